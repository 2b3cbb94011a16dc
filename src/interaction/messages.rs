//! What the threads pass each other: the haptic thread's contact commands, the simulation's
//! strand frames, and the user's controls.

use super::coupling::{StrandShape, ToolReaction};
use crate::model::HairType;
use nalgebra::{Point3, Vector3};
use std::sync::atomic::{AtomicBool, AtomicI8, AtomicU32, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;

/// The tool in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolState {
    /// Tool point (m).
    pub position: Point3<f64>,
    /// Tool velocity (m/s).
    pub velocity: Vector3<f64>,
}

impl Default for ToolState {
    fn default() -> Self {
        ToolState {
            position: Point3::origin(),
            velocity: Vector3::zeros(),
        }
    }
}

/// Where the tool holds the wisp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Strand index.
    pub strand: usize,
    /// Contact arclength (m).
    pub s: f64,
}

/// User controls as generation counters: a change of a counter is one request, so a request
/// is never lost or repeated however the threads interleave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlState {
    /// Hair type of the wisp (and of the force law).
    pub hair: HairType,
    /// Reset requests (back to the rest equilibrium; also clears a solver fault).
    pub reset: u32,
    /// "Fix hairstyle" requests (the current shape becomes the rest shape).
    pub fix: u32,
    /// Detach requests.
    pub detach: u32,
    /// The styling controls and the hairstyle file requests.
    pub style: StyleControls,
}

impl ControlState {
    /// No requests yet, with `hair`.
    pub fn new(hair: HairType) -> Self {
        ControlState {
            hair,
            reset: 0,
            fix: 0,
            detach: 0,
            style: StyleControls::default(),
        }
    }
}

/// Curliness steps the user can set: `-CURL_STEPS..=CURL_STEPS`.
pub const CURL_STEPS: i8 = 4;
/// Combing ease steps the user can set: `-EASE_STEPS..=EASE_STEPS`.
pub const EASE_STEPS: i8 = 3;

/// The high-level styling controls, as integer steps (so a command compares exactly), and the
/// hairstyle file requests as generation counters.
///
/// - *Curliness* `curl` scales every guide's rest twist and bends (the style's helix
///   curvature and torsion, or a wave's bend) by [`curl_factor`] = `2^(curl/2)`, 0.25 to 4:
///   a helix of curvature `kappa` and torsion `tau` stays a helix, of radius
///   `kappa / (kappa^2 + tau^2)` divided by the factor and pitch
///   `2 pi tau / (kappa^2 + tau^2)` divided by it (tighter, smaller curls above 0).
/// - *Combing ease* `ease` divides the brush's Coulomb friction coefficient on the hair and
///   the wisp scale (real fibres per simulated strand) by [`ease_factor`]'s inverse
///   `2^ease`: each step up halves both, so the brush slides more and drags fewer fibres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StyleControls {
    /// Curliness step (`-CURL_STEPS..=CURL_STEPS`; 0: the style as grown, fixed or loaded).
    pub curl: i8,
    /// Combing ease step (`-EASE_STEPS..=EASE_STEPS`; 0: the hair type's friction and the
    /// scene's wisp scale).
    pub ease: i8,
    /// Save requests (the hairstyle to [`StyleFiles::file`](super::StyleFiles)).
    pub save: u32,
    /// Load requests (the hairstyle from [`StyleFiles::file`](super::StyleFiles)).
    pub load: u32,
}

/// The factor on the rest twist and bends at curliness step `curl`: `2^(curl/2)`.
pub fn curl_factor(curl: i8) -> f64 {
    2f64.powf(f64::from(curl) / 2.0)
}

/// The factor on the friction coefficient and the wisp scale at combing ease step `ease`:
/// `2^-ease`.
pub fn ease_factor(ease: i8) -> f64 {
    2f64.powi(-i32::from(ease))
}

/// Controls shared between the user interface and the haptic thread (lock-free).
#[derive(Debug)]
pub struct Controls {
    hair: AtomicU8,
    reset: AtomicU32,
    fix: AtomicU32,
    detach: AtomicU32,
    curl: AtomicI8,
    ease: AtomicI8,
    save: AtomicU32,
    load: AtomicU32,
    stop: AtomicBool,
}

fn hair_index(h: HairType) -> u8 {
    HairType::ALL.iter().position(|&x| x == h).unwrap_or(0) as u8
}

impl Controls {
    /// Controls starting with `hair`.
    pub fn new(hair: HairType) -> Self {
        Controls {
            hair: AtomicU8::new(hair_index(hair)),
            reset: AtomicU32::new(0),
            fix: AtomicU32::new(0),
            detach: AtomicU32::new(0),
            curl: AtomicI8::new(0),
            ease: AtomicI8::new(0),
            save: AtomicU32::new(0),
            load: AtomicU32::new(0),
            stop: AtomicBool::new(false),
        }
    }

    /// Switches the hair type (the wisp is rebuilt at its rest equilibrium).
    pub fn set_hair(&self, hair: HairType) {
        self.hair.store(hair_index(hair), Ordering::Relaxed);
    }

