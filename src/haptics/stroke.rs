//! Scripted strokes: a TOML file of waypoints (m), speeds (m/s) and detach events (s), sampled
//! deterministically as a function of time.
//!
//! ```toml
//! name = "comb down"            # optional
//!
//! [[waypoints]]
//! position = [0.0, 0.03, 0.0]   # start (m)
//! pause = 0.1                   # optional dwell after arriving (s)
//!
//! [[waypoints]]
//! position = [0.0, -0.05, 0.0]
//! speed = 0.1                   # travel speed from the previous waypoint (m/s)
//!
//! [[detach]]                    # optional: hold the detach button
//! at = 1.5                      # (s) from the start of the stroke
//! duration = 0.05               # (s), default 0.05
//! ```

use super::device::{DeviceSample, DETACH_BUTTON};
use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Error reading a stroke file; names the file and the offending field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StrokeError {
    /// The file could not be read.
    #[error("stroke file {path}: {source}")]
    Io {
        /// File path.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Not valid TOML, or a field has the wrong type or is missing/unknown (the message from
    /// the TOML parser names the key and line).
    #[error("stroke file {origin}: {message}")]
    Parse {
        /// File path or `<string>`.
        origin: String,
        /// Parser message.
        message: String,
    },
    /// A field has a value that makes no stroke.
    #[error("stroke file {origin}: field `{field}`: {reason}")]
    Invalid {
        /// File path or `<string>`.
        origin: String,
        /// Field path, e.g. `waypoints[2].speed`.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// One waypoint of a stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Position (m) in device coordinates.
    pub position: Point3<f64>,
    /// Travel speed (m/s) from the previous waypoint (unused for the first).
    pub speed: f64,
    /// Dwell after arriving (s).
    pub pause: f64,
}

/// The detach button held from `at` for `duration` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetachEvent {
    /// Press time (s) from the start of the stroke.
    pub at: f64,
    /// How long it is held (s).
    pub duration: f64,
}

/// A piece of the timeline: constant velocity from `p0` during `[t0, t1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t0: f64,
    t1: f64,
    p0: Point3<f64>,
    velocity: Vector3<f64>,
}

