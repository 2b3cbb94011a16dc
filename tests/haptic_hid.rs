//! HID listing (must work on a machine without any HID device) and 3D-mouse report decoding.

use hairhandle::haptics::{list_hid_devices, SpaceMouseReport};

#[test]
fn listing_runs_without_error() {
    let devices =
        list_hid_devices().expect("listing HID devices must not fail, even with none attached");
    for d in &devices {
        assert!(!d.path.is_empty(), "{d:?}");
    }
}

#[test]
fn decodes_space_mouse_reports() {
    // Report 1: translation x = 100, y = -2, z = 350 (little-endian i16).
    let r = SpaceMouseReport::parse(&[1, 100, 0, 0xfe, 0xff, 0x5e, 0x01]);
    assert_eq!(r, Some(SpaceMouseReport::Translation([100, -2, 350])));
    // Newer models append rotation to report 1: translation still decoded.
    let r = SpaceMouseReport::parse(&[1, 1, 0, 2, 0, 3, 0, 9, 9, 9, 9, 9, 9]);
    assert_eq!(r, Some(SpaceMouseReport::Translation([1, 2, 3])));
    assert_eq!(
        SpaceMouseReport::parse(&[3, 0b101, 0]),
        Some(SpaceMouseReport::Buttons(0b101))
    );
    assert_eq!(
        SpaceMouseReport::parse(&[2, 0, 0, 0, 0, 0, 0]),
        Some(SpaceMouseReport::Rotation)
    );
    assert_eq!(SpaceMouseReport::parse(&[1, 0]), None, "short report");
    assert_eq!(SpaceMouseReport::parse(&[]), None);
    assert_eq!(
        SpaceMouseReport::parse(&[7, 1, 2]),
        None,
        "unknown report id"
    );
}
