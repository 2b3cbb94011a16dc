//! The Force Dimension backend against a stand-in DHD library built from
//! `tests/fixtures/dhd_stub/dhd_stub.c` with the system C compiler.
//!
//! Each test compiles its own copy into a temporary directory; the stub reads its
//! configuration from and logs every call to files next to itself, so tests run in parallel
//! without sharing state. Only `env_var_names_the_library` touches the environment.

use hairhandle::haptics::{
    DeviceError, DhdDevice, DhdOptions, ForceRequest, HapticDevice, SafeDevice, DHD_LIB_ENV,
};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use std::process::Command;

const STUB_SOURCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/dhd_stub/dhd_stub.c"
);

/// Compiles the stub into `dir` with `config` as its `dhd_stub.cfg`; returns the library path.
fn build_stub(dir: &Path, config: &str, defines: &[&str]) -> PathBuf {
    let lib = dir.join("libdhd_stub.so");
    let out = Command::new("cc")
        .args(["-shared", "-fPIC", "-O1", "-o"])
        .arg(&lib)
        .args(defines)
        .arg(STUB_SOURCE)
        .output()
        .expect("the system C compiler `cc` is needed to build the DHD stub");
    assert!(
        out.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(dir.join("dhd_stub.cfg"), config).unwrap();
    lib
}

fn options(lib: &Path) -> DhdOptions {
    DhdOptions {
        library: Some(lib.to_owned()),
        ..DhdOptions::default()
    }
}

/// The stub's call log, one entry per call: function name and arguments.
fn calls(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("dhd_stub.log")).unwrap_or_default();
    text.lines()
        .map(|l| l.split_whitespace().map(str::to_owned).collect())
        .collect()
}

fn index_of(log: &[Vec<String>], name: &str) -> Option<usize> {
    log.iter().position(|c| c[0] == name)
}

/// Forces from `dhdSetForce fx fy fz id` lines.
fn forces(log: &[Vec<String>]) -> Vec<(usize, Vector3<f64>)> {
    log.iter()
        .enumerate()
        .filter(|(_, c)| c[0] == "dhdSetForce")
        .map(|(i, c)| {
            let v: Vec<f64> = c[1..4].iter().map(|x| x.parse().unwrap()).collect();
            (i, Vector3::new(v[0], v[1], v[2]))
        })
        .collect()
}

