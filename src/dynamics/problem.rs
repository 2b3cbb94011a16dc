//! A strand's equations and its external load as an IDA problem, and consistent initial values.

use super::load::{Load, NoLoad};
use super::{ContactUnsupported, StrandDynamics};
use crate::ida::{CallbackError, DaeProblem};
use nalgebra::{DMatrix, DMatrixViewMut, DVector};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// One strand's IDA problem: any [`StrandDynamics`] and an external [`Load`] on it.
pub struct StrandProblem<L: Load = NoLoad> {
    /// The equations.
    pub dynamics: Box<dyn StrandDynamics>,
    /// The external load, applied before every evaluation.
    pub load: L,
    jac: DMatrix<f64>,
    /// Once set, the residual fails, so that IDA returns within one evaluation.
    stop: Option<Arc<AtomicBool>>,
}

impl StrandProblem {
    /// Wraps `dynamics`, with no external load.
    pub fn new(dynamics: Box<dyn StrandDynamics>) -> Self {
        StrandProblem::with_load(dynamics, NoLoad)
    }
}

impl<L: Load> StrandProblem<L> {
    /// Wraps `dynamics` with `load` on it.
    pub fn with_load(dynamics: Box<dyn StrandDynamics>, load: L) -> Self {
        let n = 2 * dynamics.model().dofs();
        StrandProblem {
            dynamics,
            load,
            jac: DMatrix::zeros(n, n),
            stop: None,
        }
    }

    /// Sets the load for time `t` and state `y` on the equations (as every evaluation does),
    /// e.g. before a consistent start at a discontinuity of the load.
    pub fn apply_load(&mut self, t: f64, y: &[f64]) -> Result<(), super::ContactUnsupported> {
        self.load.apply(t, y, &mut *self.dynamics)
    }

    /// Makes the residual fail (unrecoverably) once `stop` is set: a way to interrupt an
    /// IDA call from another thread (Ctrl-C).
    pub fn set_stop(&mut self, stop: Arc<AtomicBool>) {
        self.stop = Some(stop);
    }

    /// Whether the stop flag of [`set_stop`](Self::set_stop) is set.
    pub fn stopped(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Consistent `y'` at time `t` for `y = (q, v)`: `q' = v` and `v'` solving
    /// `M v' = f(q, v) + Q(t, y)`, with `Q` the load's generalised force.
    ///
    /// Where `M` is singular (twist of a straight strand moves no mass) `v'` is the
    /// minimum-norm least-squares solution from the eigen-decomposition of the symmetric
    /// `M`, discarding eigenvalues below `NULL_THRESHOLD` of the largest. This leaves `v`
    /// as given: use [`consistent_start`](Self::consistent_start) when `v` may violate the
    /// algebraic rows.
    pub fn consistent_yp(&mut self, t: f64, y: &[f64]) -> Result<Vec<f64>, ContactUnsupported> {
        let eig = self.mass_eigen(&y[..y.len() / 2]);
        self.yp_from(&eig, t, y)
    }

    /// `y'` of [`consistent_yp`](Self::consistent_yp) from the eigen-decomposition of `M(q)`.
    fn yp_from(
        &mut self,
        eig: &nalgebra::SymmetricEigen<f64, nalgebra::Dyn>,
        t: f64,
        y: &[f64],
    ) -> Result<Vec<f64>, ContactUnsupported> {
        let dofs = y.len() / 2;
        let top = eig.eigenvalues.amax();
        let f = DVector::from_vec(self.total_forces(t, y)?);
        let mut vp = DVector::zeros(dofs);
        for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
            if lambda > NULL_THRESHOLD * top {
                let u = eig.eigenvectors.column(i);
                vp += u * (u.dot(&f) / lambda);
            }
        }
        Ok(y[dofs..]
            .iter()
            .copied()
            .chain(vp.iter().copied())
            .collect())
    }

