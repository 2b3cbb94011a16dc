//! The 1 kHz force between simulation frames (issue 10, deliverable 5), on scripted comb
//! strokes in lockstep (virtual device, stepped clock, 2 ms frames):
//! - the local linear model (the law in series with the strand's mobility) predicts the next
//!   frame's reaction better than a zero-order hold, and better than the strand frozen;
//! - the force sent never changes between ticks by more than the guard's ramp step;
//! - energy: what the user puts in is at least what the coupling and the wisp store;
//! - a stroke that makes a sampled environment active is caught by the passivity observer
//!   and made passive by the controller, through the virtual device and the guard;
//! - NaN and stale device samples render a finite, bounded force that falls to zero.

use hairhandle::dynamics::energy;
use hairhandle::haptics::{
    Clock, CouplingGains, DeviceError, DeviceInfo, DeviceSample, ForceRequest, HapticDevice,
    LinearEnvironment, PassivityController, SafeDevice, StrokeScript, VirtualCoupling,
    VirtualDevice, Waypoint,
};
use hairhandle::interaction::{
    coefficients, comb_session, contact_velocity, ControlState, InteractionConfig, Lockstep,
    StrokeSpeeds, TickReport, ToolReaction, WispConfig,
};
use hairhandle::model::HairType;
use nalgebra::{Matrix3, Point3, Vector3};

fn config(hair: HairType) -> InteractionConfig {
    let mut config = InteractionConfig::default();
    config.sim.wisp = WispConfig {
        strands: 3,
        ..WispConfig::default()
    };
    config.sim.hair = hair;
    config
}

/// Runs `hair`'s first block (along and across strokes) tick by tick, calling `each` after
/// every tick with the lockstep session and the tick's report.
fn run_block(
    hair: HairType,
    device: Option<Box<dyn FnOnce(VirtualDevice) -> hairhandle::interaction::BoxedDevice>>,
    mut each: impl FnMut(&mut Lockstep, &TickReport),
) -> hairhandle::interaction::Block {
    let config = config(hair);
    let session = comb_session(&config.haptic.mapping, &[hair], StrokeSpeeds::default()).unwrap();
    let virt =
        VirtualDevice::scripted(session.script.clone(), Clock::Stepped { dt: config.period });
    let boxed = match device {
        Some(wrap) => wrap(virt),
        None => Box::new(virt),
    };
    let mut ls = Lockstep::new(boxed, &config, None).unwrap();
    let controls = ControlState::new(hair);
    let block = session.blocks[0];
    while ls.time() < block.end {
        let r = ls.tick(&controls).unwrap();
        each(&mut ls, &r);
    }
    block
}

/// The law's damping on the wisp with the strand frozen (the model before this one), from
/// the strand's state at the frame: `beta (I - n n^T) + f n n^T`.
fn frozen_damping(ls: &Lockstep, r: &ToolReaction, hair: HairType) -> Matrix3<f64> {
    let model = ls.sim().strand_model(r.strand).unwrap();
    let (q, v) = ls.sim().strand_state(r.strand).unwrap();
    let (_, n) = contact_velocity(model, q, v, r.s);
    let c = coefficients(hair);
    Matrix3::identity() * c.beta + n * n.transpose() * (c.friction - c.beta)
}

#[test]
fn the_local_model_predicts_the_next_frame_better_than_zero_order_hold() {
    for hair in [HairType::GA1, HairType::H2] {
        // (reaction, frozen damping) of each frame, in order.
        let mut frames: Vec<(ToolReaction, Matrix3<f64>)> = Vec::new();
        let block = run_block(hair, None, |ls, _| {
            let Some(r) = ls.frame().reaction else {
                return;
            };
            if frames.last().is_some_and(|(p, _)| p.time == r.time) {
                return;
            }
            let b = frozen_damping(ls, &r, hair);
            frames.push((r, b));
        });
        // After the attach ramps (coupling 20 ms, guard 50 ms), within either stroke.
        let settled = |t: f64| {
            (t > block.along.0 + 0.06 && t < block.along.1)
                || (t > block.across.0 + 0.06 && t < block.across.1)
        };
        let (mut zoh, mut model, mut frozen, mut pairs) = (0.0, 0.0, 0.0, 0);
        for w in frames.windows(2) {
            let ((r0, b0), (r1, _)) = (w[0], w[1]);
            if r0.strand != r1.strand || !settled(r0.time) || !settled(r1.time) {
                continue;
            }
            let x = r1.tool_position;
            let v = r1.tool_velocity;
            let predicted = r0.at_state(&x, &v);
            let held_frozen = r0.force - b0 * (v - r0.tool_velocity);
            zoh += (r0.force - r1.force).norm_squared();
            model += (predicted - r1.force).norm_squared();
            frozen += (held_frozen - r1.force).norm_squared();
            pairs += 1;
        }
        let rms = |e: f64| (e / pairs as f64).sqrt();
        println!(
            "{hair:?}: {pairs} frame pairs; rms error of the next frame's force: zero-order hold {:.3e} N, frozen strand {:.3e} N, local model {:.3e} N",
            rms(zoh),
            rms(frozen),
            rms(model)
        );
        assert!(pairs > 100, "{hair:?}: {pairs} pairs");
        assert!(
            model < zoh,
            "{hair:?}: local model {} N^2 vs zero-order hold {} N^2",
            model,
            zoh
        );
        assert!(
            model <= frozen,
            "{hair:?}: local model {} N^2 vs frozen strand {} N^2",
            model,
            frozen
        );
    }
}

