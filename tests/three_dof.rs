//! The 3-DOF Super-Helix (twist and both bends per segment, `Bending::Both`) on the
//! hand-written oracle: kinematics against closed forms (zero curvature, helix), the
//! oracle's forces and mass matrix against its own energies, beam theory in both bending
//! planes (tip load, frequencies), energy conservation under IDA, and the exact limit: with
//! `k2` held at zero, or `EI2 -> infinity`, the 2-DOF model comes out.
//!
//! Frame convention of every cantilever here: root frame = identity, so `n0 = x` (tangent),
//! `n1 = y` (major axis), `n2 = z`. Bending about `n1` (`k1`, stiffness `EI`) moves the strand
//! along `z`, bending about `n2` (`k2`, stiffness `EI2 = e^2 EI`) along `y`.

mod common;

use common::{at_k2_zero, planar_differences, planar_quantities};
use hairhandle::dynamics::{energy, Handwritten, NoLoad, PointForce, StrandDynamics};
use hairhandle::integrate::{Integrator, Tolerances};
use hairhandle::model::kinematics::{centreline, point_jacobian};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::{preferred_kind, solver_for, SolverKind};
use hairhandle::statics::equilibrium_under_load;
use hairhandle::validation::cantilever_omega;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

const L: f64 = 0.05;

/// A horizontal GA1 cantilever along +x of the 3-DOF model, `EI2 = e^2 EI` from Table 1.
fn cantilever3(n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GA1, L, n);
    m.root_frame = Matrix3::identity();
    let p = HairType::GA1.properties();
    m.with_bending(Bending::Both { ei2: p.ei2 })
}

/// Deterministic pseudo-random numbers in [-1, 1].
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn ei2(m: &StrandModel) -> f64 {
    match m.bending {
        Bending::Both { ei2 } => ei2,
        Bending::MajorAxis => panic!("a 3-DOF model"),
    }
}

#[test]
fn model_shape_stiffness_and_validation() {
    let m = cantilever3(4);
    assert_eq!(
        (m.coords_per_segment(), m.dofs(), m.rest.len()),
        (3, 12, 12)
    );
    let e = HairType::GA1.row().ellipticity;
    let k = m.stiffness();
    let l = L / 4.0;
    // K = diag(l GJ, l EI, l e^2 EI) per segment.
    assert_eq!(k[3..6], [l * m.gj, l * m.ei, l * m.ei * e * e]);
    assert!((ei2(&m) / m.ei - e * e).abs() < 1e-14);
    assert_eq!(m.validate(), Ok(()));
    let mut bad = m.clone();
    bad.bending = Bending::Both { ei2: -1.0 };
    assert!(bad.validate().unwrap_err().to_string().contains("ei2"));
    let mut bad = m.clone();
    bad.rest.truncate(8); // a 2-DOF length
    let msg = bad.validate().unwrap_err().to_string();
    assert!(msg.contains("3 per segment") && msg.contains("12"), "{msg}");
}

#[test]
fn every_solver_serves_the_3dof_model() {
    let m = cantilever3(3);
    // The 3-DOF kernel sets are compiled in (tests/generated_three_dof.rs checks them).
    assert_eq!(preferred_kind(&m, true), SolverKind::Generated);
    let gen = solver_for(&m, SolverKind::Generated).unwrap();
    assert!(gen.name().contains("kernels-sh3-g4-"), "{}", gen.name());
    assert!(solver_for(&m, SolverKind::Handwritten).is_ok());
    // The recursive baseline has both models (tests/recursive_baseline.rs).
    assert_eq!(
        solver_for(&m, SolverKind::Recursive).unwrap().name(),
        "recursive"
    );
}

