//! A virtual device: driven by a stroke script (deterministic in time) or by external input
//! such as the mouse in the demo window.

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice};
use super::stroke::StrokeScript;
use nalgebra::{Point3, Vector3};
use std::time::Instant;

/// Where a scripted virtual device takes its time from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// Each `read` advances script time by `dt` (s), starting at 0: fully deterministic.
    Stepped {
        /// Step (s), e.g. 1e-3 for a 1 kHz loop.
        dt: f64,
    },
    /// Script time is wall-clock time since the device was created.
    Wall,
}

#[derive(Debug, Clone)]
enum Source {
    Script {
        script: StrokeScript,
        clock: Clock,
        reads: u64,
        start: Instant,
    },
    External {
        sample: DeviceSample,
        previous: Option<(f64, Point3<f64>)>,
    },
}

/// A device without hardware. Its limits default to an omega.3's so the safety guard behaves
/// as it would on the real device. The commanded force is kept for display.
#[derive(Debug, Clone)]
pub struct VirtualDevice {
    info: DeviceInfo,
    source: Source,
    force: Vector3<f64>,
    enabled: bool,
}

impl VirtualDevice {
    /// A device that plays `script` on `clock`.
    pub fn scripted(script: StrokeScript, clock: Clock) -> Self {
        let info = DeviceInfo {
            name: format!("virtual ({})", script.name()),
            ..DeviceInfo::omega3()
        };
        VirtualDevice {
            info,
            source: Source::Script {
                script,
                clock,
                reads: 0,
                start: Instant::now(),
            },
            force: Vector3::zeros(),
            enabled: false,
        }
    }

    /// A device whose state is pushed with [`set_state`](Self::set_state) (e.g. the mouse).
    /// Until the second push its velocity is `None` (not yet estimated).
    pub fn external() -> Self {
        let info = DeviceInfo {
            name: "virtual (external input)".to_owned(),
            ..DeviceInfo::omega3()
        };
        let sample = DeviceSample {
            time: 0.0,
            position: Point3::origin(),
            velocity: None,
            buttons: 0,
        };
        VirtualDevice {
            info,
            source: Source::External {
                sample,
                previous: None,
            },
            force: Vector3::zeros(),
            enabled: false,
        }
    }

    /// Replaces the description (e.g. other limits).
    pub fn with_info(mut self, info: DeviceInfo) -> Self {
        self.info = info;
        self
    }

    /// External input: the tool is at `position` (m) with `buttons` at time `t` (s). The
    /// velocity is the finite difference to the previous push (kept when `t` did not advance).
    /// Ignored for a scripted device.
    pub fn set_state(&mut self, t: f64, position: Point3<f64>, buttons: u32) {
        if let Source::External { sample, previous } = &mut self.source {
            let velocity = match previous {
                Some((t0, p0)) if t > *t0 => Some((position - *p0) / (t - *t0)),
                Some(_) => sample.velocity,
                None => None,
            };
            *sample = DeviceSample {
                time: t,
                position,
                velocity,
                buttons,
            };
            *previous = Some((t, position));
        }
    }

    /// The force last commanded (N) (zero while force is disabled).
    pub fn force(&self) -> Vector3<f64> {
        if self.enabled {
            self.force
        } else {
            Vector3::zeros()
        }
    }

    /// Whether force output is enabled.
    pub fn force_enabled(&self) -> bool {
        self.enabled
    }

    /// Whether a scripted stroke is over (always `false` for external input).
    pub fn finished(&self) -> bool {
        match &self.source {
            Source::Script {
                script,
                clock,
                reads,
                start,
            } => script_time(clock, *reads, start) > script.duration(),
            Source::External { .. } => false,
        }
    }
}

fn script_time(clock: &Clock, reads: u64, start: &Instant) -> f64 {
    match clock {
        Clock::Stepped { dt } => reads as f64 * dt,
        Clock::Wall => start.elapsed().as_secs_f64(),
    }
}

impl HapticDevice for VirtualDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        match &mut self.source {
            Source::Script {
                script,
                clock,
                reads,
                start,
            } => {
                let t = script_time(clock, *reads, start);
                *reads += 1;
                Ok(script.sample_at(t))
            }
            Source::External { sample, .. } => Ok(*sample),
        }
    }

    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.force = f;
        Ok(())
    }

    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        self.enabled = on;
        Ok(())
    }
}

impl Drop for VirtualDevice {
    fn drop(&mut self) {
        self.force = Vector3::zeros();
        self.enabled = false;
    }
}
