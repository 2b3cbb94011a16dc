//! HID input devices through hidapi: listing, and a 3Dconnexion 3D mouse as an input-only tool.
//!
//! Force Dimension devices are not HID (see [`crate::haptics::DhdDevice`]); hidapi only serves
//! input devices here.

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice, Workspace};
use nalgebra::{Point3, Vector3};
use std::ffi::CString;
use std::time::Instant;

/// USB vendor ids of 3Dconnexion 3D mice: Logitech (older models) and 3Dconnexion.
pub const SPACE_MOUSE_VENDORS: [u16; 2] = [0x046d, 0x256f];

/// Logitech product ids used by 3Dconnexion devices (Logitech also makes ordinary mice and
/// keyboards, so its vendor id alone is not enough).
const LOGITECH_3DCONNEXION_PRODUCTS: std::ops::RangeInclusive<u16> = 0xc603..=0xc62b;

/// HID usage "Generic Desktop / Multi-axis Controller", which 3D mice declare.
const USAGE_PAGE_GENERIC_DESKTOP: u16 = 0x01;
const USAGE_MULTI_AXIS: u16 = 0x08;

/// One attached HID device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HidDeviceSummary {
    /// USB vendor id.
    pub vendor_id: u16,
    /// USB product id.
    pub product_id: u16,
    /// Platform path (e.g. `/dev/hidraw3`), used to open it.
    pub path: String,
    /// Manufacturer string, if the device reports one.
    pub manufacturer: Option<String>,
    /// Product string, if the device reports one.
    pub product: Option<String>,
    /// HID usage page of this interface.
    pub usage_page: u16,
    /// HID usage of this interface.
    pub usage: u16,
    /// Whether it looks like a 3Dconnexion 3D mouse.
    pub is_space_mouse: bool,
}

fn looks_like_space_mouse(vendor: u16, product: u16, usage_page: u16, usage: u16) -> bool {
    vendor == 0x256f
        || (vendor == 0x046d && LOGITECH_3DCONNEXION_PRODUCTS.contains(&product))
        || (usage_page == USAGE_PAGE_GENERIC_DESKTOP && usage == USAGE_MULTI_AXIS)
}

fn hid_error(context: &str, e: hidapi::HidError) -> DeviceError {
    DeviceError::Hid {
        context: context.to_owned(),
        message: e.to_string(),
    }
}

/// Lists attached HID devices. With no `/dev/hidraw*` (no HID at all) this is `Ok(vec![])`.
pub fn list_hid_devices() -> Result<Vec<HidDeviceSummary>, DeviceError> {
    let api = hidapi::HidApi::new().map_err(|e| hid_error("initialising hidapi", e))?;
    Ok(api
        .device_list()
        .map(|d| HidDeviceSummary {
            vendor_id: d.vendor_id(),
            product_id: d.product_id(),
            path: d.path().to_string_lossy().into_owned(),
            manufacturer: d.manufacturer_string().map(str::to_owned),
            product: d.product_string().map(str::to_owned),
            usage_page: d.usage_page(),
            usage: d.usage(),
            is_space_mouse: looks_like_space_mouse(
                d.vendor_id(),
                d.product_id(),
                d.usage_page(),
                d.usage(),
            ),
        })
        .collect())
}

/// A decoded 3D-mouse input report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpaceMouseReport {
    /// Cap translation in raw HID axes (x right, y towards the user, z down), about +-350 full
    /// scale.
    Translation([i16; 3]),
    /// Cap rotation (ignored: a 3-DoF tool).
    Rotation,
    /// Button bitmask.
    Buttons(u32),
}

impl SpaceMouseReport {
    /// Decodes one raw report (first byte: report id). Unknown or short reports give `None`.
    pub fn parse(report: &[u8]) -> Option<Self> {
        let i16_at = |k: usize| i16::from_le_bytes([report[k], report[k + 1]]);
        match report.first()? {
            // Report 1 is translation; newer models append rotation to it (13 bytes).
            1 if report.len() >= 7 => Some(Self::Translation([i16_at(1), i16_at(3), i16_at(5)])),
            2 => Some(Self::Rotation),
            3 => {
                let mut mask = [0u8; 4];
                for (m, b) in mask.iter_mut().zip(&report[1..]) {
                    *m = *b;
                }
                Some(Self::Buttons(u32::from_le_bytes(mask)))
            }
            _ => None,
        }
    }
}

