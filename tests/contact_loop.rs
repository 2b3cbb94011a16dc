//! The contact law in the haptic loop (issue 10): teeth as solid capsules against every strand
//! of the wisp, driven by the simulation loop frame by frame from the tool's path.
//!
//! References, independent of the code under test: beam theory for a tooth holding a
//! cantilevered strand deflected (`3 EI delta / s^3` per fibre, with the midpoint rule's own
//! discretisation error); a second implementation of the contact law in this file (closest
//! points by sampling and golden-section search on the centreline from `placement_at`, the
//! velocity from `contact_velocity`, the penalty and friction from their closed forms in
//! `docs/contact.md`) for the third law; and bounds for bad input.

use hairhandle::haptics::{Brush, Capsule};
use hairhandle::interaction::{
    contact_velocity, triple_buffer, ContactCommand, ControlState, DynamicsFactory, ForceLaw,
    SimConfig, SimLoop, ToolReaction, ToolState, WispConfig,
};
use hairhandle::loads::ContactParams;
use hairhandle::model::kinematics::placement_at;
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for, SolverKind};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const TOOTH: f64 = 0.00075;
const L: f64 = 0.1;
const FRAME: f64 = 2e-3;

/// Teeth along y (each 15 mm long) at the given x offsets (m) from the tool point.
fn brush(offsets: &[f64]) -> Brush {
    Brush {
        handle: Capsule {
            a: Point3::new(0.0, 0.0, 1.0),
            b: Point3::new(0.0, 0.0, 1.1),
            radius: 0.001,
        },
        teeth: offsets
            .iter()
            .map(|&x| Capsule {
                a: Point3::new(x, -0.0075, 0.0),
                b: Point3::new(x, 0.0075, 0.0),
                radius: TOOTH,
            })
            .collect(),
    }
}

/// Straight 10 cm strands of 10 segments hanging from roots 3 mm apart along x, combed by
/// `brush` under the contact law; without gravity and with internal friction near critical
/// (1e-9) (so a held strand settles within a few hundred ms).
fn config(hair: HairType, strands: usize, brush: Brush) -> SimConfig {
    SimConfig {
        wisp: WispConfig {
            strands,
            rest_bend: 0.0,
            ..WispConfig::default()
        },
        hair,
        law: ForceLaw::Contact,
        brush,
        brush_orientation: UnitQuaternion::identity(),
        settle: false,
        ..SimConfig::default()
    }
}

fn cantilever_factory() -> DynamicsFactory {
    Box::new(|m: &StrandModel| {
        let mut m = m.clone();
        m.gravity = Vector3::zeros();
        m.gamma = 1e-9;
        solver_for(&m, SolverKind::Generated)
    })
}

fn sim(config: SimConfig, factory: DynamicsFactory) -> SimLoop {
    let hair = config.hair;
    let (_tx, rx) = triple_buffer(ContactCommand::initial(hair));
    SimLoop::with_factory(config, factory, rx, Vec::new(), 0.0).expect("simulation")
}

/// Runs frames `first..=last` (each `FRAME` long) with the tool at `path(t)`; calls `each`
/// after every frame.
fn drive(
    sim: &mut SimLoop,
    frames: std::ops::RangeInclusive<u64>,
    path: impl Fn(f64) -> Vector3<f64>,
    mut each: impl FnMut(&mut SimLoop),
) {
    let hair = sim.hair();
    for k in frames {
        let t = k as f64 * FRAME;
        let x = path(t);
        let v = (x - path(t - FRAME)) / FRAME;
        sim.step_with(&command_at(hair, k, t, x, v), &mut || t);
        each(sim);
    }
}

/// The tool point that puts one tooth across the straight strand hanging from the origin at
/// arclength `s`, on its -x side, overlapping it by `overlap` (m).
fn pressing(hair: HairType, s: f64, overlap: f64) -> Vector3<f64> {
    let r = ContactParams::for_hair(hair).strand_radius;
    Vector3::new(overlap - (TOOTH + r), 0.0, -s)
}

