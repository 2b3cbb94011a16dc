//! Integrating one strand problem: the equations and a time-dependent load, under a method.
//!
//! The problem is [`StrandProblem<L>`](crate::dynamics::StrandProblem): any
//! [`StrandDynamics`](crate::dynamics::StrandDynamics) and a [`Load`](crate::dynamics::Load)
//! (none, a scripted force, the tool coupling, contacts). The methods are
//! - [`Integrator`]: SUNDIALS IDA (variable-order BDF). It owns the consistent start, the step
//!   budgets, the stops and restarts at the load's jumps, the interrupt and the counters;
//!   `hairhandle simulate`, both reports and the haptic coupling are configurations of it;
//! - [`FixedStep`]: the fixed-step schemes of real-time hair simulators (symplectic Euler,
//!   linearly implicit Euler), for the work-precision comparison.
//!
//! Units: time s, curvatures rad/m, rates rad/(m s).

mod fixed;
mod ida_method;

pub use fixed::{FixedStep, FixedStepError, Scheme};
pub use ida_method::Integrator;

use crate::dynamics::{ContactUnsupported, StartError};
use crate::ida::{IdaError, IdaStats};

/// Integrator tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance on curvatures (rad/m) and their rates (rad/(m s)).
    pub atol: f64,
    /// Use the solver's analytic Jacobian (else IDA's difference quotients).
    pub analytic_jacobian: bool,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-6,
            atol: 1e-8,
            analytic_jacobian: true,
        }
    }
}

/// IDA steps allowed per [`Integrator::advance_to`] unless [`Settings`] say otherwise.
pub const DEFAULT_STEP_BUDGET: i64 = 1_000_000;

/// How an [`Integrator`] runs: tolerances, budgets and the run's end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Tolerances.
    pub tol: Tolerances,
    /// IDA steps allowed per [`Integrator::advance_to`] (one output interval), `>= 1`.
    pub steps_per_advance: i64,
    /// IDA steps allowed over the whole run, restarts included (`>= 1`); `None`: no limit.
    pub total_steps: Option<i64>,
    /// The time the run is heading for (s), if known. IDA sizes its first step, at the start
    /// and after each restart, from the distance to where it is asked to go: this time (or the
    /// load's next jump before it) instead of the next output time.
    pub horizon: Option<f64>,
    /// Absolute tolerance on the rates `v` (rad/(m s)) where it differs from `tol.atol`;
    /// `None`: `tol.atol` on every component.
    pub rate_atol: Option<f64>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol: Tolerances::default(),
            steps_per_advance: DEFAULT_STEP_BUDGET,
            total_steps: None,
            horizon: None,
            rate_atol: None,
        }
    }
}

impl Settings {
    /// The defaults with tolerances `tol`.
    pub fn with_tolerances(tol: Tolerances) -> Self {
        Settings {
            tol,
            ..Settings::default()
        }
    }
}

/// Work counters of a run: IDA's, summed over restarts, or a fixed-step scheme's own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Steps.
    pub steps: i64,
    /// Residual evaluations (for fixed-step schemes: force or residual evaluations).
    pub residual_evals: i64,
    /// Residual evaluations spent on difference-quotient Jacobians.
    pub jacobian_residual_evals: i64,
    /// Jacobian evaluations (for symplectic Euler: mass-matrix evaluations).
    pub jacobian_evals: i64,
    /// Matrix factorisations (LU or eigen-decompositions).
    pub linear_setups: i64,
    /// Local error test failures.
    pub error_test_fails: i64,
    /// Nonlinear iterations.
    pub nonlinear_iters: i64,
    /// Nonlinear convergence failures.
    pub nonlinear_conv_fails: i64,
}

impl Counters {
    /// `self` plus IDA's counters `s`.
    fn plus(mut self, s: &IdaStats) -> Self {
        self.steps += s.steps;
        self.residual_evals += s.residual_evals;
        self.jacobian_residual_evals += s.jacobian_residual_evals;
        self.jacobian_evals += s.jacobian_evals;
        self.linear_setups += s.linear_setups;
        self.error_test_fails += s.error_test_fails;
        self.nonlinear_iters += s.nonlinear_iters;
        self.nonlinear_conv_fails += s.nonlinear_conv_fails;
        self
    }
}

/// Which budget a run spent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BudgetScope {
    /// [`Settings::steps_per_advance`].
    PerAdvance,
    /// [`Settings::total_steps`].
    Run,
}

impl std::fmt::Display for BudgetScope {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BudgetScope::PerAdvance => "per output interval",
            BudgetScope::Run => "for the run",
        })
    }
}

/// `y = (q, v)` for a strand of `dofs` coordinates, or why it cannot be a start.
fn initial_state(dofs: usize, q: &[f64], v: &[f64]) -> Result<Vec<f64>, IntegrateError> {
    if q.len() != dofs || v.len() != dofs {
        return Err(IntegrateError::InvalidInput(format!(
            "state has {} + {} entries, the strand has {dofs} coordinates",
            q.len(),
            v.len()
        )));
    }
    let y: Vec<f64> = q.iter().chain(v).copied().collect();
    if y.iter().any(|x| !x.is_finite()) {
        return Err(IntegrateError::InvalidInput(
            "initial state has a non-finite entry".into(),
        ));
    }
    Ok(y)
}

/// Why a strand could not be started or advanced.
#[derive(Debug, thiserror::Error)]
pub enum IntegrateError {
    /// A request that cannot be meant: wrong lengths, a non-finite value, a time that is not
    /// after the current one, a budget below 1.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The load needs a contact term the equations were generated without.
    #[error(transparent)]
    Contact(#[from] ContactUnsupported),
    /// No consistent state exists at a start or a restart.
    #[error(transparent)]
    Start(StartError),
    /// The run spent a step budget before reaching `target`.
    #[error("step budget of {budget} IDA steps {scope} spent at t = {reached:e} s, before the frame at t = {target} s (the strand is stiffer than the budget allows)")]
    StepBudget {
        /// Steps allowed.
        budget: i64,
        /// Which budget.
        scope: BudgetScope,
        /// Steps taken in that scope.
        steps: i64,
        /// The time asked for (s).
        target: f64,
        /// IDA's time when the budget ran out (s).
        reached: f64,
    },
    /// The interrupt flag ([`Integrator::set_interrupt`]) was set during the call.
    #[error("interrupted at t = {reached:e} s, before the frame at t = {target} s")]
    Interrupted {
        /// The time asked for (s).
        target: f64,
        /// IDA's time when it stopped (s).
        reached: f64,
    },
    /// IDA failed (a typed SUNDIALS flag), or refused an input.
    #[error(transparent)]
    Ida(#[from] IdaError),
}

impl From<StartError> for IntegrateError {
    /// A start refused for the load's contact term is [`IntegrateError::Contact`].
    fn from(e: StartError) -> Self {
        match e {
            StartError::Contact(c) => IntegrateError::Contact(c),
            other => IntegrateError::Start(other),
        }
    }
}
