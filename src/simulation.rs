//! Integrating strands with IDA: start from consistent values, advance, observe.

use crate::dynamics::{energy, Energy, StrandDynamics, StrandProblem};
use crate::ida::{Ida, IdaError, IdaFlag, IdaOptions, IdaStats, Tolerance};
use nalgebra::Vector3;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Integrator settings for a strand.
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

/// IDA steps allowed per [`StrandRun::advance`] unless [`StrandRun::with_step_budget`] sets
/// another budget.
pub const DEFAULT_STEP_BUDGET: i64 = 1_000_000;

/// Why [`StrandRun::advance_frame`] did not reach its time.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// IDA spent the step budget before reaching `target`.
    #[error("step budget of {budget} IDA steps per output interval spent at t = {reached:e} s, before the frame at t = {target} s (the strand is stiffer than the budget allows)")]
    StepBudget {
        /// Steps allowed per output interval.
        budget: i64,
        /// The frame time asked for (s).
        target: f64,
        /// IDA's time when the budget ran out (s).
        reached: f64,
    },
    /// The stop flag of [`StrandRun::set_interrupt`] was set during the call.
    #[error("interrupted at t = {reached:e} s, before the frame at t = {target} s")]
    Interrupted {
        /// The frame time asked for (s).
        target: f64,
        /// IDA's time when it stopped (s).
        reached: f64,
    },
    /// Any other failure.
    #[error(transparent)]
    Ida(#[from] IdaError),
}

/// One strand being integrated.
pub struct StrandRun {
    ida: Ida<StrandProblem>,
    dofs: usize,
    step_budget: i64,
}

impl StrandRun {
    /// Starts at `t = 0` from curvatures `q0` at rest (but for the rates the algebraic rows
    /// fix where the mass matrix is singular, see [`from_state`](Self::from_state)), with
    /// consistent `v'(0)`.
    pub fn new(
        dynamics: Box<dyn StrandDynamics>,
        q0: &[f64],
        tol: Tolerances,
    ) -> Result<Self, IdaError> {
        Self::with_step_budget(dynamics, q0, tol, DEFAULT_STEP_BUDGET)
    }

    /// [`new`](Self::new) with at most `steps` IDA steps per [`advance`](Self::advance)
    /// (`steps >= 1`), so that no output interval can take without end.
    pub fn with_step_budget(
        dynamics: Box<dyn StrandDynamics>,
        q0: &[f64],
        tol: Tolerances,
        steps: i64,
    ) -> Result<Self, IdaError> {
        let dofs = dynamics.model().dofs();
        if q0.len() != dofs {
            return Err(IdaError::InvalidInput(format!(
                "q0 has {} entries, the strand has {dofs}",
                q0.len()
            )));
        }
        if steps < 1 {
            return Err(IdaError::InvalidInput(format!(
                "step budget {steps} must be at least 1"
            )));
        }
        Self::start(dynamics, q0, &vec![0.0; dofs], tol, steps)
    }

    /// Starts at `t = 0` from `(q0, v0)`. Where the mass matrix is singular, the components
    /// of `v0` fixed by the algebraic rows are replaced by their consistent values
    /// ([`StrandProblem::consistent_start`]); a start without one is an
    /// [`IdaError::InvalidInput`] that says why.
    pub fn from_state(
        dynamics: Box<dyn StrandDynamics>,
        q0: &[f64],
        v0: &[f64],
        tol: Tolerances,
    ) -> Result<Self, IdaError> {
        Self::start(dynamics, q0, v0, tol, DEFAULT_STEP_BUDGET)
    }

