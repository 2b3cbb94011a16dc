//! One strand integrated by IDA with the tool coupled to it at the contact.
//!
//! The paper's law acts between the tooth and the wisp, on the tool velocity relative to the
//! strand material at the contact,
//!
//! `F_wisp = g(t) (beta (I - n n^T) + f n n^T) (v_tool(t) - v_contact(q, v))`.
//!
//! Each simulated strand stands for `fibres` real ones ([`super::WispConfig::fibres`]) and
//! receives `F_wisp / fibres`; the hand feels `-F_wisp` (see [`crate::interaction::haptic`]):
//! one law, one relative velocity, action equal to reaction. The law's damping (3-11 N s/m,
//! tuned to be felt) applied to one fibre (mass ~5e-7 kg) would accelerate it at ~1e6 m/s^2,
//! and any explicit (sample-and-hold) coupling of a damper that stiff is unstable at any
//! practical rate, so the strand's share is evaluated inside IDA's residual from the current
//! state (IDA treats it implicitly: stable for any gain), with the contact arclength and tool
//! velocity interpolated linearly over the frame (so the forcing is continuous in time and IDA
//! keeps its steps long). `g` is a ramp after attach. In effect the tooth carries the strand
//! across and slides along it, which is what a comb does.

use crate::dynamics::{ContactUnsupported, Load, PointForce, StrandDynamics};
use crate::haptics::HapticCoefficients;
use crate::ida::IdaError;
use crate::integrate::{Counters, IntegrateError, Integrator, Settings, Tolerances};
use crate::loads::{ContactParams, ContactPoint, ScalpContact, TeethContact, TeethMotion};
use crate::model::kinematics::{placement_at, Darboux, Placement};
use crate::model::scalar::Dual;
use crate::model::StrandModel;
use crate::solver::SolverError;
use crate::statics::{self, FixError, FixedShape};
use nalgebra::{DMatrix, Matrix3, Point3, Vector3};

/// The law between the tool and the hair, the same on both sides (the hand feels minus the
/// fibres times what the tool applies to the simulated strands).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ForceLaw {
    /// The paper's law (sec. 3.3), `beta w_perp + f(gamma) w_par` on the tool's velocity
    /// relative to the strand the contact tracker holds, at the tracked contact.
    #[default]
    Paper,
    /// Contact mechanics ([`crate::loads`]): every tooth of the brush a solid capsule against
    /// every strand of the wisp, penalty normal force and Coulomb friction (Table 1).
    Contact,
}

impl ForceLaw {
    /// Both laws.
    pub const ALL: [ForceLaw; 2] = [ForceLaw::Contact, ForceLaw::Paper];

    /// `"paper"` or `"contact"`.
    pub fn name(self) -> &'static str {
        match self {
            ForceLaw::Paper => "paper",
            ForceLaw::Contact => "contact",
        }
    }
}

impl std::fmt::Display for ForceLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ForceLaw {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ForceLaw::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown force law `{s}` (expected contact or paper)"))
    }
}

/// How the tool drives the strand it holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingConfig {
    /// Time (s) over which the coupling ramps in after an attach, so the strand is not hit by
    /// a velocity step.
    pub ramp: f64,
}

impl Default for CouplingConfig {
    fn default() -> Self {
        CouplingConfig { ramp: 0.02 }
    }
}

/// The tool as seen by one strand over one frame `[t0, t1]`: values at both ends, linearly
/// interpolated in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolSegment {
    /// Frame start (s).
    pub t0: f64,
    /// Frame end (s).
    pub t1: f64,
    /// Tool point (m, world) at `t0` and `t1`.
    pub position: [Vector3<f64>; 2],
    /// Tool velocity (m/s, world) at `t0` and `t1`.
    pub velocity: [Vector3<f64>; 2],
    /// Contact arclength (m) at `t0` and `t1`.
    pub s: [f64; 2],
    /// Coupling gain (0..=1, the attach ramp) at `t0` and `t1`.
    pub gain: [f64; 2],
    /// Strand-side coefficients (N s/m): the law's, divided by the wisp's fibres per strand.
    pub coefficients: HapticCoefficients,
}

