//! Integrating one strand for a report: a configuration of [`crate::integrate`] (IDA, or a
//! fixed-step scheme) with a scripted contact force, a step budget for the whole run, and
//! sampled, checked output.
//!
//! Units: time s, curvatures rad/m, positions m, energies J, forces N.
//!
//! The scripted force is the problem's [`Load`]: it is set from the `t` of every evaluation, so
//! a moving contact is exact in time, and a force switched on abruptly
//! ([`ContactScript::Step`]) is a jump at which IDA stops and restarts from consistent values.
//! IDA sizes its first step from the run's end ([`Settings::horizon`]); after every sample the
//! state is checked for non-finite values and for a blow-up.

use crate::dynamics::{energy, ContactUnsupported, Energy, Load, PointForce, StrandDynamics};
use crate::ida::{IdaError, IdaFlag};
pub use crate::integrate::Counters;
use crate::integrate::{
    FixedStep, FixedStepError, IntegrateError, Integrator, Scheme, Settings, Tolerances,
};
use crate::model::kinematics::polyline;
use crate::model::StrandModel;
use crate::solver::{solver_for_needs, SolverError, SolverKind};
use nalgebra::Vector3;
use std::borrow::Cow;
use std::time::Instant;

/// The kinds of equations, fastest first: the generated kernels (10 to 20 times faster than
/// the oracle at equal steps, `docs/work-precision.md`), the hand-written plain-`f64`
/// recursion, and the dual-number oracle, which serves every model.
pub const FASTEST_FIRST: [SolverKind; 3] = [
    SolverKind::Generated,
    SolverKind::Recursive,
    SolverKind::Handwritten,
];

/// The one choice of the fastest equations available for `model` (with a contact force if
/// `contact`): the first kind of [`FASTEST_FIRST`] that [`solver_for_needs`] accepts. A kind
/// that gains a model (a 3-DOF recursion or kernel set) is picked up here without a change;
/// the oracle accepts every valid model, so an invalid one falls through to it and is
/// refused by the run with the model's error.
pub fn fastest_kind(model: &StrandModel, contact: bool) -> SolverKind {
    FASTEST_FIRST
        .into_iter()
        .find(|&kind| solver_for_needs(model, kind, contact).is_ok())
        .unwrap_or(SolverKind::Handwritten)
}

/// Any curvature above this (rad/m, a radius of curvature of 1 um, 45 times below a hair's
/// radius) has no physical meaning: a run that reaches it has blown up.
pub const BLOWUP_CURVATURE: f64 = 1e6;

/// A contact force (on the strand) scripted in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactScript {
    /// A comb stroke over `[0, duration]` (s): the contact moves from arclength `s0` to `s1`
    /// (m) along the smoothstep `3x^2 - 2x^3` of `x = t / duration`, and the force is
    /// `force * sin^2(pi t / duration)` (N). Force and its rate vanish at both ends, so the
    /// forcing is continuously differentiable in time; it is zero after `duration`.
    Stroke {
        /// Start arclength (m).
        s0: f64,
        /// End arclength (m).
        s1: f64,
        /// Stroke duration (s).
        duration: f64,
        /// Peak force (N).
        force: Vector3<f64>,
    },
    /// A constant force `force` (N) at arclength `s` (m), switched on at `t_on` (s).
    Step {
        /// Switch-on time (s).
        t_on: f64,
        /// Arclength of the contact (m).
        s: f64,
        /// Force (N).
        force: Vector3<f64>,
    },
}

impl ContactScript {
    /// The contact at time `t` (a step is on for `t > t_on`).
    pub fn at(&self, t: f64) -> Option<PointForce> {
        match *self {
            ContactScript::Stroke {
                s0,
                s1,
                duration,
                force,
            } => {
                if !(0.0..=duration).contains(&t) {
                    return None;
                }
                let x = t / duration;
                let s = s0 + (s1 - s0) * x * x * (3.0 - 2.0 * x);
                let w = (std::f64::consts::PI * x).sin().powi(2);
                Some(PointForce {
                    s,
                    force: force * w,
                })
            }
            ContactScript::Step { t_on, s, force } => (t > t_on).then_some(PointForce { s, force }),
        }
    }