    /// `f(q, v) + Q(t, y)`: the equations' generalised force and the load's.
    fn total_forces(&mut self, t: f64, y: &[f64]) -> Result<Vec<f64>, ContactUnsupported> {
        let dofs = y.len() / 2;
        self.apply_load(t, y)?;
        let (q, v) = y.split_at(dofs);
        let mut f = vec![0.0; dofs];
        self.dynamics.forces(q, v, &mut f);
        // The load's part, read off its residual contribution at a zero residual.
        let mut extra = vec![0.0; 2 * dofs];
        self.load
            .add_residual(t, y, &mut *self.dynamics, &mut extra);
        for (fi, e) in f.iter_mut().zip(&extra[dofs..]) {
            *fi -= e;
        }
        Ok(f)
    }

    /// The residual `F(y, y')` at time `t` with the load applied and added.
    fn eval_residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), ContactUnsupported> {
        self.apply_load(t, y)?;
        self.dynamics.residual(y, yp, res);
        self.load.add_residual(t, y, &mut *self.dynamics, res);
        Ok(())
    }

    /// The iteration matrix at time `t` with the load's block, into the problem's own matrix.
    fn eval_jacobian(
        &mut self,
        t: f64,
        cj: f64,
        y: &[f64],
        yp: &[f64],
    ) -> Result<(), ContactUnsupported> {
        self.apply_load(t, y)?;
        self.dynamics.jacobian(cj, y, yp, &mut self.jac);
        self.load
            .add_jacobian(y, &mut *self.dynamics, &mut self.jac);
        Ok(())
    }

    /// A consistent start `(y, y')` at time `t` from `y = (q, v)`, with the load applied.
    ///
    /// Along each null vector `n` of `M(q)` the equation `n^T (M v' - f(q, v)) = 0` does not
    /// contain `v'`: it is algebraic, and fixes the component `n^T v` (through internal
    /// friction, which is the only term there that depends on `v`). Those components of `v`
    /// are solved for by Newton's method on the exact Jacobian (linear in practice: one
    /// iteration), the others are kept; then `y'` is [`consistent_yp`](Self::consistent_yp).
    ///
    /// Fails with [`StartError::Index2`] when the algebraic rows do not depend on `v` (no
    /// friction and no rotational inertia on a straight strand): they are then constraints on
    /// `q` alone, and the initial curvatures must satisfy them.
    pub fn consistent_start(
        &mut self,
        t: f64,
        y: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), StartError> {
        let dofs = y.len() / 2;
        let eig = self.mass_eigen(&y[..dofs]);
        let top = eig.eigenvalues.amax();
        let null: Vec<usize> = (0..dofs)
            .filter(|&i| eig.eigenvalues[i] <= NULL_THRESHOLD * top)
            .collect();
        let mut y = y.to_vec();
        if !null.is_empty() {
            let basis = DMatrix::from_fn(dofs, null.len(), |r, c| eig.eigenvectors[(r, null[c])]);
            self.settle_algebraic(t, &mut y, &basis)?;
        }
        // Settling changes only `v`, so `M(q)` and its eigen-decomposition still hold.
        let yp = self.yp_from(&eig, t, &y)?;
        Ok((y, yp))
    }

    /// Newton's method on `g(a) = N^T r(q, v + N a) = 0`, with `r` the dynamic rows of the
    /// residual at `v' = 0` and `N` the null basis of `M`; updates `v` in `y`.
    fn settle_algebraic(
        &mut self,
        t: f64,
        y: &mut [f64],
        basis: &DMatrix<f64>,
    ) -> Result<(), StartError> {
        let dofs = y.len() / 2;
        let mut res = vec![0.0; 2 * dofs];
        let mut force_scale = 0.0f64;
        for _ in 0..SETTLE_ITERATIONS {
            // q' = v makes the kinematic rows vanish; v' = 0 drops M v' from the others.
            let yp: Vec<f64> = y[dofs..]
                .iter()
                .copied()
                .chain(std::iter::repeat_n(0.0, dofs))
                .collect();
            self.eval_residual(t, y, &yp, &mut res)?;
            let r = DVector::from_column_slice(&res[dofs..]);
            force_scale = force_scale.max(r.amax());
            let g = basis.transpose() * &r;
            // Converged to rounding of the generalised forces (exactly zero when the start was
            // consistent by construction).
            if g.amax() <= SETTLE_TOLERANCE * force_scale {
                return Ok(());
            }
            self.eval_jacobian(t, 0.0, y, &yp)?;
            let j_vv = self.jac.view((dofs, dofs), (dofs, dofs));
            let h = basis.transpose() * j_vv * basis;
            let svd = h.svd(true, true);
            // `g` does not depend on `v` along some null direction: index 2.
            if svd.singular_values.min() <= SINGULAR_DAMPING * j_vv.amax().max(f64::MIN_POSITIVE) {
                return Err(StartError::Index2 {
                    directions: basis.ncols(),
                    violation: g.amax(),
                });
            }
            let step = svd
                .solve(&(-g), 0.0)
                .map_err(|_| StartError::NoConvergence { iterations: 0 })?;
            let dv = basis * step;
            for (vi, d) in y[dofs..].iter_mut().zip(dv.iter()) {
                *vi += d;
            }
            // When the null rows are the only forces, `g` and `force_scale` are the same
            // rounding noise near the solution: a Newton step at rounding size ends it.
            let v_scale = y[dofs..].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if dv.amax() <= SETTLE_TOLERANCE * v_scale {
                return Ok(());
            }
        }
        Err(StartError::NoConvergence {
            iterations: SETTLE_ITERATIONS,
        })
    }

    fn mass_eigen(&mut self, q: &[f64]) -> nalgebra::SymmetricEigen<f64, nalgebra::Dyn> {
        let dofs = q.len();
        let mut m = DMatrix::zeros(dofs, dofs);
        self.dynamics.mass_matrix(q, &mut m);
        m.symmetric_eigen()
    }
}

