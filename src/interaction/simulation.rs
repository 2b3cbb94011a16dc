//! The simulation loop: advances every strand of the wisp (or of a head,
//! [`SimConfig::head`]) with IDA up to the latest haptic command, with the tool coupled to the
//! held strand (and, on a head, each strand against the scalp), and publishes strand frames.
//!
//! Each frame integrates from the previous command's time to the new command's time, so the
//! strands trail the haptic thread by at most one frame and never extrapolate the tool. A
//! frame is a pure function of the previous state and the command (timing is only measured),
//! which is what makes a session replayable sample for sample.

use super::coupling::{
    CoupledStrand, CouplingConfig, ForceLaw, StrandError, StrandShape, StrandTolerances,
    ToolReaction, ToolSegment,
};
use super::lod::{Lod, LodConfig, LodError, StrandView, Sweep};
use super::messages::{
    curl_factor, ease_factor, ContactCommand, ControlState, FailureSignal, FixReport, SimCounters,
    SimFault, StrandFrame, StyleControls, StyleNote,
};
use super::pairs::{StrandAt, StrandPairs};
use super::triple_buffer::{Publisher, Subscriber};
use super::wisp::{settle, WispConfig};
use crate::dynamics::StrandDynamics;
use crate::hairstyle::Hairstyle;
use crate::haptics::{Brush, HapticCoefficients};
use crate::head::{Head, HeadError, Scalp, ScalpMesh};
use crate::loads::{
    distance_minima, Centreline, ContactParams, ScalpContact, TeethMotion, ToothState,
};
use crate::model::{HairType, StrandModel};
use crate::solver::solver_for;
use crate::solver::{SolverError, SolverKind};
use crate::statics::{FixError, StaticsError};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Options of the simulation loop.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// The wisp.
    pub wisp: WispConfig,
    /// Hair type at the start.
    pub hair: HairType,
    /// Which strand equations.
    pub solver: SolverKind,
    /// Tool-strand coupling.
    pub coupling: CouplingConfig,
    /// The law between tool and hair.
    pub law: ForceLaw,
    /// The brush whose teeth touch the strands under the contact law (the haptic loop's; see
    /// [`InteractionConfig`](super::InteractionConfig), which hands its own over).
    pub brush: Brush,
    /// Orientation of the brush (tool frame to world); the tool point is its origin.
    pub brush_orientation: UnitQuaternion<f64>,
    /// Centreline samples per segment in the published frames.
    pub points_per_segment: usize,
    /// Start (and reset) at the static equilibrium under gravity; `false` releases the
    /// strands from their rest shape, so they fall and swing.
    pub settle: bool,
    /// Longest simulated time one frame may cover (s, [`DEFAULT_MAX_FRAME`]). A loop that
    /// falls behind the haptic clock drops the excess (the strands' time slips, see
    /// [`SimCounters::slipped`](super::messages::SimCounters::slipped)) instead of integrating
    /// it: each frame would otherwise span the time the previous one took to compute, which
    /// grows without bound when the simulation runs below real time.
    pub max_frame: f64,
    /// Level of detail: which strands sleep at rest while the brush is far
    /// ([`LodConfig`]). The wisp simulates every strand (its strands all lie within the
    /// brush's reach); a head sleeps most of them.
    pub lod: LodConfig,
    /// A head of guides to simulate instead of the wisp's row: its guides (grown with the
    /// current hair type) are the strands, each touching the scalp ([`ScalpContact`]) besides
    /// the tool. The wisp's `fibres`, tolerances and rotational inertia still apply; its row
    /// geometry does not, and the guides start (and reset) at their rest shape and fall onto
    /// the scalp, since `settle`'s statics solve knows no scalp.
    pub head: Option<Head>,
    /// Contact between strands: each awake strand meets the chords of the strands near it
    /// (held over the frame, [`crate::loads::neighbours`]) with the teeth's penalty and
    /// friction. Off for the wisp (its row's strands are independent, as in the paper); on for
    /// a head from a scene ([`with_head`](Self::with_head)).
    pub strand_contact: bool,
    /// Where the loop saves and loads the hairstyle ([`StyleControls`] `save` and `load`)
    /// and autosaves it; `None`: those requests are refused (reported in the frame) and
    /// nothing is autosaved.
    pub style_files: Option<StyleFiles>,
    /// A mesh scalp for `head`: its guides grow on the mesh and touch it, and `head.scalp` is
    /// only the mesh's frame ([`ScalpMesh::frame`], where the region is read). `None`: the
    /// scalp is the ellipsoid `head.scalp`.
    pub scalp_mesh: Option<Arc<ScalpMesh>>,
}

/// The hairstyle files of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct StyleFiles {
    /// The user's hairstyle: written on a save request, read on a load request.
    pub file: PathBuf,
    /// Written (atomically) before every operation that can fail or that changes the rest
    /// shapes (load, fix hairstyle, a curliness change, a reset or hair type switch) and when
    /// the session ends
    /// ([`SimLoop::autosave`]); never the user's [`file`](Self::file).
    pub autosave: PathBuf,
}

/// Default [`SimConfig::max_frame`]: ten nominal 2 ms frames.
pub const DEFAULT_MAX_FRAME: f64 = 0.02;

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            wisp: WispConfig::default(),
            hair: HairType::GA1,
            solver: SolverKind::Generated,
            coupling: CouplingConfig::default(),
            law: ForceLaw::default(),
            brush: Brush::default(),
            brush_orientation: super::haptic::ToolMapping::default().brush,
            points_per_segment: 4,
            settle: true,
            max_frame: DEFAULT_MAX_FRAME,
            lod: LodConfig {
                everything: true,
                ..LodConfig::default()
            },
            head: None,
            strand_contact: false,
            style_files: None,
            scalp_mesh: None,
        }
    }
}

impl SimConfig {
    /// The loop for the head of a scene ([`crate::scene::HeadScene`]): its guides, hair type,
    /// model and fibres per guide, with the level of detail on ([`LodConfig::default`]: the
    /// guides far from the brush sleep) and contact between the guides; every other option as
    /// in `self`.
    pub fn with_head(self, head: &crate::scene::HeadScene) -> SimConfig {
        SimConfig {
            hair: head.head.spec.hair,
            wisp: WispConfig {
                fibres: head.fibres,
                model: head.head.model,
                segments: head.head.spec.segments,
                ..self.wisp
            },
            head: Some(head.head),
            scalp_mesh: head.scalp.mesh().cloned(),
            lod: LodConfig {
                everything: false,
                ..self.lod
            },
            strand_contact: true,
            ..self
        }
    }

    /// The surface a head's strands touch: the mesh, else the head's ellipsoid; `None`
    /// without a head.
    pub fn scalp(&self) -> Option<Scalp> {
        let head = self.head.as_ref()?;
        Some(match &self.scalp_mesh {
            Some(m) => Scalp::Mesh(m.clone()),
            None => Scalp::Ellipsoid(head.scalp),
        })
    }