/// A tooth held still against the cantilever at `s`, overlapping the straight strand by
/// `overlap`, for 1 s: the reaction at the end and the strand's deflection at the contact.
fn held(hair: HairType, s: f64, overlap: f64) -> (ToolReaction, f64) {
    let mut sim = sim(config(hair, 1, brush(&[0.0])), cantilever_factory());
    // From 10 um away, lowered in over 50 ms (4.2 mm/s), then held still.
    drive(
        &mut sim,
        1..=500,
        |t| pressing(hair, s, -1e-5 + (overlap + 1e-5) * (t / 0.05).min(1.0)),
        |_| {},
    );
    let reaction = sim.frame().reaction.expect("the tooth holds the strand");
    let model = sim.strand_model(0).unwrap().clone();
    let (q, _) = sim.strand_state(0).unwrap();
    let p = placement_at(&model, q, reaction.s);
    (reaction, p.point.values()[0])
}

#[test]
fn a_still_tool_feels_the_deflected_strands_beam_reaction() {
    let fibres = WispConfig::default().fibres;
    let n = WispConfig::default().segments as f64;
    let overlap = 2e-4;
    let (soft, d_soft) = held(HairType::GA1, L / 2.0, overlap);
    let (stiff, d_stiff) = held(HairType::H2, L / 2.0, overlap);
    let (near, d_near) = held(HairType::GA1, L / 4.0, overlap);
    let beam = |hair: HairType, s: f64, d: f64| fibres * 3.0 * hair.properties().ei * d / s.powi(3);
    // A point load at a segment end: the midpoint rule of s^3/3 over m = N s / L segments,
    // short by 1/(4 m^2) (tests/contact_mechanics.rs measures this to 1e-5 of it).
    let midpoint = |s: f64| 1.0 / (1.0 - 0.25 / (n * s / L).powi(2)) - 1.0;
    for (hair, r, d, s) in [
        (HairType::GA1, soft, d_soft, L / 2.0),
        (HairType::H2, stiff, d_stiff, L / 2.0),
        (HairType::GA1, near, d_near, L / 4.0),
    ] {
        // The hand is pushed back along -x (the tooth presses the strand towards +x).
        let felt = -r.force.x;
        let error = felt / beam(hair, s, d) - 1.0;
        println!(
            "{hair:?} at s = {:.4} m: felt {felt:.6e} N, deflection {d:.6e} m, contacts {}, \
             error against beam theory {error:.4e} (midpoint rule {:.4e}); |F_yz| {:.2e} N",
            r.s,
            r.contacts,
            midpoint(s),
            r.force.yz().norm()
        );
        assert_eq!(r.contacts, 1);
        assert!(d > 0.5 * overlap, "{hair:?}: deflection {d}");
        // Measured |error - midpoint| below 2e-4 (the contact sits (R + r) x slope, 4 um, off
        // the segment end; the strand still settling); asserted 1e-2 of the force.
        assert!((error - midpoint(s)).abs() < 1e-2, "{hair:?} {error}");
        // At rest the force is normal: friction and damping have nearly died out (measured
        // 6e-3 of it for GA1 at L/2: the strand still creeps at the loop's tolerances).
        assert!(r.force.yz().norm() < 5e-2 * felt, "{:?}", r.force);
    }
    // Stiffer hair, and a contact nearer the root, push back harder.
    assert!(-stiff.force.x > -soft.force.x);
    assert!(-near.force.x > -soft.force.x);
}

