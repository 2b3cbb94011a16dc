//! Every safety rule of the force path, checked on the recording mock device.
//!
//! Device: omega.3 limits (12 N, 30 N s/m), guard defaults (50 ms ramp, 50 ms watchdog), 1 kHz
//! ticks. Exact comparisons are used where the guard must output exactly zero or pass a value
//! through untouched; 1e-12 N where a ramp factor or damping scale multiplies the force (one
//! rounding of O(1) values).

use approx::assert_relative_eq;
use hairhandle::haptics::{
    Command, CommandLog, DeviceInfo, Fault, ForceGuard, ForceRequest, GuardConfig,
    HapticCoefficients, RecordingDevice, SafeDevice,
};
use nalgebra::Vector3;
use proptest::prelude::*;

const DT: f64 = 1e-3;
const TOL: f64 = 1e-12;

fn contact(force: Vector3<f64>) -> ForceRequest {
    ForceRequest {
        force,
        damping: 0.0,
        in_contact: true,
    }
}

/// A SafeDevice on a recording mock, enabled, with the simulation fresh at t = 0.
fn setup() -> (SafeDevice<RecordingDevice>, CommandLog) {
    let dev = RecordingDevice::new(DeviceInfo::omega3());
    let log = dev.log();
    let mut safe = SafeDevice::new(dev);
    safe.enable().unwrap();
    safe.sim_updated(0.0);
    (safe, log)
}

/// Runs ticks from `t0` for `n` ticks with `req`, keeping the simulation fresh; returns the
/// time after the last tick.
fn run(safe: &mut SafeDevice<RecordingDevice>, t0: f64, n: usize, req: &ForceRequest) -> f64 {
    let mut t = t0;
    for _ in 0..n {
        safe.sim_updated(t);
        safe.command(t, req).unwrap();
        t += DT;
    }
    t
}

#[test]
fn enable_sends_zero_first_and_starts_disabled() {
    let dev = RecordingDevice::new(DeviceInfo::omega3());
    let log = dev.log();
    let mut safe = SafeDevice::new(dev);
    assert!(!safe.is_enabled());
    // Disabled: zero goes out whatever is asked.
    safe.sim_updated(0.0);
    assert_eq!(
        safe.command(0.0, &contact(Vector3::new(5.0, 0.0, 0.0)))
            .unwrap(),
        Vector3::zeros()
    );
    safe.enable().unwrap();
    let cmds = log.commands();
    assert_eq!(
        &cmds[cmds.len() - 2..],
        &[
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(true)
        ]
    );
}

#[test]
fn nan_and_inf_become_zero_and_are_counted() {
    let (mut safe, log) = setup();
    let one = Vector3::new(1.0, 0.0, 0.0);
    let t = run(&mut safe, 0.0, 100, &contact(one));
    assert_eq!(log.last_force(), Some(one), "ramp done: passes untouched");
    for bad in [
        Vector3::new(f64::NAN, 0.0, 0.0),
        Vector3::new(0.0, f64::INFINITY, 0.0),
        Vector3::new(0.0, 0.0, f64::NEG_INFINITY),
    ] {
        safe.sim_updated(t);
        assert_eq!(safe.command(t, &contact(bad)).unwrap(), Vector3::zeros());
        assert_eq!(log.last_force(), Some(Vector3::zeros()));
    }
    // NaN damping is as bad as a NaN force.
    let r = ForceRequest {
        force: one,
        damping: f64::NAN,
        in_contact: true,
    };
    assert_eq!(safe.command(t, &r).unwrap(), Vector3::zeros());
    assert_eq!(safe.guard().stats().non_finite, 4);
    // After the zero the force ramps in again instead of stepping back to 1 N.
    safe.command(t + DT, &contact(one)).unwrap();
    assert_eq!(
        log.last_force(),
        Some(Vector3::zeros()),
        "ramp restarts at 0"
    );
}

#[test]
fn force_above_max_is_clamped_keeping_direction() {
    let (mut safe, log) = setup();
    let big = Vector3::new(100.0, -50.0, 20.0);
    run(&mut safe, 0.0, 100, &contact(big));
    let f = log.last_force().unwrap();
    assert!(f.norm() <= 12.0);
    assert_relative_eq!(f.norm(), 12.0, epsilon = 1e-12);
    assert_relative_eq!(f.normalize(), big.normalize(), epsilon = TOL);
    assert!(safe.guard().stats().clamped > 0);
    // Overflowing magnitudes (|f| = inf in f64) are still finite components: clamp, not NaN.
    let huge = Vector3::new(1e308, 1e308, -1e308);
    run(&mut safe, 0.1, 1, &contact(huge));
    let f = log.last_force().unwrap();
    assert!(f.iter().all(|c| c.is_finite()) && f.norm() <= 12.0, "{f:?}");
}