/// Eigenvalues of `M` below this fraction of the largest count as zero: twist of a straight
/// strand without rotational inertia is exactly zero; with bend 1e-10 rad/m it is ~1e-20.
const NULL_THRESHOLD: f64 = 1e-12;
/// Newton iterations for the algebraic rows (they are linear in `v`: one suffices).
const SETTLE_ITERATIONS: usize = 20;
/// Convergence of the algebraic rows, relative to the largest generalised force seen.
const SETTLE_TOLERANCE: f64 = 1e-12;
/// The algebraic rows count as independent of `v` when their Jacobian's smallest singular
/// value is below this fraction of the largest damping entry.
const SINGULAR_DAMPING: f64 = 1e-10;

/// Why no consistent initial state exists for a strand.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StartError {
    /// The mass matrix is singular and the algebraic rows do not depend on `v`.
    #[error(
        "no consistent initial state: the mass matrix is singular in {directions} direction(s) \
         (coordinates that move no mass, e.g. the twist of a straight strand) and neither internal \
         friction (gamma) nor rotational inertia (rho_i) acts on them, so their equations are \
         constraints on the curvatures alone (an index-2 DAE), which the initial curvatures violate \
         by {violation:.3e} (generalised force); start with those coordinates at rest, or set \
         gamma > 0 or rho_i > 0"
    )]
    Index2 {
        /// Dimension of the null space of `M`.
        directions: usize,
        /// Largest violated generalised force.
        violation: f64,
    },
    /// The load needs a contact term the equations were generated without.
    #[error(transparent)]
    Contact(#[from] ContactUnsupported),
    /// Newton's method on the algebraic rows did not converge.
    #[error("no consistent initial state: the algebraic rows did not converge in {iterations} Newton iterations")]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
    },
}

impl<L: Load> DaeProblem for StrandProblem<L> {
    fn len(&self) -> usize {
        self.jac.nrows()
    }

    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        if self.stopped() {
            return Err(CallbackError::Unrecoverable);
        }
        // A refused load is a solver chosen without the contact term: a bug, stop cleanly.
        self.eval_residual(t, y, yp, res)
            .map_err(|_| CallbackError::Unrecoverable)
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(
        &mut self,
        t: f64,
        cj: f64,
        y: &[f64],
        yp: &[f64],
        mut jac: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        self.eval_jacobian(t, cj, y, yp)
            .map_err(|_| CallbackError::Unrecoverable)?;
        jac.copy_from(&self.jac);
        Ok(())
    }
}
