//! The interleaving of a session: which strand frame each haptic tick used and which command
//! each simulation frame was computed from, plus the user's controls and the force sent.
//!
//! Together with the device samples ([`SessionRecording`](crate::haptics::SessionRecording))
//! this is every input of a session, so a replay reproduces the forces sample for sample even
//! for a session recorded with free-running threads. File format (text, floats in Rust's
//! shortest round-trip form):
//!
//! ```text
//! # hairhandle schedule v2
//! # key=value                                                (session settings, free-form)
//! T,time,frame_seq,failures,hair,reset,fix,detach,fx,fy,fz   (one per haptic tick, in order)
//! S,command_seq,published_at                                (one per simulation frame, in order)
//! ```
//!
//! Version 1 files (written before solver failures were announced ahead of their frame) have
//! no `failures` field; they are read with the failures of each tick's frame, which is what
//! such a tick knew.
//!
//! The styling controls ([`StyleControls`](super::StyleControls): curliness, combing ease,
//! hairstyle save and load) are not recorded: a replay of a session that used them does not
//! reproduce it.

use super::messages::ControlState;
use crate::model::HairType;
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const MAGIC: &str = "# hairhandle schedule v2";
const MAGIC_V1: &str = "# hairhandle schedule v1";

/// One haptic tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickLog {
    /// Haptic clock time (s).
    pub time: f64,
    /// Strand frame the tick used.
    pub frame_seq: u64,
    /// Solver failures the tick knew of (see [`TickReport::failures`](super::TickReport)); 0 in
    /// a version 1 file, where the frame's count applies.
    pub failures: u64,
    /// Controls at the tick.
    pub controls: ControlState,
    /// Force sent (N, device axes).
    pub sent: Vector3<f64>,
}

/// One simulation frame (frame number = position in [`Schedule::steps`] + 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLog {
    /// Command (tick number) the frame was computed from.
    pub command_seq: u64,
    /// Publication stamp (s, haptic clock).
    pub published_at: f64,
}

/// A session's interleaving.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Schedule {
    /// Session settings (`key=value` pairs), for the program that replays it.
    pub meta: Vec<(String, String)>,
    /// Haptic ticks in order.
    pub ticks: Vec<TickLog>,
    /// Simulation frames in order.
    pub steps: Vec<StepLog>,
}