impl ToolSegment {
    /// Interpolation weight of `t` in the frame (0 at `t0`, 1 at `t1`).
    fn weight(&self, t: f64) -> f64 {
        let span = self.t1 - self.t0;
        if span > 0.0 {
            ((t - self.t0) / span).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    fn position_at(&self, t: f64) -> Vector3<f64> {
        let w = self.weight(t);
        self.position[0] + (self.position[1] - self.position[0]) * w
    }

    fn at(&self, t: f64) -> (f64, Vector3<f64>, f64) {
        let w = self.weight(t);
        let lerp = |a: f64, b: f64| a + (b - a) * w;
        (
            lerp(self.s[0], self.s[1]),
            self.velocity[0] + (self.velocity[1] - self.velocity[0]) * w,
            lerp(self.gain[0], self.gain[1]),
        )
    }
}

/// Damping matrix `beta (I - n n^T) + f n n^T` of the law for unit tangent `n`.
fn damping_matrix(c: &HapticCoefficients, n: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * c.beta + n * n.transpose() * (c.friction - c.beta)
}

/// Velocity (m/s) and unit tangent of the centreline at `s`: one forward-mode pass with the
/// curvatures seeded by their rates, so `r.eps = J(s) v` without forming `J`.
pub fn contact_velocity(
    model: &StrandModel,
    q: &[f64],
    v: &[f64],
    s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let qd: Vec<Dual<f64>> = q.iter().zip(v).map(|(&x, &d)| Dual::new(x, d)).collect();
    let p = placement_at(model, &qd, s);
    let vel = Vector3::new(p.point.0[0].eps, p.point.0[1].eps, p.point.0[2].eps);
    let n = Vector3::new(p.frame.0[0][0].re, p.frame.0[1][0].re, p.frame.0[2][0].re);
    (vel, n)
}

/// The tool coupled to the strand at the contact, as the strand's load.
struct ToolCoupling {
    tool: Option<ToolSegment>,
    /// The brush's teeth over the frame, under the contact law.
    teeth: Option<TeethContact>,
    /// The other strands' chords over the frame, as held teeth (contact between strands,
    /// [`crate::loads::neighbours`]); never part of the reaction on the tool.
    neighbours: Option<TeethContact>,
    /// Contact arclength and damping matrix of the last evaluation (for the Jacobian block).
    last: Option<(f64, Matrix3<f64>)>,
    /// `J(s)` at the contact (3 x 2N scratch).
    point_jac: DMatrix<f64>,
    /// Last contact force evaluated (N, on the fibre), for display.
    force: Vector3<f64>,
}

impl Load for ToolCoupling {
    /// Sets the tool's force for time `t` and state `y` (a solver without the contact term
    /// fails here, which [`CoupledStrand::new`] has already ruled out).
    fn apply(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        // First: like the brush's teeth, it clears the solver's point force, which the paper's
        // law below may set.
        if let Some(n) = &mut self.neighbours {
            n.apply(t, y, dynamics)?;
        }
        if let Some(teeth) = &mut self.teeth {
            self.last = None;
            return teeth.apply(t, y, dynamics);
        }
        let Some(tool) = self.tool else {
            self.last = None;
            return dynamics.set_contact(None);
        };
        let n = y.len() / 2;
        let (s, v_tool, gain) = tool.at(t);
        let (v_c, tangent) = contact_velocity(dynamics.model(), &y[..n], &y[n..], s);
        let b = damping_matrix(&tool.coefficients, &tangent) * gain;
        let force = b * (v_tool - v_c);
        self.force = force;
        self.last = Some((s, b));
        dynamics.set_contact(Some(PointForce { s, force }))
    }

    fn add_residual(
        &mut self,
        t: f64,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        res: &mut [f64],
    ) {
        for c in [&mut self.teeth, &mut self.neighbours]
            .into_iter()
            .flatten()
        {
            c.add_residual(t, y, dynamics, res);
        }
    }

    fn add_jacobian(
        &mut self,
        y: &[f64],
        dynamics: &mut dyn StrandDynamics,
        jac: &mut DMatrix<f64>,
    ) {
        for c in [&mut self.teeth, &mut self.neighbours]
            .into_iter()
            .flatten()
        {
            c.add_jacobian(y, dynamics, jac);
        }
        if let Some((s, b)) = self.last {
            // The residual holds -J^T F with F = B (v_tool - J v): d/dv adds J^T B J. Its
            // dependence on q through J and n is left out; IDA's Newton iteration only needs an
            // approximate matrix, and B dominates this block.
            let n = y.len() / 2;
            // The solver's own J(s) (generated: O(N) kernels; hand-written: duals).
            dynamics.point_jacobian(&y[..n], s, &mut self.point_jac);
            let j = &self.point_jac;
            let jbj = j.transpose() * b * j;
            let mut block = jac.view_mut((n, n), (n, n));
            block += jbj;
        }
    }
}

/// The wisp's reaction on the tool at the end of a frame, and its local linear model: the
/// force the hand feels is `force - stiffness (x - tool_position) - damping (v - tool_velocity)`
/// for a tool point `x` and velocity `v` near the frame's ([`at_state`](Self::at_state)).
///
/// Paper law: the law is linear in the tool velocity and does not depend on its position, so
/// the model is exact while the strand state is that of the frame. Contact law: `force` is
/// minus the fibres times the sum of every contact force on every simulated strand, and
/// `stiffness` and `damping` are the fibres times the sum of each contact's derivatives in the
/// tooth's translation and velocity with the strands held (penalty and friction; zero when
/// apart): the compliance of the strands themselves is not in it. The state of the real
/// contacts carries the paper's stick / comb / detach: touching when `contacts > 0`; sticking
/// while every contact's `slip` stays within the friction's regularisation `v_eps` (the tooth
/// carries the strands along); combing while a contact slides (`slip > v_eps`), down to the
/// tip; detached when no tooth touches (`None`: no reaction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolReaction {
    /// The law that produced it.
    pub law: ForceLaw,
    /// The strand held (paper law); the strand with the largest contact force (contact law).
    pub strand: usize,
    /// Arclength of that contact (m).
    pub s: f64,
    /// Contact points (teeth against strands) in the frame's state: 1 for the paper's law.
    pub contacts: usize,
    /// Largest slip among them (m/s): the strand's velocity relative to the tooth in the
    /// contact plane (zero for the paper's law, which has no contact plane).
    pub slip: f64,
    /// Simulation time of the frame (s).
    pub time: f64,
    /// Force of the wisp on the tool (N, world): minus the fibres times the force the law
    /// applies to the simulated strand in the frame's state.
    pub force: Vector3<f64>,
    /// `-d force / d v_tool` (N s/m, world): the law's damping on the wisp, ramp included, in
    /// series with the wisp's mobility over the next frame ([`CoupledStrand::local_model`]).
    pub damping: Matrix3<f64>,
    /// `-d force / d x_tool` (N/m, world): the law's stiffness at the tool in series with the
    /// wisp's mobility, zero for the paper's law (a pure damper).
    pub stiffness: Matrix3<f64>,
    /// The tool point (m, world) `force` was evaluated for.
    pub tool_position: Vector3<f64>,
    /// The tool velocity (m/s, world) `force` was evaluated for.
    pub tool_velocity: Vector3<f64>,
}

impl ToolReaction {
    /// The force (N, world) of the local linear model for tool point `x` (m) and velocity `v`
    /// (m/s, world): the frame's force plus its stiffness and damping terms.
    ///
    /// Contact law: a contact pushes and never pulls, so a linear model extrapolated past
    /// separation (the force reversing against the frame's) gives zero instead.
    pub fn at_state(&self, x: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let f = self.force
            - self.stiffness * (x - self.tool_position)
            - self.damping * (v - self.tool_velocity);
        if self.law == ForceLaw::Contact && f.dot(&self.force) <= 0.0 {
            return Vector3::zeros();
        }
        f
    }

