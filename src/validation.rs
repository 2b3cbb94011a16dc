//! Independent references from beam theory, used by the tests and the reports.
//!
//! Continuum results that the discrete Super-Helix converges to as N grows (model.md,
//! "References to check against"). Nothing here uses the strand model's code.

/// `beta_n L` of a clamped-free Euler-Bernoulli beam, first three modes.
pub const CANTILEVER_BETA_L: [f64; 3] = [1.8751040687, 4.6940911330, 7.8547574382];

/// Natural angular frequency (rad/s) of mode `n` (0-based) of a cantilever.
pub fn cantilever_omega(n: usize, ei: f64, rho_a: f64, length: f64) -> f64 {
    CANTILEVER_BETA_L[n].powi(2) * (ei / (rho_a * length.powi(4))).sqrt()
}

/// Heavy elastica: a horizontal cantilever bent by its own weight, `alpha = w L^3 / EI`.
/// Solves `theta'' = -alpha (1 - s/L) cos(theta) / L^2`, `theta(0) = 0`, `theta'(L) = 0`
/// by shooting on `theta'(0)` (bisection) with classical RK4 on `steps` steps, and returns
/// the tip position `(x, z)` in units of `L` (z downward positive). RK4's error is
/// O(steps^-4); with 4000 steps it is below 1e-12 for alpha <= 100.
pub fn heavy_elastica_tip(alpha: f64, steps: usize) -> (f64, f64) {
    // State (theta, theta', x, z) in units s/L.
    let rhs = |s: f64, y: [f64; 4]| -> [f64; 4] {
        [
            y[1],
            -alpha * (1.0 - s) * y[0].cos(),
            y[0].cos(),
            y[0].sin(),
        ]
    };
    let shoot = |p: f64| -> [f64; 4] {
        let h = 1.0 / steps as f64;
        let mut y = [0.0, p, 0.0, 0.0];
        for i in 0..steps {
            let s = i as f64 * h;
            let add = |y: [f64; 4], k: [f64; 4], c: f64| std::array::from_fn(|j| y[j] + c * k[j]);
            let k1 = rhs(s, y);
            let k2 = rhs(s + 0.5 * h, add(y, k1, 0.5 * h));
            let k3 = rhs(s + 0.5 * h, add(y, k2, 0.5 * h));
            let k4 = rhs(s + h, add(y, k3, h));
            y = std::array::from_fn(|j| {
                y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            });
        }
        y
    };
    // theta'(L) grows with p; theta'(0) = alpha/2 is the small-deflection value and an
    // upper bound (cos theta <= 1 reduces the moment).
    let (mut lo, mut hi) = (0.0, 0.5 * alpha);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid)[1] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let y = shoot(0.5 * (lo + hi));
    (y[2], y[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference: for small alpha the elastica tip deflection is the linear w L^4 / (8 EI),
    // i.e. alpha / 8 in units of L, with a relative correction O(alpha^2).
    #[test]
    fn elastica_matches_linear_theory_for_small_load() {
        let alpha = 1e-3;
        let (x, z) = heavy_elastica_tip(alpha, 2000);
        assert!((z / (alpha / 8.0) - 1.0).abs() < 1e-5, "{z}");
        assert!((x - 1.0).abs() < 1e-6);
    }
}
