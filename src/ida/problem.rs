//! The user-side description of a DAE system: residual and optional Jacobian.

use nalgebra::DMatrixViewMut;

/// How a user callback failed; tells IDA whether it may retry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CallbackError {
    /// IDA may recover, typically by retrying with a smaller step (C return value `> 0`).
    Recoverable,
    /// IDA must stop; the current call returns an [`IdaError`](super::IdaError) (C value `< 0`).
    Unrecoverable,
}

/// A fully implicit DAE system `F(t, y, y') = 0` of [`len`](DaeProblem::len) equations.
///
/// All slices passed to the callbacks have length `n = self.len()`. The length is read once,
/// when the [`Ida`](super::Ida) integrator is built, and must not change afterwards.
pub trait DaeProblem {
    /// Number of equations (and unknowns) `n`; must be at least 1.
    fn len(&self) -> usize;

    /// Whether the system has no equations (never valid for IDA; provided for clippy's sake).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the residual `F(t, y, y')` into `res`.
    ///
    /// Returning `Ok` with a non-finite entry in `res` is treated like
    /// [`CallbackError::Recoverable`]: IDA cuts the step and tries again.
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError>;

    /// Whether [`jacobian`](DaeProblem::jacobian) is implemented. When `false` (the default)
    /// IDA approximates the Jacobian by difference quotients of the residual.
    fn has_jacobian(&self) -> bool {
        false
    }

    /// Writes the iteration matrix `J = dF/dy + cj dF/dy'` into `jac`.
    ///
    /// `jac` is an `n x n` column-major view of IDA's dense matrix storage, already zeroed,
    /// so only the non-zero entries need to be written (`jac[(row, col)] = dF_row/dy_col ...`).
    /// `cj` is the scalar IDA uses for `dy'/dy` in the BDF formula (about `1/h` times a
    /// coefficient of order one). Non-finite entries are treated as a recoverable failure.
    fn jacobian(
        &mut self,
        t: f64,
        cj: f64,
        y: &[f64],
        yp: &[f64],
        jac: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        let _ = (t, cj, y, yp, jac);
        Err(CallbackError::Unrecoverable)
    }
}