/// Straight strand: `r(s) = s n0`, the root frame everywhere, and the point Jacobian in
/// closed form. Segment `p` starting at `s_p`, length `l`, seen from `s` beyond its end:
/// `dr/dk0 = 0`, `dr/dk1 = -l (s - s_p - l/2) n2`, `dr/dk2 = +l (s - s_p - l/2) n1`; from
/// inside it at `u = s - s_p`: `-u^2/2 n2` and `u^2/2 n1` (first-order bending of an arc).
#[test]
fn kinematics_at_zero_curvature() {
    let mut m = cantilever3(3);
    m.lengths = vec![0.01, 0.015, 0.025];
    let q = vec![0.0; 9];
    for s in [0.0, 0.004, 0.01, 0.02, 0.031, 0.05] {
        let (r, frame) = centreline(&m, &q, s);
        assert!((r - Vector3::new(s, 0.0, 0.0)).norm() < 1e-17, "{s}: {r}");
        assert!((frame - Matrix3::identity()).abs().max() < 1e-16);
    }
    let s = 0.04; // inside the last segment, u = 0.015
    let jac = point_jacobian(&m, &q, s);
    let starts = m.segment_starts();
    for (p, (&l, &start)) in m.lengths.iter().zip(&starts).enumerate() {
        let arm = if p < 2 {
            l * (s - start - 0.5 * l)
        } else {
            0.5 * (s - start).powi(2)
        };
        let want = [Vector3::zeros(), -arm * Vector3::z(), arm * Vector3::y()];
        for (j, want) in want.iter().enumerate() {
            let got = jac.column(3 * p + j);
            assert!(
                (got - want).norm() < 1e-18,
                "segment {p} coordinate {j}: {got}"
            );
        }
    }
}

/// Constant Darboux vector `w` in every segment: the centreline is the helix about the
/// world axis `a = R0 w / |w|`, with curvature `sqrt(k1^2 + k2^2)` and torsion `k0`:
/// `r(s) = (a.t0) s a + sin(|w| s)/|w| t_perp + (1 - cos(|w| s))/|w| a x t_perp`.
#[test]
fn constant_curvature_is_the_closed_form_helix() {
    let w = Vector3::new(40.0, 150.0, -90.0); // rad/m; |w| L = 9.2 rad: 1.5 turns
    let mut m = cantilever3(4);
    m.lengths = vec![0.005, 0.02, 0.01, 0.015];
    m.root_frame = hairhandle::scene::root_frame(Vector3::new(0.3, -0.2, -1.0), None).unwrap();
    m.root = Vector3::new(0.01, 0.02, 0.03);
    let q: Vec<f64> = (0..4).flat_map(|_| [w.x, w.y, w.z]).collect();
    let big = w.norm();
    let a = m.root_frame * w / big;
    let t0 = m.root_frame.column(0).into_owned();
    let perp = t0 - a * a.dot(&t0);
    let mut worst = 0.0f64;
    for i in 0..=100 {
        let s = L * i as f64 / 100.0;
        let exact = m.root
            + a * a.dot(&t0) * s
            + perp * ((big * s).sin() / big)
            + a.cross(&perp) * ((1.0 - (big * s).cos()) / big);
        worst = worst.max((centreline(&m, &q, s).0 - exact).norm());
    }
    println!("helix: largest centreline error {worst:e} m");
    // Measured 8.5e-18 m; rounding of sin/cos at |w| s ~ 9 allows 1e-14 L = 5e-16 m.
    assert!(worst < 1e-14 * L, "{worst:e}");
    // Curvature and torsion of the same curve, by central differences of r(s) at mid-length.
    let (h, s) = (1e-4, 0.5 * L);
    let r = |s: f64| centreline(&m, &q, s).0;
    let (d1, d2) = (
        (r(s + h) - r(s - h)) / (2.0 * h),
        (r(s + h) - 2.0 * r(s) + r(s - h)) / (h * h),
    );
    let d3 =
        (r(s + 2.0 * h) - 2.0 * r(s + h) + 2.0 * r(s - h) - r(s - 2.0 * h)) / (2.0 * h.powi(3));
    let kappa = d1.cross(&d2).norm() / d1.norm().powi(3);
    let tau = d1.cross(&d2).dot(&d3) / d1.cross(&d2).norm_squared();
    // O(h^2 |w|^2) = 3e-4 relative truncation of the differences.
    assert!(
        (kappa / w.y.hypot(w.z) - 1.0).abs() < 1e-3,
        "curvature {kappa}"
    );
    assert!((tau / w.x - 1.0).abs() < 1e-2, "torsion {tau}");
}

/// A random 3-DOF strand with every term: gravity, drag, rotational inertia, rest curvature.
fn random_model(n: usize, rng: &mut Rng) -> StrandModel {
    let mut m = cantilever3(n);
    m.lengths = (0..n)
        .map(|_| L / n as f64 * (1.0 + 0.3 * rng.next()))
        .collect();
    m.root_frame = hairhandle::scene::root_frame(Vector3::new(0.4, 0.3, -1.0), None).unwrap();
    m.rho_i = HairType::GA1.properties().rho_i;
    m.gamma = 1e-11;
    m.nu = 1e-4;
    m.rest = (0..3 * n).map(|_| 50.0 * rng.next()).collect();
    m
}

