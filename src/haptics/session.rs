//! Session recording and replay: device samples (at the haptic rate, 1 kHz) to a text file and
//! back, bit for bit.
//!
//! File format (CSV with `#` metadata lines; floats in Rust's shortest round-trip form, so a
//! load reproduces every sample exactly; empty velocity fields mean "not sensed"):
//!
//! ```text
//! # hairhandle session v1
//! # name=omega.3
//! # max_force=12
//! # max_damping=30
//! # workspace=sphere 0.075
//! # has_force=true
//! # has_buttons=true
//! # senses_velocity=true
//! time,px,py,pz,vx,vy,vz,buttons
//! 0,0.01,0,0,0.1,0,0,0
//! ```

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice, Workspace};
use nalgebra::{Point3, Vector3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const MAGIC: &str = "# hairhandle session v1";
const HEADER: &str = "time,px,py,pz,vx,vy,vz,buttons";

/// Error saving or loading a session file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// The file could not be read or written.
    #[error("session file {path}: {source}")]
    Io {
        /// File path.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// The content is not a session file of this version.
    #[error("session file {origin}, line {line}: {message}")]
    Format {
        /// File path or `<string>`.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// A recorded session: the device description and every sample read, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionRecording {
    /// The recorded device.
    pub info: DeviceInfo,
    /// Samples in read order (1 kHz in the haptic loop).
    pub samples: Vec<DeviceSample>,
}

impl SessionRecording {
    /// An empty recording of a device described by `info`.
    pub fn new(info: DeviceInfo) -> Self {
        SessionRecording {
            info,
            samples: Vec::new(),
        }
    }

    /// The file text.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(64 * (self.samples.len() + 10));
        let i = &self.info;
        // Names are single-line by construction here; strip line breaks just in case.
        let name = i.name.replace(['\n', '\r'], " ");
        let ws = match i.workspace {
            Workspace::Sphere { radius } => format!("sphere {radius}"),
            Workspace::Box { min, max } => {
                format!(
                    "box {} {} {} {} {} {}",
                    min.x, min.y, min.z, max.x, max.y, max.z
                )
            }
        };
        let _ = writeln!(s, "{MAGIC}");
        let _ = writeln!(s, "# name={name}");
        let _ = writeln!(s, "# max_force={}", i.max_force);
        let _ = writeln!(s, "# max_damping={}", i.max_damping);
        let _ = writeln!(s, "# workspace={ws}");
        let _ = writeln!(s, "# has_force={}", i.has_force);
        let _ = writeln!(s, "# has_buttons={}", i.has_buttons);
        let _ = writeln!(s, "# senses_velocity={}", i.senses_velocity);
        let _ = writeln!(s, "{HEADER}");
        for x in &self.samples {
            let p = x.position;
            let _ = write!(s, "{},{},{},{},", x.time, p.x, p.y, p.z);
            match x.velocity {
                Some(v) => {
                    let _ = write!(s, "{},{},{},", v.x, v.y, v.z);
                }
                None => s.push_str(",,,"),
            }
            let _ = writeln!(s, "{}", x.buttons);
        }
        s
    }

    /// Writes the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), SessionError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_text()).map_err(|source| SessionError::Io {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads a file written by [`save`](Self::save).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SessionError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SessionError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse_from(&path.display().to_string(), &text)
    }

    /// Parses the file text.
    pub fn parse(text: &str) -> Result<Self, SessionError> {
        Self::parse_from("<string>", text)
    }

    fn parse_from(origin: &str, text: &str) -> Result<Self, SessionError> {
        let err = |line: usize, message: String| SessionError::Format {
            origin: origin.to_owned(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        match lines.next() {
            Some((_, l)) if l.trim_end() == MAGIC => {}
            _ => return Err(err(1, format!("expected `{MAGIC}`"))),
        }
        let mut info = DeviceInfo {
            name: String::new(),
            max_force: 0.0,
            max_damping: 0.0,
            workspace: Workspace::Sphere { radius: 0.0 },
            has_force: false,
            has_buttons: false,
            senses_velocity: false,
        };
        let mut samples = Vec::new();
        let mut in_data = false;
        for (n, line) in lines {
            if !in_data {
                if line.trim_end() == HEADER {
                    in_data = true;
                    continue;
                }
                let Some((key, value)) = line.strip_prefix("# ").and_then(|l| l.split_once('='))
                else {
                    return Err(err(n, format!("expected `# key=value` or `{HEADER}`")));
                };
                let num = |v: &str| {
                    v.trim()
                        .parse::<f64>()
                        .map_err(|e| err(n, format!("{key}: {e}")))
                };
                let flag = |v: &str| {
                    v.trim()
                        .parse::<bool>()
                        .map_err(|e| err(n, format!("{key}: {e}")))
                };
                match key {
                    "name" => info.name = value.to_owned(),
                    "max_force" => info.max_force = num(value)?,
                    "max_damping" => info.max_damping = num(value)?,
                    "has_force" => info.has_force = flag(value)?,
                    "has_buttons" => info.has_buttons = flag(value)?,
                    "senses_velocity" => info.senses_velocity = flag(value)?,
                    "workspace" => {
                        let mut it = value.split_whitespace();
                        let kind = it.next().unwrap_or("");
                        let nums: Vec<f64> = it.map(num).collect::<Result<_, _>>()?;
                        info.workspace = match (kind, nums.as_slice()) {
                            ("sphere", [r]) => Workspace::Sphere { radius: *r },
                            ("box", [a, b, c, d, e, f]) => Workspace::Box {
                                min: Point3::new(*a, *b, *c),
                                max: Point3::new(*d, *e, *f),
                            },
                            _ => {
                                return Err(err(
                                    n,
                                    "workspace: expected `sphere R` or `box x0 y0 z0 x1 y1 z1`"
                                        .into(),
                                ))
                            }
                        };
                    }
                    _ => return Err(err(n, format!("unknown key `{key}`"))),
                }
                continue;
            }
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != 8 {
                return Err(err(
                    n,
                    format!("expected 8 fields ({HEADER}), found {}", fields.len()),
                ));
            }
            let col = |i: usize| {
                fields[i]
                    .parse::<f64>()
                    .map_err(|e| err(n, format!("column {}: {e}", i + 1)))
            };
            let velocity = if fields[4..7].iter().all(|f| f.is_empty()) {
                None
            } else {
                Some(Vector3::new(col(4)?, col(5)?, col(6)?))
            };
            let buttons = fields[7]
                .parse::<u32>()
                .map_err(|e| err(n, format!("column 8 (buttons): {e}")))?;
            samples.push(DeviceSample {
                time: col(0)?,
                position: Point3::new(col(1)?, col(2)?, col(3)?),
                velocity,
                buttons,
            });
        }
        if !in_data {
            return Err(err(
                text.lines().count(),
                format!("missing the `{HEADER}` line"),
            ));
        }
        Ok(SessionRecording { info, samples })
    }
}

/// Wraps a device and records every sample it reads. Commands pass through unchanged.
#[derive(Debug)]
pub struct SessionRecorder<D: HapticDevice> {
    device: D,
    recording: SessionRecording,
}

impl<D: HapticDevice> SessionRecorder<D> {
    /// Starts recording `device`.
    pub fn new(device: D) -> Self {
        let recording = SessionRecording::new(device.info().clone());
        SessionRecorder { device, recording }
    }

    /// What has been recorded so far.
    pub fn recording(&self) -> &SessionRecording {
        &self.recording
    }

    /// Stops recording and returns the device and the recording.
    pub fn finish(self) -> (D, SessionRecording) {
        (self.device, self.recording)
    }
}

impl<D: HapticDevice> HapticDevice for SessionRecorder<D> {
    fn info(&self) -> &DeviceInfo {
        self.device.info()
    }
    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        let s = self.device.read()?;
        self.recording.samples.push(s);
        Ok(s)
    }
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.device.set_force(f)
    }
    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        self.device.enable_force(on)
    }
}