#[test]
fn damping_above_the_passive_limit_is_scaled() {
    let (mut safe, log) = setup();
    // beta = 60 N s/m across at 0.1 m/s: 6 N, but the omega.3 renders only 30 N s/m: 3 N.
    let c = HapticCoefficients {
        beta: 60.0,
        friction: 10.0,
    };
    let req = ForceRequest::viscous(Vector3::new(6.0, 0.0, 0.0), &c);
    assert_eq!(req.damping, 60.0);
    run(&mut safe, 0.0, 100, &req);
    assert_relative_eq!(
        log.last_force().unwrap(),
        Vector3::new(3.0, 0.0, 0.0),
        epsilon = TOL
    );
    assert!(safe.guard().stats().damping_limited > 0);
    // The coefficient helper gives the same answer before the force is computed.
    assert_eq!(
        safe.guard().limit_damping(c),
        HapticCoefficients {
            beta: 30.0,
            friction: 5.0
        }
    );
    // Within the limit: untouched.
    let ok = ForceRequest::viscous(
        Vector3::new(2.0, 0.0, 0.0),
        &HapticCoefficients {
            beta: 20.0,
            friction: 1.0,
        },
    );
    run(&mut safe, 0.1, 1, &ok);
    assert_eq!(log.last_force(), Some(Vector3::new(2.0, 0.0, 0.0)));
}

#[test]
fn force_ramps_in_linearly_on_contact() {
    let (mut safe, _log) = setup();
    let f = Vector3::new(0.0, 4.0, 0.0);
    let t0 = 1.0;
    safe.sim_updated(t0);
    // Linear over 50 ms from the first contact tick.
    for (dt, k) in [
        (0.0, 0.0),
        (0.0125, 0.25),
        (0.025, 0.5),
        (0.05, 1.0),
        (0.08, 1.0),
    ] {
        safe.sim_updated(t0 + dt);
        let sent = safe.command(t0 + dt, &contact(f)).unwrap();
        assert_relative_eq!(sent, f * k, epsilon = TOL);
    }
}

#[test]
fn zero_on_detach_and_ramp_again_on_reattach() {
    let (mut safe, _log) = setup();
    let f = Vector3::new(2.0, 0.0, 0.0);
    let t = run(&mut safe, 0.0, 100, &contact(f));
    let detached = ForceRequest {
        force: f,
        damping: 0.0,
        in_contact: false,
    };
    safe.sim_updated(t);
    assert_eq!(
        safe.command(t, &detached).unwrap(),
        Vector3::zeros(),
        "zero on detach, even with a stale force"
    );
    safe.sim_updated(t + DT);
    assert_eq!(
        safe.command(t + DT, &contact(f)).unwrap(),
        Vector3::zeros(),
        "re-attach ramps from zero"
    );
}

#[test]
fn watchdog_zeroes_a_stale_simulation() {
    let (mut safe, _log) = setup();
    let f = Vector3::new(0.0, 0.0, 1.0);
    // No sim update after t = 0: fresh through 50 ms, stale after.
    let mut t = 0.0;
    while t <= 0.05 - DT / 2.0 {
        safe.command(t, &contact(f)).unwrap();
        t += DT;
    }
    assert!(safe.last_force().norm() > 0.9, "ramped in while fresh");
    assert_eq!(safe.command(0.0505, &contact(f)).unwrap(), Vector3::zeros());
    assert_eq!(safe.command(0.2, &contact(f)).unwrap(), Vector3::zeros());
    assert_eq!(safe.guard().stats().watchdog_trips, 1);
    // Simulation resumes: force comes back through the ramp.
    safe.sim_updated(0.3);
    assert_eq!(safe.command(0.3, &contact(f)).unwrap(), Vector3::zeros());
    safe.sim_updated(0.325);
    assert_relative_eq!(
        safe.command(0.325, &contact(f)).unwrap(),
        f * 0.5,
        epsilon = TOL
    );
}

#[test]
fn guard_without_any_sim_update_outputs_zero() {
    let mut g = ForceGuard::new(GuardConfig::for_device(&DeviceInfo::omega3()));
    assert_eq!(
        g.filter(0.0, &contact(Vector3::new(1.0, 0.0, 0.0))),
        Vector3::zeros()
    );
    // A NaN clock is treated as stale.
    g.sim_updated(0.0);
    assert_eq!(
        g.filter(f64::NAN, &contact(Vector3::new(1.0, 0.0, 0.0))),
        Vector3::zeros()
    );
}