    /// The contact law's reaction on a tool at `tool_position` (m) moving at `tool_velocity`
    /// (m/s, the teeth's velocity over the frame) from the contacts `(strand, contact)` of
    /// every simulated strand at time `time` (s), each strand standing for `fibres` fibres;
    /// `None` when no tooth touches.
    pub fn from_contacts(
        contacts: &[(usize, ContactPoint)],
        fibres: f64,
        time: f64,
        tool_position: Vector3<f64>,
        tool_velocity: Vector3<f64>,
    ) -> Option<ToolReaction> {
        let largest = contacts
            .iter()
            .max_by(|a, b| a.1.force().norm().total_cmp(&b.1.force().norm()))?;
        let sum = |f: &dyn Fn(&ContactPoint) -> Matrix3<f64>| -> Matrix3<f64> {
            contacts.iter().map(|(_, c)| f(c)).sum::<Matrix3<f64>>() * fibres
        };
        Some(ToolReaction {
            law: ForceLaw::Contact,
            strand: largest.0,
            s: largest.1.s,
            contacts: contacts.len(),
            slip: contacts
                .iter()
                .map(|(_, c)| c.slip.norm())
                .fold(0.0, f64::max),
            time,
            force: -contacts
                .iter()
                .map(|(_, c)| c.force())
                .sum::<Vector3<f64>>()
                * fibres,
            damping: sum(&|c| c.tool_damping),
            stiffness: sum(&|c| c.tool_stiffness),
            tool_position,
            tool_velocity,
        })
    }
}

/// Centreline samples of one strand: points, tangents `n0` and major axes `n1`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StrandShape {
    /// Changes whenever the samples do (copies compare it to skip unchanged strands).
    pub version: u64,
    /// Points (m), root to tip.
    pub points: Vec<Point3<f64>>,
    /// Unit tangent `n0` at each point.
    pub tangents: Vec<Vector3<f64>>,
    /// Unit major axis `n1` at each point (shows the twist).
    pub normals: Vec<Vector3<f64>>,
}