/// A schedule file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// Read or write failed.
    #[error("schedule file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed content.
    #[error("schedule {origin}, line {line}: {message}")]
    Format {
        /// File or `<string>`.
        origin: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl Schedule {
    /// The file text.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(80 * (self.ticks.len() + self.steps.len()) + 32);
        let _ = writeln!(s, "{MAGIC}");
        for (k, v) in &self.meta {
            // Keys and values are single-line by construction; keep the file parseable anyway.
            let clean = |x: &str| x.replace(['\n', '\r', '='], " ");
            let _ = writeln!(s, "# {}={}", clean(k), v.replace(['\n', '\r'], " "));
        }
        for t in &self.ticks {
            let c = &t.controls;
            let _ = writeln!(
                s,
                "T,{},{},{},{},{},{},{},{},{},{}",
                t.time,
                t.frame_seq,
                t.failures,
                c.hair.name(),
                c.reset,
                c.fix,
                c.detach,
                t.sent.x,
                t.sent.y,
                t.sent.z
            );
        }
        for st in &self.steps {
            let _ = writeln!(s, "S,{},{}", st.command_seq, st.published_at);
        }
        s
    }

    /// Writes the file.
    pub fn save(&self, path: &Path) -> Result<(), ScheduleError> {
        std::fs::write(path, self.to_text()).map_err(|source| ScheduleError::Io {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads a file written by [`save`](Self::save).
    pub fn load(path: &Path) -> Result<Self, ScheduleError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScheduleError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse_from(&path.display().to_string(), &text)
    }

    /// Parses file text; `origin` names it in errors.
    pub fn parse_from(origin: &str, text: &str) -> Result<Self, ScheduleError> {
        let err = |line: usize, message: String| ScheduleError::Format {
            origin: origin.to_owned(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        // A version 1 tick line has no `failures` field.
        let v1 = match lines.next() {
            Some((_, l)) if l.trim_end() == MAGIC => false,
            Some((_, l)) if l.trim_end() == MAGIC_V1 => true,
            _ => return Err(err(1, format!("expected `{MAGIC}` (or `{MAGIC_V1}`)"))),
        };
        let tick_fields = if v1 { 10 } else { 11 };
        let mut out = Schedule::default();
        for (n, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            if let Some(kv) = line.strip_prefix("# ") {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| err(n, "expected `# key=value`".to_owned()))?;
                out.meta.push((k.to_owned(), v.to_owned()));
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| -> Result<f64, ScheduleError> {
                f[i].parse::<f64>()
                    .map_err(|e| err(n, format!("field {}: {e}", i + 1)))
            };
            let int = |i: usize| -> Result<u64, ScheduleError> {
                f[i].parse::<u64>()
                    .map_err(|e| err(n, format!("field {}: {e}", i + 1)))
            };
            let small = |i: usize| -> Result<u32, ScheduleError> {
                f[i].parse::<u32>()
                    .map_err(|e| err(n, format!("field {}: {e}", i + 1)))
            };
            match (f[0], f.len()) {
                ("T", k) if k == tick_fields => {
                    // Fields after `frame_seq` start one later in version 2.
                    let o = usize::from(!v1);
                    let hair = HairType::parse(f[3 + o])
                        .ok_or_else(|| err(n, format!("unknown hair type `{}`", f[3 + o])))?;
                    out.ticks.push(TickLog {
                        time: num(1)?,
                        frame_seq: int(2)?,
                        failures: if v1 { 0 } else { int(3)? },
                        controls: ControlState {
                            hair,
                            reset: small(4 + o)?,
                            fix: small(5 + o)?,
                            detach: small(6 + o)?,
                            // Recordings carry no styling (see `Schedule`).
                            style: Default::default(),
                        },
                        sent: Vector3::new(num(7 + o)?, num(8 + o)?, num(9 + o)?),
                    });
                }
                ("S", 3) => out.steps.push(StepLog {
                    command_seq: int(1)?,
                    published_at: num(2)?,
                }),
                _ => {
                    return Err(err(
                        n,
                        format!("expected `T,` with {tick_fields} fields or `S,` with 3 fields"),
                    ))
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_and_errors_name_the_line() {
        let s = Schedule {
            meta: vec![("strands".into(), "7".into())],
            ticks: vec![TickLog {
                time: 0.1 + 0.2,
                frame_seq: 3,
                failures: 1,
                controls: ControlState {
                    hair: HairType::GC3,
                    reset: 1,
                    fix: 2,
                    detach: 0,
                    style: Default::default(),
                },
                sent: Vector3::new(1.0 / 3.0, -0.0, 1e-300),
            }],
            steps: vec![StepLog {
                command_seq: 2,
                published_at: std::f64::consts::PI,
            }],
        };
        let back = Schedule::parse_from("x", &s.to_text()).unwrap();
        assert_eq!(back, s);
        let bad = format!("{MAGIC}\nT,1,2,0,H9,0,0,0,0,0,0\n");
        let e = Schedule::parse_from("f.sched", &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.sched, line 2") && e.contains("H9"), "{e}");
        // A version 2 tick line without its failures field is refused, naming the count.
        let short = format!("{MAGIC}\nT,1,2,GC3,0,0,0,0,0,0\n");
        let e = Schedule::parse_from("f.sched", &short)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("11 fields"), "{e}");
    }

    #[test]
    fn version_1_files_are_read_without_failures() {
        let v1 = format!("{MAGIC_V1}\nT,0.5,3,GC3,1,2,0,0.25,-0,1e-300\nS,2,0.25\n");
        let s = Schedule::parse_from("old.sched", &v1).unwrap();
        assert_eq!(
            s.ticks,
            vec![TickLog {
                time: 0.5,
                frame_seq: 3,
                failures: 0,
                controls: ControlState {
                    hair: HairType::GC3,
                    reset: 1,
                    fix: 2,
                    detach: 0,
                    style: Default::default(),
                },
                sent: Vector3::new(0.25, -0.0, 1e-300),
            }]
        );
        assert_eq!(s.steps.len(), 1);
    }
}
