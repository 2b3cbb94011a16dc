//! The safety rules end to end, on the recording mock device: zero force after stop, on a
//! solver failure and on a stalled simulation, and never a non-finite or too large force.
//!
//! The device follows the scripted comb session in its own time (1 ms per read), so the
//! strokes are the same whatever the thread timing; the threaded tests correlate ticks with
//! wall time through the reads' time stamps and use margins of tens of milliseconds.

use hairhandle::dynamics::{ContactUnsupported, PointForce, StrandDynamics};
use hairhandle::haptics::{Command, CommandLog, DeviceInfo, RecordingDevice};
use hairhandle::interaction::{
    comb_session, triple_buffer, CombSession, ContactCommand, ControlState, DynamicsFactory,
    HapticConfig, HapticLoop, Interaction, InteractionConfig, SimConfig, SimLoop, StrandFrame,
    StrokeSpeeds, WispConfig,
};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::SolverKind;
use nalgebra::{DMatrix, Vector3};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Threaded tests share 2 cores: run them one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

fn config() -> (InteractionConfig, CombSession) {
    let mut config = InteractionConfig::default();
    config.sim.wisp = WispConfig {
        strands: 3,
        ..WispConfig::default()
    };
    config.sim.hair = HairType::H2;
    let session = comb_session(
        &config.haptic.mapping,
        &[HairType::H2],
        StrokeSpeeds::default(),
    )
    .unwrap();
    (config, session)
}

/// A recording device following the session's script; returns the wall time of every read.
fn device(session: &CombSession) -> (RecordingDevice, CommandLog, Arc<Mutex<Vec<Instant>>>) {
    let script = session.script.clone();
    let reads = Arc::new(Mutex::new(Vec::new()));
    let r = reads.clone();
    let dev = RecordingDevice::new(DeviceInfo::omega3()).with_motion(move |t| {
        r.lock().unwrap().push(Instant::now());
        let s = script.sample_at(t);
        (s.position, s.velocity, s.buttons)
    });
    let log = dev.log();
    (dev, log, reads)
}

/// The force each tick left on the device: the last `SetForce` after each `Read`.
fn forces_per_tick(log: &CommandLog) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = Vec::new();
    for c in log.commands() {
        match c {
            Command::Read => out.push(Vector3::zeros()),
            Command::SetForce(f) => {
                if let Some(last) = out.last_mut() {
                    *last = f;
                }
            }
            _ => {}
        }
    }
    out
}

/// Every force sent was finite and within the omega.3's 12 N.
fn assert_all_safe(log: &CommandLog) {
    for f in log.forces() {
        assert!(f.iter().all(|c| c.is_finite()), "non-finite force {f:?}");
        assert!(f.norm() <= 12.0, "force {f:?} above 12 N");
    }
}

/// Equations that fail (NaN residual) or stall (sleep) once, after the held strand has been
/// coupled to the tool for `after`; `event` records when it happened.
struct Faulty {
    inner: Box<dyn StrandDynamics>,
    contact: bool,
    first_contact: Option<Instant>,
    after: Duration,
    stall: Option<Duration>,
    armed: Arc<AtomicBool>,
    event: Event,
    failing: bool,
}

impl StrandDynamics for Faulty {
    fn model(&self) -> &StrandModel {
        self.inner.model()
    }
    fn set_contact(&mut self, contact: Option<PointForce>) -> Result<(), ContactUnsupported> {
        self.contact = contact.is_some();
        self.inner.set_contact(contact)
    }
    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]) {
        self.inner.residual(y, yp, res);
        if self.contact {
            let first = *self.first_contact.get_or_insert_with(Instant::now);
            if first.elapsed() >= self.after && self.armed.swap(false, Ordering::SeqCst) {
                let start = Instant::now();
                match self.stall {
                    Some(d) => std::thread::sleep(d),
                    None => self.failing = true,
                }
                *self.event.lock().unwrap() = Some((start, Instant::now()));
            }
        }
        if self.failing {
            res.iter_mut().for_each(|r| *r = f64::NAN);
        }
    }
    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DMatrix<f64>) {
        self.inner.jacobian(cj, y, yp, jac);
    }
    fn mass_matrix(&mut self, q: &[f64], m: &mut DMatrix<f64>) {
        self.inner.mass_matrix(q, m);
    }
    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]) {
        self.inner.forces(q, v, f);
    }
    fn name(&self) -> String {
        format!("faulty {}", self.inner.name())
    }
}

/// When an injected fault began and ended.
type Event = Arc<Mutex<Option<(Instant, Instant)>>>;

