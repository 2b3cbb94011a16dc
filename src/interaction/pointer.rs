//! A virtual device driven by a pointer (the mouse in the demo window).
//!
//! The window publishes pointer samples at its frame rate (~60 Hz); the haptic thread reads at
//! 1 kHz. Holding the last sample would make the tool jump every frame and its velocity spike,
//! so the device replays the pointer one frame late, interpolating linearly between the last
//! two samples: continuous position, piecewise-constant velocity, ~16 ms of latency.

use super::clock::SessionClock;
use super::triple_buffer::{triple_buffer, Publisher, Subscriber};
use crate::haptics::{DeviceError, DeviceInfo, DeviceSample, HapticDevice};
use nalgebra::{Point3, Vector3};

/// One pointer reading, in device coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointerSample {
    /// Session clock time (s).
    pub time: f64,
    /// Position (m, device coordinates).
    pub position: Point3<f64>,
    /// Buttons (bit 0: detach).
    pub buttons: u32,
}

/// The device side; see the module docs.
#[derive(Debug)]
pub struct PointerDevice {
    info: DeviceInfo,
    input: Subscriber<Option<PointerSample>>,
    clock: SessionClock,
    previous: Option<PointerSample>,
    current: Option<PointerSample>,
    force: Vector3<f64>,
}

/// A pointer device and the handle that feeds it; stamp samples with [`PointerDevice::clock`].
pub fn pointer_device() -> (Publisher<Option<PointerSample>>, PointerDevice) {
    let clock = SessionClock::start();
    let (tx, rx) = triple_buffer(None);
    let info = DeviceInfo {
        name: "mouse (virtual device)".to_owned(),
        ..DeviceInfo::omega3()
    };
    (
        tx,
        PointerDevice {
            info,
            input: rx,
            clock,
            previous: None,
            current: None,
            force: Vector3::zeros(),
        },
    )
}

impl PointerDevice {
    /// The clock the samples must be stamped with.
    pub fn clock(&self) -> SessionClock {
        self.clock
    }

    /// The force last commanded (N): what a real device would render.
    pub fn force(&self) -> Vector3<f64> {
        self.force
    }
}

impl HapticDevice for PointerDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        if self.input.update() {
            if let Some(s) = *self.input.current() {
                let newer = self.current.is_none_or(|c| s.time > c.time);
                if newer && s.position.iter().all(|c| c.is_finite()) {
                    self.previous = self.current;
                    self.current = Some(s);
                }
            }
        }
        let time = self.clock.now();
        let (position, velocity, buttons) = match (self.previous, self.current) {
            (Some(p), Some(c)) => {
                let span = c.time - p.time;
                let w = ((time - c.time) / span).clamp(0.0, 1.0);
                let velocity = if w < 1.0 {
                    (c.position - p.position) / span
                } else {
                    Vector3::zeros()
                };
                (
                    p.position + (c.position - p.position) * w,
                    velocity,
                    c.buttons,
                )
            }
            (None, Some(c)) => (c.position, Vector3::zeros(), c.buttons),
            _ => (Point3::origin(), Vector3::zeros(), 0),
        };
        Ok(DeviceSample {
            time,
            position,
            velocity: Some(velocity),
            buttons,
        })
    }

    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.force = f;
        Ok(())
    }

    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        if !on {
            self.force = Vector3::zeros();
        }
        Ok(())
    }
}