    /// The strands of `hair`: the head's guides, or the wisp's row.
    fn models(&self, hair: HairType) -> Result<Vec<StrandModel>, HeadError> {
        let Some(head) = &self.head else {
            return Ok(self.wisp.models(hair));
        };
        let mut head = *head;
        head.spec.hair = hair;
        let row = self.wisp.model(hair, 0);
        let scalp = self.scalp().expect("a head has a scalp");
        Ok(head
            .guides_on(&scalp)?
            .into_iter()
            .map(|mut m| {
                m.rho_i = row.rho_i;
                m
            })
            .collect())
    }
}

/// Why the simulation could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A wisp option is out of range.
    #[error(transparent)]
    Wisp(#[from] super::wisp::WispError),
    /// No solver for the strands.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The rest equilibrium was not found.
    #[error("rest equilibrium of {hair:?}: {source}")]
    Statics {
        /// The hair type.
        hair: HairType,
        /// Why.
        source: StaticsError,
    },
    /// [`SimConfig::max_frame`] is not a positive, finite time.
    #[error("max_frame = {0} s: must be finite and > 0")]
    MaxFrame(f64),
    /// A level-of-detail option is out of range.
    #[error(transparent)]
    Lod(#[from] LodError),
    /// The head's guides could not be grown.
    #[error("head: {0}")]
    Head(#[from] HeadError),
    /// A strand could not be started.
    #[error("strand {strand}: {source}")]
    Strand {
        /// Its index.
        strand: usize,
        /// Why.
        source: StrandError,
    },
}

/// Farthest the tool may move in one simulation frame (m) and still be a motion of the teeth:
/// 5 cm, 25 m/s over a 2 ms frame (a hand moves a few m/s at most); beyond, the teeth are placed
/// at the new point at rest (a jump).
pub const MAX_TOOTH_TRAVEL: f64 = 0.05;

/// Makes the equations of one strand (the default uses [`solver_for`]; tests inject
/// failing or stalling ones).
pub type DynamicsFactory =
    Box<dyn Fn(&StrandModel) -> Result<Box<dyn StrandDynamics>, SolverError> + Send>;

/// What one [`SimLoop::step_with`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Frame number published.
    pub seq: u64,
    /// The command it was computed for.
    pub command_seq: u64,
    /// The frame's publication stamp (s, haptic clock).
    pub published_at: f64,
    /// Simulated time advanced (s).
    pub advanced: f64,
    /// Wall time spent (s).
    pub compute: f64,
    /// Whether a strand's solver failed in this frame.
    pub failed: bool,
}

/// The simulation loop's state (driven by a thread or, deterministically, by a caller).
pub struct SimLoop {
    config: SimConfig,
    factory: DynamicsFactory,
    hair: HairType,
    models: Vec<StrandModel>,
    strands: Vec<CoupledStrand>,
    equilibria: HashMap<HairType, Vec<f64>>,
    /// A head's guides at rest on the scalp, per hair type: each guide's equilibrium, or its
    /// rest shape where the statics solve did not converge (`false`: it falls and is awake).
    head_equilibria: HashMap<HairType, Vec<(Vec<f64>, bool)>>,
    commands: Subscriber<ContactCommand>,
    outputs: Vec<Publisher<StrandFrame>>,
    failure_signal: FailureSignal,
    frame: StrandFrame,
    last: ContactCommand,
    attached_at: f64,
    time: f64,
    /// IDA counters (steps, residuals, Jacobians) already counted, per strand.
    steps_seen: Vec<[u64; 3]>,
    next_seq: u64,
    /// Curvatures each published shape was sampled from (empty: resample).
    sampled: Vec<Vec<f64>>,
    versions: u64,
    /// Which strands are integrated ([`SimConfig::lod`]).
    lod: Lod,
    /// Largest speed of each strand's samples over the last frame (m/s).
    speeds: Vec<f64>,
    /// Largest distance of a tooth's surface from the tool point (m).
    brush_reach: f64,
    /// Simulated time the last frame advanced (s).
    last_advanced: f64,
    /// Contact between strands ([`SimConfig::strand_contact`]).
    pairs: StrandPairs,
    /// Each strand's level-of-detail view, and the shape version it was built from.
    views: Vec<StrandView>,
    view_versions: Vec<u64>,
    /// Each strand's rest shape at curliness step 0: the models' rest is this times
    /// [`curl_factor`] of the applied step.
    base_rest: Vec<Vec<f64>>,
}

impl SimLoop {
    /// Builds the wisp at its rest equilibrium and publishes frame 0 (stamped `published_at`).
    pub fn new(
        config: SimConfig,
        commands: Subscriber<ContactCommand>,
        outputs: Vec<Publisher<StrandFrame>>,
        published_at: f64,
    ) -> Result<Self, SimError> {
        let kind = config.solver;
        Self::with_factory(
            config,
            Box::new(move |m| solver_for(m, kind)),
            commands,
            outputs,
            published_at,
        )
    }

    /// [`new`](Self::new) with the strand equations made by `factory`.
    pub fn with_factory(
        config: SimConfig,
        factory: DynamicsFactory,
        commands: Subscriber<ContactCommand>,
        outputs: Vec<Publisher<StrandFrame>>,
        published_at: f64,
    ) -> Result<Self, SimError> {
        config.wisp.validate()?;
        if !(config.max_frame.is_finite() && config.max_frame > 0.0) {
            return Err(SimError::MaxFrame(config.max_frame));
        }
        let hair = config.hair;
        let mut sim = SimLoop {
            factory,
            hair,
            models: Vec::new(),
            strands: Vec::new(),
            equilibria: HashMap::new(),
            head_equilibria: HashMap::new(),
            commands,
            outputs,
            failure_signal: FailureSignal::new(),
            frame: StrandFrame::default(),
            last: ContactCommand::initial(hair),
            attached_at: 0.0,
            time: 0.0,
            steps_seen: Vec::new(),
            next_seq: 0,
            sampled: Vec::new(),
            versions: 0,
            lod: Lod::new(config.lod, 0)?,
            speeds: Vec::new(),
            brush_reach: brush_reach(&config.brush),
            last_advanced: 0.0,
            pairs: StrandPairs::default(),
            views: Vec::new(),
            view_versions: Vec::new(),
            base_rest: Vec::new(),
            config,
        };
        // Settle every hair type now: a type switch mid-session then costs no statics solve
        // (~0.1 s each), which would otherwise stall the frames long enough to trip the watchdog.
        // (A head's guides start at their rest shape: nothing to settle.)
        if sim.config.head.is_none() {
            for h in HairType::ALL {
                sim.equilibrium(h)?;
            }
        }
        sim.rebuild(hair)?;
        sim.publish(published_at);
        Ok(sim)
    }

    /// Time of the last command integrated (s, haptic clock).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The strands' own time (s): [`time`](Self::time) less the time dropped because the loop
    /// fell behind ([`SimConfig::max_frame`]).
    pub fn strand_time(&self) -> f64 {
        self.time - self.frame.counters.slipped
    }

    /// Where this loop announces solver failures the moment they happen (for the haptic loop,
    /// see [`FailureSignal`]).
    pub fn failure_signal(&self) -> FailureSignal {
        self.failure_signal.clone()
    }

    /// The last frame published.
    pub fn frame(&self) -> &StrandFrame {
        &self.frame
    }

    /// The current hair type.
    pub fn hair(&self) -> HairType {
        self.hair
    }

    /// Name of the solver in use.
    pub fn solver(&self) -> &str {
        &self.frame.solver
    }

    /// The model of strand `i`.
    pub fn strand_model(&self, i: usize) -> Option<&StrandModel> {
        self.strands.get(i).map(|s| s.model())
    }

    /// The state `(q, v)` of strand `i` at [`time`](Self::time).
    pub fn strand_state(&self, i: usize) -> Option<(&[f64], &[f64])> {
        self.strands.get(i).map(|s| s.state())
    }

    /// Whether strand `i` was integrated in the last frame ([`SimConfig::lod`]); `false` for an
    /// index out of range.
    pub fn is_awake(&self, i: usize) -> bool {
        i < self.strands.len() && self.lod.is_awake(i)
    }

    /// Whether the controls `c` ask for something this loop has not done yet (a reset, a hair
    /// type, a fix, a styling control or a hairstyle file request): the simulation thread then
    /// steps at once instead of waiting for a whole frame of haptic time.
    pub fn has_requests(&self, c: &ControlState) -> bool {
        c.hair != self.hair
            || c.reset != self.frame.reset
            || c.fix != self.frame.fix
            || c.style != self.frame.style
    }

    /// The strands' hairstyle now: every model's rest shape and every strand's state.
    pub fn hairstyle(&self) -> Hairstyle {
        Hairstyle::capture(
            &self.models,
            self.strands.iter().map(|s| s.state()),
            self.strand_time(),
        )
    }

    /// Writes [`hairstyle`](Self::hairstyle) to [`StyleFiles::autosave`] (atomically);
    /// returns the file written, or why not (naming it); `None` without
    /// [`SimConfig::style_files`]. The simulation thread calls it when the session ends.
    pub fn autosave(&self) -> Option<Result<PathBuf, String>> {
        let files = self.config.style_files.as_ref()?;
        let path = &files.autosave;
        Some(
            self.hairstyle()
                .save(path)
                .map(|()| path.clone())
                .map_err(|e| format!("autosave: {e}")),
        )
    }

    /// The latest command (what [`step`](Self::step) would use).
    pub fn peek_command(&mut self) -> ContactCommand {
        *self.commands.latest()
    }

    /// Takes the latest command; when it is newer than the last one, runs
    /// [`step_with`](Self::step_with) on it (stamping the frame with `now()`).
    pub fn step(&mut self, now: &mut dyn FnMut() -> f64) -> Option<StepReport> {
        let cmd = *self.commands.latest();
        (cmd.seq > self.last.seq).then(|| self.step_with(&cmd, now))
    }

    /// Applies `cmd`'s controls, integrates every strand up to `cmd.time` (at most
    /// [`SimConfig::max_frame`] of it, the rest slips) and publishes the frame,
    /// stamped with `stamp()` (called just before publishing). A solver failure is announced on
    /// the [`FailureSignal`] at once (its time also read from `stamp()`), then that strand is
    /// restarted at its rest equilibrium and the failure is reported in the frame.
    pub fn step_with(
        &mut self,
        cmd: &ContactCommand,
        stamp: &mut dyn FnMut() -> f64,
    ) -> StepReport {
        let start = Instant::now();
        let mut failed = false;
        let c = cmd.controls;
        if c.hair != self.hair || c.reset != self.frame.reset {
            // A reset or another hair type regrows the strands: what was styled goes.
            self.autosave_before("a reset");
            failed |= self.rebuild_or_report(c.hair, stamp);
            self.frame.reset = c.reset;
            self.frame.fix = c.fix;
        } else if c.fix != self.frame.fix {
            self.autosave_before("fix hairstyle");
            failed |= self.fix_hairstyle(stamp);
            self.frame.fix = c.fix;
        }
        failed |= self.apply_style(&c.style, stamp);
        let behind = (cmd.time - self.time).max(0.0);
        let advanced = behind.min(self.config.max_frame);
        if advanced > 0.0 {
            let t0 = self.strand_time();
            self.frame.counters.slipped += behind - advanced;
            failed |= self.update_lod(cmd, t0, advanced, stamp);
            failed |= self.integrate(cmd, t0, t0 + advanced, stamp);
        }
        self.last_advanced = advanced;
        self.time = self.time.max(cmd.time);
        self.last = *cmd;
        self.frame.counters.frames += 1;
        self.frame.counters.sim_time += advanced;
        let compute = start.elapsed().as_secs_f64();
        self.frame.counters.compute_time += compute;
        let published_at = stamp();
        self.publish(published_at);
        StepReport {
            seq: self.frame.seq,
            command_seq: cmd.seq,
            published_at,
            advanced,
            compute,
            failed,
        }
    }

    /// Advances every strand from `t0` to `t1` under the contact law: the brush's teeth from the
    /// previous command's tool point to this one's, against every strand near them; returns
    /// whether one failed. The reaction is the contact law's, from the contacts of every
    /// strand in the frame's end state.
    fn integrate_contact(
        &mut self,
        cmd: &ContactCommand,
        (t0, t1): (f64, f64),
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        let x1 = cmd.tool.position.coords;
        let x0 = self.last.tool.position.coords;
        // A jump (the first command, a remapped device) is not a motion: teeth that swept the
        // wisp in one frame would tunnel through strands.
        let x0 = if self.last.seq == 0 || (x1 - x0).norm() > MAX_TOOTH_TRAVEL {
            x1
        } else {
            x0
        };
        let pose = |x: Vector3<f64>| {
            Isometry3::from_parts(Translation3::from(x), self.config.brush_orientation)
        };
        let motion = TeethMotion::from_brush(&self.config.brush, t0, &pose(x0), t1, &pose(x1));
        let mut failed = false;
        let motion = match motion {
            Ok(m) => Some(m),
            Err(e) => {
                // A non-finite tool point: no teeth this frame, and a fault (zero force).
                failed = true;
                self.fail(0, t1, format!("tool for the contact law: {e}"), stamp);
                None
            }
        };
        let params = self.brush_params();
        let fibres = self.fibres();
        let (neighbours, pairs_failed) = self.neighbours((t0, t1), stamp);
        failed |= pairs_failed;
        let teeth: Vec<_> = (0..self.strands.len())
            .map(|i| {
                // A sleeping strand is beyond the wake margin of the sweep: no tooth reaches it.
                motion
                    .as_ref()
                    .filter(|_| self.lod.is_awake(i))
                    .filter(|m| self.near(i, m, t0, t1, (x1 - x0).norm()))
                    .and_then(|m| self.outside_teeth(i, m, t0))
                    .map(|m| (params, m))
            })
            .collect();
        // The strands are independent within a frame: each on a core of its own.
        let lod = &self.lod;
        let advanced: Vec<_> = self
            .strands
            .par_iter_mut()
            .zip(teeth)
            .zip(neighbours)
            .enumerate()
            .filter(|(i, _)| lod.is_awake(*i))
            .map(|(i, ((strand, teeth), neighbours))| {
                let outcome = strand
                    .advance_among(t1, neighbours, |s| s.advance_teeth(t1, teeth.clone()))
                    .map(|fell_back| (fell_back, strand.contacts()))
                    .map_err(|e| e.to_string());
                (i, outcome)
            })
            .collect();
        let (advanced, any_failed) = self.take_outcomes(advanced, t1, stamp);
        let advanced = self.count_fallbacks(advanced);
        failed |= any_failed;
        let mut contacts: Vec<_> = advanced
            .into_iter()
            .flat_map(|(i, c)| c.into_iter().map(move |c| (i, c)))
            .collect();
        let velocity = (x1 - x0) / (t1 - t0);
        self.contacts_in_series(&mut contacts, fibres, t1 - t0);
        self.frame.reaction = if failed {
            None
        } else {
            ToolReaction::from_contacts(&contacts, fibres, t1, x1, velocity)
        };
        self.frame.strand_force = contacts
            .iter()
            .filter(|(i, _)| self.frame.reaction.is_some_and(|r| r.strand == *i))
            .map(|(_, c)| c.force())
            .sum();
        failed
    }

    /// Puts each contact's tool-side stiffness and damping in series with its strand's
    /// mobility at the contact over `horizon` s (`fibres` strands in parallel), so the local
    /// model between frames is the wisp's yielding response, not that of a penalty against
    /// strands held still (about 2e6 N/m per contact for the wisp). Contacts on one strand are
    /// treated as independent (each sees the strand's whole mobility at its point, which
    /// neglects the cross-mobility between them and so errs on the stiff side); a contact
    /// whose mobility cannot be computed keeps its own values (the rigid-strand limit).
    fn contacts_in_series(
        &mut self,
        contacts: &mut [(usize, crate::loads::ContactPoint)],
        fibres: f64,
        horizon: f64,
    ) {
        // One factorisation of a strand's iteration matrix serves all its contacts (they come
        // grouped by strand; a strand split over two groups is only factored twice).
        for group in contacts.chunk_by_mut(|a, b| a.0 == b.0) {
            let at: Vec<f64> = group.iter().map(|(_, c)| c.s).collect();
            let mobility = self.strands[group[0].0].contact_mobilities(&at, horizon);
            for ((_, c), a) in group.iter_mut().zip(mobility) {
                let Some(a) = a else {
                    continue;
                };
                if let Some((d, k)) = crate::haptics::in_series(
                    &(c.tool_damping * fibres),
                    &(c.tool_stiffness * fibres),
                    &(a / fibres),
                    1.0 / horizon,
                ) {
                    c.tool_damping = d / fibres;
                    c.tool_stiffness = k / fibres;
                }
            }
        }
    }

    /// Whether strand `i`'s last published shape comes within reach of a tooth of `motion` at
    /// either end of the frame, with a margin of the tool's travel `travel` (m) and 5 mm (what
    /// a strand moves in a frame, and the samples' spacing).
    fn near(&self, i: usize, motion: &TeethMotion, t0: f64, t1: f64, travel: f64) -> bool {
        let Some(shape) = self.frame.strands.get(i) else {
            return true;
        };
        if shape.points.is_empty() {
            return true;
        }
        let margin = travel + 5e-3;
        (0..motion.len()).any(|k| {
            [t0, t1].iter().any(|&t| {
                let tooth: ToothState = motion.tooth(k, t);
                let reach = tooth.radius + margin;
                shape
                    .points
                    .iter()
                    .any(|p| tooth.distance(&p.coords) <= reach)
            })
        })
    }

    /// `motion` without the teeth whose solid core holds strand `i`'s centreline at `t0`
    /// (`None` if that leaves none): a tool that appears inside a strand (placed there, or
    /// jumped) threads it rather than expelling it with the penalty of a full overlap, which
    /// would be an impulse of `k (R + r)` per fibre, far beyond anything the hand did. The
    /// tooth acts again from the first frame that starts with the strand outside its core.
    fn outside_teeth(&self, i: usize, motion: &TeethMotion, t0: f64) -> Option<TeethMotion> {
        let strand = self.strands.get(i)?;
        let line = Centreline::new(strand.model(), strand.state().0);
        let keep: Vec<usize> = (0..motion.len())
            .filter(|&k| {
                let tooth = motion.tooth(k, t0);
                distance_minima(&line, &tooth, tooth.radius).is_empty()
            })
            .collect();
        if keep.is_empty() {
            return None;
        }
        if keep.len() == motion.len() {
            return Some(motion.clone());
        }
        motion.subset(&keep).ok()
    }

    /// Restarts strand `i` at its rest equilibrium at time `t` after a failure, keeping the
    /// wisp alive (the display, the other strands); the haptic side has latched the fault and
    /// renders no force until a reset.
    fn restart_strand(&mut self, i: usize, t: f64) {
        let restart = self
            .start_shape(i)
            .ok()
            .and_then(|q| self.start_strand(i, t, &q, None).ok());
        if let Some(s) = restart {
            self.strands[i] = s;
            self.steps_seen[i] = [0; 3];
        }
    }

    fn coefficients(&self) -> HapticCoefficients {
        // The law acts on the wisp; the simulated strand carries one fibre count's share of it.
        super::haptic::coefficients(self.hair).scaled(1.0 / self.fibres())
    }

    /// Counts a failure of `strand` at simulation time `time`, announces it to the haptic loop
    /// at once, then reads the announcement's time from `stamp` and records the fault for the
    /// frame.
    fn fail(&mut self, strand: usize, time: f64, message: String, stamp: &mut dyn FnMut() -> f64) {
        self.frame.failures += 1;
        self.failure_signal.announce(self.frame.failures);
        // Read after the announcement: a tick whose clock reads later has seen it.
        let announced_at = stamp();
        self.frame.fault = Some(SimFault {
            strand,
            time,
            announced_at,
            message,
        });
    }

    /// Advances every strand from `t0` to `t1` (their own time) with the tool of `cmd` at
    /// `t1`; returns whether one failed.
    fn integrate(
        &mut self,
        cmd: &ContactCommand,
        t0: f64,
        t1: f64,
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        let mut failed = match self.config.law {
            ForceLaw::Paper => self.integrate_paper(cmd, (t0, t1), stamp),
            ForceLaw::Contact => self.integrate_contact(cmd, (t0, t1), stamp),
        };
        self.check_pairs();
        failed |= self.count_work(t1, stamp);
        failed
    }

    /// Advances every strand from `t0` to `t1` under the paper's law, the tool coupled to the held
    /// strand; returns whether one failed.
    fn integrate_paper(
        &mut self,
        cmd: &ContactCommand,
        (t0, t1): (f64, f64),
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        let prev = self.last.contact;
        let segment = cmd.contact.map(|c| {
            let same = prev.is_some_and(|p| p.strand == c.strand);
            if !same {
                self.attached_at = t0;
            }
            let ramp = self.config.coupling.ramp;
            let gain = |t: f64| {
                if ramp > 0.0 {
                    ((t - self.attached_at) / ramp).clamp(0.0, 1.0)
                } else {
                    1.0
                }
            };
            let (s0, x0, v0) = match prev {
                Some(p) if same => (p.s, self.last.tool.position.coords, self.last.tool.velocity),
                _ => (c.s, cmd.tool.position.coords, cmd.tool.velocity),
            };
            (
                c.strand,
                ToolSegment {
                    t0,
                    t1,
                    position: [x0, cmd.tool.position.coords],
                    velocity: [v0, cmd.tool.velocity],
                    s: [s0, c.s],
                    gain: [gain(t0), gain(t1)],
                    coefficients: self.coefficients(),
                },
            )
        });
        self.frame.strand_force = nalgebra::Vector3::zeros();
        self.frame.reaction = None;
        let fibres = self.fibres();
        let (neighbours, pairs_failed) = self.neighbours((t0, t1), stamp);
        // The strands are independent within a frame: each on a core of its own.
        let lod = &self.lod;
        let advanced: Vec<_> = self
            .strands
            .par_iter_mut()
            .zip(neighbours)
            .enumerate()
            .filter(|(i, _)| lod.is_awake(*i))
            .map(|(i, (strand, neighbours))| {
                let tool = segment.filter(|(k, _)| *k == i).map(|(_, s)| s);
                let outcome = strand
                    .advance_among(t1, neighbours, |s| s.advance(t1, tool))
                    .and_then(|fell_back| {
                        // The reaction in the frame's state: what the hand feels at this instant.
                        let reaction = match tool {
                            Some(_) => strand.reaction(i, fibres)?,
                            None => None,
                        };
                        // Its local model until the next frame, taken as long as this one.
                        let model = reaction
                            .map(|r| (strand.force(), strand.local_model(r, fibres, t1 - t0)));
                        Ok((fell_back, model))
                    })
                    .map_err(|e| e.to_string());
                (i, outcome)
            })
            .collect();
        let (advanced, failed) = self.take_outcomes(advanced, t1, stamp);
        let advanced = self.count_fallbacks(advanced);
        for (force, reaction) in advanced.into_iter().filter_map(|(_, r)| r) {
            self.frame.strand_force = force;
            self.frame.reaction = Some(reaction);
        }
        failed | pairs_failed
    }

    /// The other strands' chords each awake strand meets over `[t0, t1]`, with the contact's
    /// parameters
    /// ([`SimConfig::strand_contact`]; all `None` when off), less those whose core already
    /// holds the strand's centreline at `t0` (guides that start crossed are threaded, as a
    /// brush tooth placed inside a strand is, [`outside_teeth`](Self::outside_teeth)), and
    /// whether a strand could not be sampled (reported).
    fn neighbours(
        &mut self,
        (t0, t1): (f64, f64),
        stamp: &mut dyn FnMut() -> f64,
    ) -> (Vec<Option<(ContactParams, TeethMotion)>>, bool) {
        let n = self.strands.len();
        self.frame.strand_pairs = 0;
        if !self.config.strand_contact {
            return (vec![None; n], false);
        }
        // Hair on hair: the hair type's own friction (combing ease scales the brush's only).
        let params = ContactParams::for_hair(self.hair);
        let radius = params.strand_radius;
        let at: Vec<StrandAt<'_>> = self
            .strands
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let (q, v) = s.state();
                StrandAt {
                    model: s.model(),
                    q,
                    v,
                    awake: self.lod.is_awake(i),
                    version: self.frame.strands.get(i).map_or(0, |f| f.version),
                }
            })
            .collect();
        let found = self.pairs.frame(&at, radius, (t0, t1));
        drop(at);
        self.frame.strand_pairs = found.pairs;
        let failed = !found.errors.is_empty();
        for (i, e) in found.errors {
            self.fail(i, t0, e, stamp);
        }
        let teeth = found
            .teeth
            .into_iter()
            .enumerate()
            .map(|(i, m)| m.and_then(|m| self.outside_teeth(i, &m, t0)))
            .map(|m| m.map(|m| (params, m)))
            .collect();
        (teeth, failed)
    }

    /// Counts the strands whose frame was repeated without their neighbours
    /// ([`CoupledStrand::advance_among`]) and drops the flag from their results.
    fn count_fallbacks<T>(&mut self, advanced: Vec<(usize, (bool, T))>) -> Vec<(usize, T)> {
        advanced
            .into_iter()
            .map(|(i, (fell_back, r))| {
                self.frame.counters.pair_fallbacks += u64::from(fell_back);
                (i, r)
            })
            .collect()
    }

    /// Counts the frame as a pair overrun when a strand with neighbours moved beyond the
    /// broad phase's travel bound (or its end state could not be sampled to check).
    fn check_pairs(&mut self) {
        let strands = &self.strands;
        let overrun = self.pairs.overrun(|i| {
            let (q, v) = strands[i].state();
            (strands[i].model(), q, v)
        });
        let missed = match overrun {
            Ok(None) => false,
            Ok(Some(o)) => o > 0.0,
            Err(_) => true,
        };
        if missed {
            self.frame.counters.pair_overruns += 1;
        }
    }

    /// The per-strand results of a frame that ended at `t1`, each with its strand index: each
    /// failed strand is reported ([`fail`](Self::fail)) and restarted at rest; returns the
    /// others' results, and whether one failed.
    fn take_outcomes<T>(
        &mut self,
        outcomes: Vec<(usize, Result<T, String>)>,
        t1: f64,
        stamp: &mut dyn FnMut() -> f64,
    ) -> (Vec<(usize, T)>, bool) {
        let mut ok = Vec::new();
        let mut failed = false;
        for (i, outcome) in outcomes {
            match outcome {
                Ok(r) => ok.push((i, r)),
                Err(e) => {
                    failed = true;
                    self.fail(i, t1, e, stamp);
                    self.restart_strand(i, t1);
                }
            }
        }
        (ok, failed)
    }

    /// Decides which strands the frame from `t0` over `dt` (s) integrates ([`Lod::update`],
    /// with the brush's sweep from the previous command's tool point to this one's) and
    /// restarts each strand that wakes from its held state at `t0`; returns whether one
    /// failed. The paper law's held strand is always awake.
    fn update_lod(
        &mut self,
        cmd: &ContactCommand,
        t0: f64,
        dt: f64,
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        if self.config.lod.everything {
            return false;
        }
        let tube = ContactParams::for_hair(self.hair).strand_radius;
        // Pieces of half a segment: about 5 mm for the wisp's and a head's 1 cm segments.
        let per_piece = (self.config.points_per_segment / 2).max(1);
        // A view changes only with its strand's published shape (sleeping strands' do not):
        // rebuilt where the shape's version moved, its speed refreshed every frame.
        let n = self.frame.strands.len();
        self.views.truncate(n);
        self.view_versions.truncate(n);
        for (i, (shape, &speed)) in self.frame.strands.iter().zip(&self.speeds).enumerate() {
            if self.view_versions.get(i) == Some(&shape.version) {
                self.views[i].speed = speed;
                continue;
            }
            let points: Vec<Vector3<f64>> = shape.points.iter().map(|p| p.coords).collect();
            let view = StrandView::of(&points, per_piece, tube, speed)
                .unwrap_or_else(StrandView::everywhere);
            if i < self.views.len() {
                self.views[i] = view;
                self.view_versions[i] = shape.version;
            } else {
                self.views.push(view);
                self.view_versions.push(shape.version);
            }
        }
        let to = cmd.tool.position.coords;
        let from = if self.last.seq == 0 {
            to
        } else {
            self.last.tool.position.coords
        };
        let sweep = (from.iter().chain(to.iter()).all(|x| x.is_finite())).then_some(Sweep {
            from,
            to,
            reach: self.brush_reach,
        });
        let mut woke = self.lod.update(dt, sweep.as_ref(), &self.views).woke;
        if let Some(c) = cmd.contact.filter(|_| self.config.law == ForceLaw::Paper) {
            if self.lod.wake(c.strand) {
                woke.push(c.strand);
            }
        }
        let mut failed = false;
        for i in woke {
            let (q, v) = {
                let (q, v) = self.strands[i].state();
                (q.to_vec(), v.to_vec())
            };
            failed |= self.restart_at(i, t0, &q, &v, stamp);
        }
        failed
    }

    /// Restarts strand `i` at `t` (s) in state `(q, v)` with its model as it is now; returns
    /// whether that failed (reported, the strand kept as it was).
    fn restart_at(
        &mut self,
        i: usize,
        t: f64,
        q: &[f64],
        v: &[f64],
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        match self.start_strand(i, t, q, Some(v)) {
            Ok(s) => {
                self.strands[i] = s;
                self.steps_seen[i] = [0; 3];
                false
            }
            Err(e) => {
                self.fail(i, t, e.to_string(), stamp);
                true
            }
        }
    }

    /// Adds the IDA work of the frame to the counters; returns whether a counter could not be
    /// read (a fault, reported for time `t1`).
    fn count_work(&mut self, t1: f64, stamp: &mut dyn FnMut() -> f64) -> bool {
        let mut failed = false;
        let mut failures = Vec::new();
        let mut critical = 0;
        for (i, s) in self.strands.iter().enumerate() {
            let st = match s.counters() {
                Ok(st) => st,
                Err(e) => {
                    // A counter IDA cannot report is a fault, not zero work.
                    failures.push((i, format!("cannot read IDA's counters: {e}")));
                    continue;
                }
            };
            let now = [st.steps, st.residual_evals, st.jacobian_evals].map(|x| x.max(0) as u64);
            let seen = &mut self.steps_seen[i];
            // Counters are summed over the strand's restarts; a new strand starts from 0.
            let d: Vec<u64> = (0..3).map(|k| now[k].saturating_sub(seen[k])).collect();
            let c = &mut self.frame.counters;
            c.ida_steps += d[0];
            c.ida_residuals += d[1];
            c.ida_jacobians += d[2];
            critical = critical.max(d[0]);
            *seen = now;
        }
        self.frame.counters.critical_steps += critical;
        for (i, message) in failures {
            failed = true;
            self.fail(i, t1, message, stamp);
        }
        failed
    }

    fn equilibrium(&mut self, hair: HairType) -> Result<Vec<f64>, SimError> {
        if !self.config.settle {
            return Ok(self.config.wisp.model(hair, 0).rest);
        }
        if let Some(q) = self.equilibria.get(&hair) {
            return Ok(q.clone());
        }
        let q = settle(&self.config.wisp.model(hair, 0))
            .map_err(|source| SimError::Statics { hair, source })?;
        self.equilibria.insert(hair, q.clone());
        Ok(q)
    }

    /// Where strand `i` starts and restarts: a head's guide at its rest shape, a wisp strand
    /// at the wisp's rest equilibrium.
    fn start_shape(&mut self, i: usize) -> Result<Vec<f64>, SimError> {
        match self.config.head {
            Some(_) => Ok(self
                .head_equilibria
                .get(&self.hair)
                .and_then(|e| e.get(i))
                .map_or_else(|| self.models[i].rest.clone(), |(q, _)| q.clone())),
            None => self.equilibrium(self.hair),
        }
    }

    /// Every guide of the head at rest on the scalp under gravity (in parallel, once per hair
    /// type): with [`SimConfig::settle`], [`settle_on_scalp`] from its rest shape, else (or where
    /// that fails) the rest shape itself, marked as not at rest.
    fn head_shapes(&mut self, hair: HairType, models: &[StrandModel]) -> Vec<(Vec<f64>, bool)> {
        if let Some(e) = self.head_equilibria.get(&hair) {
            if e.len() == models.len() {
                return e.clone();
            }
        }
        let (Some(scalp), true) = (self.config.scalp(), self.config.settle) else {
            return models.iter().map(|m| (m.rest.clone(), false)).collect();
        };
        let params = ContactParams::for_hair(hair);
        let kind = self.config.solver;
        let shapes: Vec<(Vec<f64>, bool)> = models
            .par_iter()
            .map(|m| match settle_on_scalp(m, scalp.clone(), params, kind) {
                Some(q) => (q, true),
                None => (m.rest.clone(), false),
            })
            .collect();
        self.head_equilibria.insert(hair, shapes.clone());
        shapes
    }

    fn start_strand(
        &self,
        i: usize,
        t0: f64,
        q: &[f64],
        v: Option<&[f64]>,
    ) -> Result<CoupledStrand, SimError> {
        let model = &self.models[i];
        let zero = vec![0.0; q.len()];
        let dynamics = (self.factory)(model)?;
        let w = &self.config.wisp;
        let failed = |source| SimError::Strand { strand: i, source };
        let scalp = match self.config.scalp() {
            Some(scalp) => Some(
                ScalpContact::new(ContactParams::for_hair(self.hair), scalp, model)
                    .map_err(|e| failed(e.into()))?,
            ),
            None => None,
        };
        let v = v.unwrap_or(&zero);
        let tol = match self.config.law {
            ForceLaw::Paper => StrandTolerances::interactive(w.rtol, w.atol),
            ForceLaw::Contact => StrandTolerances::uniform(w.rtol, w.atol),
        };
        CoupledStrand::with_scalp(dynamics, scalp, t0, q, v, tol).map_err(failed)
    }

    /// Every strand of `hair` at its start shape ([`start_shape`](Self::start_shape)), at the
    /// current time.
    fn rebuild(&mut self, hair: HairType) -> Result<(), SimError> {
        let models = self.config.models(hair)?;
        let shapes: Vec<(Vec<f64>, bool)> = match self.config.head {
            Some(_) => self.head_shapes(hair, &models),
            None => vec![(self.equilibrium(hair)?, self.config.settle); models.len()],
        };
        self.hair = hair;
        self.base_rest = models.iter().map(|m| m.rest.clone()).collect();
        self.models = models;
        let curled = self.frame.style.curl != 0;
        self.scale_rest();
        self.strands = shapes
            .iter()
            .enumerate()
            .map(|(i, (q, _))| self.start_strand(i, self.strand_time(), q, None))
            .collect::<Result<_, _>>()?;
        self.steps_seen = vec![[0; 3]; self.strands.len()];
        self.pairs.clear();
        self.views.clear();
        self.view_versions.clear();
        self.sampled.clear();
        self.speeds = vec![0.0; self.strands.len()];
        self.lod = Lod::new(self.config.lod, self.strands.len())?;
        for (i, (_, at_rest)) in shapes.iter().enumerate() {
            // A curliness step moves the rest shape off the one the shapes are at rest for.
            if !at_rest || curled {
                // Released from the rest shape, not at an equilibrium: it moves.
                self.lod.wake(i);
            }
        }
        self.frame.hair = Some(hair);
        self.frame.solver = self
            .strands
            .first()
            .map(|s| s.solver().to_owned())
            .unwrap_or_default();
        Ok(())
    }

    fn rebuild_or_report(&mut self, hair: HairType, stamp: &mut dyn FnMut() -> f64) -> bool {
        match self.rebuild(hair) {
            Ok(()) => false,
            Err(e) => {
                self.fail(0, self.strand_time(), e.to_string(), stamp);
                true
            }
        }
    }

    /// Makes every strand's current shape its rest shape where that shape is a stable
    /// equilibrium (see [`CoupledStrand::fix`]), restarts those strands from their current
    /// state, keeps the others as they were, and publishes what was done
    /// ([`StrandFrame::fix_report`]).
    fn fix_hairstyle(&mut self, stamp: &mut dyn FnMut() -> f64) -> bool {
        let mut failed = false;
        let mut report = FixReport::default();
        for i in 0..self.strands.len() {
            let fixed = match self.strands[i].fix() {
                Ok(fixed) => fixed,
                Err(FixError::Unstable { min_stiffness }) => {
                    report.refused.push((i, min_stiffness));
                    continue;
                }
                Err(e) => {
                    failed = true;
                    self.fail(i, self.strand_time(), e.to_string(), stamp);
                    continue;
                }
            };
            let (q, v) = {
                let (q, v) = self.strands[i].state();
                (q.to_vec(), v.to_vec())
            };
            let previous = std::mem::replace(&mut self.models[i].rest, fixed.rest);
            match self.start_strand(i, self.strand_time(), &q, Some(&v)) {
                Ok(s) => {
                    let f = curl_factor(self.frame.style.curl);
                    self.base_rest[i] = self.models[i].rest.iter().map(|x| x / f).collect();
                    self.strands[i] = s;
                    self.steps_seen[i] = [0; 3];
                    report.fixed += 1;
                    if fixed.held_shift > 0.0 {
                        report.held.push((i, fixed.held_shift));
                    }
                }
                Err(e) => {
                    self.models[i].rest = previous;
                    failed = true;
                    self.fail(i, self.strand_time(), e.to_string(), stamp);
                }
            }
        }
        self.frame.fix_report = Some(report);
        failed
    }

    /// Reports a hairstyle operation in the frame ([`StrandFrame::style_note`]).
    fn note(&mut self, failed: bool, message: String) {
        let seq = self.frame.style_note.as_ref().map_or(1, |n| n.seq + 1);
        self.frame.style_note = Some(StyleNote {
            seq,
            failed,
            message,
        });
    }

    /// Autosaves before `what`; returns whether the autosave was written (or there is none to
    /// write). A failed autosave is reported in the frame.
    fn autosave_before(&mut self, what: &str) -> bool {
        match self.autosave() {
            Some(Err(e)) => {
                self.note(true, format!("{e} (before {what})"));
                false
            }
            _ => true,
        }
    }

    /// The brush's contact with the hair: the hair type's, with the friction coefficient
    /// times the combing ease's [`ease_factor`].
    pub fn brush_params(&self) -> ContactParams {
        let mut p = ContactParams::for_hair(self.hair);
        p.friction.mu *= ease_factor(self.frame.style.ease);
        p
    }

    /// Real fibres per simulated strand: the wisp's (or the scene's) times the combing ease's
    /// [`ease_factor`].
    pub fn fibres(&self) -> f64 {
        self.config.wisp.fibres * ease_factor(self.frame.style.ease)
    }

    /// Applies the styling controls of `s` that differ from those applied, in this order:
    /// combing ease (from this frame on), curliness (autosave, then every strand restarts
    /// from its state with its base rest shape times [`curl_factor`]), a save to
    /// [`StyleFiles::file`], a load from it (autosave first). Returns whether a strand failed.
    fn apply_style(&mut self, s: &StyleControls, stamp: &mut dyn FnMut() -> f64) -> bool {
        let applied = self.frame.style;
        let mut failed = false;
        if s.ease != applied.ease {
            self.frame.style.ease = s.ease;
            let k = ease_factor(s.ease);
            self.note(
                false,
                format!(
                    "combing ease {:+}: friction coefficient and wisp scale x{k} ({:.0} fibres per guide)",
                    s.ease,
                    self.fibres()
                ),
            );
        }
        if s.curl != applied.curl {
            self.autosave_before("a curliness change");
            self.frame.style.curl = s.curl;
            self.scale_rest();
            failed |= self.restart_all(None, stamp);
            self.note(
                false,
                format!(
                    "curliness {:+}: rest twist and bends x{:.2}",
                    s.curl,
                    curl_factor(s.curl)
                ),
            );
        }
        if s.save != applied.save {
            self.frame.style.save = s.save;
            self.save_style();
        }
        if s.load != applied.load {
            self.frame.style.load = s.load;
            failed |= self.load_style(stamp);
        }
        failed
    }

    /// Every model's rest shape: its base rest times the applied curliness's factor.
    fn scale_rest(&mut self) {
        let f = curl_factor(self.frame.style.curl);
        for (m, base) in self.models.iter_mut().zip(&self.base_rest) {
            m.rest = base.iter().map(|x| x * f).collect();
        }
    }

    /// The base rest shapes (at curliness 0) of the models' current rest shapes.
    fn unscale_rest(&mut self) {
        let f = curl_factor(self.frame.style.curl);
        self.base_rest = self
            .models
            .iter()
            .map(|m| m.rest.iter().map(|x| x / f).collect())
            .collect();
    }

    /// Restarts every strand with its model's (new) rest shape, from `states` or else from its
    /// own state (no jump in position: `q` is kept), and wakes it (a strand asleep at the old
    /// rest's equilibrium is not at the new one's); returns whether one failed.
    fn restart_all(
        &mut self,
        states: Option<Vec<(Vec<f64>, Vec<f64>)>>,
        stamp: &mut dyn FnMut() -> f64,
    ) -> bool {
        let t = self.strand_time();
        let mut failed = false;
        for i in 0..self.strands.len() {
            let (q, v) = match &states {
                Some(st) => st[i].clone(),
                None => {
                    let (q, v) = self.strands[i].state();
                    (q.to_vec(), v.to_vec())
                }
            };
            failed |= self.restart_at(i, t, &q, &v, stamp);
            self.lod.wake(i);
        }
        self.sampled.clear();
        failed
    }

    /// Saves the hairstyle to [`StyleFiles::file`], reporting the outcome in the frame.
    fn save_style(&mut self) {
        let Some(path) = self.config.style_files.as_ref().map(|f| f.file.clone()) else {
            self.note(true, "save: no hairstyle file in this session".to_owned());
            return;
        };
        match self.hairstyle().save(&path) {
            Ok(()) => self.note(false, format!("saved {}", path.display())),
            Err(e) => self.note(true, format!("save: {e}")),
        }
    }

    /// Loads the hairstyle of [`StyleFiles::file`] after an autosave (not at all if that
    /// fails: the current style would be lost): rest shapes and states, every strand
    /// restarted from the file's state. A file of another version or head, or that does not
    /// fit the strands, is refused with the error naming the file and field, and nothing
    /// changes. Returns whether a strand failed to restart.
    fn load_style(&mut self, stamp: &mut dyn FnMut() -> f64) -> bool {
        let Some(path) = self.config.style_files.as_ref().map(|f| f.file.clone()) else {
            self.note(true, "load: no hairstyle file in this session".to_owned());
            return false;
        };
        if !self.autosave_before("the load") {
            return false;
        }
        let style = match Hairstyle::load(&path, &self.models) {
            Ok(s) => s,
            Err(e) => {
                self.note(true, format!("load refused: {e}"));
                return false;
            }
        };
        let states = style.apply(&mut self.models);
        self.unscale_rest();
        let failed = self.restart_all(Some(states), stamp);
        self.note(
            false,
            format!(
                "loaded {} ({} strands)",
                path.display(),
                style.strands.len()
            ),
        );
        failed
    }

    fn publish(&mut self, published_at: f64) {
        let per = self.config.points_per_segment;
        self.frame
            .strands
            .resize_with(self.strands.len(), StrandShape::default);
        self.sampled.resize_with(self.strands.len(), Vec::new);
        self.speeds.resize(self.strands.len(), 0.0);
        for (((shape, strand), last), speed) in self
            .frame
            .strands
            .iter_mut()
            .zip(&self.strands)
            .zip(&mut self.sampled)
            .zip(&mut self.speeds)
        {
            let q = strand.state().0;
            // The shape depends on q only (and the wisp's fixed geometry). A strand at rest
            // changes by rounding: 1e-12 rad/m moves a 10 cm strand by ~1e-14 m, so its shape is
            // kept (sampling and copying 100 strands at 500 frames/s would otherwise cost more
            // than integrating them).
            let moved = last.len() != q.len()
                || q.iter()
                    .zip(last.iter())
                    .any(|(a, b)| (a - b).abs() > 1e-12);
            if moved {
                let before = std::mem::take(&mut shape.points);
                shape.sample(strand.model(), q, per);
                *speed = max_speed(&before, &shape.points, self.last_advanced);
                self.versions += 1;
                shape.version = self.versions;
                last.clear();
                last.extend_from_slice(q);
            } else {
                *speed = 0.0;
            }
        }
        self.frame.awake = (0..self.strands.len())
            .filter(|&i| self.lod.is_awake(i))
            .count();
        self.frame.seq = self.next_seq;
        self.next_seq += 1;
        self.frame.time = self.time;
        self.frame.published_at = published_at;
        for out in &mut self.outputs {
            out.publish_with(|slot| slot.copy_from(&self.frame));
        }
    }
}