#[test]
fn device_error_latches_loss_zeroes_and_disables() {
    let (mut safe, log) = setup();
    let f = Vector3::new(1.0, 1.0, 0.0);
    let t = run(&mut safe, 0.0, 100, &contact(f));
    log.clear();
    log.fail_next(1);
    safe.sim_updated(t);
    assert!(safe.command(t, &contact(f)).is_err());
    // The failed command, then the best-effort zero and disable.
    assert_eq!(
        log.commands(),
        vec![
            Command::SetForce(f),
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(false)
        ]
    );
    assert_eq!(safe.guard().fault(), Some(Fault::DeviceLost));
    assert!(!safe.is_enabled());
    // Later commands send zero; re-enabling is refused until the fault is cleared.
    run(&mut safe, t + DT, 10, &contact(f));
    assert!(log.forces().iter().skip(1).all(|f| *f == Vector3::zeros()));
    assert!(safe.enable().is_err());
    safe.clear_fault();
    safe.enable().unwrap();
}

#[test]
fn read_error_counts_as_device_loss() {
    let (mut safe, log) = setup();
    log.fail_next(1);
    assert!(safe.read().is_err());
    assert_eq!(safe.guard().fault(), Some(Fault::DeviceLost));
    let cmds = log.commands();
    assert_eq!(
        &cmds[cmds.len() - 2..],
        &[
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(false)
        ]
    );
}

#[test]
fn unplugged_device_still_gets_a_zero_attempt() {
    let (mut safe, log) = setup();
    run(&mut safe, 0.0, 100, &contact(Vector3::new(3.0, 0.0, 0.0)));
    log.set_lost(true);
    assert!(safe
        .command(0.1, &contact(Vector3::new(3.0, 0.0, 0.0)))
        .is_err());
    let cmds = log.commands();
    assert_eq!(
        &cmds[cmds.len() - 2..],
        &[
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(false)
        ]
    );
}

#[test]
fn solver_failure_and_exit_zero_the_force() {
    let (mut safe, log) = setup();
    let f = Vector3::new(0.0, 2.0, 0.0);
    let t = run(&mut safe, 0.0, 100, &contact(f));
    safe.raise(Fault::SolverFailure);
    let cmds = log.commands();
    assert_eq!(
        &cmds[cmds.len() - 2..],
        &[
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(false)
        ]
    );
    run(&mut safe, t, 10, &contact(f));
    assert_eq!(log.last_force(), Some(Vector3::zeros()));
    assert_eq!(safe.guard().fault(), Some(Fault::SolverFailure));

    let (mut safe, log) = setup();
    run(&mut safe, 0.0, 100, &contact(f));
    safe.shutdown().unwrap();
    let cmds = log.commands();
    let end = &cmds[cmds.len() - 5..];
    assert_eq!(end[0], Command::SetForce(Vector3::zeros()));
    assert_eq!(end[1], Command::EnableForce(false));
    assert_eq!(end[4], Command::Dropped);
}

/// The commands after the last non-zero force: zero, disable, then the device is dropped.
fn assert_zeroed_before_drop(log: &CommandLog) {
    let cmds = log.commands();
    assert_eq!(cmds.last(), Some(&Command::Dropped));
    let last_nonzero = cmds
        .iter()
        .rposition(|c| matches!(c, Command::SetForce(f) if *f != Vector3::zeros()))
        .expect("had a force");
    let tail = &cmds[last_nonzero + 1..];
    assert_eq!(
        tail,
        &[
            Command::SetForce(Vector3::zeros()),
            Command::EnableForce(false),
            Command::Dropped
        ]
    );
}

#[test]
fn zero_on_drop() {
    let (mut safe, log) = setup();
    run(&mut safe, 0.0, 100, &contact(Vector3::new(5.0, 0.0, 0.0)));
    drop(safe);
    assert_zeroed_before_drop(&log);
}

#[test]
fn zero_on_drop_while_unwinding_from_a_panic() {
    let dev = RecordingDevice::new(DeviceInfo::omega3());
    let log = dev.log();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        let mut safe = SafeDevice::new(dev);
        safe.enable().unwrap();
        run(&mut safe, 0.0, 100, &contact(Vector3::new(5.0, 0.0, 0.0)));
        panic!("force computation failed");
    }));
    assert!(result.is_err());
    assert_zeroed_before_drop(&log);
}

