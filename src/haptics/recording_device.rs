//! A mock device that records every command it receives, for testing the safety rules.

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice};
use nalgebra::{Point3, Vector3};
use std::sync::{Arc, Mutex, MutexGuard};

/// One call received by a [`RecordingDevice`] (recorded whether or not it succeeded).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// `read()`.
    Read,
    /// `set_force(f)` with `f` (N) exactly as received.
    SetForce(Vector3<f64>),
    /// `enable_force(on)`.
    EnableForce(bool),
    /// The device was dropped (nothing is recorded after this).
    Dropped,
}

#[derive(Debug, Default)]
struct LogState {
    commands: Vec<Command>,
    fail_next: usize,
    lost: bool,
}

/// Shared handle on a [`RecordingDevice`]'s log; stays readable after the device is dropped,
/// and injects failures.
#[derive(Debug, Clone, Default)]
pub struct CommandLog(Arc<Mutex<LogState>>);

impl CommandLog {
    fn lock(&self) -> MutexGuard<'_, LogState> {
        // A panicking test thread may poison the lock; the log itself stays consistent.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Every command so far, in order.
    pub fn commands(&self) -> Vec<Command> {
        self.lock().commands.clone()
    }

    /// Every force sent so far (N), in order.
    pub fn forces(&self) -> Vec<Vector3<f64>> {
        self.lock()
            .commands
            .iter()
            .filter_map(|c| match c {
                Command::SetForce(f) => Some(*f),
                _ => None,
            })
            .collect()
    }

    /// The last force sent (N), if any.
    pub fn last_force(&self) -> Option<Vector3<f64>> {
        self.forces().last().copied()
    }

    /// Forgets the commands recorded so far.
    pub fn clear(&self) {
        self.lock().commands.clear();
    }

    /// Makes the next `n` calls (of any kind) fail with [`DeviceError::Lost`].
    pub fn fail_next(&self, n: usize) {
        self.lock().fail_next = n;
    }

    /// Makes every call fail (`true`) until set back to `false`: an unplugged device.
    pub fn set_lost(&self, lost: bool) {
        self.lock().lost = lost;
    }

    /// Records `c`; returns whether the call fails.
    fn record(&self, c: Command) -> bool {
        let mut s = self.lock();
        s.commands.push(c);
        if s.lost {
            return true;
        }
        if s.fail_next > 0 {
            s.fail_next -= 1;
            return true;
        }
        false
    }
}

/// Function of time (s) giving (position (m), velocity (m/s) if sensed, buttons).
pub type MotionFn = Box<dyn FnMut(f64) -> (Point3<f64>, Option<Vector3<f64>>, u32) + Send>;

/// A mock device: samples come from a motion function at a fixed rate, and every command is
/// appended to a [`CommandLog`]. It has no actuator, so `Drop` only records [`Command::Dropped`]
/// (a `SetForce(0)` there would hide whether the caller zeroed the force).
pub struct RecordingDevice {
    info: DeviceInfo,
    log: CommandLog,
    motion: MotionFn,
    /// Sample period (s).
    dt: f64,
    reads: u64,
}

impl RecordingDevice {
    /// A device described by `info`, standing still at the origin (velocity sensed: zero), no
    /// buttons, sampled at 1 kHz.
    pub fn new(info: DeviceInfo) -> Self {
        RecordingDevice {
            info,
            log: CommandLog::default(),
            motion: Box::new(|_| (Point3::origin(), Some(Vector3::zeros()), 0)),
            dt: 1e-3,
            reads: 0,
        }
    }

    /// Replaces the motion: `f(t)` gives position, velocity and buttons at time `t` (s).
    pub fn with_motion(
        mut self,
        f: impl FnMut(f64) -> (Point3<f64>, Option<Vector3<f64>>, u32) + Send + 'static,
    ) -> Self {
        self.motion = Box::new(f);
        self
    }

    /// The log handle (clone it before moving the device away).
    pub fn log(&self) -> CommandLog {
        self.log.clone()
    }

    fn lost(&self, what: &str) -> DeviceError {
        DeviceError::Lost {
            device: self.info.name.clone(),
            reason: format!("injected failure in {what}"),
        }
    }
}

impl HapticDevice for RecordingDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        if self.log.record(Command::Read) {
            return Err(self.lost("read"));
        }
        let time = self.reads as f64 * self.dt;
        self.reads += 1;
        let (position, velocity, buttons) = (self.motion)(time);
        Ok(DeviceSample {
            time,
            position,
            velocity,
            buttons,
        })
    }

    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        if self.log.record(Command::SetForce(f)) {
            return Err(self.lost("set_force"));
        }
        Ok(())
    }

    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        if self.log.record(Command::EnableForce(on)) {
            return Err(self.lost("enable_force"));
        }
        Ok(())
    }
}

impl Drop for RecordingDevice {
    fn drop(&mut self) {
        let mut s = self.log.lock();
        s.commands.push(Command::Dropped);
    }
}

impl std::fmt::Debug for RecordingDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingDevice")
            .field("info", &self.info)
            .field("reads", &self.reads)
            .finish()
    }
}