    /// The time of a discontinuity, if any.
    pub fn switch_time(&self) -> Option<f64> {
        match *self {
            ContactScript::Step { t_on, .. } => Some(t_on),
            ContactScript::Stroke { .. } => None,
        }
    }
}

/// How to integrate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// IDA (variable-order BDF, dense direct solver).
    Ida {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (rad/m on `q`, rad/(m s) on `v`).
        atol: f64,
        /// The solver's analytic Jacobian (else IDA's difference quotients).
        analytic_jacobian: bool,
    },
    /// Semi-implicit (symplectic) Euler with fixed step `h` (s):
    /// `v += h M(q)^+ f(q, v)`, then `q += h v`, with `M^+` the pseudo-inverse
    /// of [`crate::dynamics::StrandProblem::consistent_yp`]; the scheme of most real-time hair simulators.
    SymplecticEuler {
        /// Step (s).
        h: f64,
    },
    /// Linearly implicit Euler with fixed step `h` (s): one Newton iteration of backward
    /// Euler on the DAE, `y_{n+1} = y_n + h y'`, `F(y_n + h y', y') = 0`, from the previous
    /// `y'`, with the exact iteration matrix (Baraff-Witkin style; stable, heavily damped).
    LinearlyImplicitEuler {
        /// Step (s).
        h: f64,
    },
}

impl Method {
    /// A short label: `ida`, `symplectic-euler`, `implicit-euler`.
    pub fn scheme(&self) -> &'static str {
        match self {
            Method::Ida { .. } => "ida",
            Method::SymplecticEuler { .. } => "symplectic-euler",
            Method::LinearlyImplicitEuler { .. } => "implicit-euler",
        }
    }
}

/// What to integrate.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// The strand.
    pub model: StrandModel,
    /// Initial curvatures (rad/m), `2N`.
    pub q0: Vec<f64>,
    /// Initial rates (rad/(m s)), `2N`.
    pub v0: Vec<f64>,
    /// End time (s); the run starts at 0.
    pub duration: f64,
    /// Number of output intervals; samples at `duration * k / samples`, `k = 0..=samples`.
    pub samples: usize,
    /// The scripted contact, if any.
    pub contact: Option<ContactScript>,
    /// Which equations.
    pub equations: SolverKind,
    /// Largest number of steps (IDA's internal steps, or fixed steps).
    pub step_budget: i64,
    /// Centreline points sampled per segment (plus the tip).
    pub per_segment: usize,
}

/// The kind of a typed outcome: what a stability case expects and the `kind` column of the
/// reports. [`label`](OutcomeKind::label) is the text the reports write.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutcomeKind {
    /// `InvalidInput`: an input rejected before integrating ([`IdaError::InvalidInput`] or the
    /// runner's own checks).
    InvalidInput,
    /// `Model`: an invalid model parameter ([`SolverError::Model`]).
    Model,
    /// `Unavailable`: no solver for the model ([`SolverError::NotGenerated`],
    /// [`SolverError::Mismatch`], [`SolverError::Unsupported`]).
    Unavailable,
    /// `ContactUnsupported`: the equations cannot take the contact.
    ContactUnsupported,
    /// `NullPointer`: a SUNDIALS constructor returned null ([`IdaError::NullPointer`]).
    NullPointer,
    /// `NonFinite`: a non-finite result without an error.
    NonFinite,
    /// `StepBudget`: the step budget ran out ([`Outcome::StepBudget`]).
    StepBudget,
    /// `Interrupted`: the run's interrupt flag was set.
    Interrupted,
    /// A SUNDIALS flag ([`IdaError::Solver`]), labelled with its SUNDIALS name.
    Ida(IdaFlag),
    /// Two ways of making the same request that should fail alike failed differently
    /// (labelled `first/second`); no case expects it.
    Differing(Box<[OutcomeKind; 2]>),
}