impl StrandShape {
    /// Overwrites `self` with `per_segment` samples per segment plus the tip (reusing memory).
    pub fn sample(&mut self, model: &StrandModel, q: &[f64], per_segment: usize) {
        self.points.clear();
        self.tangents.clear();
        self.normals.clear();
        let per = per_segment.max(1);
        let mut push = |p: &Placement<f64>| {
            let [x, y, z] = p.point.values();
            let f = p.frame.values();
            self.points.push(Point3::new(x, y, z));
            self.tangents.push(Vector3::new(f[0][0], f[1][0], f[2][0]));
            self.normals.push(Vector3::new(f[0][1], f[1][1], f[2][1]));
        };
        // A segment is a helix: equal arclength steps are one and the same rigid motion, so
        // one segment map per segment serves all its samples (5x cheaper than one per sample).
        let mut at = Placement::<f64>::root(model);
        for (seg, &l) in model.lengths.iter().enumerate() {
            let step = Darboux::of(model, q, seg).map(l / per as f64);
            for _ in 0..per {
                push(&at);
                at = at.then(&step);
            }
        }
        push(&at);
    }
}

/// One strand under IDA with an optional tool coupling and an optional scalp: the integrator
/// configured with the tool-coupling load plus the scalp contact (a pair of loads,
/// [`crate::loads`]), a stop at the end of every coupled frame and a per-frame budget.
pub struct CoupledStrand {
    run: Integrator<(ToolCoupling, Option<ScalpContact>)>,
}

