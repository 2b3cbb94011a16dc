//! A strand's equations as an IDA problem, and consistent initial values.

use super::StrandDynamics;
use crate::ida::{CallbackError, DaeProblem};
use nalgebra::{DMatrix, DMatrixViewMut, DVector};

/// Adapts any [`StrandDynamics`] to IDA's [`DaeProblem`].
pub struct StrandProblem {
    /// The equations.
    pub dynamics: Box<dyn StrandDynamics>,
    jac: DMatrix<f64>,
}

impl StrandProblem {
    /// Wraps `dynamics`.
    pub fn new(dynamics: Box<dyn StrandDynamics>) -> Self {
        let n = 2 * dynamics.model().dofs();
        StrandProblem { dynamics, jac: DMatrix::zeros(n, n) }
    }

    /// Consistent `y'(0)` for `y = (q, v)`: `q' = v` and `v'` solving `M v' = f(q, v)`.
    ///
    /// Where `M` is singular (twist of a straight strand moves no mass) `v'` is the
    /// minimum-norm least-squares solution from the eigen-decomposition of the symmetric
    /// `M`, discarding eigenvalues below `1e-12` of the largest. Its null-space rows are
    /// the algebraic part of the DAE; they hold at `t = 0` when the strand starts at rest
    /// with its twist at rest (every shipped scene), and IDA's first steps settle them
    /// otherwise.
    pub fn consistent_yp(&mut self, y: &[f64]) -> Vec<f64> {
        let dofs = y.len() / 2;
        let (q, v) = y.split_at(dofs);
        let mut m = DMatrix::zeros(dofs, dofs);
        self.dynamics.mass_matrix(q, &mut m);
        let mut f = vec![0.0; dofs];
        self.dynamics.forces(q, v, &mut f);
        let eig = m.symmetric_eigen();
        let top = eig.eigenvalues.amax();
        let f = DVector::from_vec(f);
        let mut vp = DVector::zeros(dofs);
        for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
            if lambda > 1e-12 * top {
                let u = eig.eigenvectors.column(i);
                vp += u * (u.dot(&f) / lambda);
            }
        }
        v.iter().copied().chain(vp.iter().copied()).collect()
    }
}

impl DaeProblem for StrandProblem {
    fn len(&self) -> usize {
        self.jac.nrows()
    }

    fn residual(&mut self, _t: f64, y: &[f64], yp: &[f64], res: &mut [f64]) -> Result<(), CallbackError> {
        self.dynamics.residual(y, yp, res);
        Ok(())
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn jacobian(
        &mut self,
        _t: f64,
        cj: f64,
        y: &[f64],
        yp: &[f64],
        mut jac: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        self.dynamics.jacobian(cj, y, yp, &mut self.jac);
        jac.copy_from(&self.jac);
        Ok(())
    }
}
