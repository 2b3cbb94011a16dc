//! Static equilibrium `f(q, 0) = 0` by Newton's method with load stepping, and under an
//! external [`Load`] (e.g. a tooth held against the strand).
//!
//! Used for the beam-theory validation and to settle a strand before a simulation. The
//! tangent stiffness is the `dF/dq` block of the solver's own Jacobian (with `cj = 0`).
//! Load stepping scales gravity, so it runs on the hand-written solver, which reads every
//! parameter at evaluation time.

use crate::dynamics::{ContactUnsupported, Handwritten, Load, StrandDynamics};
use crate::loads::ScalpContact;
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
    /// The load needs a contact term the equations were generated without.
    #[error(transparent)]
    Contact(#[from] ContactUnsupported),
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

/// Newton iterations of [`equilibrium_under_load`].
const LOAD_ITERATIONS: usize = 100;
/// Step halvings of its line search.
const HALVINGS: usize = 40;

/// Solves the dynamic rows of the residual at rest, `F[2N..](q, v = 0, v' = 0) = 0`, for `q`,
/// with `load` applied at time `t` (s): the strand's own forces (elasticity, gravity) against
/// the load's. Newton's method on the residual's `dF/dq` block plus the load's
/// [`Load::add_jacobian`], from `q0`, with a backtracking line search on the residual's
/// max-norm (a penalty contact's stiffness switches on and off across its onset, where a full
/// step can overshoot). Converges when that max-norm is below `tol` (N m); the accuracy of `q`
/// is then `tol` over the tangent stiffness.
pub fn equilibrium_under_load<L: Load>(
    dynamics: &mut dyn StrandDynamics,
    load: &mut L,
    t: f64,
    q0: &[f64],
    tol: f64,
) -> Result<Vec<f64>, StaticsError> {
    let dofs = q0.len();
    let mut y: Vec<f64> = q0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, dofs))
        .collect();
    let zero = vec![0.0; 2 * dofs];
    let mut res = vec![0.0; 2 * dofs];
    let mut jac = DMatrix::zeros(2 * dofs, 2 * dofs);
    let mut norm = rest_residual(dynamics, load, t, &y, &zero, &mut res)?;
    let mut iterations = 0;
    while iterations < LOAD_ITERATIONS {
        iterations += 1;
        if norm < tol {
            return Ok(y[..dofs].to_vec());
        }
        load.apply(t, &y, dynamics)?;
        dynamics.jacobian(0.0, &y, &zero, &mut jac);
        load.add_jacobian(&y, dynamics, &mut jac);
        let k = jac.view((dofs, 0), (dofs, dofs)).into_owned();
        let rhs = -DVector::from_column_slice(&res[dofs..]);
        let dq = k.lu().solve(&rhs).ok_or(StaticsError::Singular(1.0))?;
        let start = y[..dofs].to_vec();
        let mut alpha = 1.0;
        let mut improved = false;
        for _ in 0..HALVINGS {
            for (yi, (q, d)) in y.iter_mut().zip(start.iter().zip(dq.iter())) {
                *yi = q + alpha * d;
            }
            let trial = rest_residual(dynamics, load, t, &y, &zero, &mut res)?;
            if trial < norm {
                (norm, improved) = (trial, true);
                break;
            }
            alpha *= 0.5;
        }
        if !improved {
            // Stagnation at rounding level above `tol`: report the best point's residual.
            break;
        }
    }
    if norm < tol {
        return Ok(y[..dofs].to_vec());
    }
    Err(StaticsError::NoConvergence {
        load: 1.0,
        residual: norm,
        iterations,
    })
}

/// The residual at `y = (q, 0)`, `y' = 0` with `load` at `t`, into `res`; returns the
/// max-norm of its dynamic rows (the kinematic rows `q' - v` vanish).
fn rest_residual<L: Load>(
    dynamics: &mut dyn StrandDynamics,
    load: &mut L,
    t: f64,
    y: &[f64],
    zero: &[f64],
    res: &mut [f64],
) -> Result<f64, StaticsError> {
    load.apply(t, y, dynamics)?;
    dynamics.residual(y, zero, res);
    load.add_residual(t, y, dynamics, res);
    let dofs = y.len() / 2;
    Ok(res[dofs..].iter().fold(0.0f64, |m, x| m.max(x.abs())))
}

