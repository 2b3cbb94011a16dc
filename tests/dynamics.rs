//! The hand-written dynamics against a second, independent implementation: the textbook
//! sums `M = sum w rhoA J^T J`, `c = sum w rhoA J^T (dJ/dt) v`, `Q = sum w J^T f` built from
//! the point Jacobians of `model::kinematics`, and central differences of the residual.

use hairhandle::dynamics::{Handwritten, PointForce, StrandDynamics};
use hairhandle::model::kinematics::{centreline, point_jacobian, point_jacobian_derivative};
use hairhandle::model::quadrature::gauss_legendre;
use hairhandle::model::{HairType, StrandModel};
use nalgebra::{DMatrix, DVector, Vector3};

fn curly(n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GC3, 0.12, n);
    m.rest = (0..2 * n)
        .map(|i| if i % 2 == 0 { 20.0 } else { 90.0 })
        .collect();
    m.nu = 3e-5;
    m.gamma = 2e-11;
    m
}

fn state(n: usize, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let q = (0..2 * n)
        .map(|i| scale * (1.3 * i as f64 + 0.4).sin())
        .collect();
    let v = (0..2 * n)
        .map(|i| 7.0 * (0.7 * i as f64 + 1.0).cos())
        .collect();
    (q, v)
}

/// Quadrature nodes in global arclength with weights.
fn nodes(model: &StrandModel) -> Vec<(f64, f64)> {
    let (x, w) = gauss_legendre(model.quadrature);
    let starts = model.segment_starts();
    let mut out = vec![];
    for (q, &l) in model.lengths.iter().enumerate() {
        for (xi, wi) in x.iter().zip(&w) {
            out.push((starts[q] + 0.5 * l * (1.0 + xi), 0.5 * l * wi));
        }
    }
    out
}

/// Relative max-norm difference.
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max() / b.abs().max()
}