impl OutcomeKind {
    /// The text the reports write: the variant's name, the SUNDIALS flag name, or `a/b`.
    pub fn label(&self) -> Cow<'static, str> {
        match self {
            OutcomeKind::InvalidInput => "InvalidInput".into(),
            OutcomeKind::Model => "Model".into(),
            OutcomeKind::Unavailable => "Unavailable".into(),
            OutcomeKind::ContactUnsupported => "ContactUnsupported".into(),
            OutcomeKind::NullPointer => "NullPointer".into(),
            OutcomeKind::NonFinite => "NonFinite".into(),
            OutcomeKind::StepBudget => "StepBudget".into(),
            OutcomeKind::Interrupted => "Interrupted".into(),
            OutcomeKind::Ida(flag) => flag.name(),
            OutcomeKind::Differing(pair) => format!("{}/{}", pair[0], pair[1]).into(),
        }
    }

    /// `a` if both kinds are the same, else [`OutcomeKind::Differing`].
    pub fn agreed(a: OutcomeKind, b: OutcomeKind) -> OutcomeKind {
        if a == b {
            a
        } else {
            OutcomeKind::Differing(Box::new([a, b]))
        }
    }
}

impl std::fmt::Display for OutcomeKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

impl From<&IdaError> for OutcomeKind {
    fn from(e: &IdaError) -> Self {
        match e {
            IdaError::Solver { flag, .. } => OutcomeKind::Ida(*flag),
            IdaError::InvalidInput(_) => OutcomeKind::InvalidInput,
            IdaError::NullPointer { .. } => OutcomeKind::NullPointer,
        }
    }
}

impl From<&IntegrateError> for OutcomeKind {
    fn from(e: &IntegrateError) -> Self {
        match e {
            // No consistent start is a refused initial state, as a non-finite one is.
            IntegrateError::InvalidInput(_) | IntegrateError::Start(_) => OutcomeKind::InvalidInput,
            IntegrateError::Contact(_) => OutcomeKind::ContactUnsupported,
            IntegrateError::StepBudget { .. } => OutcomeKind::StepBudget,
            IntegrateError::Interrupted { .. } => OutcomeKind::Interrupted,
            IntegrateError::Ida(e) => OutcomeKind::from(e),
        }
    }
}

impl From<&SolverError> for OutcomeKind {
    /// `Model` (an invalid parameter) or `Unavailable` (no generated solver compiled in).
    fn from(e: &SolverError) -> Self {
        match e {
            SolverError::Model(_) => OutcomeKind::Model,
            SolverError::NotGenerated { .. }
            | SolverError::Mismatch { .. }
            | SolverError::Unsupported(_) => OutcomeKind::Unavailable,
        }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reached the end time; every sample is finite.
    Finished,
    /// Refused before integrating (a typed error: invalid input, invalid model, no solver).
    Rejected {
        /// `InvalidInput`, `Model`, `Unavailable`, ...
        kind: OutcomeKind,
        /// The error's message.
        message: String,
    },
    /// IDA failed with a typed error at time `t`.
    Failed {
        /// IDA's internal time (s).
        t: f64,
        /// The SUNDIALS flag ([`OutcomeKind::Ida`]), or what else stopped the run
        /// (`ContactUnsupported`, `InvalidInput` at a restart).
        kind: OutcomeKind,
        /// The error's message.
        message: String,
    },
    /// The step budget ran out at time `t`.
    StepBudget {
        /// Time reached (s).
        t: f64,
        /// Steps taken.
        steps: i64,
    },
    /// A fixed-step scheme (or, in principle, IDA) left the physical range.
    BlewUp {
        /// Time (s).
        t: f64,
        /// What was seen.
        why: String,
    },
    /// The integrator returned non-finite values without an error (a silent NaN: a bug).
    NonFinite {
        /// Time (s).
        t: f64,
    },
}

impl Outcome {
    /// `finished`, `rejected`, `failed`, `step-budget`, `blew-up`, `non-finite`.
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Rejected { .. } => "rejected",
            Outcome::Failed { .. } => "failed",
            Outcome::StepBudget { .. } => "step-budget",
            Outcome::BlewUp { .. } => "blew-up",
            Outcome::NonFinite { .. } => "non-finite",
        }
    }

    /// Whether the run reached its end time.
    pub fn finished(&self) -> bool {
        matches!(self, Outcome::Finished)
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Finished => write!(f, "finished"),
            Outcome::Rejected { kind, message } => write!(f, "rejected ({kind}): {message}"),
            Outcome::Failed { t, kind, message } => {
                write!(f, "failed at t = {t:.6e} s ({kind}): {message}")
            }
            Outcome::StepBudget { t, steps } => write!(
                f,
                "step budget exhausted at t = {t:.6e} s after {steps} steps"
            ),
            Outcome::BlewUp { t, why } => write!(f, "blew up at t = {t:.6e} s: {why}"),
            Outcome::NonFinite { t } => {
                write!(f, "non-finite state at t = {t:.6e} s without an error")
            }
        }
    }
}

