//! Dynamic validation with IDA: cantilever frequencies, energy conservation, equilibrium
//! reached by integration, and hard cases (straight release, very curly) without failures.

use hairhandle::dynamics::{Handwritten, StrandDynamics};
use hairhandle::integrate::{Integrator, Tolerances};
use hairhandle::model::kinematics::centreline;
use hairhandle::model::{HairType, StrandModel};
use hairhandle::statics::equilibrium;
use hairhandle::validation::cantilever_omega;
use nalgebra::{DMatrix, Matrix3, Vector3};

const L: f64 = 0.05;

fn cantilever(n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GA1, L, n);
    m.root_frame = Matrix3::identity();
    m
}

/// Bending frequencies (rad/s) of the discrete model linearised about the straight,
/// unloaded state: generalized eigenvalues of (K_bb, M_bb) over the bend coordinates (the
/// twist coordinates carry no inertia there and decouple).
fn discrete_frequencies(model: &StrandModel) -> Vec<f64> {
    let n = model.segments();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    let mut solver = Handwritten::new(model.clone());
    solver.mass_matrix(&vec![0.0; 2 * n], &mut m);
    let bends: Vec<usize> = (0..n).map(|i| 2 * i + 1).collect();
    let mbb = m.select_rows(&bends).select_columns(&bends);
    let k = model.stiffness();
    let kbb = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        n,
        bends.iter().map(|&i| k[i]),
    ));
    let chol = mbb.cholesky().expect("bend inertia is positive definite");
    let linv = chol.l().try_inverse().expect("regular");
    let a = &linv * kbb * linv.transpose();
    let mut w: Vec<f64> = a.symmetric_eigenvalues().iter().map(|x| x.sqrt()).collect();
    w.sort_by(f64::total_cmp);
    w
}

#[test]
fn first_three_frequencies_converge_to_beam_theory() {
    let mut errors = vec![vec![]; 3];
    for n in [5, 10, 20, 40] {
        let mut model = cantilever(n);
        model.gravity = Vector3::zeros();
        let w = discrete_frequencies(&model);
        for mode in 0..3 {
            let exact = cantilever_omega(mode, model.ei, model.rho_a, L);
            errors[mode].push((w[mode] / exact - 1.0).abs());
        }
    }
    for (mode, e) in errors.iter().enumerate() {
        let orders: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!(
            "mode {}: relative errors {e:?}, orders {orders:?}",
            mode + 1
        );
        // Second order once a mode is resolved (a few segments per half wave).
        assert!(
            orders.last().copied().unwrap_or(0.0) > 1.8,
            "mode {mode}: {orders:?}"
        );
        assert!(
            e[3] < [1e-3, 3e-3, 1e-2][mode],
            "mode {mode} at N=40: {}",
            e[3]
        );
    }
}