#[test]
fn the_force_never_jumps_by_more_than_the_guard_ramp_step() {
    // The guard ramps a force in over 50 ms up to 12 N: at most 12 * 1e-3 / 0.05 = 0.24 N per
    // 1 ms tick. Frames arrive every 2 ticks; neither they nor the contact changes may make
    // the force step by more.
    // A detach is different: the guard zeroes the force at once by design (rule 3), so only
    // ticks that hold the same strand as the tick before count.
    let info = DeviceInfo::omega3();
    let step = info.max_force * 1e-3 / 0.05;
    for hair in [HairType::GA1, HairType::H2] {
        let mut last = (Vector3::zeros(), None);
        let mut largest: f64 = 0.0;
        let mut at_detach: f64 = 0.0;
        let mut nonzero = 0;
        run_block(hair, None, |_, r| {
            let held = r.contact.map(|c| c.strand);
            let jump = (r.sent - last.0).norm();
            if held.is_some() && held == last.1 {
                largest = largest.max(jump);
            } else {
                at_detach = at_detach.max(jump);
            }
            nonzero += usize::from(r.sent != Vector3::zeros());
            last = (r.sent, held);
        });
        println!("{hair:?}: largest tick-to-tick force change {largest:.4} N in contact (limit {step} N), {at_detach:.4} N at a contact change");
        assert!(nonzero > 500, "{hair:?}: {nonzero} ticks with force");
        assert!(largest <= step, "{hair:?}: {largest} N > {step} N");
    }
}

