//! `PositionOnly`: any device read as position input. Under the safety guard its actuators are
//! never switched on and every force it is sent is exactly zero, while its samples pass through
//! unchanged; a non-zero force sent past the guard is refused by name.

use hairhandle::haptics::{
    Command, DeviceError, DeviceInfo, ForceRequest, HapticDevice, PositionOnly, RecordingDevice,
    SafeDevice,
};
use nalgebra::{Point3, Vector3};

#[test]
fn the_guard_over_a_position_only_device_sends_only_zeros_and_never_enables() {
    let inner = RecordingDevice::new(DeviceInfo::omega3()).with_motion(|t| {
        (
            Point3::new(0.01 * t, 0.0, 0.0),
            Some(Vector3::new(0.01, 0.0, 0.0)),
            0,
        )
    });
    let log = inner.log();
    let device = PositionOnly::new(inner);
    let info = device.info().clone();
    assert_eq!(info.name, "omega.3 (position only)");
    assert!(!info.has_force);
    assert_eq!((info.max_force, info.max_damping), (0.0, 0.0));
    // Position and velocity pass through.
    assert_eq!(info.workspace, DeviceInfo::omega3().workspace);

    let mut safe = SafeDevice::new(device);
    safe.enable().unwrap();
    let mut read = Vec::new();
    for k in 0..100 {
        let t = k as f64 * 1e-3;
        read.push(safe.read().unwrap());
        // 5 N in contact: what the hair would push with on a device that has force.
        let request = ForceRequest {
            force: Vector3::new(5.0, -2.0, 1.0),
            damping: 1.0,
            in_contact: true,
        };
        assert_eq!(safe.command(t, &request).unwrap(), Vector3::zeros());
    }
    assert_eq!(read[50].position, Point3::new(0.01 * 0.05, 0.0, 0.0));
    safe.shutdown().unwrap();
    let commands = log.commands();
    assert!(commands
        .iter()
        .all(|c| !matches!(c, Command::EnableForce(true))));
    assert!(commands.contains(&Command::EnableForce(false)));
    assert!(log.forces().iter().all(|f| *f == Vector3::zeros()));
    assert!(log.forces().len() >= 100);
}

#[test]
fn a_force_past_the_guard_is_refused_by_name() {
    let mut device = PositionOnly::new(RecordingDevice::new(DeviceInfo::omega3()));
    let e = device.set_force(Vector3::new(0.0, 3.0, 4.0)).unwrap_err();
    assert!(matches!(e, DeviceError::NoForceOutput { .. }));
    assert_eq!(
        e.to_string(),
        "omega.3 (position only) has no force output; refused a force of 5 N"
    );
    device.enable_force(true).unwrap();
    assert_eq!(
        device.inner().log().commands(),
        vec![Command::EnableForce(false)]
    );
}