fn faulty(after: Duration, stall: Option<Duration>) -> (DynamicsFactory, Event) {
    let armed = Arc::new(AtomicBool::new(true));
    let event = Arc::new(Mutex::new(None));
    let e = event.clone();
    let factory: DynamicsFactory = Box::new(move |m: &StrandModel| {
        Ok(Box::new(Faulty {
            inner: hairhandle::solver::solver_for(m, SolverKind::Generated)?,
            contact: false,
            first_contact: None,
            after,
            stall,
            armed: armed.clone(),
            event: e.clone(),
            failing: false,
        }) as Box<dyn StrandDynamics>)
    });
    (factory, event)
}

/// Runs a threaded session of `seconds` with `factory`.
fn session(
    seconds: f64,
    factory: Option<DynamicsFactory>,
) -> (
    CommandLog,
    Arc<Mutex<Vec<Instant>>>,
    hairhandle::interaction::InteractionReport,
) {
    let (mut config, session) = config();
    config.duration = Some(seconds);
    let (dev, log, reads) = device(&session);
    let it = Interaction::start(Box::new(dev), &config, factory).unwrap();
    while !it.finished() {
        std::thread::sleep(Duration::from_millis(10));
    }
    (log, reads, it.stop().unwrap())
}

#[test]
fn force_is_zero_after_stop_and_nothing_is_sent_after_it() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (log, _, report) = session(0.9, None);
    assert!(report.haptic.error.is_none());
    let forces = forces_per_tick(&log);
    assert!(
        forces.iter().any(|f| f.norm() > 0.1),
        "no contact force before the stop"
    );
    let cmds = log.commands();
    let last_nonzero = cmds
        .iter()
        .rposition(|c| matches!(c, Command::SetForce(f) if f.norm() > 0.0))
        .expect("some force was sent");
    let disable = cmds
        .iter()
        .rposition(|c| *c == Command::EnableForce(false))
        .expect("force disabled at stop");
    assert!(
        disable > last_nonzero,
        "force was not disabled after the last non-zero force"
    );
    assert!(cmds[last_nonzero + 1..]
        .iter()
        .all(|c| !matches!(c, Command::SetForce(f) if f.norm() > 0.0)));
    assert_eq!(cmds.last(), Some(&Command::Dropped));
    let n = cmds.len();
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(
        log.commands().len(),
        n,
        "commands after the session stopped"
    );
    assert_all_safe(&log);
}

#[test]
fn force_is_zero_from_a_solver_failure_on() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (factory, event) = faulty(Duration::from_millis(200), None);
    let (log, reads, report) = session(1.2, Some(factory));
    let (failed_at, _) = event.lock().unwrap().expect("the failure was injected");
    assert!(
        report.sim.failures >= 1,
        "the simulation did not report the failure"
    );
    assert!(
        report.haptic.guard.faults >= 1,
        "the guard latched no fault"
    );
    let forces = forces_per_tick(&log);
    let reads = reads.lock().unwrap();
    let before = reads
        .iter()
        .zip(&forces)
        .filter(|(t, f)| **t < failed_at && f.norm() > 0.1)
        .count();
    assert!(
        before > 50,
        "the tool was not pushing back before the failure ({before} ticks)"
    );
    // Latched: zero from the frame reporting the failure to the end (no reset in this test);
    // 100 ms covers IDA giving up and a busy machine delaying the simulation thread.
    let late = failed_at + Duration::from_millis(100);
    let after: Vec<_> = reads
        .iter()
        .zip(&forces)
        .filter(|(t, _)| **t > late)
        .collect();
    assert!(after.len() > 200);
    assert!(
        after.iter().all(|(_, f)| f.norm() == 0.0),
        "force after the solver failure"
    );
    assert_all_safe(&log);
}

#[test]
fn force_is_zero_while_the_simulation_stalls() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (factory, event) = faulty(Duration::from_millis(200), Some(Duration::from_millis(400)));
    let (log, reads, report) = session(1.2, Some(factory));
    let (start, end) = event.lock().unwrap().expect("the stall was injected");
    assert!(
        report.haptic.guard.watchdog_trips >= 1,
        "the watchdog never tripped"
    );
    let forces = forces_per_tick(&log);
    let reads = reads.lock().unwrap();
    let pushing = reads
        .iter()
        .zip(&forces)
        .filter(|(t, f)| **t < start && **t > start - Duration::from_millis(100) && f.norm() > 0.1)
        .count();
    assert!(
        pushing > 50,
        "not in contact just before the stall ({pushing} ticks)"
    );
    // 50 ms watchdog, plus up to one frame of the last state's age, plus slack.
    let stale = start + Duration::from_millis(75);
    let during: Vec<_> = reads
        .iter()
        .zip(&forces)
        .filter(|(t, _)| **t > stale && **t < end)
        .collect();
    assert!(
        during.len() > 200,
        "only {} ticks during the stall",
        during.len()
    );
    assert!(
        during.iter().all(|(_, f)| f.norm() == 0.0),
        "force while the simulation stalled"
    );
    assert_all_safe(&log);
}