/// Independent references inside the oracle: its static generalized force is minus the
/// gradient of its potential energy (central differences of `energy`), and its mass matrix
/// is the Hessian of its kinetic energy in `v` (`T = v^T M v / 2`, from the positions'
/// time derivatives, not from the projections the residual uses).
#[test]
fn oracle_forces_and_mass_matrix_match_its_energies() {
    let mut rng = Rng(7);
    let (mut worst_f, mut worst_t) = (0.0f64, 0.0f64);
    for n in [1, 3, 5] {
        let m = random_model(n, &mut rng);
        let d = m.dofs();
        let q: Vec<f64> = (0..d).map(|_| 80.0 * rng.next()).collect();
        let mut hw = Handwritten::new(m.clone());
        let mut f = vec![0.0; d];
        hw.forces(&q, &vec![0.0; d], &mut f);
        let potential = |q: &[f64]| {
            let e = energy(&m, q, &vec![0.0; d]);
            e.elastic + e.gravity
        };
        let scale = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let h = 1e-4;
        for i in 0..d {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[i] += h;
            qm[i] -= h;
            let grad = (potential(&qp) - potential(&qm)) / (2.0 * h);
            worst_f = worst_f.max((f[i] + grad).abs() / scale);
            // Central differences: truncation O(h^2) and cancellation, measured 1.4e-10 of
            // the largest force; bound 1e-8.
            assert!(
                (f[i] + grad).abs() < 1e-8 * scale,
                "n {n} coordinate {i}: {} vs {}",
                f[i],
                -grad
            );
        }
        let mut mass = DMatrix::zeros(d, d);
        hw.mass_matrix(&q, &mut mass);
        for _ in 0..3 {
            let v: Vec<f64> = (0..d).map(|_| rng.next()).collect();
            let vv = DVector::from_column_slice(&v);
            let t = 0.5 * (vv.transpose() * &mass * &vv)[(0, 0)];
            let kinetic = energy(&m, &q, &v).kinetic;
            worst_t = worst_t.max((t / kinetic - 1.0).abs());
            // Both are the same quadrature sum: agreement to rounding (measured 5.6e-16).
            assert!((t / kinetic - 1.0).abs() < 5e-14, "n {n}: {t} vs {kinetic}");
        }
    }
    println!(
        "forces against -dU/dq: {worst_f:e} of the largest; v^T M v / 2 against T: {worst_t:e}"
    );
}

/// Static tip deflection of a horizontal cantilever without gravity under a small tip force
/// `F` along `dir`, and the twist at the tip, on the hand-written oracle.
fn tip_deflection(m: &StrandModel, force: Vector3<f64>) -> Vector3<f64> {
    let mut hw = Handwritten::new(m.clone());
    hw.set_contact(Some(PointForce { s: L, force })).unwrap();
    let q0 = vec![0.0; m.dofs()];
    let q = equilibrium_under_load(&mut hw, &mut NoLoad, 0.0, &q0, 1e-22).expect("equilibrium");
    centreline(m, &q, L).0 - Vector3::new(L, 0.0, 0.0)
}