/// The closest point of the segment `a`-`b` to `r` and its parameter in `[0, 1]`.
fn on_segment(a: &Vector3<f64>, b: &Vector3<f64>, r: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let ab = b - a;
    let u = ((r - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (u, a + ab * u)
}

/// The force of a tooth with axis `a`-`b` moving at `v_tooth` on the strand, from the
/// strand's state, by this file's own implementation of the law (`docs/contact.md`): every
/// local minimum of the distance by 4000 samples refined by golden-section search.
fn contact_force(
    model: &StrandModel,
    q: &[f64],
    v: &[f64],
    params: &ContactParams,
    (a, b, v_tooth): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
) -> Vector3<f64> {
    let point = |s: f64| Vector3::from(placement_at(model, q, s).point.values());
    let dist = |s: f64| (point(s) - on_segment(&a, &b, &point(s)).1).norm();
    let samples = 4000;
    let d: Vec<f64> = (0..=samples)
        .map(|i| dist(L * i as f64 / samples as f64))
        .collect();
    let reach = TOOTH + params.strand_radius;
    let mut total = Vector3::zeros();
    for i in 0..=samples {
        let left = if i > 0 { d[i - 1] } else { f64::INFINITY };
        let right = if i < samples { d[i + 1] } else { f64::INFINITY };
        if !(d[i] <= left && d[i] < right) || d[i] > reach + 1e-4 {
            continue;
        }
        let step = L / samples as f64;
        let (mut lo, mut hi) = (
            (i as f64 - 1.0).max(0.0) * step,
            ((i + 1) as f64 * step).min(L),
        );
        for _ in 0..200 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if dist(m1) <= dist(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let s = 0.5 * (lo + hi);
        let r = point(s);
        let (_, p) = on_segment(&a, &b, &r);
        let gap = (r - p).norm() - reach;
        if gap >= 0.0 {
            continue;
        }
        let n = (r - p).normalize();
        let (v_strand, _) = contact_velocity(model, q, v, s);
        let w = v_strand - v_tooth;
        let (pen, rate) = (-gap, -n.dot(&w));
        let law = &params.normal;
        let x = (pen / law.onset).min(1.0);
        let elastic = if pen < law.onset {
            law.stiffness * law.onset * x.powi(3) * (1.0 - 0.5 * x)
        } else {
            law.stiffness * (pen - 0.5 * law.onset)
        };
        let lambda = (elastic + law.damping * x * x * (3.0 - 2.0 * x) * rate).max(0.0);
        let slip = w - n * n.dot(&w);
        let eps = params.friction.slip_scale;
        let friction =
            -slip * (params.friction.mu * lambda / (slip.norm_squared() + eps * eps).sqrt());
        total += n * lambda + friction;
    }
    total
}

#[test]
fn the_hand_feels_minus_the_fibres_times_the_forces_on_all_strands() {
    // Three teeth 4 mm apart across three strands 3 mm apart, moving across the wisp at 5 cm/s
    // 5 cm below the roots: several teeth on several strands at once.
    let hair = HairType::GC3;
    let offsets = [-0.004, 0.0, 0.004];
    let mut sim = sim(config(hair, 3, brush(&offsets)), cantilever_factory());
    let path = |t: f64| Vector3::new(-0.008 + 0.05 * t, 0.0, -0.05);
    let params = ContactParams::for_hair(hair);
    let fibres = WispConfig::default().fibres;
    let (mut checked, mut most, mut largest) = (0, 0, 0.0f64);
    drive(&mut sim, 1..=160, path, |sim| {
        let Some(r) = sim.frame().reaction else {
            return;
        };
        let t = sim.time();
        let v_tooth = (path(t) - path(t - FRAME)) / FRAME;
        let mut sum = Vector3::zeros();
        for i in 0..3 {
            let model = sim.strand_model(i).unwrap().clone();
            let (q, v) = sim.strand_state(i).unwrap();
            for &dx in &offsets {
                let c = path(t) + Vector3::new(dx, 0.0, 0.0);
                let tooth = (
                    c - Vector3::new(0.0, 0.0075, 0.0),
                    c + Vector3::new(0.0, 0.0075, 0.0),
                    v_tooth,
                );
                sum += contact_force(&model, q, v, &params, tooth);
            }
        }
        let expected = -sum * fibres;
        let err = (r.force - expected).norm() / expected.norm();
        // Measured up to 1.4e-4 (2e-6 in most frames). Not traced to its source yet: the
        // strand's velocity at the contact is the generated solver's J(s) v in the loop and a
        // dual-number pass through `placement_at` here; asserted 1e-3.
        assert!(
            err < 1e-3,
            "t = {t}: reaction {} against {expected} ({err:.2e})",
            r.force
        );
        checked += 1;
        most = most.max(r.contacts);
        largest = largest.max(err);
    });
    println!("{checked} frames checked, up to {most} contacts at once, largest relative difference {largest:.2e}");
    assert!(checked > 50, "{checked}");
    assert!(most >= 3, "{most}");
}

/// A tool inside a strand at attach: a tooth that appears with the strand's centreline inside
/// its core threads the strand (no force) instead of expelling it; any reaction stays finite
/// and within the bound of the penalty at full overlap, `fibres (k (R + r) + c |v|)`.
/// (Contacts at s = 0 and s = L through the loop: not covered yet.)
#[test]
fn bad_contacts_give_bounded_reactions() {
    let hair = HairType::H1;
    let params = ContactParams::for_hair(hair);
    let fibres = WispConfig::default().fibres;
    let reach = TOOTH + params.strand_radius;
    let cases = [
        // The tooth's axis through the strand at mid-length at the first frame.
        (
            "inside at attach",
            Vector3::new(0.0, 0.0, -L / 2.0),
            Vector3::zeros(),
        ),
        // Pressing on the root (clamped: it cannot move away), 20 um deep, moving into it at
        // 1 mm/s.
        (
            "at the root",
            Vector3::new(-reach + 2e-5, 0.0, 0.0),
            Vector3::new(0.001, 0.0, 0.0),
        ),
        // Across the strand 1 mm above the tip, 20 um deep, sliding off the tip at 2 cm/s.
        (
            "at the tip",
            Vector3::new(-reach + 2e-5, 0.0, -L + 1e-3),
            Vector3::new(0.0, 0.0, -0.02),
        ),
    ];
    for (name, x0, v) in cases {
        let mut sim = sim(config(hair, 1, brush(&[0.0])), cantilever_factory());
        let mut seen = 0;
        drive(
            &mut sim,
            1..=100,
            |t| x0 + v * t,
            |sim| {
                let Some(r) = sim.frame().reaction else {
                    return;
                };
                seen += 1;
                let bound = fibres
                    * (params.normal.stiffness * reach + params.normal.damping * (v.norm() + 1.0));
                assert!(
                    r.force.iter().all(|f| f.is_finite()),
                    "{name}: {:?}",
                    r.force
                );
                assert!(
                    r.force.norm() <= bound,
                    "{name}: {} > {bound}",
                    r.force.norm()
                );
                assert!(r
                    .stiffness
                    .iter()
                    .chain(r.damping.iter())
                    .all(|x| x.is_finite()));
            },
        );
        assert_eq!(sim.frame().failures, 0, "{name}");
        if name == "inside at attach" {
            assert_eq!(seen, 0, "{name}: a threaded strand is not pushed");
        } else {
            assert!(seen > 0, "{name}: no contact");
        }
        println!(
            "{name}: {seen} frames with a reaction, last {:?}",
            sim.frame().reaction.map(|r| r.force)
        );
    }
}

/// Equations that return NaN from every residual once `fail` is set.
struct FailingAfter {
    inner: Box<dyn hairhandle::dynamics::StrandDynamics>,
    fail: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl hairhandle::dynamics::StrandDynamics for FailingAfter {
    fn model(&self) -> &StrandModel {
        self.inner.model()
    }
    fn set_contact(
        &mut self,
        c: Option<hairhandle::dynamics::PointForce>,
    ) -> Result<(), hairhandle::dynamics::ContactUnsupported> {
        self.inner.set_contact(c)
    }
    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]) {
        self.inner.residual(y, yp, res);
        if self.fail.load(std::sync::atomic::Ordering::SeqCst) {
            res.iter_mut().for_each(|r| *r = f64::NAN);
        }
    }
    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut nalgebra::DMatrix<f64>) {
        self.inner.jacobian(cj, y, yp, jac);
    }
    fn mass_matrix(&mut self, q: &[f64], m: &mut nalgebra::DMatrix<f64>) {
        self.inner.mass_matrix(q, m);
    }
    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]) {
        self.inner.forces(q, v, f);
    }
    fn point_jacobian(
        &mut self,
        q: &[f64],
        s: f64,
        jac: &mut nalgebra::DMatrix<f64>,
    ) -> Vector3<f64> {
        self.inner.point_jacobian(q, s, jac)
    }
    fn centreline(&mut self, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
        self.inner.centreline(q, per_segment)
    }
    fn name(&self) -> String {
        format!("failing {}", self.inner.name())
    }
}