#[test]
fn stall_zeroes_the_force_exactly_at_the_watchdog_timeout() {
    // Deterministic: the loops are driven by hand and the simulation simply stops.
    let (config, session) = config();
    let (dev, log, _) = device(&session);
    let (cmd_tx, cmd_rx) = triple_buffer(ContactCommand::initial(HairType::H2));
    let (frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
    let sim_config = SimConfig {
        hair: HairType::H2,
        ..config.sim.clone()
    };
    let mut sim = SimLoop::new(sim_config, cmd_rx, vec![frame_tx], 0.0).unwrap();
    let mut haptic = HapticLoop::new(
        dev,
        &HapticConfig::default(),
        frame_rx,
        sim.failure_signal(),
        cmd_tx,
        ControlState::new(HairType::H2),
    )
    .unwrap();
    let controls = ControlState::new(HairType::H2);
    let (mut k, mut stalled_at) = (0u64, None);
    let mut forces = Vec::new();
    while k < 1500 {
        let t = k as f64 * 1e-3;
        let r = haptic.tick(t, &controls).unwrap();
        forces.push(r.sent);
        // Stall once the contact force is fully ramped in.
        if stalled_at.is_none() && r.sent.norm() > 0.3 && k > 600 {
            stalled_at = Some((k, sim.frame().published_at));
        }
        if stalled_at.is_none() && k % 2 == 1 {
            sim.step(&mut || t);
        }
        k += 1;
    }
    let (k0, last_stamp) = stalled_at.expect("contact force reached");
    for (i, f) in forces.iter().enumerate().skip(k0 as usize) {
        let t = i as f64 * 1e-3;
        if (t - last_stamp - 0.05).abs() < 1e-9 {
            continue; // exactly at the timeout: either side is right
        }
        if t - last_stamp > 0.05 {
            assert_eq!(
                f.norm(),
                0.0,
                "tick {i}: force {f:?} with a state {:.3} s old",
                t - last_stamp
            );
        } else {
            assert!(f.norm() > 0.0, "tick {i}: zeroed before the timeout");
        }
    }
    haptic.shutdown().unwrap();
    assert_eq!(log.last_force(), Some(Vector3::zeros()));
}

/// Hair stiffer than the guard's damping limit (H2: beta 11.1 N s/m against a 5 N s/m limit):
/// the loop scales the coefficients down to the limit once, and the guard, told the limited
/// damping, sends that force unscaled (it scaled it by 5/11.1 a second time before).
#[test]
fn damping_above_the_guard_limit_is_scaled_once() {
    let (config, session) = config();
    let (dev, _log, _) = device(&session);
    let (cmd_tx, cmd_rx) = triple_buffer(ContactCommand::initial(HairType::H2));
    let (frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
    let sim_config = SimConfig {
        hair: HairType::H2,
        ..config.sim.clone()
    };
    let mut sim = SimLoop::new(sim_config, cmd_rx, vec![frame_tx], 0.0).unwrap();
    let guard = hairhandle::haptics::GuardConfig {
        max_damping: 5.0,
        ..hairhandle::haptics::GuardConfig::for_device(&DeviceInfo::omega3())
    };
    let haptic_config = HapticConfig {
        guard: Some(guard),
        ..HapticConfig::default()
    };
    let mut haptic = HapticLoop::new(
        dev,
        &haptic_config,
        frame_rx,
        sim.failure_signal(),
        cmd_tx,
        ControlState::new(HairType::H2),
    )
    .unwrap();
    let controls = ControlState::new(HairType::H2);
    let (mut checked, mut since) = (0, None);
    for k in 0..1500u64 {
        let t = k as f64 * 1e-3;
        let r = haptic.tick(t, &controls).unwrap();
        if k % 2 == 1 {
            sim.step(&mut || t);
        }
        since = r.contact.map(|_| since.unwrap_or(t));
        // Fully ramped in (50 ms after the contact began) and well below the force clamp.
        if let (Some(law), Some(t0)) = (r.law, since) {
            let expected = law.device_force().norm();
            if t - t0 > 0.06 && expected > 1e-3 && expected < 10.0 {
                // Same vector up to the device mapping (a rotation): rounding only.
                assert!(
                    (r.sent.norm() - expected).abs() <= 1e-12 * expected,
                    "tick {k}: sent {} N, law {expected} N",
                    r.sent.norm()
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} ramped contact ticks");
    haptic.shutdown().unwrap();
}
