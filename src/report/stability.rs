//! The stability suite: named cases, each with what is checked, the expected outcome and the
//! observed one.
//!
//! Integrations run through [`super::runner`] (IDA with the options and consistent initial
//! values of [`Integrator`], plus a step budget) at `rtol = atol = 1e-6` unless a case says
//! otherwise, on the equations users get by default ([`preferred_kind`]); invalid requests go through the public API ([`Integrator`], [`solver_for_needs`]).
//! A case passes when its outcome is the expected one, no sample holds a NaN, and its energy
//! check and any case-specific check hold. A panic anywhere is caught and reported as a failed
//! case (it never stops the suite).
//!
//! Energy checks use the energy scale `E_s = max_t (T + U_elastic) + rhoA |g| L^2` (J): the
//! largest kinetic plus elastic energy seen, plus the weight times the length, which bounds
//! any change of the gravitational energy.
//! - *passive* (damping and drag `>= 0`, no contact): `dE/dt <= 0` holds exactly for the
//!   discrete model, so `max_t E(t) - E(0) <= PASSIVE_SLACK * E_s`;
//! - *conservative* (no damping, drag or contact): `max_t |E(t) - E(0)| <= tol * E_s`.

use super::runner::{
    integrate, ContactScript, Counters, Method, Outcome, OutcomeKind, RunSpec, Trajectory,
};
use super::scenes::tilted_strand;
use super::table::{ms, sci, Table};
use super::{create_dir, progress_bar, write_file, ReportError};
use crate::dynamics::{NoLoad, PointForce};
use crate::ida::IdaFlag;
use crate::integrate::{IntegrateError, Integrator, Settings, Tolerances};
use crate::model::{HairType, StrandModel};
use crate::scene::{rest_curvature, RestShape};
use crate::solver::preferred_kind;
use crate::solver::{solver_for_needs, SolverError, SolverKind};
use nalgebra::Vector3;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Case names (empty: all).
    pub cases: Vec<String>,
    /// Shorter time spans and budgets (for CI).
    pub quick: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// Largest energy gain of a passive case, as a fraction of the energy scale. IDA at
/// `rtol = 1e-6` keeps the relative state error near 1e-6 per unit time, so a gain of that
/// order would be integration error; the measured gains (docs/stability.md) are exactly 0 at
/// every sample of every passive case. 1e-4 leaves a wide margin while still catching any real
/// instability, which grows the energy by orders of magnitude.
pub const PASSIVE_SLACK: f64 = 1e-4;

/// Tolerance of the cases' IDA runs (`rtol = atol`).
pub const CASE_RTOL: f64 = 1e-6;

/// What a case must do.
#[derive(Clone, Debug, PartialEq)]
pub enum Expect {
    /// Finish; passive energy check.
    FinishPassive,
    /// Finish; `|E(t) - E(0)| <= tol * E_s`.
    FinishConserved(f64),
    /// Finish; the contact does work, so only finiteness is checked.
    FinishForced,
    /// End with one of these typed outcomes: an error kind (`InvalidInput`, `Model`, an IDA
    /// flag, ...) or `StepBudget`.
    Typed(Vec<OutcomeKind>),
}

impl Expect {
    /// Whether an outcome of `kind` (`None`: not a typed outcome) is one this expectation
    /// allows; only [`Expect::Typed`] allows any.
    pub fn allows(&self, kind: Option<&OutcomeKind>) -> bool {
        match self {
            Expect::Typed(kinds) => kind.is_some_and(|k| kinds.contains(k)),
            _ => false,
        }
    }
}

impl std::fmt::Display for Expect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Expect::FinishPassive => write!(
                f,
                "finishes, no NaN, energy never rises by more than {PASSIVE_SLACK:e} E_s"
            ),
            Expect::FinishConserved(t) => write!(f, "finishes, no NaN, |E(t) - E(0)| <= {t:e} E_s"),
            Expect::FinishForced => write!(f, "finishes, no NaN (the contact does work)"),
            Expect::Typed(kinds) => {
                let labels: Vec<_> = kinds.iter().map(OutcomeKind::label).collect();
                write!(f, "stops with a typed outcome: {}", labels.join(" or "))
            }
        }
    }
}

/// A case-specific check of a finished run: `Ok(note)` or `Err(why it failed)`.
pub type Extra = fn(&RunSpec, &Trajectory) -> Result<String, String>;

/// How a case is run.
#[allow(clippy::large_enum_variant)] // built once per case
pub enum Setup {
    /// An integration.
    Run {
        /// What.
        spec: RunSpec,
        /// How.
        method: Method,
        /// A further check.
        extra: Option<Extra>,
    },
    /// A request through the public API; returns `Ok(what happened)` when it was accepted,
    /// `Err((kind, message))` for a typed error.
    Request(Box<dyn FnOnce() -> Result<String, Refusal>>),
    /// The case could not be set up (a typed error from the set-up itself).
    Broken(String),
}

