//! Every segment count runs at generated speed with no regeneration; a model no compiled
//! kernel set covers gets an error that names the regeneration command (never a panic or a
//! silent fallback); each solver names the equations it uses.

use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::spec::MAX_SEGMENTS;
use hairhandle::solver::{solver_for, solver_for_needs, SolverError, SolverKind};

#[test]
fn every_segment_count_has_a_generated_solver() {
    for n in 1..=MAX_SEGMENTS {
        let model = StrandModel::uniform(HairType::GA1, 0.1, n);
        let mut s =
            solver_for(&model, SolverKind::Generated).unwrap_or_else(|e| panic!("N = {n}: {e}"));
        assert_eq!(s.name(), format!("generated n{n}-g4-uniform-gravity+drag+contact+rotinertia+damping (kernels-g4-drag+rotinertia+contact)"));
        // It evaluates: the hanging straight strand at rest feels only gravity.
        let d = 2 * n;
        let (y, yp) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
        let mut res = vec![f64::NAN; 2 * d];
        s.residual(&y, &yp, &mut res);
        assert!(res.iter().all(|r| r.is_finite()), "N = {n}");
    }
}

#[test]
fn the_cheapest_covering_set_is_chosen_and_named() {
    let mut m = StrandModel::uniform(HairType::GA1, 0.1, 24);
    m.nu = 0.0;
    let s = solver_for_needs(&m, SolverKind::Generated, false).unwrap();
    assert_eq!(
        s.name(),
        "generated n24-g4-uniform-gravity+damping (kernels-g4-plain)"
    );
    m.nu = 1e-5;
    let s = solver_for_needs(&m, SolverKind::Generated, false).unwrap();
    assert_eq!(
        s.name(),
        "generated n24-g4-uniform-gravity+drag+damping (kernels-g4-drag)"
    );
    m.lengths = (1..=24).map(|i| 0.1 * i as f64 / 300.0).collect();
    let s = solver_for_needs(&m, SolverKind::Generated, false).unwrap();
    assert_eq!(
        s.name(),
        "generated n24-g4-given-gravity+drag+damping (kernels-g4-drag)"
    );
}

#[test]
fn missing_kernel_set_names_the_command() {
    let mut m = StrandModel::uniform(HairType::GA1, 0.1, 3);
    m.quadrature = 6;
    let err = solver_for(&m, SolverKind::Generated)
        .err()
        .expect("no g6 kernel set is committed");
    assert!(matches!(err, SolverError::NotGenerated { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains(
            "cargo run -p hairhandle-codegen --release -- --quadrature 6 --terms drag,contact"
        ),
        "{msg}"
    );
    assert!(msg.contains("kernels-g6-drag+contact"), "{msg}");
    // The hand-written solver serves any quadrature.
    assert!(solver_for(&m, SolverKind::Handwritten).is_ok());
}