/// Beam theory in both planes: `delta = F L^3 / (3 EI)` with the plane's own stiffness. The
/// discrete model's curvature per segment is the mean of the moment `F (L - s)` over it, so
/// to first order in `F` its deflection is `F L^3/(3 EI) (1 - 1/(4 N^2))` (the integral of
/// piecewise-constant curvature times the lever `L - s`): checked against both.
#[test]
fn tip_load_deflection_in_both_planes() {
    let e = HairType::GA1.row().ellipticity;
    for n in [4, 8, 16] {
        let mut m = cantilever3(n);
        m.gravity = Vector3::zeros();
        // F L^2 / EI = 1e-4: the geometric nonlinearity is O(1e-8) relative.
        let f = 1e-4 * m.ei / (L * L);
        let soft = tip_deflection(&m, Vector3::new(0.0, 0.0, -f));
        let stiff = tip_deflection(&m, Vector3::new(0.0, -f, 0.0));
        let discrete = 1.0 - 1.0 / (4.0 * (n * n) as f64);
        let beam_soft = f * L.powi(3) / (3.0 * m.ei);
        let beam_stiff = f * L.powi(3) / (3.0 * ei2(&m));
        let (rs, rt) = (-soft.z / beam_soft, -stiff.y / beam_stiff);
        println!(
            "N = {n}: delta / (F L^3/3EI) soft {rs:.9}, stiff {rt:.9}, discrete form {discrete:.9}; \
             stiffness ratio {:.9} (e^2 = {:.9}); off-plane {:e} {:e} m",
            soft.z / stiff.y,
            e * e,
            soft.y,
            stiff.z
        );
        // Measured |ratio - discrete form| <= 1e-9 (the O(F^2) nonlinearity): allow 1e-7.
        assert!((rs - discrete).abs() < 1e-7 && (rt - discrete).abs() < 1e-7);
        // Continuum beam theory to the stated discretisation error.
        assert!((rs - 1.0).abs() < 1.01 / (4.0 * (n * n) as f64));
        // The stiff plane is e^2 stiffer (measured 2.1025000 = e^2 to the 9 digits printed).
        assert!((soft.z / stiff.y / (e * e) - 1.0).abs() < 1e-7);
        // A load in one principal plane does not move the strand out of it.
        assert!(soft.y.abs() < 1e-12 * soft.z.abs() && stiff.z.abs() < 1e-12 * stiff.y.abs());
    }
}

