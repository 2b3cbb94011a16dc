//! Determinism and replay: a lockstep session is a pure function of its inputs, and a recorded
//! session (device samples + schedule) replays to the same forces bit for bit, including one
//! recorded with free-running real-time threads.

use hairhandle::haptics::{Clock, ReplayDevice, SessionRecording, VirtualDevice};
use hairhandle::interaction::{
    comb_session, CombSession, Interaction, InteractionConfig, Lockstep, Schedule, StrokeSpeeds,
    WispConfig,
};
use hairhandle::model::HairType;
use nalgebra::Vector3;

/// A small, quick session: 3 strands, two hair types.
fn setup(record: bool) -> (InteractionConfig, CombSession) {
    let mut config = InteractionConfig {
        record,
        ..InteractionConfig::default()
    };
    config.sim.wisp = WispConfig {
        strands: 3,
        ..WispConfig::default()
    };
    let hairs = [HairType::H2, HairType::GC3];
    config.sim.hair = hairs[0];
    let session = comb_session(&config.haptic.mapping, &hairs, StrokeSpeeds::default()).unwrap();
    (config, session)
}

fn lockstep_forces(record: bool) -> (Vec<Vector3<f64>>, Option<SessionRecording>, Schedule) {
    let (config, session) = setup(record);
    let device =
        VirtualDevice::scripted(session.script.clone(), Clock::Stepped { dt: config.period });
    let mut ls = Lockstep::new(Box::new(device), &config, None).unwrap();
    let n = (session.duration() / config.period) as usize;
    let mut forces = Vec::with_capacity(n);
    for _ in 0..n {
        let c = session.controls_at(ls.time());
        forces.push(ls.tick(&c).unwrap().sent);
    }
    let out = ls.finish().unwrap();
    (forces, out.recording, out.schedule)
}

fn bits(v: &[Vector3<f64>]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|f| [f.x.to_bits(), f.y.to_bits(), f.z.to_bits()])
        .collect()
}

fn replay(
    config: &InteractionConfig,
    recording: SessionRecording,
    schedule: &Schedule,
) -> Vec<Vector3<f64>> {
    let mut config = config.clone();
    config.record = false;
    let mut ls = Lockstep::new(Box::new(ReplayDevice::new(recording)), &config, None).unwrap();
    schedule
        .ticks
        .iter()
        .map(|log| ls.replay_tick(log, &schedule.steps).unwrap().sent)
        .collect()
}

#[test]
fn lockstep_is_deterministic_and_its_recording_replays_bit_for_bit() {
    let (a, recording, schedule) = lockstep_forces(true);
    let (b, _, _) = lockstep_forces(false);
    assert_eq!(bits(&a), bits(&b), "two identical lockstep runs differ");
    assert!(
        a.iter().filter(|f| f.norm() > 0.1).count() > 500,
        "the session never pushed back"
    );
    let recording = recording.unwrap();
    assert_eq!(recording.samples.len(), a.len());
    assert_eq!(schedule.ticks.len(), a.len());

    // Through the files, as `--record` / `--replay` do.
    let dir = tempfile::tempdir().unwrap();
    let (rec_path, sched_path) = (
        dir.path().join("s.session"),
        dir.path().join("s.session.schedule"),
    );
    recording.save(&rec_path).unwrap();
    schedule.save(&sched_path).unwrap();
    let recording = SessionRecording::load(&rec_path).unwrap();
    let schedule = Schedule::load(&sched_path).unwrap();
    let (config, _) = setup(false);
    let replayed = replay(&config, recording, &schedule);
    assert_eq!(
        bits(&replayed),
        bits(&a),
        "replay differs from the recorded session"
    );
    let logged: Vec<Vector3<f64>> = schedule.ticks.iter().map(|t| t.sent).collect();
    assert_eq!(bits(&logged), bits(&a));
}

#[test]
fn a_real_time_threaded_session_replays_bit_for_bit() {
    let (mut config, session) = setup(true);
    config.duration = Some(2.0);
    let device = VirtualDevice::scripted(session.script.clone(), Clock::Wall);
    let it = Interaction::start(Box::new(device), &config, None).unwrap();
    while !it.finished() {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let report = it.stop().unwrap();
    assert!(report.haptic.error.is_none(), "{:?}", report.haptic.error);
    let schedule = report.schedule();
    let recording = report.haptic.recording.clone().unwrap();
    assert!(
        schedule.ticks.len() > 1500,
        "only {} ticks in 2 s",
        schedule.ticks.len()
    );
    assert!(
        schedule.steps.len() > 100,
        "only {} frames in 2 s",
        schedule.steps.len()
    );
    let recorded: Vec<Vector3<f64>> = schedule.ticks.iter().map(|t| t.sent).collect();
    assert!(
        recorded.iter().any(|f| f.norm() > 0.1),
        "the threaded session never pushed back"
    );
    let replayed = replay(&config, recording, &schedule);
    assert_eq!(
        bits(&replayed),
        bits(&recorded),
        "replay of the threaded session differs"
    );
}

#[test]
fn a_schedule_that_does_not_fit_its_recording_is_an_error_not_a_panic() {
    let (_, recording, mut schedule) = lockstep_forces(true);
    schedule.steps.truncate(10);
    let (config, _) = setup(false);
    let mut ls = Lockstep::new(
        Box::new(ReplayDevice::new(recording.unwrap())),
        &config,
        None,
    )
    .unwrap();
    let err = schedule
        .ticks
        .iter()
        .find_map(|log| ls.replay_tick(log, &schedule.steps).err())
        .expect("a truncated schedule must fail");
    assert!(err.to_string().contains("schedule has 10 frames"), "{err}");
}