/// Iterations of [`rest_on_scalp`].
const REST_ITERATIONS: usize = 1000;
/// Smallest non-zero shift of [`rest_on_scalp`], relative to the stiffness: below it, plain
/// Newton.
const MIN_SHIFT: f64 = 1e-8;
/// The shift of [`rest_on_scalp`] after a rejection from plain Newton, relative to the stiffness.
const FIRST_SHIFT: f64 = 1e-3;

/// How [`rest_on_scalp`] got there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RestReport {
    /// Newton iterations (accepted steps).
    pub iterations: usize,
    /// Rejected trial steps (the energy rose).
    pub rejected: usize,
    /// Residual max-norm at the end (N m).
    pub residual: f64,
    /// Whether the descent stalled at rounding (no trial step lowered `E` or `|R|`) below
    /// [`STALL_FACTOR`] times the tolerance, and the result was taken there.
    pub stalled: bool,
}

/// How far above the tolerance [`rest_on_scalp`] takes a point where its descent stalls: the
/// residual's rounding floor grows with the contact forces (the penalty's stiffness times the
/// rounding of the distance, times the lever), and on the `head_lod` bench head it lies up to
/// 4.7e-15 N m = 900 `1e-9 EI` for 3 of 100 guides. At `1e4 x 1e-9 EI` the shape is off the
/// equilibrium by that over the tangent stiffness (about `EI / l`): under 1e-8 m at the tip.
pub const STALL_FACTOR: f64 = 1e4;