/// A typed error of a [`Setup::Request`]: its kind and message.
pub type Refusal = (OutcomeKind, String);

/// A named case.
pub struct Case {
    /// Name (`--case`).
    pub name: &'static str,
    /// Group: stiff, singular, shape, forcing, request, energy.
    pub group: &'static str,
    /// What is checked, in words.
    pub checked: &'static str,
    /// The expected outcome.
    pub expect: Expect,
    /// Builds the case (`quick`: shorter).
    pub build: fn(bool) -> Setup,
}

/// The result of one case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// Name.
    pub name: String,
    /// Group.
    pub group: String,
    /// What was checked.
    pub checked: String,
    /// Expected outcome.
    pub expected: String,
    /// Observed outcome, in words.
    pub outcome: String,
    /// `finished`, `failed`, `rejected`, `step-budget`, `typed-error`, `accepted`, `panic`, ...
    pub outcome_label: String,
    /// The typed outcome's kind, if any.
    pub kind: Option<OutcomeKind>,
    /// Whether the outcome is the expected one and every check held.
    pub passed: bool,
    /// Results of the checks.
    pub notes: Vec<String>,
    /// IDA's counters (zero for requests).
    pub counters: Counters,
    /// Time reached (s).
    pub t_reached: f64,
    /// Requested end time (s).
    pub duration: f64,
    /// Largest `|E(t) - E(0)|` (J).
    pub max_energy_change: f64,
    /// Largest `E(t) - E(0)` (J).
    pub max_energy_gain: f64,
    /// Energy scale `E_s` (J).
    pub energy_scale: f64,
    /// Whether a NaN was seen in any sample.
    pub nan_seen: bool,
    /// The equations used (`StrandDynamics::name`; empty for requests).
    pub solver: String,
    /// Wall time (s).
    pub wall_s: f64,
}

/// The report.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Quick mode?
    pub quick: bool,
    /// Every case run.
    pub cases: Vec<CaseResult>,
}

/// A run on the equations users get by default: the generated solver when one covers the
/// model (with the contact term, so that a case may add a contact), else the hand-written one.
fn run_spec(
    model: StrandModel,
    q0: Vec<f64>,
    v0: Vec<f64>,
    duration: f64,
    samples: usize,
    budget: i64,
) -> RunSpec {
    let equations = preferred_kind(&model, true);
    RunSpec {
        model,
        q0,
        v0,
        duration,
        samples,
        contact: None,
        equations,
        step_budget: budget,
        per_segment: 4,
    }
}

fn ida() -> Method {
    Method::Ida {
        rtol: CASE_RTOL,
        atol: CASE_RTOL,
        analytic_jacobian: true,
    }
}

/// A run of the tilted hanging strand `model` released straight, for `full` s (`short` s
/// quick).
fn released(model: StrandModel, quick: bool, full: f64, short: f64) -> Setup {
    let dofs = model.dofs();
    let (t, samples) = if quick { (short, 10) } else { (full, 50) };
    Setup::Run {
        spec: run_spec(model, vec![0.0; dofs], vec![0.0; dofs], t, samples, 200_000),
        method: ida(),
        extra: None,
    }
}

/// Rest twist (rad/m) of the twist-relaxation cases.
const TWIST: f64 = 10.0;

/// A vertical straight strand whose rest twist is [`TWIST`], starting untwisted; with
/// `consistent`, its twist rate starts at the value the algebraic twist equation fixes,
/// `v = GJ * TWIST / gamma` (no rotational inertia: `gamma v + GJ (k0 - TWIST) = 0`).
fn twisting(gamma: f64, rho_i: f64, bend: f64, consistent: bool, quick: bool) -> RunSpec {
    let n = 10;
    let mut m = StrandModel::uniform(HairType::H1, 0.1, n);
    m.gamma = gamma;
    m.rho_i = rho_i;
    for q in 0..n {
        m.rest[2 * q] = TWIST;
    }
    let q0: Vec<f64> = (0..2 * n)
        .map(|i| if i % 2 == 1 { bend } else { 0.0 })
        .collect();
    let rate = if consistent && gamma > 0.0 {
        m.gj * TWIST / gamma
    } else {
        0.0
    };
    let v0: Vec<f64> = (0..2 * n)
        .map(|i| if i % 2 == 0 { rate } else { 0.0 })
        .collect();
    let (t, samples) = if quick { (0.01, 10) } else { (0.05, 50) };
    run_spec(m, q0, v0, t, samples, 200_000)
}