/// Through the haptic loop and its guard (lockstep, scripted virtual device): the tool pushes a
/// strand, the reaction reaches the device within the guard's limit and never as NaN, and a
/// solver failure mid-stroke drops the force to zero at once and keeps it there.
#[test]
fn a_solver_failure_mid_stroke_drops_the_felt_force_to_zero() {
    use hairhandle::haptics::{Clock, DeviceInfo, StrokeScript, VirtualDevice, Waypoint};
    use hairhandle::interaction::{InteractionConfig, Lockstep, ToolMapping};
    let hair = HairType::GA1;
    let mut session = InteractionConfig {
        sim: config(hair, 1, brush(&[0.0])),
        ..InteractionConfig::default()
    };
    session.haptic.brush = brush(&[0.0]);
    session.haptic.mapping = ToolMapping {
        offset: Vector3::zeros(),
        axes: UnitQuaternion::identity(),
        brush: UnitQuaternion::identity(),
    };
    // Device coordinates = world: 1 mm clear of the strand at mid-length, then across it at
    // 2 cm/s, pushing it 5 mm.
    let at = |x: f64, speed: f64| Waypoint {
        position: Point3::new(x, 0.0, -0.05),
        speed,
        pause: 0.0,
    };
    let script =
        StrokeScript::new("push", vec![at(-0.0018, 0.02), at(0.005, 0.02)], vec![]).unwrap();
    let fail = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let switch = fail.clone();
    let factory: DynamicsFactory = Box::new(move |m: &StrandModel| {
        Ok(Box::new(FailingAfter {
            inner: solver_for(m, SolverKind::Generated)?,
            fail: switch.clone(),
        }) as Box<dyn hairhandle::dynamics::StrandDynamics>)
    });
    // The tooth touches at about 0.07 s and the stroke ends at 0.3 s: the equations fail from
    // 0.15 s on, mid-stroke, while it pushes.
    const FAIL_AT: f64 = 0.15;
    let device = VirtualDevice::scripted(script, Clock::Stepped { dt: session.period });
    let mut ls = Lockstep::new(Box::new(device), &session, Some(factory)).unwrap();
    let controls = ControlState::new(hair);
    let max_force = DeviceInfo::omega3().max_force;
    let (mut pushed, mut failed_at) = (0.0f64, None);
    while ls.time() < 0.3 {
        if ls.time() >= FAIL_AT {
            fail.store(true, std::sync::atomic::Ordering::SeqCst);
        }
        let r = ls.tick(&controls).unwrap();
        assert!(r.sent.iter().all(|f| f.is_finite()), "{:?}", r.sent);
        assert!(r.sent.norm() <= max_force, "{}", r.sent.norm());
        if r.failures > 0 {
            failed_at.get_or_insert(r.time);
            assert_eq!(
                r.sent,
                Vector3::zeros(),
                "force after a failure at {}",
                r.time
            );
        } else {
            pushed = pushed.max(r.felt.norm());
        }
    }
    let failed_at = failed_at.unwrap_or_else(|| panic!("no failure reported after {FAIL_AT} s"));
    println!("largest force felt before the failure {pushed:.3e} N, failure at {failed_at:.3} s");
    assert!(pushed > 0.0);
    // Reported within the frame after the equations start failing (2 ms frames).
    assert!(
        (FAIL_AT..FAIL_AT + 0.01).contains(&failed_at),
        "{failed_at}"
    );
}