/// The strand at rest on the scalp: a local minimum of its potential energy `E(q)` = elastic +
/// gravitational ([`crate::dynamics::energy`]) + the scalp penalty's ([`ScalpContact::potential`]),
/// from `q0`, to a residual max-norm below `tol` (N m) in the dynamic rows of the residual at
/// rest (what [`equilibrium_under_load`] solves). At `v = 0` friction and damping vanish, so the
/// residual is `grad E`: a point where it vanishes is an equilibrium of the dynamics, and a
/// minimum a stable one.
///
/// Method: a Levenberg-Marquardt (shifted Newton) descent. Each step solves `(H_s + mu D) dq =
/// -R` with `H_s` the symmetric part of the residual's `dF/dq` block plus the scalp's
/// ([`Load::add_jacobian`]; it leaves out the change of `J` with `q`, so it is the Hessian to
/// 5e-4), `D = diag(K)` the elastic stiffness, and accepts it when `E` falls. The shift `mu`
/// follows Nielsen's rule: after an accepted step it is scaled by `max(1/3, 1 - (2 rho - 1)^3)`
/// with `rho` the actual over the quadratic model's decrease (to zero below 1e-8: plain Newton
/// near the minimum); a rise of `E`, or `H_s + mu D` not positive definite, multiplies it by 2,
/// 4, 8, ... (from 1e-3).
///
/// Why not plain Newton with a line search on `|R|` ([`equilibrium_under_load`], gravity in 4
/// steps, as `settle_on_scalp` did): on the 50 guides of the `head_lod` bench head it failed for
/// 15, 14 of them stuck at a residual near 1e-10 N m (1e8 times the tolerance) after its 100
/// iterations: a guide released from its rest shape above the head meets an energy whose Hessian
/// is indefinite (a strand held up at its root, gravity pulling it over, contacts switching on
/// across the onset), so the Newton step is no descent direction and the line search only
/// shortens it. The shift makes every step a descent direction of `E`, shortened towards a
/// stiffness-weighted gradient step, and `E` (not `|R|`) is the merit: it falls towards a stable
/// equilibrium only. Near the minimum `E`'s decrease falls below its rounding, so a step is
/// also accepted when `E` stays within `1e-12 |E|` and `|R|` falls; where no step lowers either,
/// the descent has reached the residual's rounding floor, and a point below [`STALL_FACTOR`]
/// times `tol` is returned as converged ([`RestReport::stalled`]).
pub fn rest_on_scalp(
    dynamics: &mut dyn StrandDynamics,
    scalp: &mut ScalpContact,
    q0: &[f64],
    tol: f64,
) -> Result<(Vec<f64>, RestReport), StaticsError> {
    let dofs = q0.len();
    let stiffness = dynamics.model().stiffness();
    let zero = vec![0.0; 2 * dofs];
    let mut y: Vec<f64> = q0
        .iter()
        .copied()
        .chain(zero[..dofs].iter().copied())
        .collect();
    let mut res = vec![0.0; 2 * dofs];
    let mut jac = DMatrix::zeros(2 * dofs, 2 * dofs);
    let energy = |q: &[f64], d: &mut dyn StrandDynamics, scalp: &mut ScalpContact| {
        let e = crate::dynamics::energy(d.model(), q, &zero[..dofs]);
        let contact = scalp.potential(q, d);
        (
            e.elastic + e.gravity + contact,
            e.elastic.abs() + e.gravity.abs() + contact,
        )
    };
    let mut norm = rest_residual(dynamics, scalp, 0.0, &y, &zero, &mut res)?;
    let (mut e, _) = energy(&y[..dofs], dynamics, scalp);
    let (mut shift, mut growth) = (0.0, 2.0);
    let mut report = RestReport {
        iterations: 0,
        rejected: 0,
        residual: norm,
        stalled: false,
    };
    while report.iterations < REST_ITERATIONS && norm.is_finite() {
        if norm < tol {
            report.residual = norm;
            return Ok((y[..dofs].to_vec(), report));
        }
        dynamics.jacobian(0.0, &y, &zero, &mut jac);
        scalp.add_jacobian(&y, dynamics, &mut jac);
        let k = jac.view((dofs, 0), (dofs, dofs));
        let h = (k + k.transpose()) * 0.5;
        let rhs = -DVector::from_column_slice(&res[dofs..]);
        let start = y[..dofs].to_vec();
        let mut trial_res = vec![0.0; 2 * dofs];
        let mut accepted = false;
        for _ in 0..60 {
            let mut a = h.clone();
            for (i, k) in stiffness.iter().enumerate() {
                a[(i, i)] += shift * k;
            }
            let Some(chol) = a.cholesky() else {
                (shift, growth) = ((shift * growth).max(FIRST_SHIFT), growth * 2.0);
                continue;
            };
            let dq = chol.solve(&rhs);
            // The quadratic model's decrease: -(R . dq + dq^T H dq / 2).
            let predicted = rhs.dot(&dq) - 0.5 * dq.dot(&(&h * &dq));
            for (yi, (q, d)) in y.iter_mut().zip(start.iter().zip(dq.iter())) {
                *yi = q + d;
            }
            let trial = rest_residual(dynamics, scalp, 0.0, &y, &zero, &mut trial_res)?;
            let (e_trial, scale) = energy(&y[..dofs], dynamics, scalp);
            let flat = e_trial - e <= 1e-12 * scale && trial < norm;
            if trial.is_finite() && (e_trial < e || flat) {
                // Nielsen's update of the shift from the gain ratio actual / predicted.
                // Differences within E's rounding say nothing: taken as the model's (gain 1).
                let noise = 1e-12 * scale;
                let gain = if predicted > noise && e - e_trial > noise {
                    (e - e_trial) / predicted
                } else {
                    1.0
                };
                shift *= (1.0 - (2.0 * gain - 1.0).powi(3)).max(1.0 / 3.0);
                if shift < MIN_SHIFT {
                    shift = 0.0;
                }
                growth = 2.0;
                (e, norm, accepted) = (e_trial, trial, true);
                std::mem::swap(&mut res, &mut trial_res);
                break;
            }
            report.rejected += 1;
            (shift, growth) = ((shift * growth).max(FIRST_SHIFT), growth * 2.0);
        }
        if !accepted {
            y[..dofs].copy_from_slice(&start);
            report.stalled = norm < STALL_FACTOR * tol;
            break;
        }
        report.iterations += 1;
    }
    report.residual = norm;
    if norm < tol || report.stalled {
        return Ok((y[..dofs].to_vec(), report));
    }
    Err(StaticsError::NoConvergence {
        load: 1.0,
        residual: norm,
        iterations: report.iterations,
    })
}

/// A rest shape that makes a strand's current shape its static equilibrium ("fix hairstyle").
#[derive(Debug, Clone, PartialEq)]
pub struct FixedShape {
    /// The new rest twist and bend (rad/m), as [`StrandModel::rest`].
    pub rest: Vec<f64>,
    /// Smallest eigenvalue (N m) of the tangent stiffness `K - dg/dq` at the shape: positive,
    /// so the shape is a strict minimum of elastic plus gravitational energy.
    pub min_stiffness: f64,
    /// Generalized force (max-norm, N m) the load applied at the moment of fixing.
    pub load: f64,
    /// How far (m, largest centreline displacement, linearised) that load pushes the fixed
    /// strand off its new rest shape while it keeps acting: `|J H^-1 Q|` at the segment ends.
    pub held_shift: f64,
}