/// Twist against the exact relaxation `k0(t) = TWIST (1 - exp(-t GJ / gamma))` of a straight
/// strand without rotational inertia (each twist equation decouples: no mass moves). The
/// bound 1e-4 * TWIST is 100 times the IDA tolerance, in rad/m.
fn twist_relaxation(spec: &RunSpec, run: &Trajectory) -> Result<String, String> {
    let m = &spec.model;
    let mut worst = 0.0f64;
    for (t, y) in run.times.iter().zip(&run.states) {
        let exact = TWIST * (1.0 - (-t * m.gj / m.gamma).exp());
        for q in 0..m.segments() {
            worst = worst.max((y[2 * q] - exact).abs());
        }
    }
    let text = format!(
        "twist vs exact relaxation (time constant {:.2e} s): max error {worst:.2e} rad/m",
        m.gamma / m.gj
    );
    if worst <= 1e-4 * TWIST {
        Ok(text)
    } else {
        Err(text + " > 1e-3 rad/m")
    }
}

/// Tip drift of a strand at equilibrium: below 1e-9 m (a millionth of the hair's diameter)
/// over the whole run, and IDA's steps grow (fewer than 2000 steps for 1e4 s).
fn at_rest(_spec: &RunSpec, run: &Trajectory) -> Result<String, String> {
    let tip0 = run
        .points
        .first()
        .and_then(|p| p.last())
        .copied()
        .unwrap_or_default();
    let drift = run
        .points
        .iter()
        .filter_map(|p| p.last())
        .map(|p| (p - tip0).norm())
        .fold(0.0, f64::max);
    let text = format!(
        "tip drift {drift:.2e} m over {:.0} s in {} steps",
        run.times.last().unwrap_or(&0.0),
        run.counters.steps
    );
    if drift <= 1e-9 && run.counters.steps < 2000 {
        Ok(text)
    } else {
        Err(text + " (expected <= 1e-9 m and < 2000 steps)")
    }
}

fn request(f: impl FnOnce() -> Result<String, Refusal> + 'static) -> Setup {
    Setup::Request(Box::new(f))
}

fn ida_kind(e: &IntegrateError) -> Refusal {
    (OutcomeKind::from(e), e.to_string())
}

fn solver_kind(e: &SolverError) -> Refusal {
    (OutcomeKind::from(e), e.to_string())
}

/// A fresh [`Integrator`] of the tilted strand (N = 4) through the public API.
fn fresh_run(tol: Tolerances) -> Result<Integrator, Refusal> {
    let m = tilted_strand(4);
    let q0 = vec![0.0; m.dofs()];
    let d = solver_for_needs(&m, preferred_kind(&m, true), true).map_err(|e| solver_kind(&e))?;
    Integrator::new(d, &q0, tol).map_err(|e| ida_kind(&e))
}

fn tol() -> Tolerances {
    Tolerances {
        rtol: CASE_RTOL,
        atol: CASE_RTOL,
        analytic_jacobian: true,
    }
}