/// A head's guide at rest on `scalp` under gravity: the local minimum of its potential energy
/// (elastic, gravitational and the scalp penalty's) that a shifted Newton descent reaches from
/// its rest shape ([`rest_on_scalp`](crate::statics::rest_on_scalp)), to a residual of `1e-9
/// EI` (N m; or the rounding floor where the descent stalls below `1e4` times that), on the
/// equations of `kind`. `None` where it does not converge (the guide then starts at
/// its rest shape and falls).
pub fn settle_on_scalp(
    model: &StrandModel,
    scalp: impl Into<Scalp>,
    params: ContactParams,
    kind: SolverKind,
) -> Option<Vec<f64>> {
    let mut dynamics = solver_for(model, kind).ok()?;
    let mut scalp = ScalpContact::new(params, scalp.into(), model).ok()?;
    crate::statics::rest_on_scalp(dynamics.as_mut(), &mut scalp, &model.rest, 1e-9 * model.ei)
        .ok()
        .map(|(q, _)| q)
}

/// Largest distance of a tooth's surface from the tool point (m): the brush's reach around
/// its path.
fn brush_reach(brush: &Brush) -> f64 {
    brush
        .teeth
        .iter()
        .map(|c| c.a.coords.norm().max(c.b.coords.norm()) + c.radius)
        .fold(0.0, f64::max)
}

/// Largest displacement between matching samples over `dt` (m/s); 0 when the samples do not
/// match (a new model) or no time passed (a restart).
fn max_speed(before: &[nalgebra::Point3<f64>], after: &[nalgebra::Point3<f64>], dt: f64) -> f64 {
    if before.len() != after.len() || dt <= 0.0 {
        return 0.0;
    }
    before
        .iter()
        .zip(after)
        .map(|(a, b)| (b - a).norm() / dt)
        .fold(0.0, f64::max)
}

impl SimCounters {
    /// Real-time factor over `wall` seconds: simulated time per wall time.
    pub fn real_time_factor(&self, wall: f64) -> f64 {
        if wall > 0.0 {
            self.sim_time / wall
        } else {
            0.0
        }
    }
}