    /// Asks for a reset.
    pub fn request_reset(&self) {
        self.reset.fetch_add(1, Ordering::Relaxed);
    }

    /// Asks to fix the hairstyle.
    pub fn request_fix(&self) {
        self.fix.fetch_add(1, Ordering::Relaxed);
    }

    /// Asks to detach the tool.
    pub fn request_detach(&self) {
        self.detach.fetch_add(1, Ordering::Relaxed);
    }

    /// Sets the curliness step, clamped to `-CURL_STEPS..=CURL_STEPS`; returns the step set.
    pub fn set_curl(&self, curl: i8) -> i8 {
        let c = curl.clamp(-CURL_STEPS, CURL_STEPS);
        self.curl.store(c, Ordering::Relaxed);
        c
    }

    /// Sets the combing ease step, clamped to `-EASE_STEPS..=EASE_STEPS`; returns the step set.
    pub fn set_ease(&self, ease: i8) -> i8 {
        let e = ease.clamp(-EASE_STEPS, EASE_STEPS);
        self.ease.store(e, Ordering::Relaxed);
        e
    }

    /// Asks to save the hairstyle.
    pub fn request_save(&self) {
        self.save.fetch_add(1, Ordering::Relaxed);
    }

    /// Asks to load the hairstyle.
    pub fn request_load(&self) {
        self.load.fetch_add(1, Ordering::Relaxed);
    }

    /// Asks every loop to stop.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Whether a stop was requested.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Acquire)
    }

    /// The current state.
    pub fn snapshot(&self) -> ControlState {
        ControlState {
            hair: HairType::ALL[usize::from(self.hair.load(Ordering::Relaxed)) % 4],
            reset: self.reset.load(Ordering::Relaxed),
            fix: self.fix.load(Ordering::Relaxed),
            detach: self.detach.load(Ordering::Relaxed),
            style: StyleControls {
                curl: self.curl.load(Ordering::Relaxed),
                ease: self.ease.load(Ordering::Relaxed),
                save: self.save.load(Ordering::Relaxed),
                load: self.load.load(Ordering::Relaxed),
            },
        }
    }
}

/// One haptic tick's message to the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactCommand {
    /// Tick number (1-based; 0 is the initial command before any tick).
    pub seq: u64,
    /// Haptic clock time of the tick (s).
    pub time: f64,
    /// The tool.
    pub tool: ToolState,
    /// The contact, when attached.
    pub contact: Option<ContactPoint>,
    /// Controls as the haptic thread saw them.
    pub controls: ControlState,
}

impl ContactCommand {
    /// The command before the first tick.
    pub fn initial(hair: HairType) -> Self {
        ContactCommand {
            seq: 0,
            time: 0.0,
            tool: ToolState::default(),
            contact: None,
            controls: ControlState::new(hair),
        }
    }
}

/// A solver failure, as reported in frames.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFault {
    /// Strand that failed.
    pub strand: usize,
    /// Simulation time (s).
    pub time: f64,
    /// Haptic clock time (s) read just after the failure was announced on the
    /// [`FailureSignal`]: a tick whose clock reads later latches it (in a replay, the frame's
    /// recorded stamp).
    pub announced_at: f64,
    /// IDA's message.
    pub message: String,
}

/// The simulation's count of solver failures, announced the moment a strand fails: before the
/// strand is restarted, the other strands are advanced and the frame reporting the failure is
/// published. The haptic loop reads it just before it sends each force, so a failure zeroes
/// the force from the first tick after the announcement instead of up to a frame later.
/// Lock-free: one atomic counter that only grows.
#[derive(Debug, Clone, Default)]
pub struct FailureSignal(Arc<AtomicU64>);

impl FailureSignal {
    /// A signal with no failure announced.
    pub fn new() -> Self {
        Self::default()
    }

    /// Announces that `failures` failures have happened so far (a smaller count than one
    /// already announced changes nothing).
    pub fn announce(&self, failures: u64) {
        // Release (with the Acquire of `failures`): a reader of the count sees what came before.
        self.0.fetch_max(failures, Ordering::AcqRel);
    }

    /// Failures announced so far.
    pub fn failures(&self) -> u64 {
        self.0.load(Ordering::Acquire)
    }
}

/// Counters of the simulation loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimCounters {
    /// Frames computed.
    pub frames: u64,
    /// Simulated time (s) since the start.
    pub sim_time: f64,
    /// Wall time spent computing frames (s).
    pub compute_time: f64,
    /// IDA steps, summed over strands.
    pub ida_steps: u64,
    /// Residual evaluations, summed over strands.
    pub ida_residuals: u64,
    /// Jacobian evaluations (each one dense LU factorisation), summed over strands.
    pub ida_jacobians: u64,
    /// IDA steps of the strand that took the most in each frame, summed over frames: the
    /// frames' critical path, since the strands of a frame are integrated in parallel (equal
    /// to `ida_steps` when one strand does all the work).
    pub critical_steps: u64,
    /// Time (s) the loop dropped because it fell behind: commands more than a
    /// [`max_frame`](super::SimConfig::max_frame) ahead were integrated over `max_frame` only.
    pub slipped: f64,
    /// Frames in which a strand with neighbours moved farther than the broad phase allowed
    /// for ([`crate::loads::broad_phase::travel_overrun`]): a contact between strands could
    /// have been missed in them.
    pub pair_overruns: u64,
    /// Strand frames repeated without their neighbours because IDA could not integrate them
    /// with them ([`crate::interaction::CoupledStrand::advance_among`]).
    pub pair_fallbacks: u64,
}

