//! Static validation against beam theory: the discrete Super-Helix converges to the
//! continuum cantilever (small deflection) and to the heavy elastica (large deflection).
//!
//! Measured convergence is second order in 1/N for both; the tests assert order >= 1.8
//! and the error of the finest discretisation.

use hairhandle::model::kinematics::centreline;
use hairhandle::model::{HairType, StrandModel};
use hairhandle::statics::equilibrium;
use hairhandle::validation::heavy_elastica_tip;
use nalgebra::Matrix3;

const L: f64 = 0.05;

/// A horizontal cantilever along +x bending in the x-z plane, with `EI` set so that the
/// load parameter `w L^3 / EI` equals `alpha`.
fn cantilever(n: usize, alpha: f64) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GA1, L, n);
    m.root_frame = Matrix3::identity(); // n0 = x, n1 = y, n2 = z
    m.ei = m.rho_a * 9.81 * L.powi(3) / alpha;
    m
}

/// Tip position in units of L (x, downward z) and tip angle (rad, downward positive).
fn tip(n: usize, alpha: f64) -> (f64, f64, f64) {
    let m = cantilever(n, alpha);
    let steps = (alpha / 2.0).ceil() as usize; // load steps keep Newton in its basin
    let q = equilibrium(&m, &vec![0.0; 2 * n], steps, 1e-13 * m.ei).expect("equilibrium");
    let (r, frame) = centreline(&m, &q, L);
    (r.x / L, -r.z / L, (-frame[(2, 0)]).atan2(frame[(0, 0)]))
}

/// Observed orders log2(e_N / e_2N) over successive halvings.
fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn small_deflection_converges_to_euler_bernoulli() {
    // alpha = 1e-4: geometric nonlinearity changes the deflection by O(alpha^2) = 1e-8
    // relative, far below the discretisation errors measured here (>= 1e-6 at N = 32).
    let alpha = 1e-4;
    let (deflection, angle) = (alpha / 8.0, alpha / 6.0); // w L^4/(8 EI) / L and w L^3/(6 EI)
    let mut e_def = vec![];
    let mut e_ang = vec![];
    for n in [4, 8, 16, 32] {
        let (_, z, theta) = tip(n, alpha);
        e_def.push((z / deflection - 1.0).abs());
        e_ang.push((theta / angle - 1.0).abs());
    }
    println!(
        "tip deflection relative errors {e_def:?}, orders {:?}",
        orders(&e_def)
    );
    println!(
        "tip angle relative errors {e_ang:?}, orders {:?}",
        orders(&e_ang)
    );
    // Measured: the relative deflection error is 1/(3 N^2) (2.1e-2 at N = 4, 3.3e-4 at 32).
    assert!(
        orders(&e_def).iter().all(|&p| p > 1.8),
        "deflection order {:?}",
        orders(&e_def)
    );
    assert!(e_def[3] < 4e-4, "N=32 deflection error {}", e_def[3]);
    // Each segment's equilibrium curvature is the mean of w (L - s)^2 / (2 EI) over it, so
    // the tip angle, the integral of the curvature, is exact for every N (to rounding).
    assert!(e_ang.iter().all(|&e| e < 1e-12), "{e_ang:?}");
}

#[test]
fn large_deflection_converges_to_the_heavy_elastica() {
    for alpha in [1.0, 10.0, 100.0] {
        let (xr, zr) = heavy_elastica_tip(alpha, 4000);
        let errors: Vec<f64> = [8, 16, 32]
            .iter()
            .map(|&n| {
                let (x, z, _) = tip(n, alpha);
                ((x - xr).powi(2) + (z - zr).powi(2)).sqrt()
            })
            .collect();
        println!(
            "alpha {alpha}: tip error / L {errors:?}, orders {:?}",
            orders(&errors)
        );
        assert!(
            orders(&errors).iter().all(|&p| p > 1.8),
            "alpha {alpha}: {errors:?}"
        );
        // Measured: 4e-5 (alpha 1), 1.8e-4 (10), 5.7e-4 (100) at N = 32.
        assert!(errors[2] < 1e-3, "alpha {alpha}: {errors:?}");
    }
}