/// Every case, in report order.
pub fn cases() -> Vec<Case> {
    vec![
        // --- stiff ---
        Case {
            name: "stiff_ei_x1e3",
            group: "stiff",
            checked: "tilted H1 strand (N = 10) with bending stiffness EI x 1e3, released straight",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = tilted_strand(10);
                m.ei *= 1e3;
                released(m, quick, 0.5, 0.01)
            },
        },
        Case {
            name: "stiff_ei_x1e6",
            group: "stiff",
            checked: "as stiff_ei_x1e3 with EI x 1e6 (first mode about 1.2e4 rad/s, highest about 3e6 rad/s); 20 ms (0.5 ms quick)",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = tilted_strand(10);
                m.ei *= 1e6;
                let dofs = m.dofs();
                let (t, samples) = if quick { (5e-4, 5) } else { (2e-2, 50) };
                Setup::Run { spec: run_spec(m, vec![0.0; dofs], vec![0.0; dofs], t, samples, 1_000_000), method: ida(), extra: None }
            },
        },
        Case {
            name: "stiff_rhoa_x1e-3",
            group: "stiff",
            checked: "tilted strand with mass per length rhoA x 1e-3 (frequencies x 32)",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = tilted_strand(10);
                m.rho_a *= 1e-3;
                released(m, quick, 0.5, 0.05)
            },
        },
        Case {
            name: "stiff_damping_x1e5",
            group: "stiff",
            checked: "tilted strand with internal friction gamma = 1e-6 N m^2 s (1e5 x default; creeps, time constant about 130 s)",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = tilted_strand(10);
                m.gamma = 1e-6;
                released(m, quick, 0.5, 0.05)
            },
        },
        Case {
            name: "stiff_n50",
            group: "stiff",
            checked: "tilted strand with N = 50 segments (200 unknowns)",
            expect: Expect::FinishPassive,
            build: |quick| released(tilted_strand(50), quick, 0.1, 0.005),
        },
        // --- singular mass matrix ---
        Case {
            name: "singular_straight_damped",
            group: "singular",
            checked: "perfectly straight vertical strand, no rotational inertia (twist moves no mass: M singular), \
                      internal friction on (index 1); rest twist 10 rad/m, starting untwisted with the consistent twist rate; \
                      twist compared with the exact relaxation",
            expect: Expect::FinishPassive,
            build: |quick| Setup::Run { spec: twisting(1e-11, 0.0, 0.0, true, quick), method: ida(), extra: Some(twist_relaxation) },
        },
        Case {
            name: "singular_straight_rot_inertia",
            group: "singular",
            checked: "as singular_straight_damped with the cross-section's rotational inertia (M regular but twist inertia tiny: stiff)",
            expect: Expect::FinishPassive,
            build: |quick| Setup::Run { spec: twisting(1e-11, HairType::H1.properties().rho_i, 0.0, true, quick), method: ida(), extra: None },
        },
        Case {
            name: "singular_inconsistent_rate",
            group: "singular",
            checked: "as singular_straight_damped but starting with twist rate 0, which violates the algebraic twist equation: \
                      the start replaces the algebraic rates by their consistent values (StrandProblem::consistent_start), \
                      then the twist must follow the exact relaxation",
            expect: Expect::FinishPassive,
            build: |quick| Setup::Run { spec: twisting(1e-11, 0.0, 0.0, false, quick), method: ida(), extra: Some(twist_relaxation) },
        },
        Case {
            name: "singular_index2",
            group: "singular",
            checked: "straight strand, no internal friction and no rotational inertia, twist off its rest value: the twist rows \
                      are the constraint GJ (k0 - k0_rest) = 0 on q alone (index 2, no consistent initial state); must be \
                      refused before integrating, with a message naming the cause",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |quick| Setup::Run { spec: twisting(0.0, 0.0, 0.0, false, quick), method: ida(), extra: None },
        },
        Case {
            name: "singular_index2_inactive",
            group: "singular",
            checked: "straight vertical strand, no internal friction and no rotational inertia, twist at rest: index 2, but \
                      the constraint holds and nothing moves",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut spec = twisting(0.0, 0.0, 0.0, false, quick);
                spec.model.rest = vec![0.0; spec.model.dofs()];
                Setup::Run { spec, method: ida(), extra: None }
            },
        },
        Case {
            name: "near_singular_bend_1e-10",
            group: "singular",
            checked: "as singular_straight_damped with bend 1e-10 rad/m on every segment (twist inertia ~1e-20 of the bend's: \
                      nearly singular); twist compared with the exact relaxation",
            expect: Expect::FinishPassive,
            build: |quick| Setup::Run { spec: twisting(1e-11, 0.0, 1e-10, true, quick), method: ida(), extra: Some(twist_relaxation) },
        },
        // --- extreme shapes ---
        Case {
            name: "shape_curl_500",
            group: "shape",
            checked: "GC3 strand (N = 10) with rest twist 40 and bend 500 rad/m (radius 2 mm; 5 rad per segment), released in its rest shape",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = StrandModel::uniform(HairType::GC3, 0.1, 10);
                m.rest = rest_curvature(RestShape::Curly, 10, Some(40.0), Some(500.0));
                m.gamma = 2e-11;
                let q0 = m.rest.clone();
                let (t, samples) = if quick { (0.05, 10) } else { (0.5, 50) };
                Setup::Run { spec: run_spec(m, q0, vec![0.0; 20], t, samples, 200_000), method: ida(), extra: None }
            },
        },
        Case {
            name: "shape_twist_large",
            group: "shape",
            checked: "GC3 strand (N = 10) with rest twist 2000 and bend 200 rad/m (a tight helix, 20 rad of twist per segment), released in its rest shape",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = StrandModel::uniform(HairType::GC3, 0.1, 10);
                m.rest = rest_curvature(RestShape::Curly, 10, Some(2000.0), Some(200.0));
                m.gamma = 2e-11;
                let q0 = m.rest.clone();
                let (t, samples) = if quick { (0.05, 10) } else { (0.5, 50) };
                Setup::Run { spec: run_spec(m, q0, vec![0.0; 20], t, samples, 200_000), method: ida(), extra: None }
            },
        },
        Case {
            name: "shape_n1",
            group: "shape",
            checked: "tilted strand with a single segment (N = 1)",
            expect: Expect::FinishPassive,
            build: |quick| released(tilted_strand(1), quick, 0.5, 0.05),
        },
        // --- extreme forcing ---
        Case {
            name: "force_contact_12n_step",
            group: "forcing",
            checked: "tilted strand, a 12 N contact force (the omega.3's maximum) at mid-length switched on at t = 1 ms in one step \
                      (restart at the discontinuity), 1 ms more; step budget 5000 (300 quick)",
            expect: Expect::Typed(vec![OutcomeKind::StepBudget]),
            build: |quick| {
                let m = tilted_strand(10);
                let mut spec = run_spec(m, vec![0.0; 20], vec![0.0; 20], 2e-3, 20, if quick { 300 } else { 5000 });
                spec.contact = Some(ContactScript::Step { t_on: 1e-3, s: 0.05, force: Vector3::new(12.0, 0.0, 0.0) });
                Setup::Run { spec, method: ida(), extra: None }
            },
        },
        Case {
            name: "force_gravity_x100",
            group: "forcing",
            checked: "tilted strand under 100 g",
            expect: Expect::FinishPassive,
            build: |quick| {
                let mut m = tilted_strand(10);
                m.gravity *= 100.0;
                released(m, quick, 0.5, 0.01)
            },
        },
        Case {
            name: "force_long_rest_1e4s",
            group: "forcing",
            checked: "tilted strand settled to its static equilibrium (Newton), then integrated for 1e4 s; tip drift and step count",
            expect: Expect::FinishPassive,
            build: |_quick| {
                let m = tilted_strand(10);
                match crate::statics::equilibrium(&m, &[0.0; 20], 10, 1e-14) {
                    Ok(q) => Setup::Run { spec: run_spec(m, q, vec![0.0; 20], 1e4, 100, 200_000), method: ida(), extra: Some(at_rest) },
                    Err(e) => Setup::Broken(format!("statics: {e}")),
                }
            },
        },
        // --- energy ---
        Case {
            name: "energy_conservative",
            group: "energy",
            checked: "tilted strand with rotational inertia, no internal friction and no air drag, at rtol = atol = 1e-8, 0.1 s (5 ms quick): energy is conserved",
            expect: Expect::FinishConserved(1e-5),
            build: |quick| {
                let mut m = tilted_strand(10);
                m.gamma = 0.0;
                m.nu = 0.0;
                m.rho_i = HairType::H1.properties().rho_i;
                let (t, samples) = if quick { (5e-3, 5) } else { (0.1, 50) };
                Setup::Run {
                    spec: run_spec(m, vec![0.0; 20], vec![0.0; 20], t, samples, 200_000),
                    method: Method::Ida { rtol: 1e-8, atol: 1e-8, analytic_jacobian: true },
                    extra: None,
                }
            },
        },
        // --- bad requests (public API) ---
        Case {
            name: "request_zero_span",
            group: "request",
            checked: "Integrator::advance_to(0.0) right after Integrator::new (t = 0)",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| request(|| fresh_run(tol())?.advance_to(0.0).map(|_| "advanced".into()).map_err(|e| ida_kind(&e))),
        },
        Case {
            name: "request_negative_span",
            group: "request",
            checked: "Integrator::advance_to(-1e-4) right after Integrator::new (an end time before the start)",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| {
                request(|| {
                    let mut run = fresh_run(tol())?;
                    let (q, _) = run.advance_to(-1e-4).map_err(|e| ida_kind(&e))?;
                    Ok(format!("accepted: integrated backwards to t = -1e-4 s (tip bend {:.3e} rad/m)", q[q.len() - 1]))
                })
            },
        },
        Case {
            name: "request_backwards_after_advance",
            group: "request",
            checked: "Integrator::advance_to(0.05) after advance_to(0.1)",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| {
                request(|| {
                    let mut run = fresh_run(tol())?;
                    run.advance_to(0.1).map_err(|e| ida_kind(&e))?;
                    run.advance_to(0.05).map(|_| "accepted".into()).map_err(|e| ida_kind(&e))
                })
            },
        },
        Case {
            name: "request_nan_end_time",
            group: "request",
            checked: "Integrator::advance_to(NaN)",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| request(|| fresh_run(tol())?.advance_to(f64::NAN).map(|_| "accepted".into()).map_err(|e| ida_kind(&e))),
        },
        Case {
            name: "request_zero_tolerances",
            group: "request",
            checked: "Integrator::new with rtol = 0 and atol = 0",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| request(|| fresh_run(Tolerances { rtol: 0.0, atol: 0.0, analytic_jacobian: true }).map(|_| "accepted".into())),
        },
        Case {
            name: "request_negative_tolerance",
            group: "request",
            checked: "Integrator::new with rtol = -1e-6",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| request(|| fresh_run(Tolerances { rtol: -1e-6, atol: 1e-6, analytic_jacobian: true }).map(|_| "accepted".into())),
        },
        Case {
            name: "request_nan_initial_state",
            group: "request",
            checked: "Integrator::new with a NaN curvature in q0, and Integrator::start with a NaN rate in v0",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| {
                request(|| {
                    let m = tilted_strand(4);
                    let mut q0 = vec![0.0; m.dofs()];
                    q0[3] = f64::NAN;
                    let d = || solver_for_needs(&m, preferred_kind(&m, false), false).map_err(|e| solver_kind(&e));
                    let first = Integrator::new(d()?, &q0, tol()).map(|_| ()).map_err(|e| ida_kind(&e));
                    let mut v0 = vec![0.0; m.dofs()];
                    v0[0] = f64::NAN;
                    let second = Integrator::start(d()?, NoLoad, 0.0, &vec![0.0; m.dofs()], &v0, &Settings::with_tolerances(tol())).map(|_| ()).map_err(|e| ida_kind(&e));
                    match (first, second) {
                        (Err(a), Err(b)) => Err((OutcomeKind::agreed(a.0, b.0), format!("{}; {}", a.1, b.1))),
                        _ => Ok("accepted a NaN initial state".into()),
                    }
                })
            },
        },
        Case {
            name: "request_wrong_length",
            group: "request",
            checked: "Integrator::new with q0 of the wrong length",
            expect: Expect::Typed(vec![OutcomeKind::InvalidInput]),
            build: |_| {
                request(|| {
                    let m = tilted_strand(4);
                    let d = solver_for_needs(&m, preferred_kind(&m, false), false).map_err(|e| solver_kind(&e))?;
                    Integrator::new(d, &[0.0; 3], tol()).map(|_| "accepted".into()).map_err(|e| ida_kind(&e))
                })
            },
        },
        Case {
            name: "request_nan_parameter",
            group: "request",
            checked: "a solver (generated and hand-written) for a model with EI = NaN",
            expect: Expect::Typed(vec![OutcomeKind::Model]),
            build: |_| {
                request(|| {
                    let mut m = tilted_strand(4);
                    m.ei = f64::NAN;
                    // Both implementations must refuse it with the model's typed error.
                    let generated = solver_for_needs(&m, SolverKind::Generated, false).map(|_| ()).map_err(|e| solver_kind(&e));
                    let handwritten = solver_for_needs(&m, SolverKind::Handwritten, false).map(|_| ()).map_err(|e| solver_kind(&e));
                    match (generated, handwritten) {
                        (Err(g), Err(h)) => Err((OutcomeKind::agreed(g.0, h.0), format!("generated: {}; handwritten: {}", g.1, h.1))),
                        _ => Ok("accepted a NaN stiffness".into()),
                    }
                })
            },
        },
        Case {
            name: "request_nan_contact_force",
            group: "request",
            checked: "a NaN contact force set on a running Integrator, then advance_to(0.01)",
            expect: Expect::Typed(
                [IdaFlag::ErrFail, IdaFlag::ConvFail, IdaFlag::RepResErr, IdaFlag::ResFail, IdaFlag::LsetupFail, IdaFlag::FirstResFail]
                    .map(OutcomeKind::Ida)
                    .into(),
            ),
            build: |_| {
                request(|| {
                    let mut run = fresh_run(tol())?;
                    run.dynamics()
                        .set_contact(Some(PointForce { s: 0.05, force: Vector3::new(f64::NAN, 0.0, 0.0) }))
                        .map_err(|e| (OutcomeKind::ContactUnsupported, e.to_string()))?;
                    let (q, _) = run.advance_to(0.01).map_err(|e| ida_kind(&e))?;
                    if q.iter().any(|x| !x.is_finite()) {
                        Err((OutcomeKind::NonFinite, "advance_to returned NaN without an error".into()))
                    } else {
                        Ok("accepted".into())
                    }
                })
            },
        },
    ]
}