/// Samples of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Sample times (s), from 0 up to where the run ended.
    pub times: Vec<f64>,
    /// Centreline points (m) at each sample.
    pub points: Vec<Vec<Vector3<f64>>>,
    /// `(q, v)` at each sample.
    pub states: Vec<Vec<f64>>,
    /// Energies at each sample.
    pub energies: Vec<Energy>,
    /// Work done.
    pub counters: Counters,
    /// How it ended.
    pub outcome: Outcome,
    /// Wall time (s) of the whole run, set-up and sampling included.
    pub wall_s: f64,
    /// The equations' name (`StrandDynamics::name`).
    pub solver: String,
    /// The step actually used by a fixed-step scheme (s).
    pub fixed_step: Option<f64>,
}

impl Trajectory {
    fn empty(outcome: Outcome) -> Self {
        Trajectory {
            times: Vec::new(),
            points: Vec::new(),
            states: Vec::new(),
            energies: Vec::new(),
            counters: Counters::default(),
            outcome,
            wall_s: 0.0,
            solver: String::new(),
            fixed_step: None,
        }
    }

    /// Largest `|E(t) - E(0)|` over the samples (J); 0 without samples.
    pub fn max_energy_change(&self) -> f64 {
        let Some(e0) = self.energies.first().map(Energy::total) else {
            return 0.0;
        };
        self.energies
            .iter()
            .map(|e| (e.total() - e0).abs())
            .fold(0.0, f64::max)
    }

    /// Largest `E(t) - E(0)` over the samples (J): the largest energy gain (0 if none).
    pub fn max_energy_gain(&self) -> f64 {
        let Some(e0) = self.energies.first().map(Energy::total) else {
            return 0.0;
        };
        self.energies
            .iter()
            .map(|e| e.total() - e0)
            .fold(0.0, f64::max)
    }

    /// Whether any sample holds a non-finite number.
    pub fn any_non_finite(&self) -> bool {
        self.states.iter().flatten().any(|x| !x.is_finite())
            || self
                .points
                .iter()
                .flatten()
                .any(|p| !p.iter().all(|x| x.is_finite()))
    }
}

/// Distances between two runs' centrelines (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorNorms {
    /// Largest point distance at the final time.
    pub final_max: f64,
    /// Largest point distance over every sample (time-series max norm).
    pub series_max: f64,
    /// Root mean square point distance over every sample and point.
    pub series_rms: f64,
}

