//! The haptic force law of sec. 3.3: `F_hap = beta * v_perp + f(gamma) * v_par`.

use nalgebra::Vector3;

/// Viscous coefficients of the force law, both in N s/m (force per unit sliding speed).
///
/// The mapping from a hair type (bending stiffness EI, fibre friction gamma of Table 1) to these
/// numbers lives with the hair-type data, not here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticCoefficients {
    /// `beta` (N s/m): resistance to moving the tool across the strand (perpendicular to the
    /// tangent); "directly related to the bending stiffness".
    pub beta: f64,
    /// `f(gamma)` (N s/m): resistance to sliding the tool along the strand (parallel to the
    /// tangent); a function of the internal friction coefficient gamma.
    pub friction: f64,
}

impl HapticCoefficients {
    /// Largest damping (N s/m) of the law, i.e. the spectral norm of the damping matrix
    /// `B = beta (I - n n^T) + f n n^T`, whose eigenvalues are `beta` (twice) and `f`.
    /// Non-finite coefficients give `f64::INFINITY` so that limits treat them as unsafe.
    pub fn effective_damping(&self) -> f64 {
        if !(self.beta.is_finite() && self.friction.is_finite()) {
            return f64::INFINITY;
        }
        self.beta.abs().max(self.friction.abs())
    }

    /// Both coefficients multiplied by `s`.
    pub fn scaled(&self, s: f64) -> Self {
        HapticCoefficients {
            beta: self.beta * s,
            friction: self.friction * s,
        }
    }
}

/// The force law evaluated at one contact, split into its two parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSplit {
    /// `beta * v_perp` (N), on the strand.
    pub perpendicular: Vector3<f64>,
    /// `f(gamma) * v_par` (N), on the strand.
    pub parallel: Vector3<f64>,
}

impl ForceSplit {
    /// `F_hap` (N): the force applied to the strand at the contact.
    pub fn on_strand(&self) -> Vector3<f64> {
        self.perpendicular + self.parallel
    }

    /// `-F_hap` (N): the reaction the device renders, i.e. what the user feels.
    pub fn device_force(&self) -> Vector3<f64> {
        -self.on_strand()
    }
}

/// Splits `v` into the parts (parallel, perpendicular) to the direction of `tangent`.
///
/// `tangent` need not be unit length. A zero or non-finite tangent (a degenerate strand segment)
/// has no direction; all of `v` then counts as perpendicular, which keeps the result finite.
pub fn split_velocity(v: &Vector3<f64>, tangent: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    match tangent.try_normalize(f64::MIN_POSITIVE) {
        Some(n) if n.iter().all(|c| c.is_finite()) => {
            let par = n * n.dot(v);
            (par, v - par)
        }
        _ => (Vector3::zeros(), *v),
    }
}

/// Evaluates `F_hap = beta * v_perp + f(gamma) * v_par`.
///
/// `v_rel` (m/s) is the tool velocity relative to the strand material at the contact (tool
/// velocity minus strand velocity there); `tangent` is the strand tangent `n0` at the contact.
pub fn haptic_force(
    coefficients: &HapticCoefficients,
    v_rel: &Vector3<f64>,
    tangent: &Vector3<f64>,
) -> ForceSplit {
    let (par, perp) = split_velocity(v_rel, tangent);
    ForceSplit {
        perpendicular: perp * coefficients.beta,
        parallel: par * coefficients.friction,
    }
}
