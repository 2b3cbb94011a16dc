//! Strand dynamics: the DAE residual, its Jacobian, the mass matrix and the energies.
//!
//! [`StrandDynamics`] is the one interface that the hand-written reference ([`Handwritten`],
//! dual numbers), the hand-written recursive baseline ([`Recursive`], plain `f64`) and the
//! generated solvers implement; the integrator and the haptic
//! loop see only this trait. The equations are those of `docs/discretisation.md`.

mod handwritten;
mod load;
mod problem;
mod recursive;

pub use handwritten::{energy, Energy, Handwritten};
pub use load::{Load, NoLoad};
pub use problem::{StartError, StrandProblem};
pub use recursive::Recursive;

use crate::model::kinematics;
use crate::model::StrandModel;
use nalgebra::{DMatrix, Vector3};

/// An external point force on the strand (the haptic contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointForce {
    /// Arclength of the contact (m), clamped to `[0, L]`.
    pub s: f64,
    /// Force on the strand (N).
    pub force: Vector3<f64>,
}

/// A contact force was set on a solver generated without the contact term.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("solver `{solver}` was generated without the contact term; choose one with solver_for_needs(.., contact = true)")]
pub struct ContactUnsupported {
    /// The solver's name.
    pub solver: String,
}

/// A solver written for one model was asked to solve another (the recursive baseline is
/// 2-DOF only; the generated solvers and the hand-written oracle solve both).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("solver `{solver}` implements the 2-DOF Super-Helix only, not model `{model}`; use the hand-written solver (--solver handwritten)")]
pub struct ModelUnsupported {
    /// The solver's kind.
    pub solver: String,
    /// The model's name ([`crate::model::Bending::name`]).
    pub model: &'static str,
}

/// The equations of motion of one strand, `y = (q, v)`, `F(y, y') = 0` (length `2D`, with
/// `D = model().dofs()` coordinates: `2N` for the 2-DOF model, `3N` for the 3-DOF one; the
/// sizes below are written for `D = 2N`).
pub trait StrandDynamics: Send {
    /// The strand this solves.
    fn model(&self) -> &StrandModel;
    /// Sets or clears the contact force used by the following evaluations. A solver generated
    /// without the contact term refuses a force (clearing always succeeds).
    fn set_contact(&mut self, contact: Option<PointForce>) -> Result<(), ContactUnsupported>;
    /// The residual `F(y, y')` of `docs/discretisation.md`.
    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]);
    /// The iteration matrix `dF/dy + cj dF/dy'` (4N x 4N).
    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DMatrix<f64>);
    /// The mass matrix `M(q)` (2N x 2N), symmetric positive semi-definite.
    fn mass_matrix(&mut self, q: &[f64], m: &mut DMatrix<f64>);
    /// The generalized force `f(q, v)` with `F[2N..] = M v' - f` (length 2N).
    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]);
    /// The centreline point `r(s)` (m, world frame) at arclength `s` (m, clamped to `[0, L]`),
    /// with `J(s) = dr/dq` written into `jac` (resized to 3 x 2N if needed): where a contact acts and how it moves.
    /// The default is the hand-written kinematics (`model::kinematics`).
    fn point_jacobian(&mut self, q: &[f64], s: f64, jac: &mut DMatrix<f64>) -> Vector3<f64> {
        *jac = kinematics::point_jacobian(self.model(), q, s);
        kinematics::centreline(self.model(), q, s).0
    }
    /// The centreline (m, world frame) at `per_segment` equally spaced points per segment
    /// plus the tip. The default is the hand-written kinematics.
    fn centreline(&mut self, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
        kinematics::polyline(self.model(), q, per_segment.max(1))
    }
    /// A short name for reports ("handwritten", "generated N=10 full", ...).
    fn name(&self) -> String;
}