/// The centreline distance of `run` from `reference`, if both finished on the same samples.
pub fn error_norms(run: &Trajectory, reference: &Trajectory) -> Option<ErrorNorms> {
    if !run.outcome.finished()
        || !reference.outcome.finished()
        || run.times.len() != reference.times.len()
    {
        return None;
    }
    let (mut series_max, mut sum, mut count, mut final_max) = (0.0f64, 0.0, 0usize, 0.0f64);
    let last = run.points.len().checked_sub(1)?;
    for (k, (a, b)) in run.points.iter().zip(&reference.points).enumerate() {
        if a.len() != b.len()
            || (run.times[k] - reference.times[k]).abs() > 1e-12 * (1.0 + reference.times[k])
        {
            return None;
        }
        for (p, r) in a.iter().zip(b) {
            let d = (p - r).norm();
            series_max = series_max.max(d);
            sum += d * d;
            count += 1;
            if k == last {
                final_max = final_max.max(d);
            }
        }
    }
    Some(ErrorNorms {
        final_max,
        series_max,
        series_rms: (sum / count.max(1) as f64).sqrt(),
    })
}

/// Records samples and checks them.
struct Recorder<'a> {
    model: &'a StrandModel,
    per_segment: usize,
    out: Trajectory,
}

impl Recorder<'_> {
    /// Records the first sample of a started method, or its refusal to start; returns the
    /// method and the outcome so far.
    fn start<M>(
        &mut self,
        started: Result<M, IntegrateError>,
        state: impl Fn(&M) -> (&[f64], &[f64]),
    ) -> Option<(M, Outcome)> {
        match started {
            Ok(method) => {
                let outcome = self.record_state(0.0, state(&method));
                Some((method, outcome.unwrap_or(Outcome::Finished)))
            }
            Err(e) => {
                self.out.outcome = Outcome::Rejected {
                    kind: OutcomeKind::from(&e),
                    message: e.to_string(),
                };
                None
            }
        }
    }

    /// [`record`](Self::record) of `(q, v)`.
    fn record_state(&mut self, t: f64, (q, v): (&[f64], &[f64])) -> Option<Outcome> {
        let y: Vec<f64> = q.iter().chain(v).copied().collect();
        self.record(t, &y)
    }

    /// Records the sample `(t, y)`; returns an outcome if the state is unusable.
    fn record(&mut self, t: f64, y: &[f64]) -> Option<Outcome> {
        let dofs = self.model.dofs();
        if y.iter().any(|x| !x.is_finite()) {
            return Some(Outcome::NonFinite { t });
        }
        let (q, v) = y.split_at(dofs);
        let kmax = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.out.times.push(t);
        self.out
            .points
            .push(polyline(self.model, q, self.per_segment));
        self.out.energies.push(energy(self.model, q, v));
        self.out.states.push(y.to_vec());
        (kmax > BLOWUP_CURVATURE).then(|| Outcome::BlewUp {
            t,
            why: format!("curvature {kmax:.3e} rad/m"),
        })
    }
}

/// The scripted contact as the strand's load: the script's force at the time of each
/// evaluation; a step is a jump, switched on once passed.
struct ScriptedLoad {
    script: Option<ContactScript>,
    switched: bool,
}

impl Load for ScriptedLoad {
    fn apply(
        &mut self,
        t: f64,
        _y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        match self.script {
            None => Ok(()),
            Some(script @ ContactScript::Stroke { .. }) => dynamics.set_contact(script.at(t)),
            Some(ContactScript::Step { s, force, .. }) => {
                dynamics.set_contact(self.switched.then_some(PointForce { s, force }))
            }
        }
    }

    fn next_jump(&self) -> Option<f64> {
        match self.script {
            Some(ContactScript::Step { t_on, .. }) if !self.switched => Some(t_on),
            _ => None,
        }
    }

    fn pass_jump(&mut self, _t: f64) {
        self.switched = true;
    }
}

impl ScriptedLoad {
    fn new(script: Option<ContactScript>) -> Self {
        ScriptedLoad {
            script,
            switched: false,
        }
    }
}

