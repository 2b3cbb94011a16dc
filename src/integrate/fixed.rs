//! Fixed-step methods on the same strand problem: the schemes of real-time hair simulators,
//! for comparison with IDA (work-precision report). No error control: the step is the user's.

use super::{initial_state, Counters, IntegrateError};
use crate::dynamics::{ContactUnsupported, Load, StrandDynamics, StrandProblem};
use crate::ida::DaeProblem;
use nalgebra::{DMatrix, DVector};

/// A fixed-step scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// Semi-implicit (symplectic) Euler: `v += h M(q)^+ (f(q, v) + Q(t))`, then `q += h v`,
    /// with `M^+` the pseudo-inverse of [`StrandProblem::consistent_yp`]; the scheme of most
    /// real-time hair simulators.
    SymplecticEuler,
    /// Linearly implicit Euler: one Newton iteration of backward Euler on the DAE,
    /// `y_{n+1} = y_n + h y'`, `F(t + h, y_n + h y', y') = 0`, from the previous `y'`, with
    /// the exact iteration matrix (Baraff-Witkin style; stable, heavily damped).
    LinearlyImplicitEuler,
}

/// Why a fixed step could not be taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FixedStepError {
    /// The implicit scheme's iteration matrix is singular.
    #[error("singular iteration matrix")]
    Singular,
    /// The equations refused the load (a solver without the contact term).
    #[error(transparent)]
    Load(#[from] ContactUnsupported),
}

/// One strand problem stepped by a fixed-step [`Scheme`] with step `h` (s).
pub struct FixedStep<L: Load> {
    problem: StrandProblem<L>,
    scheme: Scheme,
    solver: String,
    h: f64,
    /// Steps taken; the time is `t0 + steps h` (not a running sum, which would drift).
    steps: u64,
    t0: f64,
    y: Vec<f64>,
    yp: Vec<f64>,
    jac: DMatrix<f64>,
    res: Vec<f64>,
    counters: Counters,
}

impl<L: Load> FixedStep<L> {
    /// Starts at `t0` from `(q, v)` with `y'` from [`StrandProblem::consistent_yp`] (the rates
    /// are kept as given: a fixed-step scheme has no consistent start of its own).
    pub fn start(
        dynamics: Box<dyn StrandDynamics>,
        load: L,
        t0: f64,
        q: &[f64],
        v: &[f64],
        scheme: Scheme,
        h: f64,
    ) -> Result<Self, IntegrateError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(IntegrateError::InvalidInput(format!(
                "step h = {h} s must be finite and > 0"
            )));
        }
        let dofs = dynamics.model().dofs();
        let y = initial_state(dofs, q, v)?;
        let solver = dynamics.name();
        let mut problem = StrandProblem::with_load(dynamics, load);
        pass_jumps(&mut problem.load, t0);
        let yp = problem.consistent_yp(t0, &y)?;
        Ok(FixedStep {
            problem,
            scheme,
            solver,
            h,
            steps: 0,
            t0,
            y,
            yp,
            jac: DMatrix::zeros(2 * dofs, 2 * dofs),
            res: vec![0.0; 2 * dofs],
            // The start's force evaluation and factorisation.
            counters: Counters {
                jacobian_evals: 1,
                linear_setups: 1,
                residual_evals: 1,
                ..Counters::default()
            },
        })
    }

    /// Takes one step of `h`.
    pub fn step(&mut self) -> Result<(), FixedStepError> {
        let (t, h) = (self.time(), self.h);
        match self.scheme {
            Scheme::LinearlyImplicitEuler => {
                pass_jumps(&mut self.problem.load, t + h);
                let trial: Vec<f64> = self
                    .y
                    .iter()
                    .zip(&self.yp)
                    .map(|(a, b)| a + h * b)
                    .collect();
                // Applied once here to tell a refused load; the evaluations apply it again.
                self.problem.apply_load(t + h, &trial)?;
                let refused = |_| {
                    FixedStepError::Load(ContactUnsupported {
                        solver: self.solver.clone(),
                    })
                };
                self.problem
                    .residual(t + h, &trial, &self.yp, &mut self.res)
                    .map_err(refused)?;
                let n = self.res.len();
                self.problem
                    .jacobian(
                        t + h,
                        1.0 / h,
                        &trial,
                        &self.yp,
                        self.jac.view_mut((0, 0), (n, n)),
                    )
                    .map_err(refused)?;
                let a = &self.jac * h;
                let d = a
                    .lu()
                    .solve(&DVector::from_column_slice(&self.res))
                    .ok_or(FixedStepError::Singular)?;
                for (p, dp) in self.yp.iter_mut().zip(d.iter()) {
                    *p -= dp;
                }
                for (x, p) in self.y.iter_mut().zip(&self.yp) {
                    *x += h * p;
                }
            }
            Scheme::SymplecticEuler => {
                pass_jumps(&mut self.problem.load, t);
                let dofs = self.y.len() / 2;
                let a = self.problem.consistent_yp(t, &self.y)?.split_off(dofs);
                let (q, v) = self.y.split_at_mut(dofs);
                for i in 0..dofs {
                    v[i] += h * a[i];
                    q[i] += h * v[i];
                }
            }
        }
        self.counters.residual_evals += 1;
        self.counters.jacobian_evals += 1;
        self.counters.linear_setups += 1;
        self.counters.steps += 1;
        self.steps += 1;
        Ok(())
    }

    /// The time (s) of [`state`](Self::state).
    pub fn time(&self) -> f64 {
        self.t0 + self.steps as f64 * self.h
    }

    /// The current `(q, v)`.
    pub fn state(&self) -> (&[f64], &[f64]) {
        self.y.split_at(self.y.len() / 2)
    }

    /// Work done (one force or residual evaluation and one factorisation per step).
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The equations' name.
    pub fn solver(&self) -> &str {
        &self.solver
    }

    /// The step (s).
    pub fn h(&self) -> f64 {
        self.h
    }
}

/// Passes the load's jumps at or before the evaluation time `t`.
fn pass_jumps<L: Load>(load: &mut L, t: f64) {
    while let Some(tj) = load.next_jump().filter(|&tj| tj < t) {
        load.pass_jump(tj);
    }
}