impl SimCounters {
    /// Simulated seconds per second of computation: above 1, the loop could run faster than
    /// real time on this core.
    pub fn capacity(&self) -> f64 {
        if self.compute_time > 0.0 {
            self.sim_time / self.compute_time
        } else {
            0.0
        }
    }
}

/// The outcome of one "fix hairstyle" over the wisp.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FixReport {
    /// Strands whose current shape became their rest shape.
    pub fixed: usize,
    /// Strands left unchanged because their shape is not a stable equilibrium, with the
    /// smallest eigenvalue of the tangent stiffness (N m).
    pub refused: Vec<(usize, f64)>,
    /// Fixed strands the tool was pushing at that moment, with how far (m) it holds them off
    /// their new style (they return to it once released).
    pub held: Vec<(usize, f64)>,
}

impl std::fmt::Display for FixReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "fixed {} strand(s)", self.fixed)?;
        if !self.refused.is_empty() {
            let list: Vec<String> = self.refused.iter().map(|(i, _)| i.to_string()).collect();
            write!(
                f,
                "; not fixed (unstable: gravity beats stiffness): strand {}",
                list.join(", ")
            )?;
        }
        for (i, shift) in &self.held {
            write!(
                f,
                "; strand {i} held {:.2} mm off its style by the brush",
                shift * 1e3
            )?;
        }
        Ok(())
    }
}

/// The simulation's output for one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StrandFrame {
    /// Frame number (0: the initial state).
    pub seq: u64,
    /// Simulation time of the state (s).
    pub time: f64,
    /// Haptic clock time at which the frame was published (s): feeds the watchdog.
    pub published_at: f64,
    /// Hair type of the strands.
    pub hair: Option<HairType>,
    /// Last reset generation applied.
    pub reset: u32,
    /// Last fix generation applied.
    pub fix: u32,
    /// Every strand's centreline.
    pub strands: Vec<StrandShape>,
    /// Solver failures so far.
    pub failures: u64,
    /// The last failure.
    pub fault: Option<SimFault>,
    /// Coupling force on the held strand (N), zero when free.
    pub strand_force: Vector3<f64>,
    /// The wisp's reaction on the tool at [`time`](Self::time); `None` when free.
    pub reaction: Option<ToolReaction>,
    /// What the last "fix hairstyle" did; `None` before the first.
    pub fix_report: Option<FixReport>,
    /// Loop counters.
    pub counters: SimCounters,
    /// Name of the solver in use.
    pub solver: String,
    /// Strands integrated in the last frame (the level of detail lets the others sleep at
    /// rest).
    pub awake: usize,
    /// Chord pairs of different strands within reach in the last frame (contact between
    /// strands, [`SimConfig::strand_contact`](super::SimConfig::strand_contact)).
    pub strand_pairs: usize,
    /// The styling controls applied (their save and load generations included).
    pub style: StyleControls,
    /// What the last hairstyle operation (save, load, autosave, a control change) did, or
    /// why it failed (naming the file and field); `None` before the first.
    pub style_note: Option<StyleNote>,
}

/// The outcome of a hairstyle operation, for the user.
#[derive(Debug, Clone, PartialEq)]
pub struct StyleNote {
    /// Which request it answers (increases with every note).
    pub seq: u64,
    /// Whether it failed.
    pub failed: bool,
    /// What happened.
    pub message: String,
}

impl StrandFrame {
    /// Overwrites `self` with `other`, reusing `self`'s vectors (strands whose
    /// [`StrandShape::version`] matches are already equal and are not copied).
    pub fn copy_from(&mut self, other: &StrandFrame) {
        self.seq = other.seq;
        self.time = other.time;
        self.published_at = other.published_at;
        self.hair = other.hair;
        self.reset = other.reset;
        self.fix = other.fix;
        self.strands
            .resize_with(other.strands.len(), StrandShape::default);
        for (dst, src) in self.strands.iter_mut().zip(&other.strands) {
            // Most strands of a large wisp are at rest: copy only what changed.
            if dst.version != src.version || dst.points.len() != src.points.len() {
                dst.points.clone_from(&src.points);
                dst.tangents.clone_from(&src.tangents);
                dst.normals.clone_from(&src.normals);
                dst.version = src.version;
            }
        }
        self.failures = other.failures;
        self.fault.clone_from(&other.fault);
        self.strand_force = other.strand_force;
        self.reaction = other.reaction;
        self.fix_report.clone_from(&other.fix_report);
        self.counters = other.counters;
        self.solver.clone_from(&other.solver);
        self.awake = other.awake;
        self.strand_pairs = other.strand_pairs;
        self.style = other.style;
        self.style_note.clone_from(&other.style_note);
    }
}
