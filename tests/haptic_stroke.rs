//! Stroke files, the scripted virtual device, and session record/replay.
//!
//! Replay is checked bit for bit (`to_bits`), the only tolerance that proves "the same forces
//! sample for sample". Stroke positions are compared with 1e-12 m (a handful of flops on
//! O(0.1) values).

use approx::assert_relative_eq;
use hairhandle::haptics::{
    Clock, DeviceInfo, DeviceSample, ForceRequest, HapticDevice, ReplayDevice, SafeDevice,
    SessionError, SessionRecorder, SessionRecording, StrokeError, StrokeScript, VirtualDevice,
    DETACH_BUTTON,
};
use nalgebra::{Point3, Vector3};

const STROKE: &str = r#"
name = "comb down"

[[waypoints]]
position = [0.0, 0.03, 0.0]
pause = 0.1

[[waypoints]]
position = [0.0, -0.05, 0.0]
speed = 0.1

[[detach]]
at = 0.6
"#;

#[test]
fn stroke_parses_and_samples_by_hand() {
    let s = StrokeScript::parse(STROKE).unwrap();
    assert_eq!(s.name(), "comb down");
    // 0.1 s pause, then 0.08 m at 0.1 m/s = 0.8 s.
    assert_relative_eq!(s.duration(), 0.9, epsilon = 1e-12);
    let a = s.sample_at(0.05);
    assert_eq!(
        (a.position, a.velocity),
        (Point3::new(0.0, 0.03, 0.0), Some(Vector3::zeros()))
    );
    // At 0.5 s: 0.4 s of travel, y = 0.03 - 0.04 = -0.01.
    let b = s.sample_at(0.5);
    assert_relative_eq!(b.position, Point3::new(0.0, -0.01, 0.0), epsilon = 1e-12);
    assert_relative_eq!(
        b.velocity.unwrap(),
        Vector3::new(0.0, -0.1, 0.0),
        epsilon = 1e-12
    );
    // Detach held 0.6 .. 0.65 s (default 50 ms).
    assert_eq!(s.sample_at(0.62).buttons, DETACH_BUTTON);
    assert_eq!(s.sample_at(0.66).buttons, 0);
    // After the end: still at the last waypoint.
    let c = s.sample_at(5.0);
    assert_eq!(
        (c.position, c.velocity),
        (Point3::new(0.0, -0.05, 0.0), Some(Vector3::zeros()))
    );
}

fn parse_err(text: &str) -> String {
    let e = StrokeScript::parse(text).unwrap_err();
    e.to_string()
}

#[test]
fn malformed_stroke_files_name_the_field() {
    // Wrong type.
    let msg = parse_err("[[waypoints]]\nposition = [0.0, 0.0, 0.0]\n[[waypoints]]\nposition = [0.0, 1.0, 0.0]\nspeed = \"fast\"\n");
    assert!(msg.contains("speed"), "{msg}");
    // Missing required speed after the first waypoint.
    let e = StrokeScript::parse(
        "[[waypoints]]\nposition = [0.0, 0.0, 0.0]\n[[waypoints]]\nposition = [0.0, 1.0, 0.0]\n",
    )
    .unwrap_err();
    match &e {
        StrokeError::Invalid { field, .. } => assert_eq!(field, "waypoints[1].speed"),
        other => panic!("{other:?}"),
    }
    // Value out of range.
    let msg = parse_err("[[waypoints]]\nposition = [0.0, 0.0, 0.0]\n[[waypoints]]\nposition = [0.0, 1.0, 0.0]\nspeed = -1.0\n");
    assert!(
        msg.contains("waypoints[1].speed") && msg.contains("positive"),
        "{msg}"
    );
    // Missing position, misspelt key, wrong arity, no waypoints at all, bad detach.
    assert!(parse_err("[[waypoints]]\nspeed = 1.0\n").contains("position"));
    let msg = parse_err("[[waypoints]]\nposition = [0.0, 0.0, 0.0]\nsped = 1.0\n");
    assert!(msg.contains("sped"), "{msg}");
    assert!(parse_err("[[waypoints]]\nposition = [0.0, 0.0]\n").contains("position"));
    assert!(parse_err("name = \"x\"\n").contains("waypoints"));
    let msg = parse_err("[[waypoints]]\nposition = [0.0, 0.0, 0.0]\n[[detach]]\nat = -1.0\n");
    assert!(msg.contains("detach[0].at"), "{msg}");
    // Every message is about a stroke file.
    assert!(msg.starts_with("stroke file"), "{msg}");
}

#[test]
fn stroke_file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, "[[waypoints]]\nposition = [0.0, 0.0, nan]\n").unwrap();
    let msg = StrokeScript::from_file(&path).unwrap_err().to_string();
    assert!(
        msg.contains("bad.toml") && msg.contains("waypoints[0].position"),
        "{msg}"
    );
    assert!(matches!(
        StrokeScript::from_file(dir.path().join("none.toml")),
        Err(StrokeError::Io { .. })
    ));
}