#[test]
fn the_user_puts_in_at_least_what_the_coupling_and_the_wisp_store() {
    // Energy at the device port, E_in = -sum f_k . (x_{k+1} - x_k) (the work of each held
    // force over the device's motion), against the energy stored behind it: the coupling's
    // spring plus the wisp's mechanical energy (fibres x each strand's kinetic, elastic and
    // gravity energy), both from the stroke's settled start, when the guard's ramp is over
    // (during it the guard renders less than the strand receives, by design). The rest is
    // dissipated (the law's damper, internal friction, air, the coupling's damper) and must
    // not be negative.
    let hair = HairType::GA1;
    let fibres = config(hair).sim.wisp.fibres;
    let mut samples: Vec<(f64, f64, f64)> = Vec::new(); // (t, E_in, stored)
    let mut e_in = 0.0;
    let mut last: Option<(Vector3<f64>, Vector3<f64>)> = None;
    let mut frame_seen = u64::MAX;
    let mut observer = (0.0, 0, 0.0);
    // The observer's reserve at the end of each contact, and at the first tick of the next.
    let (mut touching, mut reserve_before, mut restarts) = (false, 0.0, Vec::new());
    let block = run_block(hair, None, |ls, r| {
        if r.reaction.is_some() && !touching {
            restarts.push((reserve_before, r.passivity.energy));
        }
        touching = r.reaction.is_some();
        reserve_before = ls.haptic().passivity().energy();
        let x = r.device_tool.position.coords;
        if let Some((x0, f0)) = last {
            e_in += -f0.dot(&(x - x0));
        }
        last = Some((x, r.felt));
        let seq = ls.frame().seq;
        if seq == frame_seen {
            return;
        }
        frame_seen = seq;
        let wisp: f64 = (0..3)
            .map(|i| {
                let m = ls.sim().strand_model(i).unwrap();
                let (q, v) = ls.sim().strand_state(i).unwrap();
                energy(m, q, v).total()
            })
            .sum::<f64>()
            * fibres;
        samples.push((r.time, e_in, ls.haptic().coupling_energy() + wisp));
        let pc = ls.haptic().passivity();
        observer = (pc.min_energy(), pc.active_ticks(), pc.dissipated());
    });
    // The tick's own observer over the whole block (attach ramps included): the port never
    // went below zero (measured: never below 0 J, no active tick; the bound is the rounding
    // of a sum of ~1e-5 J terms).
    println!(
        "tick's observer: lowest energy {:.3e} J, {} ticks it found active, {:.3e} J dissipated by the controller",
        observer.0, observer.1, observer.2
    );
    assert!(observer.0 >= -1e-12, "observer: {} J", observer.0);
    // Each contact starts the observer from zero (the along stroke's reserve is not spent by
    // the across stroke), and there was a reserve to drop.
    println!("reserve at the end of a contact and at the next one's first tick: {restarts:?}");
    assert!(restarts.len() >= 2, "{restarts:?}");
    assert!(restarts.iter().all(|&(_, at)| at == 0.0), "{restarts:?}");
    assert!(
        restarts.iter().any(|&(before, _)| before > 1e-4),
        "{restarts:?}"
    );
    for (t0, t1) in [block.along, block.across] {
        let start = t0 + 0.06;
        let s: Vec<_> = samples
            .iter()
            .filter(|(t, _, _)| *t >= start && *t < t1)
            .collect();
        assert!(s.len() > 50);
        let (_, e0, st0) = *s[0];
        let mut worst = f64::INFINITY;
        let mut total_in: f64 = 0.0;
        for (_, e, st) in &s {
            let dissipated = (e - e0) - (st - st0);
            worst = worst.min(dissipated);
            total_in = total_in.max(e - e0);
        }
        println!(
            "stroke [{t0:.2}, {t1:.2}] s: user put in {total_in:.3e} J; least dissipated so far {worst:.3e} J"
        );
        assert!(total_in > 1e-4, "{total_in}");
        // Measured: -5e-7 J of 3e-2 J put in (GA1 along), the energy mismatch of the local
        // model between frames; 1e-3 of the energy put in is 60x above that.
        assert!(worst >= -1e-3 * total_in, "dissipation {worst} J < 0");
    }
}

/// A stiff environment updated at a simulation frame rate, zero-order held between frames:
/// a spring of 1000 N/m around the origin, sampled every `frame` ticks at the proxy's position
/// with no local model (the rendering SOFA users complain of).
fn sampled_spring_stroke(passivity: bool) -> (PassivityController, f64, f64) {
    let dt = 1e-3;
    // 10 mm back and forth at 0.2 m/s (50 ms a leg, 10 Hz) for 2 s, through the virtual
    // device.
    let points = (0..=40)
        .map(|i| Waypoint {
            position: Point3::new(if i % 2 == 0 { -0.005 } else { 0.005 }, 0.0, 0.0),
            speed: 0.2,
            pause: 0.0,
        })
        .collect();
    let script = StrokeScript::new("oscillation", points, Vec::new()).unwrap();
    let mut dev = SafeDevice::new(VirtualDevice::scripted(script, Clock::Stepped { dt }));
    dev.enable().unwrap();
    let mut coupling = VirtualCoupling::new(CouplingGains::default());
    let mut pc = PassivityController::new(dev.guard().config().max_damping, passivity);
    let k_env = 1000.0;
    let frame = 20;
    let mut env = LinearEnvironment {
        force: Vector3::zeros(),
        stiffness: Matrix3::zeros(),
        damping: Matrix3::zeros(),
        position: Vector3::zeros(),
        velocity: Vector3::zeros(),
    };
    let mut proxy = Vector3::zeros();
    let (mut e_in, mut last) = (0.0, None::<(Vector3<f64>, Vector3<f64>)>);
    let mut largest: f64 = 0.0;
    for k in 0..2000 {
        let t = k as f64 * dt;
        let s = dev.read().unwrap();
        let x = s.position.coords;
        let v = s.velocity.unwrap_or_default();
        if let Some((x0, f0)) = last {
            e_in += -f0.dot(&(x - x0));
        }
        pc.observe(&x);
        if k % frame == 0 {
            env.force = -proxy * k_env;
            dev.sim_updated(t);
        }
        let step = coupling.step(dt, &x, &v, Some(&env));
        proxy = step.position;
        let (f, action) = pc.control(&step.force, &v, dt);
        let request = ForceRequest {
            force: f,
            damping: action.damping,
            in_contact: true,
        };
        let sent = dev.command(t, &request).unwrap();
        pc.sent(&sent, &action, &v, dt);
        largest = largest.max(sent.norm());
        last = Some((x, sent));
    }
    (pc, e_in, largest)
}

