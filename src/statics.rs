//! Static equilibrium `f(q, 0) = 0` by Newton's method with load stepping.
//!
//! Used for the beam-theory validation and to settle a strand before a simulation. The
//! tangent stiffness is the `dF/dq` block of the solver's own Jacobian (with `cj = 0`).
//! Load stepping scales gravity, so it runs on the hand-written solver, which reads every
//! parameter at evaluation time.

use crate::dynamics::{Handwritten, StrandDynamics};
use crate::model::StrandModel;
use nalgebra::{DMatrix, DVector};

/// Why no equilibrium was found.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StaticsError {
    /// Newton did not converge at a load step.
    #[error("Newton did not converge at load factor {load}: residual {residual:e} after {iterations} iterations")]
    NoConvergence {
        /// Fraction of the full load.
        load: f64,
        /// Final residual norm (N m).
        residual: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// The tangent stiffness is singular.
    #[error("singular tangent stiffness at load factor {0}")]
    Singular(f64),
}

/// Solves `f(q, 0) = 0` from `q0`, scaling gravity from `1/steps` to 1 in `steps` steps.
/// Converges when the generalized force is below `tol` (N m) in max-norm.
pub fn equilibrium(
    model: &StrandModel,
    q0: &[f64],
    steps: usize,
    tol: f64,
) -> Result<Vec<f64>, StaticsError> {
    let dofs = q0.len();
    let mut q = q0.to_vec();
    let mut f = vec![0.0; dofs];
    let mut jac = DMatrix::zeros(2 * dofs, 2 * dofs);
    let zero = vec![0.0; 2 * dofs];
    let steps = steps.max(1);
    for step in 1..=steps {
        let load = step as f64 / steps as f64;
        let mut scaled = model.clone();
        scaled.gravity *= load;
        let mut dynamics = Handwritten::new(scaled);
        newton(&mut dynamics, &mut q, &mut f, &mut jac, &zero, tol, load)?;
    }
    Ok(q)
}

fn newton(
    dynamics: &mut dyn StrandDynamics,
    q: &mut [f64],
    f: &mut [f64],
    jac: &mut DMatrix<f64>,
    zero: &[f64],
    tol: f64,
    load: f64,
) -> Result<(), StaticsError> {
    let dofs = q.len();
    let v = &zero[..dofs];
    for it in 0..50 {
        dynamics.forces(q, v, f);
        let norm = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if norm < tol {
            return Ok(());
        }
        let y: Vec<f64> = q.iter().chain(v).copied().collect();
        dynamics.jacobian(0.0, &y, zero, jac);
        // dF2/dq = -df/dq: solve (dF2/dq) dq = f.
        let k = jac.view((dofs, 0), (dofs, dofs)).into_owned();
        let dq = k
            .lu()
            .solve(&DVector::from_column_slice(f))
            .ok_or(StaticsError::Singular(load))?;
        for (qi, d) in q.iter_mut().zip(dq.iter()) {
            *qi += d;
        }
        if it == 49 {
            return Err(StaticsError::NoConvergence {
                load,
                residual: norm,
                iterations: 50,
            });
        }
    }
    Ok(())
}