#[test]
fn ida_oscillation_has_the_discrete_first_frequency() {
    // Time domain check of the eigen-analysis above: a small bend of the first mode shape,
    // no gravity, damping or drag; rotational inertia keeps M regular (it shifts the
    // frequency by (radius of gyration / L)^2 ~ 1e-7).
    let n = 8;
    let mut model = cantilever(n);
    model.gravity = Vector3::zeros();
    model.gamma = 0.0;
    model.nu = 0.0;
    model.rho_i = HairType::GA1.properties().rho_i;
    let omega = discrete_frequencies(&model)[0];
    let period = 2.0 * std::f64::consts::PI / omega;
    // Static shape under a tip-ish load approximates mode 1 closely; use uniform bend.
    let q0: Vec<f64> = (0..2 * n)
        .map(|i| if i % 2 == 1 { 1e-3 } else { 0.0 })
        .collect();
    let tol = Tolerances {
        rtol: 1e-9,
        atol: 1e-12,
        analytic_jacobian: true,
    };
    let mut run = Integrator::new(Box::new(Handwritten::new(model.clone())), &q0, tol).unwrap();
    // Upward zero crossings of the tip height over 3 periods, located by linear interpolation.
    let steps = 600;
    let dt = 3.0 * period / steps as f64;
    let mut prev = centreline(&model, &q0, L).0.z;
    let mut crossings = vec![];
    for i in 1..=steps {
        let t = i as f64 * dt;
        let (q, _) = run.advance_to(t).unwrap();
        let z = centreline(&model, q, L).0.z;
        if prev < 0.0 && z >= 0.0 {
            crossings.push(t - dt * z / (z - prev));
        }
        prev = z;
    }
    assert!(crossings.len() >= 2, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    // The uniform-bend start excites higher modes by a few per cent of amplitude; they
    // shift zero crossings by well under 1 % of the period.
    assert!(
        (measured / period - 1.0).abs() < 1e-2,
        "period {measured} vs {period}"
    );
}

#[test]
fn energy_is_conserved_and_drift_shrinks_with_tolerance() {
    // No damping, drag or contact; curly rest shape plus rotational inertia keep M regular.
    let n = 6;
    let mut model = StrandModel::uniform(HairType::GC3, 0.06, n);
    model.rest = (0..2 * n)
        .map(|i| if i % 2 == 0 { 30.0 } else { 120.0 })
        .collect();
    model.gamma = 0.0;
    model.nu = 0.0;
    model.rho_i = HairType::GC3.properties().rho_i;
    let q0 = model.rest.clone();
    let mut drifts = vec![];
    for rtol in [1e-5, 1e-7, 1e-9] {
        let tol = Tolerances {
            rtol,
            atol: rtol * 1e-2,
            analytic_jacobian: true,
        };
        let mut run = Integrator::new(Box::new(Handwritten::new(model.clone())), &q0, tol).unwrap();
        let e0 = run.energy().total();
        let (mut drift, mut swing) = (0.0f64, 0.0f64);
        for i in 1..=100 {
            run.advance_to(i as f64 * 2e-3).unwrap();
            let e = run.energy();
            drift = drift.max((e.total() - e0).abs());
            swing = swing.max(e.kinetic);
        }
        // Relative to the largest kinetic energy: the energy that is being exchanged.
        drifts.push(drift / swing);
    }
    println!("relative energy drift for rtol 1e-5, 1e-7, 1e-9: {drifts:?}");
    assert!(
        drifts[0] < 1e-2 && drifts[1] < drifts[0] && drifts[2] < drifts[1],
        "{drifts:?}"
    );
    assert!(drifts[2] < 1e-5, "{drifts:?}");
}

#[test]
fn integration_with_damping_settles_on_the_static_equilibrium() {
    // Two independent routes to the same state: Newton on f(q, 0) = 0 and IDA over time.
    let n = 6;
    let mut model = cantilever(n);
    model.gamma = 5e-10; // critically-ish damped: settles within ~0.5 s
    model.nu = 5e-4;
    let statics = equilibrium(&model, &vec![0.0; 2 * n], 1, 1e-14).unwrap();
    let tol = Tolerances {
        rtol: 1e-8,
        atol: 1e-10,
        analytic_jacobian: true,
    };
    let mut run = Integrator::new(
        Box::new(Handwritten::new(model.clone())),
        &vec![0.0; 2 * n],
        tol,
    )
    .unwrap();
    let (q, v) = run.advance_to(3.0).unwrap();
    let tip_ida = centreline(&model, q, L).0;
    let tip_static = centreline(&model, &statics, L).0;
    assert!(v.iter().all(|x| x.abs() < 1e-3), "not at rest: {v:?}");
    // The tip sags by about 9 mm (alpha = w L^3 / EI = 1.3). Residual motion after 3 s and
    // IDA's global error at rtol 1e-8 leave a few nm (measured 5e-9 m); allow 1e-7 m, 1e-5
    // of the deflection.
    let gap = (tip_ida - tip_static).norm();
    assert!(gap < 1e-7, "tip gap {gap:e} m: {tip_ida} vs {tip_static}");
}

#[test]
fn straight_release_and_very_curly_strands_run_without_failures() {
    // Straight strand released from 17 degrees: M is singular (twist moves no mass), the
    // null rows are algebraic (index 1 thanks to internal friction).
    let mut straight = StrandModel::uniform(HairType::H1, 0.1, 10);
    straight.root_frame =
        hairhandle::scene::root_frame(Vector3::new(0.3, 0.0, -1.0), None).unwrap();
    let mut curly = StrandModel::uniform(HairType::GC3, 0.1, 10);
    curly.rest = (0..20)
        .map(|i| if i % 2 == 0 { 100.0 } else { 500.0 })
        .collect();
    for (name, model, min_move) in [("straight", straight, 1e-2), ("curly 500/m", curly, 1e-4)] {
        let q0 = model.rest.clone();
        let tip0 = centreline(&model, &q0, model.length()).0;
        let mut run = Integrator::new(
            Box::new(Handwritten::new(model)),
            &q0,
            Tolerances::default(),
        )
        .unwrap();
        for i in 1..=20 {
            let (q, v) = run
                .advance_to(i as f64 * 0.01)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                q.iter().chain(v).all(|x| x.is_finite()),
                "{name}: non-finite state"
            );
        }
        // Both start out of equilibrium and must actually move: the tilted strand swings by
        // centimetres in 0.2 s, the stiff 1.9 mm-radius helix sags by a few tenths of a mm.
        let moved = (run.centreline(1).last().unwrap() - tip0).norm();
        assert!(moved > min_move, "{name}: tip moved only {moved:e} m");
        let s = run.counters().unwrap();
        println!(
            "{name}: {} steps, {} error-test and {} convergence failures",
            s.steps, s.error_test_fails, s.nonlinear_conv_fails
        );
        assert!(s.steps > 0);
    }
}