/// IDA steps allowed per frame: a frame that needs more has stalled; fail it instead of hanging.
const STEPS_PER_FRAME: i64 = 20_000;

/// Time (s) that turns the tolerance on curvatures into the one on their rates
/// ([`StrandTolerances::interactive`]): rates held to `atol / RATE_TIME` (rad/(m s)), so a rate
/// error within it, kept over one haptic period (1 ms), moves a curvature by at most `atol`.
/// The same `atol` on both holds the rates a thousand times tighter than the shape they move
/// over a period; IDA's error estimate of a dragged strand is dominated by its rates (the
/// distal segments' twist).
pub const RATE_TIME: f64 = 1e-3;

/// IDA's tolerances for one strand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrandTolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance on the curvatures (rad/m).
    pub atol: f64,
    /// Absolute tolerance on their rates (rad/(m s)).
    pub rate_atol: f64,
}

impl StrandTolerances {
    /// `atol` on the curvatures, `atol / RATE_TIME` on the rates: for the paper's law, whose
    /// felt force is a damper on the tool's velocity relative to the strand
    /// (`tests/rate_tolerance.rs`: 7e-4 of the force's peak from a reference at 1e-9).
    pub fn interactive(rtol: f64, atol: f64) -> Self {
        StrandTolerances {
            rtol,
            atol,
            rate_atol: atol / RATE_TIME,
        }
    }

    /// `atol` on curvatures and rates alike: for the contact law, whose friction against the
    /// teeth turns over a slip of 1 mm/s and whose felt peaks moved with looser rates (the
    /// headless table's GA1 peak from 1.0 to 4.8 N).
    pub fn uniform(rtol: f64, atol: f64) -> Self {
        StrandTolerances {
            rtol,
            atol,
            rate_atol: atol,
        }
    }
}