/// Integrates `spec` with `method`. Never panics on bad input: every problem becomes an
/// [`Outcome`].
pub fn integrate(spec: &RunSpec, method: Method) -> Trajectory {
    let start = Instant::now();
    let mut out = match check_spec(spec) {
        Err(outcome) => Trajectory::empty(outcome),
        Ok(()) => match solver_for_needs(&spec.model, spec.equations, spec.contact.is_some()) {
            Err(e) => Trajectory::empty(Outcome::Rejected {
                kind: OutcomeKind::from(&e),
                message: e.to_string(),
            }),
            Ok(dynamics) => match method {
                Method::Ida {
                    rtol,
                    atol,
                    analytic_jacobian,
                } => run_ida(
                    spec,
                    dynamics,
                    Tolerances {
                        rtol,
                        atol,
                        analytic_jacobian,
                    },
                ),
                Method::SymplecticEuler { h } => {
                    run_fixed(spec, dynamics, h, Scheme::SymplecticEuler)
                }
                Method::LinearlyImplicitEuler { h } => {
                    run_fixed(spec, dynamics, h, Scheme::LinearlyImplicitEuler)
                }
            },
        },
    };
    out.wall_s = start.elapsed().as_secs_f64();
    out
}

fn check_spec(spec: &RunSpec) -> Result<(), Outcome> {
    let bad = |message: String| {
        Err(Outcome::Rejected {
            kind: OutcomeKind::InvalidInput,
            message,
        })
    };
    let dofs = spec.model.dofs();
    if spec.q0.len() != dofs || spec.v0.len() != dofs {
        return bad(format!(
            "q0 and v0 need {dofs} entries, got {} and {}",
            spec.q0.len(),
            spec.v0.len()
        ));
    }
    if !(spec.duration.is_finite() && spec.duration > 0.0) {
        return bad(format!(
            "duration = {} s must be finite and > 0",
            spec.duration
        ));
    }
    if spec.samples == 0 || spec.per_segment == 0 || spec.step_budget < 1 {
        return bad("samples, per_segment and step_budget must be at least 1".into());
    }
    let finite = |f: &Vector3<f64>| f.iter().all(|x| x.is_finite());
    match spec.contact {
        Some(ContactScript::Stroke { s0, s1, duration, force })
            if !(s0.is_finite() && s1.is_finite() && duration.is_finite() && duration > 0.0 && finite(&force)) =>
        {
            bad(format!("stroke needs finite arclengths and force and a duration > 0 (s0 = {s0}, s1 = {s1}, duration = {duration})"))
        }
        Some(ContactScript::Step { t_on, s, force }) if !(t_on.is_finite() && s.is_finite() && finite(&force)) => {
            bad(format!("step contact needs finite t_on, s and force (t_on = {t_on}, s = {s})"))
        }
        _ => Ok(()),
    }
}

fn run_ida(spec: &RunSpec, dynamics: Box<dyn StrandDynamics>, tol: Tolerances) -> Trajectory {
    let mut rec = Recorder {
        model: &spec.model,
        per_segment: spec.per_segment,
        out: Trajectory::empty(Outcome::Finished),
    };
    rec.out.solver = dynamics.name();
    let settings = Settings {
        tol,
        // The run's budget is the one that counts; the per-call one never fires before it.
        steps_per_advance: spec.step_budget,
        total_steps: Some(spec.step_budget),
        horizon: Some(spec.duration),
        rate_atol: None,
    };
    let load = ScriptedLoad::new(spec.contact);
    let started = Integrator::start(dynamics, load, 0.0, &spec.q0, &spec.v0, &settings);
    let Some((mut run, mut outcome)) = rec.start(started, |r| r.state()) else {
        return rec.out;
    };
    for k in 1..=spec.samples {
        if !outcome.finished() {
            break;
        }
        let t = spec.duration * k as f64 / spec.samples as f64;
        match run.advance_to(t) {
            Ok(state) => {
                if let Some(o) = rec.record_state(t, state) {
                    outcome = o;
                }
            }
            Err(IntegrateError::StepBudget { reached, steps, .. }) => {
                outcome = Outcome::StepBudget { t: reached, steps };
            }
            Err(e) => {
                outcome = match run.current_time() {
                    Ok(t) => Outcome::Failed {
                        t,
                        kind: OutcomeKind::from(&e),
                        message: e.to_string(),
                    },
                    Err(read) => unreadable(run.time(), &read, &format!("after: {e}")),
                };
            }
        }
    }
    match run.counters() {
        Ok(c) => rec.out.counters = c,
        Err(e) => {
            let context = format!("at the end of a run that was {outcome}");
            outcome = unreadable(run.time(), &e, &context);
        }
    }
    rec.out.outcome = outcome;
    rec.out
}