/// Why a shape cannot be fixed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FixError {
    /// Elasticity does not hold the shape against gravity: the tangent stiffness is not
    /// positive definite (e.g. a strand standing up beyond Greenhill's self-buckling length).
    #[error("the shape is not a stable equilibrium: the tangent stiffness has eigenvalue {min_stiffness:.3e} N m <= 0 (gravity overcomes the strand's stiffness); it cannot be fixed")]
    Unstable {
        /// Smallest eigenvalue of the tangent stiffness (N m).
        min_stiffness: f64,
    },
    /// The load needs a contact term the equations were generated without.
    #[error(transparent)]
    Contact(#[from] ContactUnsupported),
}

/// The rest shape for which the strand's shape `q` (state `y = (q, v)`, length `4N`) is a
/// static equilibrium under gravity alone: `K (q - rest) = g(q)`, i.e. `rest = q - K^-1 g(q)`
/// with `g` the generalized gravity force (plain `rest = q` would let the shape sag).
///
/// A style is the shape the hair keeps when left alone, so the force `load` applies at time
/// `t` in state `y` (the brush holding or dragging the strand) is not built into the rest
/// shape: it is measured and reported as [`FixedShape::held_shift`], the deflection it causes
/// while it keeps acting (the strand returns to `q` once released). The shape is refused when
/// the energy has no strict minimum there: the symmetric tangent stiffness `H = K - dg/dq`
/// (the `dF/dq` block of the residual's Jacobian at rest; it does not depend on the rest shape)
/// must be positive definite. Gravity is conservative, so `H` is the energy's Hessian and the
/// criterion is exact; it reproduces Greenhill's self-buckling length (`tests/fix_hairstyle.rs`).
pub fn fix_rest_shape<L: Load>(
    model: &StrandModel,
    load: &mut L,
    t: f64,
    y: &[f64],
) -> Result<FixedShape, FixError> {
    let dofs = model.dofs();
    let q = &y[..dofs];
    let mut at_q = model.clone();
    at_q.rest = q.to_vec();
    // With rest = q the elastic term vanishes, and at v = 0 so do damping and drag: what is
    // left of the generalized force is gravity's.
    let mut probe = Handwritten::new(at_q);
    let zero = vec![0.0; 2 * dofs];
    let mut g = vec![0.0; dofs];
    probe.forces(q, &zero[..dofs], &mut g);
    let rest = q
        .iter()
        .zip(&g)
        .zip(&model.stiffness())
        .map(|((q, g), k)| q - g / k)
        .collect();

    let at_rest: Vec<f64> = q
        .iter()
        .copied()
        .chain(zero[..dofs].iter().copied())
        .collect();
    let mut jac = DMatrix::zeros(2 * dofs, 2 * dofs);
    probe.jacobian(0.0, &at_rest, &zero, &mut jac);
    let h = jac.view((dofs, 0), (dofs, dofs)).into_owned();
    let h = (&h + h.transpose()) * 0.5;
    let min_stiffness = h.symmetric_eigenvalues().min();
    // NaN (a non-finite state) is refused as well.
    if min_stiffness.is_nan() || min_stiffness <= 0.0 {
        return Err(FixError::Unstable { min_stiffness });
    }

    // The load's generalized force in the actual state: residual without it minus with it.
    let mut free = vec![0.0; 2 * dofs];
    probe.set_contact(None)?;
    probe.residual(y, &zero, &mut free);
    let mut loaded = vec![0.0; 2 * dofs];
    load.apply(t, y, &mut probe)?;
    probe.residual(y, &zero, &mut loaded);
    load.add_residual(t, y, &mut probe, &mut loaded);
    probe.set_contact(None)?;
    let generalized = DVector::from_iterator(
        dofs,
        free[dofs..].iter().zip(&loaded[dofs..]).map(|(a, b)| a - b),
    );
    let load_norm = generalized.amax();
    let held_shift = if load_norm > 0.0 {
        // H is positive definite here, so Cholesky succeeds.
        let dq = h
            .cholesky()
            .map(|c| c.solve(&generalized))
            .ok_or(FixError::Unstable { min_stiffness })?;
        let mut pj = DMatrix::zeros(3, dofs);
        model
            .segment_starts()
            .iter()
            .map(|&s| {
                probe.point_jacobian(q, s, &mut pj);
                (&pj * &dq).norm()
            })
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    Ok(FixedShape {
        rest,
        min_stiffness,
        load: load_norm,
        held_shift,
    })
}
