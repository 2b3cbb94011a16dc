//! What the integrator hands back: the state at an output time and run statistics.

/// The solution at time `t`, borrowed from the integrator's output buffers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<'a> {
    /// Time the values refer to (units of the problem's `t`).
    pub t: f64,
    /// `y(t)`, length `n`.
    pub y: &'a [f64],
    /// `y'(t)`, length `n`.
    pub yp: &'a [f64],
}

/// Cumulative counters since [`Ida::new`](super::Ida::new) or the last
/// [`Ida::reinit`](super::Ida::reinit), read from IDA's optional outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct IdaStats {
    /// Internal steps taken (`IDAGetNumSteps`).
    pub steps: i64,
    /// Residual evaluations by the integrator and nonlinear solver (`IDAGetNumResEvals`),
    /// not counting the difference-quotient Jacobian.
    pub residual_evals: i64,
    /// Residual evaluations spent on difference-quotient Jacobians (`IDAGetNumLinResEvals`);
    /// zero with an analytic Jacobian.
    pub jacobian_residual_evals: i64,
    /// Jacobian evaluations, analytic or difference quotient (`IDAGetNumJacEvals`).
    pub jacobian_evals: i64,
    /// Linear solver setups, i.e. LU factorisations (`IDAGetNumLinSolvSetups`).
    pub linear_setups: i64,
    /// Local error test failures (`IDAGetNumErrTestFails`).
    pub error_test_fails: i64,
    /// Nonlinear (Newton) iterations (`IDAGetNumNonlinSolvIters`).
    pub nonlinear_iters: i64,
    /// Nonlinear solver convergence failures (`IDAGetNumNonlinSolvConvFails`).
    pub nonlinear_conv_fails: i64,
    /// Size of the last successful step (`IDAGetLastStep`, units of `t`; 0 before any step).
    pub last_step: f64,
    /// Step size IDA will try next (`IDAGetCurrentStep`, units of `t`).
    pub current_step: f64,
    /// BDF order of the last successful step (`IDAGetLastOrder`).
    pub last_order: i32,
    /// IDA's internal time `t_n` (`IDAGetCurrentTime`); may lie beyond the last output time.
    pub current_time: f64,
}

impl IdaStats {
    /// All residual evaluations: `residual_evals + jacobian_residual_evals`.
    pub fn total_residual_evals(&self) -> i64 {
        self.residual_evals + self.jacobian_residual_evals
    }
}