/// The outcome of a run whose IDA counters (or time) could not be read: a failure at the last
/// output time `t`, so that no report shows a 0 or a NaN as if it had been counted.
fn unreadable(t: f64, e: &IdaError, context: &str) -> Outcome {
    Outcome::Failed {
        t,
        kind: OutcomeKind::from(e),
        message: format!("cannot read IDA's counters {context}: {e}"),
    }
}

fn run_fixed(
    spec: &RunSpec,
    dynamics: Box<dyn StrandDynamics>,
    h: f64,
    scheme: Scheme,
) -> Trajectory {
    let mut rec = Recorder {
        model: &spec.model,
        per_segment: spec.per_segment,
        out: Trajectory::empty(Outcome::Finished),
    };
    rec.out.solver = dynamics.name();
    if !(h.is_finite() && h > 0.0) {
        rec.out.outcome = Outcome::Rejected {
            kind: OutcomeKind::InvalidInput,
            message: format!("step h = {h} s must be finite and > 0"),
        };
        return rec.out;
    }
    // A whole number of steps per output interval.
    let interval = spec.duration / spec.samples as f64;
    let per_sample = (interval / h).round().max(1.0) as usize;
    let h = interval / per_sample as f64;
    rec.out.fixed_step = Some(h);
    let load = ScriptedLoad::new(spec.contact);
    let started = FixedStep::start(dynamics, load, 0.0, &spec.q0, &spec.v0, scheme, h);
    let Some((mut run, mut outcome)) = rec.start(started, |r| r.state()) else {
        return rec.out;
    };
    'samples: for k in 1..=spec.samples {
        if !outcome.finished() {
            break;
        }
        for _ in 0..per_sample {
            let t = run.time();
            let steps = run.counters().steps;
            if steps >= spec.step_budget {
                outcome = Outcome::StepBudget { t, steps };
                break 'samples;
            }
            if let Err(e) = run.step() {
                outcome = match e {
                    FixedStepError::Singular => Outcome::BlewUp {
                        t,
                        why: e.to_string(),
                    },
                    FixedStepError::Load(e) => Outcome::Failed {
                        t,
                        kind: OutcomeKind::ContactUnsupported,
                        message: e.to_string(),
                    },
                };
                break 'samples;
            }
            let (q, v) = run.state();
            let kmax = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let finite = q.iter().chain(v).all(|x| x.is_finite());
            if !finite || kmax > BLOWUP_CURVATURE {
                let why = if kmax.is_finite() && finite {
                    format!("curvature {kmax:.3e} rad/m")
                } else {
                    "non-finite state".into()
                };
                outcome = Outcome::BlewUp { t: run.time(), why };
                break 'samples;
            }
        }
        let t = spec.duration * k as f64 / spec.samples as f64;
        if let Some(o) = rec.record_state(t, run.state()) {
            outcome = o;
        }
    }
    rec.out.counters = run.counters();
    rec.out.outcome = outcome;
    rec.out
}