/// The names of every case.
pub fn case_names() -> Vec<&'static str> {
    cases().iter().map(|c| c.name).collect()
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Energy scale `E_s` (J) of a run, see the module documentation.
pub fn energy_scale(model: &StrandModel, run: &Trajectory) -> f64 {
    let dynamic = run
        .energies
        .iter()
        .map(|e| e.kinetic + e.elastic)
        .fold(0.0, f64::max);
    // Never zero (a strand without gravity that does not move): the ratios stay finite.
    (dynamic + model.rho_a * model.gravity.norm() * model.length().powi(2)).max(f64::MIN_POSITIVE)
}

fn typed_kind(o: &Outcome) -> Option<OutcomeKind> {
    match o {
        Outcome::Rejected { kind, .. } | Outcome::Failed { kind, .. } => Some(kind.clone()),
        Outcome::StepBudget { .. } => Some(OutcomeKind::StepBudget),
        _ => None,
    }
}

/// Runs one case (panics are caught and reported).
pub fn run_case(case: &Case, quick: bool) -> CaseResult {
    let mut r = CaseResult {
        name: case.name.into(),
        group: case.group.into(),
        checked: case.checked.into(),
        expected: case.expect.to_string(),
        outcome: String::new(),
        outcome_label: String::new(),
        kind: None,
        passed: false,
        notes: Vec::new(),
        counters: Counters::default(),
        t_reached: 0.0,
        duration: 0.0,
        max_energy_change: 0.0,
        max_energy_gain: 0.0,
        energy_scale: 0.0,
        nan_seen: false,
        solver: String::new(),
        wall_s: 0.0,
    };
    let start = std::time::Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| match (case.build)(quick) {
        Setup::Run {
            spec,
            method,
            extra,
        } => {
            let run = integrate(&spec, method);
            let note = (run.outcome.finished())
                .then(|| extra.map(|f| f(&spec, &run)))
                .flatten();
            Ok((Some((spec, run)), note, None))
        }
        Setup::Request(f) => Ok((None, None, Some(f()))),
        Setup::Broken(why) => Err(why),
    }));
    r.wall_s = start.elapsed().as_secs_f64();
    match result {
        Err(p) => {
            r.outcome = format!("PANIC: {}", panic_text(p));
            r.outcome_label = "panic".into();
        }
        Ok(Err(why)) => {
            r.outcome = format!("set-up failed: {why}");
            r.outcome_label = "setup-failed".into();
        }
        Ok(Ok((Some((spec, run)), note, _))) => {
            r.duration = spec.duration;
            r.t_reached = run.times.last().copied().unwrap_or(0.0);
            r.counters = run.counters;
            r.solver = run.solver.clone();
            r.max_energy_change = run.max_energy_change();
            r.max_energy_gain = run.max_energy_gain();
            r.energy_scale = energy_scale(&spec.model, &run);
            r.nan_seen = run.any_non_finite() || matches!(run.outcome, Outcome::NonFinite { .. });
            r.outcome = run.outcome.to_string();
            r.outcome_label = run.outcome.label().into();
            r.kind = typed_kind(&run.outcome);
            let mut ok = !r.nan_seen;
            match &case.expect {
                Expect::FinishPassive | Expect::FinishConserved(_) | Expect::FinishForced => {
                    ok &= run.outcome.finished();
                    let rel_gain = r.max_energy_gain / r.energy_scale;
                    let rel_change = r.max_energy_change / r.energy_scale;
                    match case.expect {
                        Expect::FinishPassive => {
                            r.notes.push(format!(
                                "largest energy gain {rel_gain:.2e} E_s (bound {PASSIVE_SLACK:e})"
                            ));
                            ok &= rel_gain <= PASSIVE_SLACK;
                        }
                        Expect::FinishConserved(t) => {
                            r.notes.push(format!(
                                "largest energy change {rel_change:.2e} E_s (bound {t:e})"
                            ));
                            ok &= rel_change <= t;
                        }
                        _ => {}
                    }
                }
                Expect::Typed(_) => ok &= case.expect.allows(r.kind.as_ref()),
            }
            match note {
                Some(Ok(n)) => r.notes.push(n),
                Some(Err(n)) => {
                    r.notes.push(format!("FAILED: {n}"));
                    ok = false;
                }
                None => {}
            }
            r.passed = ok;
        }
        Ok(Ok((None, _, Some(outcome)))) => {
            match outcome {
                Ok(what) => {
                    r.outcome = what;
                    r.outcome_label = "accepted".into();
                }
                Err((kind, message)) => {
                    r.outcome = format!("typed error {kind}: {message}");
                    r.outcome_label = "typed-error".into();
                    r.kind = Some(kind);
                }
            }
            r.passed = match &case.expect {
                Expect::Typed(_) => case.expect.allows(r.kind.as_ref()),
                _ => r.outcome_label == "accepted",
            };
        }
        Ok(Ok((None, _, None))) => {
            r.outcome = "nothing was run".into();
            r.outcome_label = "setup-failed".into();
        }
    }
    r
}