#[test]
fn the_observer_catches_an_active_stroke_and_the_controller_makes_it_passive() {
    let (off, e_off, _) = sampled_spring_stroke(false);
    let (on, e_on, largest) = sampled_spring_stroke(true);
    println!(
        "sampled spring: without control E_in = {e_off:.3e} J (min {:.3e} J, {} active ticks); with control E_in = {e_on:.3e} J (min {:.3e} J), {:.3e} J dissipated, largest force {largest:.2} N",
        off.min_energy(),
        off.active_ticks(),
        on.min_energy(),
        on.dissipated()
    );
    // Without control the loop returns more than it got: the observer's energy and the
    // independent sum here both go negative.
    assert!(off.min_energy() < -1e-3, "{}", off.min_energy());
    assert!(e_off < -1e-3, "{e_off}");
    // With control the port is passive up to the one-tick prediction error of v T against
    // the real displacement, nonzero only at a reversal: |f| |dv| T^2 <= 5 N * 0.4 m/s *
    // 1e-6 s^2 = 2e-6 J (measured: -3e-17 J, rounding); -1e-5 J allows five of them.
    assert!(on.min_energy() > -1e-5, "{}", on.min_energy());
    assert!(e_on > -1e-5, "{e_on}");
    assert!(on.dissipated() > 0.0);
    assert!(largest.is_finite() && largest <= 12.0);
}

/// A scripted device that, from `from` s on, returns NaN positions (`nan`) or the same sample
/// again and again (stale).
struct Glitchy {
    inner: VirtualDevice,
    from: f64,
    nan: bool,
    frozen: Option<DeviceSample>,
}

impl HapticDevice for Glitchy {
    fn info(&self) -> &DeviceInfo {
        self.inner.info()
    }
    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        let s = self.inner.read()?;
        if s.time < self.from {
            return Ok(s);
        }
        if self.nan {
            return Ok(DeviceSample {
                position: Point3::new(f64::NAN, 0.0, 0.0),
                velocity: Some(Vector3::new(f64::NAN, 0.0, 0.0)),
                ..s
            });
        }
        Ok(*self.frozen.get_or_insert(s))
    }
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.inner.set_force(f)
    }
    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        self.inner.enable_force(on)
    }
}

#[test]
fn nan_or_stale_device_samples_give_a_bounded_force_that_falls_to_zero() {
    let hair = HairType::GA1;
    // Find a time well inside the across stroke, when the force is on.
    let session = comb_session(
        &config(hair).haptic.mapping,
        &[hair],
        StrokeSpeeds::default(),
    )
    .unwrap();
    let from = session.blocks[0].across.0 + 0.2;
    for nan in [true, false] {
        let mut before = Vector3::zeros();
        let mut after: Vec<(f64, Vector3<f64>, bool)> = Vec::new();
        run_block(
            hair,
            Some(Box::new(move |v| {
                Box::new(Glitchy {
                    inner: v,
                    from,
                    nan,
                    frozen: None,
                })
            })),
            |_, r| {
                assert!(r.sent.iter().all(|c| c.is_finite()) && r.sent.norm() <= 12.0);
                assert!(r.tool.position.iter().all(|c| c.is_finite()));
                if r.time < from {
                    before = r.sent;
                } else {
                    after.push((r.time, r.sent, r.sample_ok));
                }
            },
        );
        assert!(before.norm() > 1e-3, "force on before the glitch: {before}");
        // NaN: zero from the first bad sample. Stale: held for STALE_SAMPLE_TICKS ticks
        // (the repeated sample still says where the device is), then zero.
        let held = if nan { 0 } else { 3 };
        // The sample's time itself stops at `from` for a stale device: the first stale
        // reading is the frozen one, usable; the next 3 are within the allowance.
        let allowed = if nan { 0 } else { held + 1 };
        for (i, (t, f, ok)) in after.iter().enumerate() {
            if i >= allowed {
                assert!(!ok, "nan = {nan}: sample at {t} s counted usable");
                assert_eq!(*f, Vector3::zeros(), "nan = {nan}: {f} at {t} s");
            }
        }
        assert!(after.len() > 100);
    }
}

