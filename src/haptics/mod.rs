//! Haptic device layer, force safety, and haptic rendering (brush contact and the paper's force law).
//!
//! Layout:
//! - [`HapticDevice`] is the one device trait; backends are [`DhdDevice`] (Force Dimension, vendor
//!   library loaded at run time), [`SpaceMouse`] (HID 3D mouse, input only), [`VirtualDevice`]
//!   (scripted strokes or externally driven), [`ReplayDevice`] (recorded session) and
//!   [`RecordingDevice`] (test mock that logs every command); [`PositionOnly`] reads any of
//!   them as position input with its actuators off.
//! - [`SafeDevice`] wraps any backend; every force reaches a device through its [`ForceGuard`].
//! - [`Brush`] + [`ContactTracker`] implement the stick / comb / detach state machine of
//!   sec. 3.3, and [`haptic_force`] the law `F_hap = beta v_perp + f(gamma) v_par`.
//! - Between simulation frames: [`in_series`] (the law in series with the strand's mobility,
//!   the local linear model), [`VirtualCoupling`] (spring-damper to a proxy tool) and
//!   [`PassivityController`] (Hannaford-Ryu observer and controller); the guard stays last.
//!
//! Sign convention used throughout: `F_hap` acts on the strand at the contact point; the device
//! renders `-F_hap` (what the user feels). See [`ForceSplit::device_force`].

mod brush;
mod contact;
mod device;
// The DHD backend is the only FFI in this module: raw C calls into the vendor library.
#[allow(unsafe_code)]
mod dhd;
mod force;
#[cfg(feature = "hid")]
mod hid;
mod local_model;
mod passivity;
mod position_only;
mod recording_device;
mod safety;
mod session;
mod stroke;
mod virtual_coupling;
mod virtual_device;

pub use self::brush::{closest_points_segments, Brush, Capsule};
pub use self::contact::{
    Contact, ContactConfig, ContactEvent, ContactState, ContactTracker, DetachReason, Strand,
};
pub use self::device::{
    DeviceError, DeviceInfo, DeviceSample, HapticDevice, Workspace, DETACH_BUTTON,
};
pub use self::dhd::{DhdDevice, DhdOptions, DHD_LIB_ENV};
pub use self::force::{haptic_force, split_velocity, ForceSplit, HapticCoefficients};
#[cfg(feature = "hid")]
pub use self::hid::{
    list_hid_devices, HidDeviceSummary, SpaceMouse, SpaceMouseReport, SPACE_MOUSE_VENDORS,
};
pub use self::local_model::{in_series, positive_part};
pub use self::passivity::{PassivityAction, PassivityController};
pub use self::position_only::PositionOnly;
pub use self::recording_device::{Command, CommandLog, RecordingDevice};
pub use self::safety::{
    limit_damping, Fault, ForceGuard, ForceRequest, GuardConfig, GuardOutcome, GuardStats,
    SafeDevice,
};
pub use self::session::{ReplayDevice, SessionError, SessionRecorder, SessionRecording};
pub use self::stroke::{DetachEvent, StrokeError, StrokeScript, Waypoint};
pub use self::virtual_coupling::{
    CouplingError, CouplingGains, CouplingStep, LinearEnvironment, VirtualCoupling,
    OMEGA3_MAX_STIFFNESS,
};
pub use self::virtual_device::{Clock, VirtualDevice};