/// Runs the case called `name` (None if there is no such case).
pub fn run_named(name: &str, quick: bool) -> Option<CaseResult> {
    cases()
        .iter()
        .find(|c| c.name == name)
        .map(|c| run_case(c, quick))
}

/// Runs the suite.
pub fn stability(config: &Config) -> Result<Report, ReportError> {
    let all = cases();
    let names = case_names();
    for n in &config.cases {
        if !names.contains(&n.as_str()) {
            return Err(ReportError::UnknownCase(n.clone(), names.join(", ")));
        }
    }
    let chosen: Vec<&Case> = all
        .iter()
        .filter(|c| config.cases.is_empty() || config.cases.iter().any(|n| n == c.name))
        .collect();
    let bar = progress_bar(chosen.len() as u64, config.progress);
    let mut report = Report {
        quick: config.quick,
        cases: Vec::new(),
    };
    for case in chosen {
        bar.set_message(case.name);
        report.cases.push(run_case(case, config.quick));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(report)
}

impl Report {
    /// The result of case `name`.
    pub fn case(&self, name: &str) -> Option<&CaseResult> {
        self.cases.iter().find(|c| c.name == name)
    }

    /// The table (CSV columns; the Markdown shows a subset).
    pub fn table(&self, markdown: bool) -> Table {
        let mut t = if markdown {
            Table::new(&[
                "case",
                "result",
                "outcome",
                "equations",
                "steps",
                "res evals",
                "Jac evals",
                "err test fails",
                "conv fails",
                "t reached (s)",
                "max abs(dE) (J)",
                "max dE / E_s",
                "NaN",
                "wall (ms)",
                "checks",
            ])
        } else {
            Table::new(&[
                "case",
                "group",
                "passed",
                "outcome_label",
                "kind",
                "outcome",
                "expected",
                "checked",
                "equations",
                "steps",
                "residual_evals",
                "jacobian_evals",
                "linear_setups",
                "error_test_fails",
                "nonlinear_conv_fails",
                "t_reached_s",
                "duration_s",
                "max_energy_change_J",
                "max_energy_gain_J",
                "energy_scale_J",
                "nan_seen",
                "wall_s",
                "notes",
            ])
        };
        for c in &self.cases {
            let k = &c.counters;
            let rel = (c.energy_scale > 0.0).then(|| c.max_energy_change / c.energy_scale);
            if markdown {
                t.push(vec![
                    format!("`{}`", c.name),
                    if c.passed {
                        "pass".into()
                    } else {
                        "**FAIL**".into()
                    },
                    c.outcome.clone(),
                    if c.solver.is_empty() {
                        "-".into()
                    } else {
                        c.solver.clone()
                    },
                    k.steps.to_string(),
                    k.residual_evals.to_string(),
                    k.jacobian_evals.to_string(),
                    k.error_test_fails.to_string(),
                    k.nonlinear_conv_fails.to_string(),
                    if c.duration > 0.0 {
                        format!("{:.3e} / {:.3e}", c.t_reached, c.duration)
                    } else {
                        "-".into()
                    },
                    if c.energy_scale > 0.0 {
                        sci(Some(c.max_energy_change))
                    } else {
                        "-".into()
                    },
                    sci(rel),
                    if c.nan_seen {
                        "yes".into()
                    } else {
                        "no".into()
                    },
                    ms(c.wall_s),
                    c.notes.join("; "),
                ]);
            } else {
                t.push(vec![
                    c.name.clone(),
                    c.group.clone(),
                    c.passed.to_string(),
                    c.outcome_label.clone(),
                    c.kind.as_ref().map(ToString::to_string).unwrap_or_default(),
                    c.outcome.clone(),
                    c.expected.clone(),
                    c.checked.clone(),
                    c.solver.clone(),
                    k.steps.to_string(),
                    k.residual_evals.to_string(),
                    k.jacobian_evals.to_string(),
                    k.linear_setups.to_string(),
                    k.error_test_fails.to_string(),
                    k.nonlinear_conv_fails.to_string(),
                    format!("{:e}", c.t_reached),
                    format!("{:e}", c.duration),
                    format!("{:e}", c.max_energy_change),
                    format!("{:e}", c.max_energy_gain),
                    format!("{:e}", c.energy_scale),
                    c.nan_seen.to_string(),
                    format!("{:e}", c.wall_s),
                    c.notes.join("; "),
                ]);
            }
        }
        t
    }

    /// The Markdown report.
    pub fn markdown(&self, command: &str) -> String {
        let passed = self.cases.iter().filter(|c| c.passed).count();
        let mut md = String::from("# Stability report\n\n");
        md += &format!(
            "Produced by `{command}`{}.\n\n",
            if self.quick { " (quick mode)" } else { "" }
        );
        md += &format!(
            "{passed} of {} cases met their expected outcome.\n\n",
            self.cases.len()
        );
        md += &format!(
            "IDA runs: the generated equations where a generated solver covers the model (else the hand-written ones; the `equations` column says which), analytic Jacobian, rtol = atol = {CASE_RTOL:e} unless the case says otherwise. \
             `E_s` = largest (kinetic + elastic) energy seen + rhoA |g| L^2. dE = E(t) - E(0) over the samples.\n\n"
        );
        md += "## Cases\n\n";
        let mut t = Table::new(&["case", "group", "what is checked", "expected"]);
        for c in &self.cases {
            t.push(vec![
                format!("`{}`", c.name),
                c.group.clone(),
                c.checked.clone(),
                c.expected.clone(),
            ]);
        }
        md += &t.markdown();
        md += "\n## Results\n\n";
        md += &self.table(true).markdown();
        md
    }

    /// Writes `stability.md` and `stability.csv` into `dir`.
    pub fn write(&self, dir: &Path, command: &str) -> Result<Vec<PathBuf>, ReportError> {
        create_dir(dir)?;
        let csv = dir.join("stability.csv");
        write_file(&csv, &self.table(false).csv())?;
        let md = dir.join("stability.md");
        write_file(&md, &self.markdown(command))?;
        Ok(vec![csv, md])
    }
}