/// The mobility from the solver's iteration matrix against a second computation from other
/// entry points: `J (cj M + D + K / cj)^-1 J^T` with `M` from `mass_matrix`, and `K = -df/dq`,
/// `D = -df/dv` by central differences of the hand-written `forces`, at the rest equilibrium
/// (v = 0, v' = 0, so the `dM/dq v'` terms vanish). At the root (s = 0) nothing moves.
#[test]
fn the_mobility_matches_mass_damping_and_stiffness_by_finite_differences() {
    use hairhandle::dynamics::{Handwritten, StrandDynamics};
    use hairhandle::interaction::{settle, CoupledStrand};
    use hairhandle::model::kinematics::point_jacobian;
    use hairhandle::solver::{solver_for, SolverKind};
    use nalgebra::DMatrix;

    let model = WispConfig::default().model(HairType::GA1, 0);
    let q = settle(&model).unwrap();
    let n = q.len();
    let zero = vec![0.0; n];
    let h = 2e-3;
    let cj = 1.0 / h;
    let mut hw = Handwritten::new(model.clone());
    let mut m = DMatrix::zeros(n, n);
    hw.mass_matrix(&q, &mut m);
    let (mut k, mut d) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let eps = 1e-6;
    for i in 0..n {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[i] += eps;
        qm[i] -= eps;
        hw.forces(&qp, &zero, &mut fp);
        hw.forces(&qm, &zero, &mut fm);
        for r in 0..n {
            k[(r, i)] = -(fp[r] - fm[r]) / (2.0 * eps);
        }
        let mut vp = zero.clone();
        let mut vm = zero.clone();
        vp[i] = eps;
        vm[i] = -eps;
        hw.forces(&q, &vp, &mut fp);
        hw.forces(&q, &vm, &mut fm);
        for r in 0..n {
            d[(r, i)] = -(fp[r] - fm[r]) / (2.0 * eps);
        }
    }
    let s_mat = &m * cj + &d + &k / cj;
    for kind in [SolverKind::Generated, SolverKind::Handwritten] {
        let dynamics = solver_for(&model, kind).unwrap();
        let mut strand = CoupledStrand::new(dynamics, 0.0, &q, &zero, 1e-8, 1e-10).unwrap();
        for s in [0.03, 0.06, 0.1] {
            let j = point_jacobian(&model, &q, s);
            let reference = &j * s_mat.clone().lu().solve(&j.transpose()).unwrap();
            let a = strand.contact_mobility(s, h).unwrap();
            let err = (a - Matrix3::from_iterator(reference.iter().copied())).norm();
            let scale = reference.norm();
            println!("{kind:?} s = {s}: |A| = {scale:.3e} m/(N s), difference {err:.2e}");
            // Central differences with 1e-6 steps: measured relative difference 3e-9 (both
            // solvers, mid-strand and at the tip s = L = 0.1 m); the bound is 30x that.
            assert!(err <= 1e-7 * scale, "{kind:?} s = {s}: {err} vs {scale}");
        }
        let root = strand.contact_mobility(0.0, h).unwrap();
        assert!(root.norm() <= 1e-12, "{root}");
        assert!(strand.contact_mobility(0.05, 0.0).is_none());
        assert!(strand.contact_mobility(0.05, f64::NAN).is_none());
    }
}

#[test]
fn bad_coupling_gains_are_refused_with_a_typed_error() {
    use hairhandle::haptics::{CouplingError, RecordingDevice};
    use hairhandle::interaction::{
        triple_buffer, ContactCommand, FailureSignal, HapticConfig, HapticLoop, StrandFrame,
    };
    for (stiffness, damping, what) in [
        (f64::NAN, 1.0, "stiffness"),
        (2000.0, -1.0, "damping"),
        (f64::INFINITY, 1.0, "stiffness"),
    ] {
        let (cmd_tx, _cmd_rx) = triple_buffer(ContactCommand::initial(HairType::GA1));
        let (_frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
        let config = HapticConfig {
            coupling: Some(CouplingGains { stiffness, damping }),
            ..HapticConfig::default()
        };
        let dev = RecordingDevice::new(DeviceInfo::omega3());
        let log = dev.log();
        let err = HapticLoop::new(
            dev,
            &config,
            frame_rx,
            FailureSignal::new(),
            cmd_tx,
            ControlState::new(HairType::GA1),
        )
        .err()
        .expect("refused");
        match &err {
            DeviceError::Coupling(CouplingError::Gain { what: w, .. }) => assert_eq!(*w, what),
            e => panic!("{e}"),
        }
        assert!(
            format!("{err}").contains(what),
            "the message names the gain: {err}"
        );
        // Refused before the actuators were enabled.
        assert!(log.forces().iter().all(|f| *f == Vector3::zeros()));
    }
}