/// Why a strand could not be built or advanced.
#[derive(Debug, thiserror::Error)]
pub enum StrandError {
    /// No solver for the model.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The integrator refused the initial state or options, or failed.
    #[error(transparent)]
    Integrate(#[from] IntegrateError),
    /// The scalp contact refused its parameters.
    #[error("scalp contact: {0}")]
    Scalp(#[from] crate::loads::ContactError),
}

impl CoupledStrand {
    /// Starts `dynamics` at time `t0` from `(q, v)`, made consistent by
    /// [`Integrator::start`], with [`StrandTolerances::interactive`] tolerances. A solver
    /// without the contact term is refused now, since the tool touches the strand later.
    pub fn new(
        dynamics: Box<dyn StrandDynamics>,
        t0: f64,
        q: &[f64],
        v: &[f64],
        rtol: f64,
        atol: f64,
    ) -> Result<Self, StrandError> {
        let tol = StrandTolerances::interactive(rtol, atol);
        Self::with_scalp(dynamics, None, t0, q, v, tol)
    }

    /// [`new`](Self::new) for a strand that also touches `scalp` (when `Some`) at all times,
    /// integrated to `tol`.
    pub fn with_scalp(
        dynamics: Box<dyn StrandDynamics>,
        scalp: Option<ScalpContact>,
        t0: f64,
        q: &[f64],
        v: &[f64],
        tol: StrandTolerances,
    ) -> Result<Self, StrandError> {
        let mut dynamics = dynamics;
        dynamics
            .set_contact(Some(PointForce {
                s: 0.0,
                force: Vector3::zeros(),
            }))
            .map_err(IntegrateError::from)?;
        dynamics.set_contact(None).map_err(IntegrateError::from)?;
        let free = ToolCoupling {
            tool: None,
            teeth: None,
            neighbours: None,
            last: None,
            point_jac: DMatrix::zeros(3, dynamics.model().dofs()),
            force: Vector3::zeros(),
        };
        let settings = Settings {
            tol: Tolerances {
                rtol: tol.rtol,
                atol: tol.atol,
                analytic_jacobian: true,
            },
            steps_per_advance: STEPS_PER_FRAME,
            rate_atol: Some(tol.rate_atol),
            ..Settings::default()
        };
        Ok(CoupledStrand {
            run: Integrator::start(dynamics, (free, scalp), t0, q, v, &settings)?,
        })
    }

    /// The solver's name.
    pub fn solver(&self) -> &str {
        self.run.solver()
    }

    /// The model.
    pub fn model(&self) -> &StrandModel {
        self.run.model()
    }

    /// Advances to `t1` (s) with `tool` coupled over the frame (or free). A coupled frame stops
    /// exactly at `t1`: beyond it the tool's motion is not known yet.
    pub fn advance(&mut self, t1: f64, tool: Option<ToolSegment>) -> Result<(), IntegrateError> {
        if tool.is_some() {
            // A free strand may have stepped past the frame start (IDA steps beyond its output
            // time and interpolates); a coupling that starts in its past needs a restart there.
            self.run.rewind_to_output()?;
            self.run.set_stop_time(t1)?;
        }
        let load = &mut self.run.load_mut().0;
        load.tool = tool;
        load.teeth = None;
        if tool.is_none() {
            load.force = Vector3::zeros();
        }
        self.run.advance_to(t1)?;
        Ok(())
    }

    /// Advances to `t1` (s) with the brush's teeth moving by `teeth` over the frame (contact
    /// law), or free. Like [`advance`](Self::advance), a frame with teeth stops exactly at `t1`.
    pub fn advance_teeth(
        &mut self,
        t1: f64,
        teeth: Option<(ContactParams, TeethMotion)>,
    ) -> Result<(), IntegrateError> {
        let load = &mut self.run.load_mut().0;
        load.tool = None;
        load.force = Vector3::zeros();
        match teeth {
            Some((params, motion)) => {
                let touched = load.teeth.is_some();
                match &mut load.teeth {
                    Some(c) if *c.params() == params => c.set_motion(motion),
                    slot => {
                        let contact = TeethContact::new(params, motion)
                            .map_err(|e| IntegrateError::InvalidInput(e.to_string()))?;
                        *slot = Some(contact);
                    }
                }
                if !touched {
                    // The strand may have stepped past the frame's start while free, and the
                    // teeth may already overlap it there (a strand restarted at rest, a tool
                    // placed against it): go back, and start from y' consistent with them.
                    self.run.rewind_to_output()?;
                    self.run.restart_at_output()?;
                }
                self.run.set_stop_time(t1)?;
            }
            None => load.teeth = None,
        }
        self.run.advance_to(t1)?;
        Ok(())
    }

    /// Sets the other strands' chords this strand meets over the frame ending at `t1` (s), as
    /// held teeth of `params` (`None`: no neighbour), and stops the integration exactly at `t1`.
    ///
    /// Held chords jump between frames, and so does their force where one touches the strand:
    /// then the integration restarts at the output from `y'` consistent with the new chords.
    /// Where no chord touches the strand at the output, old or new, the force is zero on both
    /// sides of the frame boundary and nothing jumps: IDA goes on with its step size and order
    /// (a restart costs a new start at order 1 from a small step, most of a frame's steps for a
    /// strand at rest among its neighbours). A chord that reaches the strand later in the frame
    /// does so continuously, through the penalty's onset.
    pub fn set_neighbours(
        &mut self,
        t1: f64,
        neighbours: Option<(ContactParams, TeethMotion)>,
    ) -> Result<(), IntegrateError> {
        let slot = &mut self.run.load_mut().0.neighbours;
        if slot.is_none() && neighbours.is_none() {
            return Ok(());
        }
        self.run.rewind_to_output()?;
        let touched = self.touches_neighbours();
        let slot = &mut self.run.load_mut().0.neighbours;
        match neighbours {
            Some((params, motion)) => match slot {
                Some(c) if *c.params() == params => c.set_motion(motion),
                slot => {
                    let contact = TeethContact::new(params, motion)
                        .map_err(|e| IntegrateError::InvalidInput(e.to_string()))?;
                    *slot = Some(contact);
                }
            },
            None => *slot = None,
        }
        if touched || self.touches_neighbours() {
            self.run.restart_at_output()?;
        }
        self.run.set_stop_time(t1)
    }

    /// Whether a neighbour's chord touches the strand in the output state (a force acts).
    fn touches_neighbours(&mut self) -> bool {
        !self.neighbour_contacts().is_empty()
    }

    /// Advances over the frame ending at `t1` (s) by `advance` with `neighbours` set
    /// ([`set_neighbours`](Self::set_neighbours)). A frame that fails with neighbours is
    /// repeated from its start without them (a contact between strands IDA could not
    /// integrate within the frame's step budget, `docs/contact.md`): the strand then meets its
    /// neighbours again from the next frame, instead of failing and restarting at rest.
    /// Returns whether it did.
    pub fn advance_among(
        &mut self,
        t1: f64,
        neighbours: Option<(ContactParams, TeethMotion)>,
        mut advance: impl FnMut(&mut Self) -> Result<(), IntegrateError>,
    ) -> Result<bool, IntegrateError> {
        let had = neighbours.is_some();
        match self
            .set_neighbours(t1, neighbours)
            .and_then(|()| advance(self))
        {
            Err(_) if had => {
                self.set_neighbours(t1, None)?;
                advance(self)?;
                Ok(true)
            }
            done => done.map(|()| false),
        }
    }

    /// The contacts of the other strands' chords on this strand in the current state (empty
    /// without neighbours).
    pub fn neighbour_contacts(&mut self) -> Vec<ContactPoint> {
        let (t, y, dynamics, load) = self.run.at_output();
        match &mut load.0.neighbours {
            Some(n) => n.evaluate(t, &y, dynamics).to_vec(),
            None => Vec::new(),
        }
    }

    /// The contacts of the teeth on this strand in the current state (empty when free or
    /// under the paper's law).
    pub fn contacts(&mut self) -> Vec<ContactPoint> {
        let (t, y, dynamics, load) = self.run.at_output();
        match &mut load.0.teeth {
            Some(teeth) => teeth.evaluate(t, &y, dynamics).to_vec(),
            None => Vec::new(),
        }
    }

    /// The scalp's contacts with this strand in the current state (empty without a scalp).
    pub fn scalp_contacts(&mut self) -> Vec<crate::loads::ScalpPoint> {
        let (_, y, dynamics, load) = self.run.at_output();
        match &mut load.1 {
            Some(scalp) => scalp.evaluate(&y, dynamics).to_vec(),
            None => Vec::new(),
        }
    }

    /// Time (s) of [`state`](Self::state).
    pub fn time(&self) -> f64 {
        self.run.time()
    }

    /// Curvatures `q` (rad/m) and rates `v` (rad/(m s)) at [`time`](Self::time).
    pub fn state(&self) -> (&[f64], &[f64]) {
        self.run.state()
    }

    /// Last coupling force evaluated (N, on the fibre; zero when free).
    pub fn force(&self) -> Vector3<f64> {
        self.run.load().0.force
    }

    /// The wisp's reaction on the tool in the current state, for a wisp of `fibres` fibres per
    /// simulated strand; `None` when free.
    pub fn reaction(
        &mut self,
        strand: usize,
        fibres: f64,
    ) -> Result<Option<ToolReaction>, ContactUnsupported> {
        self.run.apply_load_at_output()?;
        let t = self.run.time();
        let load = &self.run.load().0;
        Ok(match (load.tool, load.last) {
            (Some(tool), Some((s, b))) => Some(ToolReaction {
                law: ForceLaw::Paper,
                strand,
                s,
                contacts: 1,
                slip: 0.0,
                time: t,
                force: -load.force * fibres,
                damping: b * fibres,
                stiffness: Matrix3::zeros(),
                tool_position: tool.position_at(t),
                tool_velocity: tool.at(t).1,
            }),
            _ => None,
        })
    }

    /// The strand's mobility at arclength `s` (m / (N s), world, one simulated strand) over a
    /// horizon of `horizon` s in the current state: `A = J [G^-1]_vv J^T`, `G` the solver's
    /// iteration matrix `dF/dy + cj dF/dy'` at `cj = 1 / horizon` (the strand alone: the
    /// tool's law is not in it), `J = dr/dq` at `s` (see [`crate::haptics::in_series`] for
    /// the derivation). `None` for a horizon that is not positive or a singular `G`.
    pub fn contact_mobility(&mut self, s: f64, horizon: f64) -> Option<Matrix3<f64>> {
        self.contact_mobilities(&[s], horizon).pop().flatten()
    }

    /// [`contact_mobility`](Self::contact_mobility) at each arclength of `s`, factoring the
    /// iteration matrix once for all of them. Each entry is `None` where the mobility is not
    /// finite; all are `None` for a horizon that is not positive or a singular `G`.
    pub fn contact_mobilities(&mut self, s: &[f64], horizon: f64) -> Vec<Option<Matrix3<f64>>> {
        if !(horizon.is_finite() && horizon > 0.0) {
            return vec![None; s.len()];
        }
        let y: Vec<f64> = {
            let (q, v) = self.run.state();
            q.iter().chain(v).copied().collect()
        };
        let yp = self.run.state_rates().to_vec();
        let n = y.len() / 2;
        let d = self.run.dynamics();
        let mut g = DMatrix::zeros(2 * n, 2 * n);
        d.jacobian(1.0 / horizon, &y, &yp, &mut g);
        let lu = g.lu();
        let mut j = DMatrix::zeros(3, n);
        s.iter()
            .map(|&s| {
                d.point_jacobian(&y[..n], s, &mut j);
                // A contact force dF enters the velocity rows as -J^T dF: G dy = [0; J^T dF].
                let mut rhs = DMatrix::zeros(2 * n, 3);
                rhs.view_mut((n, 0), (n, 3)).copy_from(&j.transpose());
                let x = lu.solve(&rhs)?;
                let a = &j * x.view((n, 0), (n, 3));
                let a = Matrix3::from_iterator(a.iter().copied());
                a.iter().all(|c| c.is_finite()).then_some(a)
            })
            .collect()
    }

    /// `reaction` with its damping and stiffness put in series with the wisp's mobility over
    /// `horizon` s (`fibres` strands in parallel: mobility `A / fibres`); unchanged (the
    /// strand taken as not moving, the `A = 0` limit) when the mobility is not available.
    pub fn local_model(
        &mut self,
        reaction: ToolReaction,
        fibres: f64,
        horizon: f64,
    ) -> ToolReaction {
        let series = self.contact_mobility(reaction.s, horizon).and_then(|a| {
            crate::haptics::in_series(
                &reaction.damping,
                &reaction.stiffness,
                &(a / fibres),
                1.0 / horizon,
            )
        });
        match series {
            Some((damping, stiffness)) => ToolReaction {
                damping,
                stiffness,
                ..reaction
            },
            None => reaction,
        }
    }

    /// Work done since the start, summed over restarts, or the error of a getter that could
    /// not read a counter.
    pub fn counters(&self) -> Result<Counters, IdaError> {
        self.run.counters()
    }

    /// "Fix hairstyle": the rest shape that makes the current shape a static equilibrium
    /// under gravity, with the tool's force at this instant measured (see
    /// [`statics::fix_rest_shape`]), or why the shape cannot be fixed.
    pub fn fix(&mut self) -> Result<FixedShape, FixError> {
        let t = self.run.time();
        let (q, v) = self.run.state();
        let y: Vec<f64> = q.iter().chain(v).copied().collect();
        let model = self.run.model().clone();
        statics::fix_rest_shape(&model, self.run.load_mut(), t, &y)
    }
}