/// A validated stroke, ready to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeScript {
    name: String,
    waypoints: Vec<Waypoint>,
    detach: Vec<DetachEvent>,
    pieces: Vec<Piece>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStroke {
    name: Option<String>,
    waypoints: Vec<RawWaypoint>,
    #[serde(default)]
    detach: Vec<RawDetach>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWaypoint {
    position: [f64; 3],
    speed: Option<f64>,
    pause: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDetach {
    at: f64,
    duration: Option<f64>,
}

/// Default hold time of a detach event (s): longer than a 1 kHz tick, shorter than a stroke.
const DEFAULT_DETACH_DURATION: f64 = 0.05;

impl StrokeScript {
    /// Builds and validates a stroke. Errors name the field as in the TOML form.
    pub fn new(
        name: &str,
        waypoints: Vec<Waypoint>,
        detach: Vec<DetachEvent>,
    ) -> Result<Self, StrokeError> {
        Self::validated("<code>", name.to_owned(), waypoints, detach)
    }

    /// Parses the TOML form (see the module docs).
    pub fn parse(text: &str) -> Result<Self, StrokeError> {
        Self::parse_from("<string>", text)
    }

    /// Reads and parses a stroke file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, StrokeError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| StrokeError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse_from(&path.display().to_string(), &text)
    }

    fn parse_from(origin: &str, text: &str) -> Result<Self, StrokeError> {
        let raw: RawStroke = toml::from_str(text).map_err(|e| StrokeError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let mut waypoints = Vec::with_capacity(raw.waypoints.len());
        for (i, w) in raw.waypoints.iter().enumerate() {
            let speed = match w.speed {
                Some(v) => v,
                None if i == 0 => 0.0,
                None => {
                    return Err(StrokeError::Invalid {
                        origin: origin.to_owned(),
                        field: format!("waypoints[{i}].speed"),
                        reason: "missing: travel speed from the previous waypoint (m/s)".to_owned(),
                    })
                }
            };
            waypoints.push(Waypoint {
                position: Point3::from(w.position),
                speed,
                pause: w.pause.unwrap_or(0.0),
            });
        }
        let detach = raw
            .detach
            .iter()
            .map(|d| DetachEvent {
                at: d.at,
                duration: d.duration.unwrap_or(DEFAULT_DETACH_DURATION),
            })
            .collect();
        let name = raw.name.unwrap_or_else(|| origin.to_owned());
        Self::validated(origin, name, waypoints, detach)
    }

    fn validated(
        origin: &str,
        name: String,
        waypoints: Vec<Waypoint>,
        detach: Vec<DetachEvent>,
    ) -> Result<Self, StrokeError> {
        let invalid = |field: String, reason: &str| StrokeError::Invalid {
            origin: origin.to_owned(),
            field,
            reason: reason.to_owned(),
        };
        if waypoints.is_empty() {
            return Err(invalid("waypoints".into(), "needs at least one waypoint"));
        }
        for (i, w) in waypoints.iter().enumerate() {
            if !w.position.iter().all(|c| c.is_finite()) {
                return Err(invalid(
                    format!("waypoints[{i}].position"),
                    "must be finite (m)",
                ));
            }
            if i > 0 && !(w.speed.is_finite() && w.speed > 0.0) {
                return Err(invalid(
                    format!("waypoints[{i}].speed"),
                    "must be a positive finite speed (m/s)",
                ));
            }
            if !(w.pause.is_finite() && w.pause >= 0.0) {
                return Err(invalid(
                    format!("waypoints[{i}].pause"),
                    "must be a finite duration >= 0 (s)",
                ));
            }
        }
        for (i, d) in detach.iter().enumerate() {
            if !(d.at.is_finite() && d.at >= 0.0) {
                return Err(invalid(
                    format!("detach[{i}].at"),
                    "must be a finite time >= 0 (s)",
                ));
            }
            if !(d.duration.is_finite() && d.duration > 0.0) {
                return Err(invalid(
                    format!("detach[{i}].duration"),
                    "must be a positive finite duration (s)",
                ));
            }
        }

        let mut pieces = Vec::new();
        let mut t = 0.0;
        let mut push = |t0: f64, dt: f64, p0: Point3<f64>, velocity: Vector3<f64>| {
            if dt > 0.0 {
                pieces.push(Piece {
                    t0,
                    t1: t0 + dt,
                    p0,
                    velocity,
                });
            }
            t0 + dt
        };
        for (i, w) in waypoints.iter().enumerate() {
            if i > 0 {
                let from = waypoints[i - 1].position;
                let d = w.position - from;
                let dt = d.norm() / w.speed;
                t = push(
                    t,
                    dt,
                    from,
                    if dt > 0.0 { d / dt } else { Vector3::zeros() },
                );
            }
            t = push(t, w.pause, w.position, Vector3::zeros());
        }
        Ok(StrokeScript {
            name,
            waypoints,
            detach,
            pieces,
        })
    }

    /// The stroke's name (the file's `name`, else its path).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The waypoints.
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints
    }

    /// The detach events.
    pub fn detach_events(&self) -> &[DetachEvent] {
        &self.detach
    }

    /// Time (s) at which the last waypoint is reached and its pause is over.
    pub fn duration(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.t1)
    }

    /// The device state at time `t` (s): before 0 and after [`duration`](Self::duration) the
    /// tool stands still at the first/last waypoint. Velocity is exact (piecewise constant).
    pub fn sample_at(&self, t: f64) -> DeviceSample {
        let first = self.waypoints[0].position;
        let last = self.waypoints[self.waypoints.len() - 1].position;
        let (position, velocity) = if t.is_nan() || t < 0.0 {
            (first, Vector3::zeros())
        } else {
            // Last piece starting at or before t.
            let i = self.pieces.partition_point(|p| p.t0 <= t);
            match i.checked_sub(1).map(|i| &self.pieces[i]) {
                Some(p) if t < p.t1 => (p.p0 + p.velocity * (t - p.t0), p.velocity),
                _ if i == 0 => (first, Vector3::zeros()),
                _ => {
                    // Between pieces only at the very end (pieces are contiguous).
                    (last, Vector3::zeros())
                }
            }
        };
        let held = self
            .detach
            .iter()
            .any(|d| d.at <= t && t < d.at + d.duration);
        DeviceSample {
            time: t,
            position,
            velocity: Some(velocity),
            buttons: if held { DETACH_BUTTON } else { 0 },
        }
    }
}
