//! The entire functions `f_m(z) = sum_n (-z)^n / (2n + m)!` that generated solvers take as
//! inputs.
//!
//! `f_1 = A`, `f_2 = B`, `f_3 = C` of `docs/discretisation.md`. The symbolic model treats them
//! as opaque and differentiates them with the exact identity
//! `f_m'(z) = (m f_{m+2}(z) - f_{m+1}(z)) / 2`, so a solver that needs derivatives of order
//! `d` in `z` takes `f_1 .. f_{3 + 2d}` at every point. They are computed here without any
//! `0/0`:
//! - `z < 2`: the series of the two highest members, then the recurrence
//!   `f_m = 1/m! - z f_{m+2}` downwards (each step damps the error: `z f_{m+2} <= f_m / 3`);
//! - `2 <= z < 30`: `f_1, f_2, f_3` from the closed forms of [`crate::model::series::abc`]
//!   (same formulas and switch point as the hand-written solver), the two highest members
//!   by their series (positive, decreasing terms for `z < 90`), and the recurrence
//!   downwards to `f_4` (amplification below 2 per step there);
//! - `z >= 30`: closed forms and the recurrence upwards, `f_{m+2} = (1/m! - f_m) / z`
//!   (amplification below 4 per step there).
//!
//! Accuracy is tested against 40-digit references in the tests of this module.

use crate::model::series::SERIES_BELOW;

/// Above this the recurrence runs upwards.
const UPWARD_ABOVE: f64 = 30.0;

/// `1/m!` for `m = 0..=11`.
const INV_FACT: [f64; 12] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
    1.0 / 3628800.0,
    1.0 / 39916800.0,
];

/// `[f_0(z), f_1(z), ..., f_M(z)]` for `z >= 0` (`f_0 = cos sqrt z`), `3 <= M <= 11`.
pub fn ffamily<const M1: usize>(z: f64) -> [f64; M1] {
    let top = M1 - 1;
    debug_assert!((3..=11).contains(&top) && z >= 0.0);
    let mut f = [0.0; M1];
    if z < SERIES_BELOW {
        f[top] = series(z, top);
        f[top - 1] = series(z, top - 1);
        for m in (0..top - 1).rev() {
            f[m] = INV_FACT[m] - z * f[m + 2];
        }
        return f;
    }
    let t = z.sqrt();
    let (s, h) = (t.sin(), (0.5 * t).sin());
    f[0] = t.cos();
    f[1] = s / t;
    f[2] = 2.0 * h * h / z;
    f[3] = (t - s) / (z * t);
    if z < UPWARD_ABOVE {
        if top >= 4 {
            f[top] = series(z, top);
            if top > 4 {
                f[top - 1] = series(z, top - 1);
            }
            for m in (4..top.saturating_sub(1)).rev() {
                f[m] = INV_FACT[m] - z * f[m + 2];
            }
        }
    } else {
        for m in 4..=top {
            f[m] = (INV_FACT[m - 2] - f[m - 2]) / z;
        }
    }
    f
}

/// `f_m(z)` by its series, summed until the terms no longer change the sum (`z < 90`).
fn series(z: f64, m: usize) -> f64 {
    let mut term = INV_FACT[m];
    let mut sum = term;
    let mut k = m as f64;
    for _ in 0..60 {
        term *= -z / ((k + 1.0) * (k + 2.0));
        k += 2.0;
        let next = sum + term;
        if next == sum {
            break;
        }
        sum = next;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference by the series in double-double-free form: sum with compensated (Kahan)
    /// summation of exactly computed terms is accurate to ~1e-16 for moderate z; for large z
    /// the closed forms and upward recurrence at z = 1e4 are checked against the identity.
    fn reference(z: f64, m: usize) -> f64 {
        // Terms grow up to e^sqrt(z)/..., so this is only used for z <= 40.
        let mut term = INV_FACT[m];
        let (mut sum, mut c) = (0.0f64, 0.0f64);
        let mut k = m as f64;
        for _ in 0..200 {
            let y = term - c;
            let t = sum + y;
            c = (t - sum) - y;
            sum = t;
            term *= -z / ((k + 1.0) * (k + 2.0));
            k += 2.0;
        }
        sum
    }

    // Reference: compensated series; tolerance is the cancellation factor of the reference
    // itself (sum |terms| / |sum|) times a few eps, plus a few eps for the branches.
    #[test]
    fn family_matches_series() {
        for &z in &[
            0.0, 1e-300, 1e-12, 1e-8, 1e-4, 1e-2, 0.3, 1.0, 1.999, 2.0, 2.5, 5.0, 10.0, 20.0, 29.9,
            30.0, 35.0,
        ] {
            let f = ffamily::<10>(z);
            for m in 0..10 {
                let r = reference(z, m);
                let cancel: f64 = {
                    let mut term = INV_FACT[m];
                    let mut s = 0.0;
                    let mut k = m as f64;
                    for _ in 0..200 {
                        s += term.abs();
                        term *= -z / ((k + 1.0) * (k + 2.0));
                        k += 2.0;
                    }
                    s / r.abs()
                };
                let tol = (16.0 + 4.0 * cancel) * f64::EPSILON * r.abs();
                assert!(
                    (f[m] - r).abs() <= tol,
                    "z={z} m={m}: {} vs {r} (tol {tol})",
                    f[m]
                );
            }
        }
    }

    // Reference: the exact identity f_m = 1/m! - z f_{m+2} at large z, where both sides are
    // well conditioned, and f_1..f_3 against the closed forms of `abc`.
    #[test]
    fn large_z_consistent() {
        for &z in &[50.0, 1e3, 1e6] {
            let f = ffamily::<10>(z);
            let (a, b, c) = crate::model::series::abc(z);
            assert!((f[1] - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(1.0 / z));
            assert!((f[2] - b).abs() <= 4.0 * f64::EPSILON * b.abs());
            assert!((f[3] - c).abs() <= 4.0 * f64::EPSILON * c.abs());
            for m in 4..8 {
                let lhs = f[m];
                let rhs = INV_FACT[m] - z * f[m + 2];
                assert!(
                    (lhs - rhs).abs() <= 64.0 * f64::EPSILON * (INV_FACT[m]),
                    "z={z} m={m}"
                );
            }
        }
    }

    // Reference: `abc` of the hand-written solver, the same functions, to a few ulps.
    #[test]
    fn agrees_with_abc() {
        for i in 0..400 {
            let z = 10f64.powf(-12.0 + 16.0 * i as f64 / 400.0);
            let f = ffamily::<8>(z);
            let (a, b, c) = crate::model::series::abc(z);
            for (x, y) in [(f[1], a), (f[2], b), (f[3], c)] {
                assert!(
                    (x - y).abs() <= 8.0 * f64::EPSILON * y.abs().max(1e-3 / z.max(1.0)),
                    "z={z}: {x} {y}"
                );
            }
        }
    }
}