#[test]
fn scripted_device_is_deterministic() {
    let s = StrokeScript::parse(STROKE).unwrap();
    let mut a = VirtualDevice::scripted(s.clone(), Clock::Stepped { dt: 1e-3 });
    let mut b = VirtualDevice::scripted(s.clone(), Clock::Stepped { dt: 1e-3 });
    for i in 0..1000 {
        let (x, y) = (a.read().unwrap(), b.read().unwrap());
        assert_eq!(x, y);
        assert_eq!(x, s.sample_at(i as f64 * 1e-3));
    }
    assert!(a.finished());
}

#[test]
fn external_virtual_device_differentiates_position() {
    let mut d = VirtualDevice::external();
    d.set_state(0.0, Point3::new(0.0, 0.0, 0.0), 0);
    assert_eq!(
        d.read().unwrap().velocity,
        None,
        "no estimate from one sample"
    );
    d.set_state(0.01, Point3::new(0.001, 0.0, 0.0), DETACH_BUTTON);
    let s = d.read().unwrap();
    assert_relative_eq!(
        s.velocity.unwrap(),
        Vector3::new(0.1, 0.0, 0.0),
        epsilon = 1e-12
    );
    assert!(s.pressed(DETACH_BUTTON));
}

fn same_bits(a: &DeviceSample, b: &DeviceSample) -> bool {
    let v = |s: &DeviceSample| {
        s.velocity
            .map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
    };
    a.time.to_bits() == b.time.to_bits()
        && a.position
            .iter()
            .zip(b.position.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
        && v(a) == v(b)
        && a.buttons == b.buttons
}

#[test]
fn record_save_load_replay_is_exact() {
    // Awkward numbers on purpose: speeds that give non-terminating binary fractions.
    let s = StrokeScript::parse(
        "[[waypoints]]\nposition = [0.0123, 0.0311, -0.007]\n[[waypoints]]\nposition = [-0.0201, -0.0457, 0.0033]\nspeed = 0.0913\n[[detach]]\nat = 0.3\n",
    )
    .unwrap();
    let mut rec = SessionRecorder::new(VirtualDevice::scripted(s, Clock::Stepped { dt: 1e-3 }));
    for _ in 0..1000 {
        rec.read().unwrap();
    }
    let (_dev, mut recording) = rec.finish();
    // Unsensed velocity, negative zero and odd button masks must survive too.
    recording.samples.push(DeviceSample {
        time: 1.0,
        position: Point3::new(-0.0, 1e-300, 5e-324),
        velocity: None,
        buttons: 0xdead_beef,
    });

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session.csv");
    recording.save(&path).unwrap();
    let loaded = SessionRecording::load(&path).unwrap();
    assert_eq!(loaded.info, recording.info);
    assert_eq!(loaded.samples.len(), 1001);
    for (a, b) in recording.samples.iter().zip(&loaded.samples) {
        assert!(same_bits(a, b), "{a:?} != {b:?}");
    }

    // Replay returns the samples in order, then reports the end of the stream.
    let mut replay = ReplayDevice::new(loaded.clone());
    for a in &recording.samples {
        assert!(same_bits(a, &replay.read().unwrap()));
    }
    assert!(replay.read().is_err());

    // The same samples through the same guard give the same forces, bit for bit.
    let forces = |dev: ReplayDevice| {
        let mut safe = SafeDevice::new(dev);
        safe.enable().unwrap();
        let mut out = Vec::new();
        while let Ok(s) = safe.read() {
            safe.sim_updated(s.time);
            let f = -s.velocity.unwrap_or_else(Vector3::zeros) * 25.0;
            let sent = safe
                .command(
                    s.time,
                    &ForceRequest {
                        force: f,
                        damping: 25.0,
                        in_contact: true,
                    },
                )
                .unwrap();
            out.push([sent.x.to_bits(), sent.y.to_bits(), sent.z.to_bits()]);
        }
        out
    };
    let first = forces(ReplayDevice::new(recording.clone()));
    let second = forces(ReplayDevice::new(SessionRecording::load(&path).unwrap()));
    assert_eq!(first.len(), 1001);
    assert_eq!(first, second);
}

#[test]
fn malformed_session_file_reports_the_line() {
    let good = SessionRecording {
        info: DeviceInfo::omega3(),
        samples: vec![],
    }
    .to_text();
    let bad = format!("{good}0,1,2\n");
    match SessionRecording::parse(&bad) {
        Err(SessionError::Format { line, message, .. }) => {
            assert_eq!(line, good.lines().count() + 1);
            assert!(message.contains("8 fields"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert!(SessionRecording::parse("not a session\n").is_err());
}
