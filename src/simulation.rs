//! Integrating strands with IDA: start from consistent values, advance, observe.

use crate::dynamics::{energy, Energy, StrandDynamics, StrandProblem};
use crate::ida::{Ida, IdaError, IdaOptions, IdaStats, Tolerance};
use nalgebra::Vector3;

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
        Tolerances { rtol: 1e-6, atol: 1e-8, analytic_jacobian: true }
    }
}

/// One strand being integrated.
pub struct StrandRun {
    ida: Ida<StrandProblem>,
    dofs: usize,
}

impl StrandRun {
    /// Starts at `t = 0` from curvatures `q0` at rest (but for the rates the algebraic rows
    /// fix where the mass matrix is singular, see [`from_state`](Self::from_state)), with
    /// consistent `v'(0)`.
    pub fn new(dynamics: Box<dyn StrandDynamics>, q0: &[f64], tol: Tolerances) -> Result<Self, IdaError> {
        let dofs = dynamics.model().dofs();
        if q0.len() != dofs {
            return Err(IdaError::InvalidInput(format!("q0 has {} entries, the strand has {dofs}", q0.len())));
        }
        Self::from_state(dynamics, q0, &vec![0.0; dofs], tol)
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
            return Err(IdaError::InvalidInput("initial state has a non-finite entry".into()));
        }
        let (y, yp) = problem.consistent_start(&y).map_err(|e| IdaError::InvalidInput(e.to_string()))?;
        let opts = IdaOptions {
            rtol: tol.rtol,
            atol: Tolerance::Scalar(tol.atol),
            max_steps: Some(1_000_000),
            use_analytic_jacobian: tol.analytic_jacobian,
            ..IdaOptions::default()
        };
        Ok(StrandRun { ida: Ida::new(problem, 0.0, &y, &yp, &opts)?, dofs })
    }

    /// Advances to `t` (s), which must lie after the current time, and returns `(q, v)` there
    /// (IDA's interpolation).
    pub fn advance(&mut self, t: f64) -> Result<(&[f64], &[f64]), IdaError> {
        let dofs = self.dofs;
        let now = self.ida.state().t;
        // IDA would integrate backwards (unstable for a damped strand) or stop at once.
        if t.is_nan() || t <= now {
            return Err(IdaError::InvalidInput(format!("end time t = {t} s must be after the current time {now} s")));
        }
        let state = self.ida.solve_to(t)?;
        Ok(state.y.split_at(dofs))
    }

    /// The current `(q, v)`.
    pub fn state(&self) -> (&[f64], &[f64]) {
        self.ida.state().y.split_at(self.dofs)
    }

    /// IDA's counters.
    pub fn stats(&self) -> IdaStats {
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