    fn start(
        dynamics: Box<dyn StrandDynamics>,
        q0: &[f64],
        v0: &[f64],
        tol: Tolerances,
        step_budget: i64,
    ) -> Result<Self, IdaError> {
        let dofs = dynamics.model().dofs();
        if q0.len() != dofs || v0.len() != dofs {
            return Err(IdaError::InvalidInput(format!(
                "state has {} + {} entries, the strand has {dofs} coordinates",
                q0.len(),
                v0.len()
            )));
        }
        let mut problem = StrandProblem::new(dynamics);
        let y: Vec<f64> = q0.iter().chain(v0).copied().collect();
        if y.iter().any(|x| !x.is_finite()) {
            return Err(IdaError::InvalidInput(
                "initial state has a non-finite entry".into(),
            ));
        }
        let (y, yp) = problem
            .consistent_start(0.0, &y)
            .map_err(|e| IdaError::InvalidInput(e.to_string()))?;
        let opts = IdaOptions {
            rtol: tol.rtol,
            atol: Tolerance::Scalar(tol.atol),
            max_steps: Some(step_budget),
            use_analytic_jacobian: tol.analytic_jacobian,
            ..IdaOptions::default()
        };
        Ok(StrandRun {
            ida: Ida::new(problem, 0.0, &y, &yp, &opts)?,
            dofs,
            step_budget,
        })
    }

    /// Advances to `t` (s), which must lie after the current time, and returns `(q, v)` there
    /// (IDA's interpolation).
    pub fn advance(&mut self, t: f64) -> Result<(&[f64], &[f64]), IdaError> {
        let dofs = self.dofs;
        let now = self.ida.state().t;
        // IDA would integrate backwards (unstable for a damped strand) or stop at once.
        if t.is_nan() || t <= now {
            return Err(IdaError::InvalidInput(format!(
                "end time t = {t} s must be after the current time {now} s"
            )));
        }
        let state = self.ida.solve_to(t)?;
        Ok(state.y.split_at(dofs))
    }

    /// [`advance`](Self::advance) to an output time, telling a spent step budget
    /// ([`FrameError::StepBudget`]) from other failures.
    pub fn advance_frame(&mut self, t: f64) -> Result<(), FrameError> {
        let budget = self.step_budget;
        let result = self.advance(t).map(|_| ());
        match result {
            Ok(()) => Ok(()),
            Err(IdaError::Solver { t: reached, .. }) if self.ida.problem().stopped() => {
                Err(FrameError::Interrupted { target: t, reached })
            }
            Err(IdaError::Solver {
                flag: IdaFlag::TooMuchWork,
                t: reached,
                ..
            }) => Err(FrameError::StepBudget {
                budget,
                target: t,
                reached,
            }),
            Err(e) => Err(e.into()),
        }
    }

    /// Once `stop` is set, the next residual evaluation fails and
    /// [`advance_frame`](Self::advance_frame) returns [`FrameError::Interrupted`]; the
    /// numbers of an uninterrupted run are unchanged.
    pub fn set_interrupt(&mut self, stop: Arc<AtomicBool>) {
        self.ida.problem_mut().set_stop(stop);
    }

    /// The current `(q, v)`.
    pub fn state(&self) -> (&[f64], &[f64]) {
        self.ida.state().y.split_at(self.dofs)
    }

    /// IDA's counters, or the error of a getter that could not read one.
    pub fn stats(&self) -> Result<IdaStats, IdaError> {
        self.ida.stats()
    }

    /// The equations (to set a contact force, or read the model).
    pub fn dynamics(&mut self) -> &mut dyn StrandDynamics {
        self.ida.problem_mut().dynamics.as_mut()
    }

    /// Energies of the current state.
    pub fn energy(&self) -> Energy {
        let (q, v) = self.state();
        energy(self.ida.problem().dynamics.model(), q, v)
    }

    /// Centreline at `per_segment` points per segment plus the tip (m), from the solver's
    /// own kinematics.
    pub fn centreline(&mut self, per_segment: usize) -> Vec<Vector3<f64>> {
        let q = self.state().0.to_vec();
        self.ida.problem_mut().dynamics.centreline(&q, per_segment)
    }
}