#[test]
fn missing_library_is_not_found() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("libdhd.so");
    let err = DhdDevice::open_with(&options(&missing)).unwrap_err();
    assert!(
        matches!(err, DeviceError::LibraryNotFound { .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(
        msg.contains("not found") && msg.contains(missing.to_str().unwrap()),
        "{msg}"
    );
}

#[test]
fn env_var_names_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere/libdhd.so");
    std::env::set_var(DHD_LIB_ENV, &missing);
    let err = DhdDevice::open().unwrap_err();
    assert!(
        matches!(err, DeviceError::LibraryNotFound { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("nowhere"), "{err}");

    let lib = build_stub(dir.path(), "devices=1\n", &[]);
    std::env::set_var(DHD_LIB_ENV, &lib);
    let dev = DhdDevice::open().expect("loads the library named by the environment");
    assert_eq!(dev.library_path(), lib);
    std::env::remove_var(DHD_LIB_ENV);
}

#[test]
fn zero_devices_is_no_device() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build_stub(dir.path(), "devices=0\n", &[]);
    let err = DhdDevice::open_with(&options(&lib)).unwrap_err();
    assert!(matches!(err, DeviceError::NoDevice { .. }), "{err:?}");
    assert_eq!(err.to_string(), "no Force Dimension device found");
    // Nothing was opened, so nothing needs closing.
    assert_eq!(index_of(&calls(dir.path()), "dhdOpen"), None);
}

#[test]
fn missing_function_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build_stub(dir.path(), "", &["-DSTUB_NO_SET_FORCE"]);
    let err = DhdDevice::open_with(&options(&lib)).unwrap_err();
    match &err {
        DeviceError::MissingSymbol { symbol, .. } => assert_eq!(*symbol, "dhdSetForce"),
        other => panic!("expected MissingSymbol, got {other:?}"),
    }
}

#[test]
fn normal_session_call_sequence_and_safety() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build_stub(dir.path(), "devices=1\nsystem_type=33\nbuttons=1\n", &[]);
    let dev = DhdDevice::open_with(&options(&lib)).unwrap();
    assert_eq!(dev.info().name, "omega.3 (stub)");
    assert_eq!((dev.info().max_force, dev.info().max_damping), (12.0, 30.0));

    let mut safe = SafeDevice::new(dev);
    safe.enable().unwrap();
    let requests = [
        Vector3::new(1.0, 2.0, 3.0),
        Vector3::new(500.0, 0.0, 0.0),
        Vector3::new(f64::NAN, 0.0, 0.0),
        Vector3::new(0.0, f64::INFINITY, 0.0),
        Vector3::new(-3.0, 0.5, 0.0),
    ];
    let mut t = 0.0;
    for i in 0..200 {
        let s = safe.read().unwrap();
        // The stub moves 1 mm per read along x and reports 1 m/s; the velocity is sensed.
        assert!((s.position.x - (-0.05 + 0.001 * i as f64)).abs() < 1e-12);
        assert_eq!(s.velocity, Some(Vector3::new(1.0, 0.0, 0.0)));
        assert_eq!(s.buttons, 1);
        safe.sim_updated(t);
        let f = requests[i % requests.len()];
        safe.command(
            t,
            &ForceRequest {
                force: f,
                damping: 0.0,
                in_contact: true,
            },
        )
        .unwrap();
        t += 1e-3;
    }
    drop(safe);

    let log = calls(dir.path());
    let names: Vec<&str> = log.iter().map(|c| c[0].as_str()).collect();
    let pos = |n: &str| index_of(&log, n).unwrap_or_else(|| panic!("{n} never called: {names:?}"));
    // open -> configure velocity (5 ms window, windowing mode) -> enable -> forces -> zero -> close.
    assert!(pos("dhdGetDeviceCount") < pos("dhdOpen"));
    let cfg = pos("dhdConfigLinearVelocity");
    assert!(pos("dhdOpen") < cfg);
    assert_eq!(
        log[cfg][1..],
        ["5", "0", "0"],
        "5 ms window, DHD_VELOCITY_WINDOWING, device 0"
    );
    let enable_on = log
        .iter()
        .position(|c| c[0] == "dhdEnableForce" && c[1] == "1")
        .expect("force enabled");
    assert!(cfg < enable_on);
    let fs = forces(&log);
    let first_nonzero = fs
        .iter()
        .find(|(_, f)| *f != Vector3::zeros())
        .expect("some force was rendered")
        .0;
    assert!(enable_on < first_nonzero, "no force before enabling");
    // Safety: every force finite and within 12 N.
    for (_, f) in &fs {
        assert!(f.iter().all(|c| c.is_finite()) && f.norm() <= 12.0, "{f:?}");
    }
    // The last force before close is zero, and force is disabled after it.
    let close = names.iter().rposition(|n| *n == "dhdClose").unwrap();
    assert_eq!(close, names.len() - 1, "close is the last call");
    assert_eq!(
        names.iter().filter(|n| **n == "dhdClose").count(),
        1,
        "closed once"
    );
    let (last_i, last_f) = *fs.last().unwrap();
    assert!(last_i < close);
    assert_eq!(last_f, Vector3::zeros());
    let last_nonzero = fs
        .iter()
        .rev()
        .find(|(_, f)| *f != Vector3::zeros())
        .unwrap()
        .0;
    assert!(log[last_nonzero..close]
        .iter()
        .any(|c| c[0] == "dhdEnableForce" && c[1] == "0"));
    // Every call addressed the device ID returned by dhdOpen (0).
    for c in log
        .iter()
        .filter(|c| c[0] != "dhdGetDeviceCount" && c[0] != "dhdOpen")
    {
        assert_eq!(c.last().unwrap(), "0", "{c:?}");
    }
}

#[test]
fn device_loss_zeroes_and_disables() {
    let dir = tempfile::tempdir().unwrap();
    // dhdSetForce fails from its 51st call on (an unplugged USB cable).
    let lib = build_stub(dir.path(), "fail_set_force_after=50\n", &[]);
    let mut safe = SafeDevice::new(DhdDevice::open_with(&options(&lib)).unwrap());
    safe.enable().unwrap();
    let mut failed_at = None;
    for i in 0..100 {
        let t = i as f64 * 1e-3;
        safe.sim_updated(t);
        if safe
            .command(
                t,
                &ForceRequest {
                    force: Vector3::new(2.0, 0.0, 0.0),
                    damping: 0.0,
                    in_contact: true,
                },
            )
            .is_err()
        {
            failed_at.get_or_insert(i);
        }
    }
    assert!(failed_at.is_some());
    assert_eq!(
        safe.guard().fault(),
        Some(hairhandle::haptics::Fault::DeviceLost)
    );
    drop(safe);
    let log = calls(dir.path());
    let fs = forces(&log);
    let (fail_line, _) = fs[50];
    // After the failed command: only zero forces, force disabled, then close.
    assert!(fs[51..].iter().all(|(_, f)| *f == Vector3::zeros()));
    assert_eq!(log[fail_line + 2][..2], ["dhdEnableForce", "0"]);
    assert_eq!(log.last().unwrap()[0], "dhdClose");
}

#[test]
fn backend_refuses_non_finite_force_and_closes_once() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build_stub(dir.path(), "", &[]);
    let mut dev = DhdDevice::open_with(&options(&lib)).unwrap();
    assert!(dev.set_force(Vector3::new(f64::NAN, 1.0, 0.0)).is_err());
    dev.close().unwrap();
    let log = calls(dir.path());
    let fs = forces(&log);
    assert!(
        fs.iter().all(|(_, f)| *f == Vector3::zeros()),
        "NaN never reaches the library: {fs:?}"
    );
    assert_eq!(log.iter().filter(|c| c[0] == "dhdClose").count(), 1);
    assert_eq!(log.last().unwrap()[0], "dhdClose");
}