#[test]
fn mass_matrix_is_the_sum_of_j_transpose_j() {
    for n in [1, 3, 7] {
        let model = curly(n);
        let (q, _) = state(n, 60.0);
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        Handwritten::new(model.clone()).mass_matrix(&q, &mut m);
        let mut reference = DMatrix::zeros(2 * n, 2 * n);
        for (s, w) in nodes(&model) {
            let j = point_jacobian(&model, &q, s);
            reference += j.transpose() * &j * (w * model.rho_a);
        }
        // Same sums in another order: rounding only, ~1e-15 relative.
        assert!(
            rel(&m, &reference) < 1e-12,
            "N={n}: {:e}",
            rel(&m, &reference)
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_psd_and_singular_exactly_where_expected() {
    let n = 6;
    let sym_eig = |m: &DMatrix<f64>| {
        assert!(rel(m, &m.transpose()) < 1e-13, "M not symmetric");
        let mut e: Vec<f64> = m.clone().symmetric_eigenvalues().iter().copied().collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    // Bent everywhere: positive definite.
    let model = curly(n);
    let (q, _) = state(n, 50.0);
    Handwritten::new(model.clone()).mass_matrix(&q, &mut m);
    let e = sym_eig(&m);
    assert!(e[0] > 1e-10 * e[2 * n - 1], "bent strand: {e:?}");
    // Straight: the N twist directions move no mass; exactly N zero eigenvalues
    // (zero relative to the largest at rounding level), the N bends stay positive.
    Handwritten::new(model.clone()).mass_matrix(&vec![0.0; 2 * n], &mut m);
    let e = sym_eig(&m);
    let top = e[2 * n - 1];
    assert!(
        e[..n].iter().all(|x| x.abs() < 1e-13 * top),
        "straight: {e:?}"
    );
    assert!(e[n] > 1e-8 * top, "straight: {e:?}");
    for i in 0..n {
        assert!(
            m[(2 * i, 2 * i)].abs() < 1e-14 * top,
            "twist {i} has inertia"
        );
    }
    // Straight beyond segment 2 only: the twists of segments 3.. carry no inertia.
    let mut q = vec![0.0; 2 * n];
    q[1] = 40.0;
    q[3] = -30.0;
    q[4] = 15.0;
    Handwritten::new(model.clone()).mass_matrix(&q, &mut m);
    for i in 3..n {
        assert!(
            m.row(2 * i).abs().max() < 1e-14 * top,
            "twist {i} beyond the bend"
        );
    }
    // Rotational inertia removes the singularity.
    let mut with_inertia = model.clone();
    with_inertia.rho_i = HairType::GC3.properties().rho_i;
    Handwritten::new(with_inertia).mass_matrix(&vec![0.0; 2 * n], &mut m);
    let e = sym_eig(&m);
    assert!(e[0] > 0.0 && e[0] > 1e-16 * e[2 * n - 1], "rhoI > 0: {e:?}");
}

#[test]
fn forces_match_the_textbook_sums() {
    let n = 4;
    let mut model = curly(n);
    let (q, v) = state(n, 45.0);
    let contact = PointForce {
        s: 0.07,
        force: Vector3::new(0.01, -0.02, 0.005),
    };
    let mut solver = Handwritten::new(model.clone());
    solver.set_contact(Some(contact)).unwrap();
    let mut f = vec![0.0; 2 * n];
    solver.forces(&q, &v, &mut f);
    // f = sum w J^T (rhoA g - nu J v - rhoA (dJ/dt) v) + J(s_c)^T F - K (q - q0) - D v
    let vv = DVector::from_column_slice(&v);
    let mut reference = DVector::zeros(2 * n);
    for (s, w) in nodes(&model) {
        let j = point_jacobian(&model, &q, s);
        let dj = point_jacobian_derivative(&model, &q, s);
        let jdot = dj
            .iter()
            .enumerate()
            .fold(DMatrix::zeros(3, 2 * n), |acc, (b, d)| acc + d * v[b]);
        let g = DVector::from_column_slice(model.gravity.as_slice());
        let load = g * model.rho_a - &j * &vv * model.nu - jdot * &vv * model.rho_a;
        reference += j.transpose() * load * w;
    }
    let jc = point_jacobian(&model, &q, contact.s);
    reference += jc.transpose() * DVector::from_column_slice(contact.force.as_slice());
    let k = model.stiffness();
    for i in 0..2 * n {
        reference[i] -= k[i] * (q[i] - model.rest[i]) + model.gamma * model.lengths[i / 2] * v[i];
    }
    let err = (DVector::from_vec(f.clone()) - &reference).abs().max() / reference.abs().max();
    assert!(err < 1e-11, "forces differ by {err:e}");
    // Without gravity or drag, a strand at rest in its rest shape feels nothing.
    model.gravity = Vector3::zeros();
    let mut solver = Handwritten::new(model.clone());
    solver.forces(&model.rest.clone(), &vec![0.0; 2 * n], &mut f);
    assert!(f.iter().all(|x| x.abs() < 1e-25), "{f:?}");
}

#[test]
fn jacobian_matches_central_differences_of_the_residual() {
    let n = 3;
    let model = curly(n);
    let (q, v) = state(n, 30.0);
    let y: Vec<f64> = q.iter().chain(&v).copied().collect();
    let yp: Vec<f64> = v.iter().chain(&q).map(|x| 0.3 * x).collect();
    let mut solver = Handwritten::new(model);
    solver
        .set_contact(Some(PointForce {
            s: 0.05,
            force: Vector3::new(0.0, 0.01, 0.0),
        }))
        .unwrap();
    let cj = 250.0;
    let mut jac = DMatrix::zeros(4 * n, 4 * n);
    solver.jacobian(cj, &y, &yp, &mut jac);
    let mut fd = DMatrix::zeros(4 * n, 4 * n);
    let (mut rp, mut rm) = (vec![0.0; 4 * n], vec![0.0; 4 * n]);
    for c in 0..4 * n {
        // h relative to the variable's scale: curvatures ~ 30 1/m, rates ~ 7 1/(m s).
        let h = 1e-5 * y[c].abs().max(1.0);
        let (mut y1, mut y2, mut p1, mut p2) = (y.clone(), y.clone(), yp.clone(), yp.clone());
        y1[c] += h;
        y2[c] -= h;
        p1[c] += cj * h;
        p2[c] -= cj * h;
        solver.residual(&y1, &p1, &mut rp);
        solver.residual(&y2, &p2, &mut rm);
        for r in 0..4 * n {
            fd[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    // Central differences: O(h^2) truncation, ~1e-8 relative for these scales.
    assert!(
        rel(&jac, &fd) < 1e-6,
        "Jacobian vs FD: {:e}",
        rel(&jac, &fd)
    );
}

#[test]
fn rest_shape_without_gravity_is_an_equilibrium_helix() {
    let mut model = curly(5);
    model.gravity = Vector3::zeros();
    let mut solver = Handwritten::new(model.clone());
    let y: Vec<f64> = model.rest.iter().copied().chain([0.0; 10]).collect();
    let mut res = vec![1.0; 20];
    solver.residual(&y, &[0.0; 20], &mut res);
    assert!(res.iter().all(|r| r.abs() < 1e-25), "{res:?}");
    // And its centreline is one helix: constant curvature means equal chords.
    let chord = |s: f64| {
        (centreline(&model, &model.rest, s + 0.01).0 - centreline(&model, &model.rest, s).0).norm()
    };
    assert!((chord(0.0) - chord(0.07)).abs() < 1e-15);
}

/// A straight strand without rotational inertia: twist moves no mass, so each twist row is
/// algebraic, `gamma k0' = GJ (k0_rest - k0)` (the segments decouple: nothing else moves).
/// `consistent_start` must replace the given twist rates by exactly that value and keep the
/// bend rates; without friction the rows are constraints on `q` and the start is refused.
#[test]
fn consistent_start_settles_the_algebraic_twist_rates() {
    use hairhandle::dynamics::{StartError, StrandProblem};
    let n = 4;
    let twist = 10.0;
    let mut m = StrandModel::uniform(HairType::H1, 0.1, n);
    m.rho_i = 0.0;
    m.gamma = 1e-11;
    for q in 0..n {
        m.rest[2 * q] = twist;
    }
    let q0 = vec![0.0; 2 * n];
    let v0: Vec<f64> = (0..2 * n)
        .map(|i| if i % 2 == 0 { 0.0 } else { 0.3 })
        .collect();
    let y0: Vec<f64> = q0.iter().chain(&v0).copied().collect();
    let mut problem = StrandProblem::new(Box::new(Handwritten::new(m.clone())));
    let (y, yp) = problem.consistent_start(0.0, &y0).unwrap();
    let exact = m.gj * twist / m.gamma;
    for i in 0..2 * n {
        let v = y[2 * n + i];
        if i % 2 == 0 {
            // Linear equation solved by one Newton step: rounding only.
            assert!(
                (v - exact).abs() <= 1e-9 * exact,
                "twist rate {i}: {v} vs {exact}"
            );
        } else {
            // Kept up to the rounding of the null basis (the update is of size `exact`).
            assert!(
                (v - 0.3).abs() <= 1e-14 * exact,
                "bend rate {i}: {v}, must stay 0.3"
            );
        }
    }
    // The residual vanishes at the consistent start (kinematic rows exactly, dynamic rows to
    // rounding of the largest generalised force).
    let mut res = vec![0.0; 4 * n];
    problem.dynamics.residual(&y, &yp, &mut res);
    let mut f = vec![0.0; 2 * n];
    problem.dynamics.forces(&y[..2 * n], &y[2 * n..], &mut f);
    let scale = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(res.iter().all(|r| r.abs() <= 1e-10 * scale), "{res:?}");
    // Starting again from the consistent state (a restart): accepted and kept, although the
    // twist rows, the only forces on this vertical strand, are then pure rounding noise.
    let (y2, _) = problem.consistent_start(0.0, &y).unwrap();
    assert!(
        y2.iter()
            .zip(&y)
            .all(|(a, b)| (a - b).abs() <= 1e-12 * exact),
        "{y2:?} vs {y:?}"
    );

    m.gamma = 0.0;
    let mut problem = StrandProblem::new(Box::new(Handwritten::new(m.clone())));
    let err = problem.consistent_start(0.0, &y0).unwrap_err();
    assert!(
        matches!(err, StartError::Index2 { directions, .. } if directions == n),
        "{err}"
    );
    // With the twist at rest the constraint holds: accepted, rates untouched.
    m.rest = vec![0.0; 2 * n];
    let mut problem = StrandProblem::new(Box::new(Handwritten::new(m)));
    let (y, _) = problem.consistent_start(0.0, &y0).unwrap();
    assert_eq!(y, y0);
}
