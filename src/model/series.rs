//! The entire functions behind a helical segment, safe at zero curvature.
//!
//! With `t = sqrt(z)`:
//! `A(z) = sin t / t`, `B(z) = (1 - cos t)/z`, `C(z) = (t - sin t)/t^3`.
//! They are entire in `z = u^2 |W|^2`, so the segment map and all its derivatives are
//! smooth at `|W| = 0`. The closed forms lose accuracy for small `z` (0/0, and
//! cancellation in `t - sin t`), so below [`SERIES_BELOW`] the Maclaurin series is summed
//! instead. Accuracy (tested against 50-digit references in `tests/kinematics.rs`): a few
//! ulps for every `z >= 0`, including the derivatives a [`Dual`](super::scalar::Dual)
//! or [`Jet2`](super::scalar::Jet2) carries.

use super::scalar::Real;

/// Series are used for `z` below this; above it the closed forms' cancellation error is
/// at most about `6 eps / z < 3 eps`.
pub const SERIES_BELOW: f64 = 2.0;

/// `(A(z), B(z), C(z))`, see the module documentation.
pub fn abc<S: Real>(z: S) -> (S, S, S) {
    let zv = z.value();
    if zv < SERIES_BELOW {
        let n = terms_for(zv);
        (series(z, 1, n), series(z, 2, n), series(z, 3, n))
    } else {
        let t = z.sqrt();
        let (s, h) = (t.sin(), (t.scale(0.5)).sin());
        (s / t, (h * h).scale(2.0) / z, (t - s) / (z * t))
    }
}

/// Number of series terms so that the first omitted term is below 1e-18 of the sum
/// (the sum is at least 1/6 of its first term's size for `z < 2`).
fn terms_for(z: f64) -> usize {
    match z {
        z if z < 1e-8 => 3,
        z if z < 1e-4 => 5,
        z if z < 1e-2 => 7,
        z if z < 0.3 => 10,
        _ => MAX_TERMS,
    }
}

/// Most terms [`terms_for`] asks for.
const MAX_TERMS: usize = 14;

/// `(-1)^n / (2n + offset)!` for `offset = 1, 2, 3` (rows) and `n < MAX_TERMS`, evaluated at
/// compile time by the same divisions a run-time loop would do (IEEE arithmetic, so the
/// values are bit for bit those of `1 / 1 / 2 / ... / (2n + offset)`). A table because these
/// functions sit in every centreline point: summing the factorials per call was 59 % of a
/// 300-guide head's profile.
const COEFFICIENTS: [[f64; MAX_TERMS]; 3] = {
    let mut table = [[0.0; MAX_TERMS]; 3];
    let mut row = 0;
    while row < 3 {
        let mut n = 0;
        while n < MAX_TERMS {
            let mut c = 1.0;
            let mut k = 1;
            while k <= 2 * n + row + 1 {
                c /= k as f64;
                k += 1;
            }
            table[row][n] = if n % 2 == 1 { -c } else { c };
            n += 1;
        }
        row += 1;
    }
    table
};

/// `sum_{n<terms} (-z)^n / (2n + offset)!` by Horner's rule (`offset` 1 to 3, `terms` at most
/// [`MAX_TERMS`]).
fn series<S: Real>(z: S, offset: u32, terms: usize) -> S {
    debug_assert!((1..=3).contains(&offset) && (1..=MAX_TERMS).contains(&terms));
    let coef = &COEFFICIENTS[offset as usize - 1][..terms];
    let mut acc = S::cst(coef[terms - 1]);
    for &c in coef[..terms - 1].iter().rev() {
        acc = acc * z + S::cst(c);
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::scalar::Dual;

    // Reference: the coefficients as a run-time loop divides them out, compared bit for bit
    // (the table must not change any result of the model).
    #[test]
    fn table_is_the_factorial_loop() {
        for offset in 1..=3u32 {
            for (n, got) in COEFFICIENTS[offset as usize - 1].iter().enumerate() {
                let mut c = 1.0;
                for k in 1..=(2 * n as u32 + offset) {
                    c /= k as f64;
                }
                let expected = if n % 2 == 1 { -c } else { c };
                assert_eq!(
                    got.to_bits(),
                    expected.to_bits(),
                    "offset {offset}, term {n}"
                );
            }
        }
    }

    // Reference: the two branches are the same analytic function, so they must agree at the
    // switch to a few ulps, values and derivatives alike (cancellation bound 6 eps / z).
    #[test]
    fn branches_agree_at_the_switch() {
        let z = Dual::new(SERIES_BELOW, 1.0);
        let (a1, b1, c1) = abc(z);
        let n = terms_for(SERIES_BELOW);
        let (a2, b2, c2) = (series(z, 1, n), series(z, 2, n), series(z, 3, n));
        for (x, y) in [(a1, a2), (b1, b2), (c1, c2)] {
            assert!((x.re - y.re).abs() <= 8.0 * f64::EPSILON * y.re.abs());
            assert!((x.eps - y.eps).abs() <= 32.0 * f64::EPSILON * y.eps.abs());
        }
    }
}
