//! Any device read as position input only: its actuators are kept off and it reports no force
//! output, so the safety guard over it limits every force to 0 N (the demo's `--device position`:
//! an Omega as a 3D tracker, e.g. to comb without feeling the hair).

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice};
use nalgebra::Vector3;

/// `device` with its force output switched off for good; see the module docs.
///
/// `info` is the device's own with `has_force` false and zero force and damping limits;
/// `enable_force` always switches the actuators *off*; `set_force` passes an exactly zero force
/// on (so the device is held at zero) and refuses any other with
/// [`DeviceError::NoForceOutput`], so a caller that bypassed the guard hears about it.
#[derive(Debug)]
pub struct PositionOnly<D> {
    device: D,
    info: DeviceInfo,
}

impl<D: HapticDevice> PositionOnly<D> {
    /// Wraps `device`; its name gets `" (position only)"`.
    pub fn new(device: D) -> Self {
        let inner = device.info();
        let info = DeviceInfo {
            name: format!("{} (position only)", inner.name),
            max_force: 0.0,
            max_damping: 0.0,
            has_force: false,
            ..inner.clone()
        };
        PositionOnly { device, info }
    }

    /// The wrapped device.
    pub fn inner(&self) -> &D {
        &self.device
    }
}

impl<D: HapticDevice> HapticDevice for PositionOnly<D> {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        self.device.read()
    }

    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        if f.iter().all(|c| *c == 0.0) {
            self.device.set_force(Vector3::zeros())
        } else {
            Err(DeviceError::NoForceOutput {
                device: self.info.name.clone(),
                magnitude: f.norm(),
            })
        }
    }

    fn enable_force(&mut self, _on: bool) -> Result<(), DeviceError> {
        self.device.enable_force(false)
    }
}