/// Bending frequencies of the 3-DOF model linearised about the straight, unloaded state, for
/// the coordinates `idx` (the `k1` or the `k2` of every segment).
fn plane_frequencies(m: &StrandModel, idx: &[usize]) -> Vec<f64> {
    let d = m.dofs();
    let mut mass = DMatrix::zeros(d, d);
    Handwritten::new(m.clone()).mass_matrix(&vec![0.0; d], &mut mass);
    let mbb = mass.select_rows(idx).select_columns(idx);
    let k = m.stiffness();
    let kbb = DMatrix::from_diagonal(&DVector::from_iterator(
        idx.len(),
        idx.iter().map(|&i| k[i]),
    ));
    let linv = mbb
        .cholesky()
        .expect("positive definite")
        .l()
        .try_inverse()
        .unwrap();
    let mut w: Vec<f64> = (&linv * kbb * linv.transpose())
        .symmetric_eigenvalues()
        .iter()
        .map(|x| x.sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

#[test]
fn small_oscillation_frequencies_in_both_planes() {
    let e = HairType::GA1.row().ellipticity;
    let mut last = vec![];
    for n in [10, 20, 40] {
        let mut m = cantilever3(n);
        m.gravity = Vector3::zeros();
        let d = m.dofs();
        let mut mass = DMatrix::zeros(d, d);
        Handwritten::new(m.clone()).mass_matrix(&vec![0.0; d], &mut mass);
        let k1: Vec<usize> = (0..n).map(|i| 3 * i + 1).collect();
        let k2: Vec<usize> = (0..n).map(|i| 3 * i + 2).collect();
        // Straight: the two planes decouple exactly (dr/dk1 along n2, dr/dk2 along n1).
        let cross = mass.select_rows(&k1).select_columns(&k2).abs().max();
        assert!(cross < 1e-15 * mass.abs().max(), "{cross:e}");
        let (soft, stiff) = (plane_frequencies(&m, &k1), plane_frequencies(&m, &k2));
        let mut errs = vec![];
        for mode in 0..3 {
            let ws = cantilever_omega(mode, m.ei, m.rho_a, L);
            let wt = cantilever_omega(mode, ei2(&m), m.rho_a, L);
            errs.push((
                (soft[mode] / ws - 1.0).abs(),
                (stiff[mode] / wt - 1.0).abs(),
            ));
            // Same mass in both planes: frequencies in the ratio sqrt(EI2/EI) = e exactly.
            // Measured at most 7e-11 (the eigen-solver's rounding of two equal blocks).
            let ratio = stiff[mode] / soft[mode] / e - 1.0;
            assert!(ratio.abs() < 1e-9, "mode {mode}: ratio / e - 1 = {ratio:e}");
        }
        println!(
            "N = {n}: relative errors (soft, stiff) of modes 1-3 against Euler-Bernoulli {errs:?}"
        );
        last = errs;
    }
    // Same bounds as the 2-DOF model's test at N = 40 (second-order convergence).
    for (mode, (s, t)) in last.iter().enumerate() {
        let bound = [1e-3, 3e-3, 1e-2][mode];
        assert!(*s < bound && *t < bound, "mode {mode}: {s:e} {t:e}");
    }
}

fn tolerances(rtol: f64) -> Tolerances {
    Tolerances {
        rtol,
        atol: rtol * 1e-2,
        analytic_jacobian: true,
    }
}

#[test]
fn energy_is_conserved_without_damping() {
    // A curly strand bent in both planes, no damping or drag; rotational inertia keeps M
    // regular. Released at its rest shape, gravity sets all three coordinates moving.
    let n = 5;
    let mut m = StrandModel::uniform(HairType::GC3, 0.06, n).with_bending(Bending::Both {
        ei2: HairType::GC3.properties().ei2,
    });
    m.rest = (0..n).flat_map(|_| [30.0, 120.0, -60.0]).collect();
    m.gamma = 0.0;
    m.nu = 0.0;
    m.rho_i = HairType::GC3.properties().rho_i;
    let q0 = m.rest.clone();
    let mut drifts = vec![];
    for rtol in [1e-6, 1e-8] {
        let mut run =
            Integrator::new(Box::new(Handwritten::new(m.clone())), &q0, tolerances(rtol)).unwrap();
        let e0 = run.energy().total();
        let (mut drift, mut swing) = (0.0f64, 0.0f64);
        for i in 1..=50 {
            run.advance_to(i as f64 * 2e-3).unwrap();
            let e = run.energy();
            drift = drift.max((e.total() - e0).abs());
            swing = swing.max(e.kinetic);
        }
        drifts.push(drift / swing);
    }
    println!("3-DOF relative energy drift for rtol 1e-6, 1e-8: {drifts:?}");
    // Measured 4.6e-9 and 1.4e-11 of the largest kinetic energy: it shrinks with the
    // tolerance; bounds 100 times above.
    assert!(drifts[1] < drifts[0] && drifts[0] < 5e-7, "{drifts:?}");
    assert!(drifts[1] < 1.5e-9, "{drifts:?}");
}

/// The 2-DOF model of the same strand: the 3-DOF one without `k2`.
fn two_dof(m: &StrandModel) -> StrandModel {
    m.clone().with_bending(Bending::MajorAxis)
}

/// The exact limit, term by term: at states with `k2 = k2' = k2'' = 0` the 3-DOF oracle's
/// residual, iteration matrix, mass matrix and forces restricted to `(k0, k1)` are the 2-DOF
/// equations (with gravity, drag, rotational inertia, damping, rest curvature and a contact):
/// those of the 2-DOF oracle (its own closed form of the segment map) and, as an
/// independent derivation, those of the generated 2-DOF solver (Symbolica). The generated
/// 3-DOF solver (its own kernel set) gives the generated 2-DOF equations the same way.
#[test]
fn k2_held_at_zero_gives_the_2dof_equations() {
    let mut rng = Rng(11);
    let mut worst = [0.0f64; 4];
    let mut worst_gen = [0.0f64; 4];
    let mut worst_gen3 = [0.0f64; 4];
    for n in [1, 2, 4, 7] {
        let mut m3 = random_model(n, &mut rng);
        for seg in 0..n {
            m3.rest[3 * seg + 2] = 0.0;
        }
        let m2 = two_dof(&m3);
        let d2 = 2 * n;
        let contact = Some(PointForce {
            s: 0.7 * m3.length(),
            force: Vector3::new(1e-6, -2e-6, 3e-6),
        });
        let (mut h2, mut h3) = (Handwritten::new(m2.clone()), Handwritten::new(m3.clone()));
        h2.set_contact(contact).unwrap();
        h3.set_contact(contact).unwrap();
        let mut gen = solver_for(&m2, SolverKind::Generated).expect("a g4 kernel set with contact");
        gen.set_contact(contact).unwrap();
        let mut gen3 = solver_for(&m3, SolverKind::Generated).expect("a 3-DOF set with contact");
        gen3.set_contact(contact).unwrap();
        let rand = |k: f64, rng: &mut Rng| (0..d2).map(|_| k * rng.next()).collect::<Vec<_>>();
        let (q, v, qp, vp) = (
            rand(60.0, &mut rng),
            rand(5.0, &mut rng),
            rand(5.0, &mut rng),
            rand(100.0, &mut rng),
        );
        let y2: Vec<f64> = q.iter().chain(&v).copied().collect();
        let yp2: Vec<f64> = qp.iter().chain(&vp).copied().collect();
        let rel = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            a.iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
                / scale
        };
        // The dynamic rows (the kinematic rows q' - v are trivially equal and far larger).
        let three = at_k2_zero(&mut h3, &y2, &yp2, 1234.0);
        let two_gen = planar_quantities(gen.as_mut(), &y2, &yp2, 1234.0);
        let e = planar_differences(&three, &planar_quantities(&mut h2, &y2, &yp2, 1234.0), rel);
        let eg = planar_differences(&three, &two_gen, rel);
        let eg3 = planar_differences(&at_k2_zero(gen3.as_mut(), &y2, &yp2, 1234.0), &two_gen, rel);
        for i in 0..4 {
            worst[i] = worst[i].max(e[i]);
            worst_gen[i] = worst_gen[i].max(eg[i]);
            worst_gen3[i] = worst_gen3[i].max(eg3[i]);
        }
    }
    println!("k2 = 0, generated 3-DOF against generated 2-DOF: residual {:e}, Jacobian {:e}, mass matrix {:e}, forces {:e}", worst_gen3[0], worst_gen3[1], worst_gen3[2], worst_gen3[3]);
    println!("k2 = 0 against the generated 2-DOF solver: residual {:e}, Jacobian {:e}, mass matrix {:e}, forces {:e}", worst_gen[0], worst_gen[1], worst_gen[2], worst_gen[3]);
    println!("k2 = 0: largest relative differences, residual {:e}, Jacobian {:e}, mass matrix {:e}, forces {:e}", worst[0], worst[1], worst[2], worst[3]);
    // The 2-DOF oracle evaluates its own closed form (`segment_map`), the 3-DOF one the
    // general form with exact zeros for every k2 term; the generated solver another order
    // again: rounding only (measured at most 1.3e-16 and 3.4e-16 of the largest entry).
    assert!(worst.iter().all(|&w| w < 3e-14), "{worst:?}");
    assert!(worst_gen.iter().all(|&w| w < 3e-14), "{worst_gen:?}");
    // Two Symbolica derivations (the 3-DOF set's k2 terms vanish exactly at k2 = 0), optimised
    // into different programs: rounding only (measured at most 1.8e-16 of the largest entry,
    // the Jacobian; bound 56 times above).
    assert!(worst_gen3.iter().all(|&w| w < 1e-14), "{worst_gen3:?}");
}

/// `EI2 -> infinity`: the static shape of a strand loaded in both planes tends to the 2-DOF
/// model's as `1/EI2` (the `k2` of every segment is its moment over `EI2`).
#[test]
fn infinite_minor_axis_stiffness_gives_the_2dof_statics() {
    let n = 6;
    let mut m3 = cantilever3(n);
    m3.gravity = Vector3::zeros();
    let force = Vector3::new(0.0, -3e-7, -1e-6);
    let tip = |m: &StrandModel| {
        let mut hw = Handwritten::new(m.clone());
        hw.set_contact(Some(PointForce { s: L, force })).unwrap();
        let q0 = vec![0.0; m.dofs()];
        let q = equilibrium_under_load(&mut hw, &mut NoLoad, 0.0, &q0, 1e-23).expect("equilibrium");
        centreline(m, &q, L).0
    };
    let r2 = tip(&two_dof(&m3));
    let gaps: Vec<f64> = [1.0, 1e2, 1e4, 1e6]
        .iter()
        .map(|&k| {
            m3.bending = Bending::Both { ei2: k * m3.ei };
            (tip(&m3) - r2).norm()
        })
        .collect();
    println!("tip gap to the 2-DOF model for EI2/EI = 1, 1e2, 1e4, 1e6: {gaps:?} m");
    // First order in 1/EI2: each factor 100 in EI2 shrinks the gap about 100 times.
    for w in gaps.windows(2).skip(1) {
        let ratio = w[0] / w[1];
        assert!((50.0..200.0).contains(&ratio), "{gaps:?}");
    }
    assert!(gaps[3] < 1e-6 * gaps[0], "{gaps:?}");
}

/// A motion in the soft plane (gravity in the plane of `n0` and `n2`, released from straight):
/// the 3-DOF model keeps `k0 = k2 = 0` by symmetry, and its centreline follows the 2-DOF
/// model's to the integrator's tolerance.
#[test]
fn in_plane_motion_agrees_with_the_2dof_model() {
    let n = 6;
    let mut m3 = cantilever3(n);
    m3.gamma = 0.0;
    m3.rho_i = HairType::GA1.properties().rho_i;
    let m2 = two_dof(&m3);
    let tol = tolerances(1e-9);
    let mut run3 = Integrator::new(
        Box::new(Handwritten::new(m3.clone())),
        &vec![0.0; 3 * n],
        tol,
    )
    .unwrap();
    let mut run2 = Integrator::new(
        Box::new(Handwritten::new(m2.clone())),
        &vec![0.0; 2 * n],
        tol,
    )
    .unwrap();
    let (mut worst, mut off_plane, mut sag) = (0.0f64, 0.0f64, 0.0f64);
    for i in 1..=20 {
        let t = i as f64 * 5e-3;
        let q3 = run3.advance_to(t).unwrap().0.to_vec();
        let q2 = run2.advance_to(t).unwrap().0.to_vec();
        for k in 0..=10 {
            let s = L * k as f64 / 10.0;
            let (a, b) = (centreline(&m3, &q3, s).0, centreline(&m2, &q2, s).0);
            worst = worst.max((a - b).norm());
            sag = sag.max(-b.z);
        }
        off_plane = off_plane.max((0..n).fold(0.0f64, |m, s| {
            m.max(q3[3 * s].abs()).max(q3[3 * s + 2].abs())
        }));
    }
    println!("in-plane motion over 0.1 s: largest centreline gap {worst:e} m (sag up to {sag:e} m), largest |k0|, |k2| {off_plane:e} rad/m");
    // Two IDA runs at rtol 1e-9 of the same equations (measured gap 1.6e-14 m, 1e-12 of the
    // 15 mm sag; k0, k2 stay at 2e-14 rad/m, rounding): bounds 100 times above.
    assert!(worst < 1e-10 * sag, "{worst:e} vs {sag:e}");
    assert!(off_plane < 1e-11, "{off_plane:e}");
}

/// The scene selects the model; the section fields set both stiffnesses (`EI` scaled with
/// `I1 ~ d^4 / e^3` from the hair type's row, `EI2 = e^2 EI`), and the rest shapes get a
/// zero third curvature.
#[test]
fn scene_selects_the_model_and_its_section() {
    let scene = |extra: &str| {
        let text = format!(
            "[simulation]\nduration = 1.0\noutput_interval = 0.1\n\n[[strand]]\nhair = \"GA1\"\nlength = 0.05\nsegments = 3\n{extra}\n"
        );
        hairhandle::scene::Scene::parse(&text, "test").map(|s| s.strands[0].clone())
    };
    let (m2, q2) = scene("rest = \"curly\"").unwrap();
    assert_eq!((m2.bending, q2.len()), (Bending::MajorAxis, 6));
    assert_eq!(
        m2,
        scene("model = \"super-helix-2\"\nrest = \"curly\"")
            .unwrap()
            .0
    );
    let (m3, q3) = scene("model = \"super-helix-3\"\nrest = \"curly\"").unwrap();
    assert_eq!(q3, [40.0, 200.0, 0.0].repeat(3));
    let p = HairType::GA1.properties();
    assert_eq!((m3.ei, ei2(&m3), m3.rho_a), (p.ei, p.ei2, p.rho_a));
    let (m, _) = scene("model = \"super-helix-3\"\ndiameter = 179.0\nellipticity = 1.0").unwrap();
    // d doubled (89.5 -> 179 um), round: EI = EI_table * 2^4 * 1.45^3, EI2 = EI.
    let want = p.ei * 16.0 * 1.45f64.powi(3);
    assert!((m.ei / want - 1.0).abs() < 1e-12 && (ei2(&m) / m.ei - 1.0).abs() < 1e-15);
    let (m, q) = scene(
        "model = \"super-helix-3\"\nrest_curvatures = [1, 2, 3, 4, 5, 6, 7, 8, 9]\nei = 1e-9",
    )
    .unwrap();
    assert_eq!(q, (1..=9).map(f64::from).collect::<Vec<_>>());
    assert!((ei2(&m) - 1.45f64.powi(2) * 1e-9).abs() < 1e-24);
}