/// One command of the tool at `x` (m) at time `t` (s), tick `seq`.
fn command_at(
    hair: HairType,
    seq: u64,
    t: f64,
    x: Vector3<f64>,
    v: Vector3<f64>,
) -> ContactCommand {
    ContactCommand {
        seq,
        time: t,
        tool: ToolState {
            position: Point3::from(x),
            velocity: v,
        },
        contact: None,
        controls: ControlState::new(hair),
    }
}

#[test]
fn a_loop_that_falls_behind_drops_time_instead_of_lengthening_its_frames() {
    // The tooth 10 um off the strand at L/2 for 20 ms, then (the loop stalled for 1 s) the next
    // command has it 0.3 mm further in. The loop integrates only max_frame (20 ms) of that
    // second, the tooth pressing in over it, and drops the rest: the strands then match a
    // second run that received the same motion as ten 2 ms frames over those 20 ms (a
    // reference computed without any slip), instead of having run a 1 s frame.
    let hair = HairType::GA1;
    let max_frame = SimConfig::default().max_frame;
    let start = pressing(hair, L / 2.0, -1e-5);
    let end = pressing(hair, L / 2.0, 3e-4);
    let mut slipping = sim(config(hair, 1, brush(&[0.0])), cantilever_factory());
    let mut reference = sim(config(hair, 1, brush(&[0.0])), cantilever_factory());
    for sim in [&mut slipping, &mut reference] {
        drive(sim, 1..=10, |_| start, |_| {});
    }
    let t0 = 10.0 * FRAME;
    let v = (end - start) / max_frame;
    slipping.step_with(&command_at(hair, 11, t0 + 1.0, end, v), &mut || t0 + 1.0);
    for k in 1..=10u64 {
        let t = t0 + k as f64 * FRAME;
        let x = start + (end - start) * (k as f64 * FRAME / max_frame);
        reference.step_with(&command_at(hair, 10 + k, t, x, v), &mut || t);
    }
    let slipped = slipping.frame().counters.slipped;
    println!(
        "slipped {slipped} s; strand time {} s (reference {} s); commands at {} s",
        slipping.strand_time(),
        reference.strand_time(),
        slipping.time()
    );
    assert!((slipped - (1.0 - max_frame)).abs() < 1e-12, "{slipped}");
    assert!((slipping.strand_time() - reference.strand_time()).abs() < 1e-12);
    assert_eq!(reference.frame().counters.slipped, 0.0);
    let (q, _) = slipping.strand_state(0).unwrap();
    let (q_ref, _) = reference.strand_state(0).unwrap();
    let scale = q_ref.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = q
        .iter()
        .zip(q_ref)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let (f, f_ref) = (
        slipping.frame().reaction.expect("pressed").force,
        reference.frame().reaction.expect("pressed").force,
    );
    println!(
        "curvatures: max |q| {scale:.3e} rad/m, max difference {diff:.3e}; felt {:.4e} N against {:.4e} N (relative difference {:.2e})",
        f.norm(),
        f_ref.norm(),
        (f - f_ref).norm() / f_ref.norm()
    );
    // The strand is pressed: a visible deflection, not a trivial agreement at rest. Measured:
    // curvatures 1.6e-6 of max |q| apart, forces 1.5e-5 (IDA's error at rtol 1e-4 over one
    // 20 ms frame against ten 2 ms ones); bounds 1e-4 and 1e-3, 60x and 70x above.
    assert!(scale > 1e-2, "{scale}");
    assert!(diff < 1e-4 * scale, "{diff} of {scale}");
    assert!(
        (f - f_ref).norm() < 1e-3 * f_ref.norm(),
        "{f} against {f_ref}"
    );
}
