//! Gauss-Legendre rules on [-1, 1], exact for polynomials of degree `2G - 1`.

/// Nodes and weights of the `g`-point rule, `1 <= g <= 8`, computed by Newton's method on
/// the Legendre polynomial (converges to machine precision in a few iterations).
pub fn gauss_legendre(g: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(
        (1..=super::strand::MAX_QUADRATURE).contains(&g),
        "validated by StrandModel"
    );
    let mut nodes = vec![0.0; g];
    let mut weights = vec![0.0; g];
    for i in 0..g {
        // Chebyshev-like initial guess for the i-th root, ascending order.
        let mut x = -(std::f64::consts::PI * (i as f64 + 0.75) / (g as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre(g, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(g, x);
        dp = if d != 0.0 { d } else { dp };
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (nodes, weights)
}

/// `(P_n(x), P_n'(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference: a G-point rule integrates x^k exactly for k <= 2G - 1.
    #[test]
    fn exact_for_polynomials() {
        for g in 1..=8 {
            let (x, w) = gauss_legendre(g);
            for k in 0..(2 * g) {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = if k % 2 == 0 {
                    2.0 / (k as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((q - exact).abs() < 1e-14, "g={g} k={k} {q} {exact}");
            }
        }
    }
}