/// Plays a recording back, sample for sample. After the last sample `read` fails with
/// [`DeviceError::Lost`] (the stream ended), which a [`crate::haptics::SafeDevice`] answers by
/// zeroing the force. Forces sent are kept only as the last value.
#[derive(Debug, Clone)]
pub struct ReplayDevice {
    recording: SessionRecording,
    next: usize,
    force: Vector3<f64>,
}

impl ReplayDevice {
    /// Replays `recording` from its first sample; reports the recorded device's limits.
    pub fn new(recording: SessionRecording) -> Self {
        ReplayDevice {
            recording,
            next: 0,
            force: Vector3::zeros(),
        }
    }

    /// Samples not yet returned.
    pub fn remaining(&self) -> usize {
        self.recording.samples.len() - self.next
    }

    /// Last force received (N).
    pub fn force(&self) -> Vector3<f64> {
        self.force
    }
}

impl HapticDevice for ReplayDevice {
    fn info(&self) -> &DeviceInfo {
        &self.recording.info
    }
    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        let s = self
            .recording
            .samples
            .get(self.next)
            .copied()
            .ok_or_else(|| DeviceError::Lost {
                device: format!("replay of {}", self.recording.info.name),
                reason: format!(
                    "recording ended after {} samples",
                    self.recording.samples.len()
                ),
            })?;
        self.next += 1;
        Ok(s)
    }
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.force = f;
        Ok(())
    }
    fn enable_force(&mut self, _on: bool) -> Result<(), DeviceError> {
        Ok(())
    }
}

impl Drop for ReplayDevice {
    fn drop(&mut self) {
        self.force = Vector3::zeros();
    }
}