/// A 3Dconnexion 3D mouse used as an input-only tool, in rate control: the cap deflection sets
/// the tool velocity (`gain` (m/s) at full deflection) and the tool position integrates it,
/// clamped to a ball of radius 0.075 m (an omega.3-sized workspace). The velocity reported is
/// exactly the rate of the reported position, so it is real, not estimated.
///
/// It has no actuators: `has_force` is false, `enable_force` is accepted and does nothing, and
/// `set_force` returns `Ok` for an exactly zero force and [`DeviceError::NoForceOutput`] for
/// anything else, so a caller that forgot the guard hears about it.
pub struct SpaceMouse {
    device: hidapi::HidDevice,
    info: DeviceInfo,
    start: Instant,
    last: f64,
    position: Point3<f64>,
    rate: Vector3<f64>,
    buttons: u32,
    gain: f64,
}

/// Raw deflection that counts as full scale.
const FULL_SCALE: f64 = 350.0;

impl SpaceMouse {
    /// Opens the first attached 3D mouse; [`DeviceError::NoDevice`] when there is none.
    pub fn open_first() -> Result<Self, DeviceError> {
        let found = list_hid_devices()?.into_iter().find(|d| d.is_space_mouse);
        match found {
            Some(d) => Self::open(&d),
            None => Err(DeviceError::NoDevice {
                backend: "HID 3D mouse",
            }),
        }
    }

    /// Opens the device listed as `summary`.
    pub fn open(summary: &HidDeviceSummary) -> Result<Self, DeviceError> {
        let api = hidapi::HidApi::new().map_err(|e| hid_error("initialising hidapi", e))?;
        let path = CString::new(summary.path.clone()).map_err(|_| DeviceError::Hid {
            context: "opening".into(),
            message: format!("bad path {:?}", summary.path),
        })?;
        let device = api
            .open_path(&path)
            .map_err(|e| hid_error(&format!("opening {}", summary.path), e))?;
        device
            .set_blocking_mode(false)
            .map_err(|e| hid_error(&format!("non-blocking mode on {}", summary.path), e))?;
        let name = summary
            .product
            .clone()
            .unwrap_or_else(|| "3D mouse".to_owned());
        let info = DeviceInfo {
            name,
            max_force: 0.0,
            max_damping: 0.0,
            workspace: Workspace::Sphere { radius: 0.075 },
            has_force: false,
            has_buttons: true,
            senses_velocity: true,
        };
        Ok(SpaceMouse {
            device,
            info,
            start: Instant::now(),
            last: 0.0,
            position: Point3::origin(),
            rate: Vector3::zeros(),
            buttons: 0,
            gain: 0.1,
        })
    }

    /// Sets the tool speed at full cap deflection (m/s) (default 0.1).
    pub fn set_gain(&mut self, gain: f64) {
        self.gain = gain;
    }

    fn apply(&mut self, report: SpaceMouseReport) {
        match report {
            SpaceMouseReport::Translation([x, y, z]) => {
                // HID axes (x right, y towards the user, z down) to device axes (x right, y up,
                // z towards the user).
                let d = Vector3::new(x as f64, -(z as f64), y as f64) / FULL_SCALE;
                self.rate = d * self.gain;
            }
            SpaceMouseReport::Rotation => {}
            SpaceMouseReport::Buttons(b) => self.buttons = b,
        }
    }
}

impl HapticDevice for SpaceMouse {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        let mut buf = [0u8; 64];
        loop {
            let n = self
                .device
                .read_timeout(&mut buf, 0)
                .map_err(|e| DeviceError::Lost {
                    device: self.info.name.clone(),
                    reason: e.to_string(),
                })?;
            if n == 0 {
                break;
            }
            if let Some(r) = SpaceMouseReport::parse(&buf[..n]) {
                self.apply(r);
            }
        }
        let t = self.start.elapsed().as_secs_f64();
        let dt = t - self.last;
        let mut p = self.position + self.rate * dt;
        let mut velocity = self.rate;
        let r = self.info.workspace.bounding_radius();
        if p.coords.norm() > r {
            // Held at the workspace boundary: report the motion that actually happened.
            p = Point3::from(p.coords.normalize() * r);
            velocity = if dt > 0.0 {
                (p - self.position) / dt
            } else {
                Vector3::zeros()
            };
        }
        self.position = p;
        self.last = t;
        Ok(DeviceSample {
            time: t,
            position: p,
            velocity: Some(velocity),
            buttons: self.buttons,
        })
    }

    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        if f.iter().all(|c| *c == 0.0) {
            Ok(())
        } else {
            Err(DeviceError::NoForceOutput {
                device: self.info.name.clone(),
                magnitude: f.norm(),
            })
        }
    }

    fn enable_force(&mut self, _on: bool) -> Result<(), DeviceError> {
        Ok(())
    }
}

impl std::fmt::Debug for SpaceMouse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpaceMouse")
            .field("info", &self.info)
            .field("position", &self.position)
            .finish()
    }
}
