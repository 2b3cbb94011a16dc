//! The scripted comb session of the headless demo and the benchmark: per hair type, one stroke
//! along the strands (root to tip) and one across them, over the default wisp.

use super::haptic::ToolMapping;
use super::messages::ControlState;
use crate::haptics::{DetachEvent, StrokeScript, Waypoint};
use crate::model::HairType;
use nalgebra::Point3;

/// Which part of a block a time falls in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Moving the comb around without a planned contact.
    Approach,
    /// Combing down along the strands, root to tip.
    Along,
    /// Dragging the held strand sideways.
    Across,
}

/// One hair type's part of the session (times in s from the session start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block {
    /// Hair type (switched to, with a reset, at `start`).
    pub hair: HairType,
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
    /// The along stroke `[t0, t1)` (s).
    pub along: (f64, f64),
    /// The across stroke `[t0, t1)` (s).
    pub across: (f64, f64),
}

/// A scripted session: the stroke (device coordinates) and its blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct CombSession {
    /// The stroke for a scripted virtual device.
    pub script: StrokeScript,
    /// One block per hair type, in order.
    pub blocks: Vec<Block>,
}

/// Comb speeds (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeSpeeds {
    /// Along the strands (root to tip).
    pub along: f64,
    /// Across the held strand.
    pub across: f64,
    /// Moving around without contact.
    pub travel: f64,
}

impl Default for StrokeSpeeds {
    /// Brisk combing: 10 cm/s down the hair, 5 cm/s sideways.
    fn default() -> Self {
        StrokeSpeeds {
            along: 0.10,
            across: 0.05,
            travel: 0.25,
        }
    }
}

/// The session for `hairs` in order, for the default wisp (roots on the x axis at z = 0,
/// 10 cm long, hanging along -z) seen through `mapping`. Returns `None` for no hair types.
pub fn comb_session(
    mapping: &ToolMapping,
    hairs: &[HairType],
    v: StrokeSpeeds,
) -> Option<CombSession> {
    if hairs.is_empty() {
        return None;
    }
    // World positions of the tool point. `IN`: the teeth cross the wisp's plane (y = 0);
    // `OUT`: the comb is 4 cm in front of it, clear of every strand.
    const IN: f64 = -0.0075;
    const OUT: f64 = -0.040;
    const ABOVE: f64 = 0.010; // above the roots
    const BELOW: f64 = -0.120; // below the tips (10 cm strands plus sag)
    const MID: f64 = -0.040; // height of the across stroke
    const SIDE: f64 = 0.025; // length of the across stroke
    let w = |x, y, z| Point3::new(x, y, z);
    let mut waypoints = vec![Waypoint {
        position: mapping.to_device(&w(0.0, OUT, ABOVE)),
        speed: 0.0,
        pause: 0.1,
    }];
    let mut t = 0.1;
    let mut detach = Vec::new();
    let mut blocks = Vec::new();
    let mut last = w(0.0, OUT, ABOVE);
    let mut go = |to: Point3<f64>, speed: f64, pause: f64, t: &mut f64, last: &mut Point3<f64>| {
        *t += (to - *last).norm() / speed + pause;
        *last = to;
        waypoints.push(Waypoint {
            position: mapping.to_device(&to),
            speed,
            pause,
        });
    };
    for &hair in hairs {
        let start = t;
        go(w(0.0, IN, ABOVE), v.travel, 0.05, &mut t, &mut last);
        let a0 = t;
        go(w(0.0, IN, BELOW), v.along, 0.0, &mut t, &mut last);
        let a1 = t;
        go(w(0.0, OUT, BELOW), v.travel, 0.0, &mut t, &mut last);
        go(w(0.0, OUT, ABOVE), v.travel, 0.0, &mut t, &mut last);
        go(w(0.0, IN, ABOVE), v.travel, 0.05, &mut t, &mut last);
        go(w(0.0, IN, MID), v.along, 0.05, &mut t, &mut last);
        let c0 = t;
        go(w(SIDE, IN, MID), v.across, 0.0, &mut t, &mut last);
        let c1 = t;
        detach.push(DetachEvent {
            at: c1,
            duration: 0.05,
        });
        go(w(SIDE, IN, MID), v.travel, 0.06, &mut t, &mut last);
        go(w(SIDE, OUT, MID), v.travel, 0.0, &mut t, &mut last);
        go(w(0.0, OUT, ABOVE), v.travel, 0.1, &mut t, &mut last);
        blocks.push(Block {
            hair,
            start,
            end: t,
            along: (a0, a1),
            across: (c0, c1),
        });
    }
    let script = StrokeScript::new("comb session", waypoints, detach).ok()?;
    Some(CombSession { script, blocks })
}

impl CombSession {
    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.script.duration()
    }

    /// The block and phase at time `t` (s).
    pub fn phase_at(&self, t: f64) -> Option<(usize, Phase)> {
        let i = self.blocks.iter().rposition(|b| b.start <= t)?;
        let b = &self.blocks[i];
        let phase = if (b.along.0..b.along.1).contains(&t) {
            Phase::Along
        } else if (b.across.0..b.across.1).contains(&t) {
            Phase::Across
        } else {
            Phase::Approach
        };
        Some((i, phase))
    }

    /// The controls at time `t`: block `k` has its hair type and reset generation `k`.
    pub fn controls_at(&self, t: f64) -> ControlState {
        let i = self.phase_at(t).map_or(0, |(i, _)| i);
        ControlState {
            reset: i as u32,
            ..ControlState::new(self.blocks[i].hair)
        }
    }
}