#[test]
fn device_without_force_never_gets_a_force() {
    let info = DeviceInfo {
        has_force: false,
        max_force: 0.0,
        ..DeviceInfo::omega3()
    };
    let dev = RecordingDevice::new(info);
    let log = dev.log();
    let mut safe = SafeDevice::new(dev);
    safe.enable().unwrap();
    run(&mut safe, 0.0, 100, &contact(Vector3::new(5.0, 0.0, 0.0)));
    assert!(log.forces().iter().all(|f| *f == Vector3::zeros()));
}

#[test]
fn config_cannot_exceed_the_device_and_bad_limits_mean_zero() {
    let dev = RecordingDevice::new(DeviceInfo::omega3());
    let cfg = GuardConfig {
        max_force: 100.0,
        max_damping: 100.0,
        ramp_time: 0.0,
        watchdog_timeout: 0.05,
    };
    let safe = SafeDevice::with_config(dev, cfg);
    assert_eq!(safe.guard().config().max_force, 12.0);
    assert_eq!(safe.guard().config().max_damping, 30.0);

    let mut g = ForceGuard::new(GuardConfig {
        max_force: f64::NAN,
        ..cfg
    });
    g.sim_updated(0.0);
    assert_eq!(
        g.filter(0.0, &contact(Vector3::new(1.0, 0.0, 0.0))),
        Vector3::zeros()
    );
}

/// Forces that stress the guard: ordinary, huge, subnormal, NaN and infinite components.
fn component() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -50.0..50.0f64,
        1 => -1e308..1e308f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MIN_POSITIVE / 4.0),
        1 => Just(0.0),
    ]
}

#[derive(Debug, Clone)]
struct Tick {
    force: [f64; 3],
    damping: f64,
    in_contact: bool,
    sim_update: bool,
    dt: f64,
}

fn tick() -> impl Strategy<Value = Tick> {
    let damping = prop_oneof![4 => 0.0..200.0f64, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => -10.0..0.0f64];
    (
        [component(), component(), component()],
        damping,
        prop::bool::weighted(0.8),
        prop::bool::weighted(0.9),
        prop_oneof![8 => Just(1e-3), 1 => 0.0..0.2f64, 1 => Just(0.0)],
    )
        .prop_map(|(force, damping, in_contact, sim_update, dt)| Tick {
            force,
            damping,
            in_contact,
            sim_update,
            dt,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Whatever is asked, every force the device receives is finite and within max_force.
    #[test]
    fn every_sent_force_is_finite_and_bounded(
        ticks in prop::collection::vec(tick(), 1..300),
        max_force in 0.1..12.0f64,
        // Also viscous requests built from random coefficients and velocities.
        beta in -5.0..100.0f64,
        friction in -5.0..100.0f64,
        v in [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64],
    ) {
        let dev = RecordingDevice::new(DeviceInfo::omega3());
        let log = dev.log();
        let cfg = GuardConfig { max_force, ..GuardConfig::for_device(&DeviceInfo::omega3()) };
        let mut safe = SafeDevice::with_config(dev, cfg);
        safe.enable().unwrap();
        let coeffs = HapticCoefficients { beta, friction };
        let v = Vector3::from(v);
        let viscous = hairhandle::haptics::haptic_force(&coeffs, &v, &Vector3::new(0.0, -1.0, 0.0));
        let mut t = 0.0;
        for (i, k) in ticks.iter().enumerate() {
            t += k.dt;
            if k.sim_update {
                safe.sim_updated(t);
            }
            let req = if i % 5 == 0 {
                ForceRequest::viscous(viscous.device_force(), &coeffs)
            } else {
                ForceRequest { force: Vector3::from(k.force), damping: k.damping, in_contact: k.in_contact }
            };
            safe.command(t, &req).unwrap();
        }
        drop(safe);
        let forces = log.forces();
        for f in &forces {
            prop_assert!(f.iter().all(|c| c.is_finite()), "non-finite {:?}", f);
            prop_assert!(f.norm() <= max_force, "|{:?}| = {} > {}", f, f.norm(), max_force);
        }
        prop_assert_eq!(forces.last().copied(), Some(Vector3::zeros()));
    }
}

/// The haptic thread owns its device: every backend must move to another thread.
#[test]
fn devices_are_send() {
    fn assert_send<T: Send>() {}
    assert_send::<SafeDevice<hairhandle::haptics::DhdDevice>>();
    #[cfg(feature = "hid")]
    assert_send::<SafeDevice<hairhandle::haptics::SpaceMouse>>();
    assert_send::<SafeDevice<hairhandle::haptics::VirtualDevice>>();
    assert_send::<SafeDevice<hairhandle::haptics::ReplayDevice>>();
    assert_send::<SafeDevice<RecordingDevice>>();
}
