//! A reduced kernel set against the full one, and the selection between them.
//!
//! `kernels-g4-plain` has no drag, contact or rotational inertia in its code; on a model that
//! has none of them it must give the full set's results. The two are different optimised
//! programs of the same expressions (the absent terms' coefficients are zero in the full
//! one), so they agree to rounding: 1e-12 relative to the norm is a few hundred ulps of the
//! largest terms.

mod common;

use common::rel;
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::KernelSet;
use hairhandle::solver::{
    find_kernels, generated_with, kernel_sets, required_terms, set_key, solver_for,
    solver_for_needs, SolverKind,
};
use nalgebra::DMatrix;

fn hanging(n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::H1, 0.1, n);
    m.nu = 0.0; // no drag; gravity and internal damping stay
    m
}

fn by_name(name: &str) -> &'static KernelSet {
    kernel_sets()
        .into_iter()
        .find(|k| set_key(k).name() == name)
        .expect(name)
}

#[test]
fn reduced_matches_full_on_its_scene() {
    let model = hanging(10);
    let mut reduced = generated_with(by_name("kernels-g4-plain"), &model, false).unwrap();
    let mut full =
        generated_with(by_name("kernels-g4-drag+rotinertia+contact"), &model, false).unwrap();
    let d = model.dofs();
    for trial in 0..5 {
        let y: Vec<f64> = (0..2 * d)
            .map(|i| 40.0 * ((i * 7 + trial) as f64 * 0.61).sin())
            .collect();
        let yp: Vec<f64> = (0..2 * d)
            .map(|i| 300.0 * ((i * 3 + trial) as f64 * 1.37).cos())
            .collect();
        let (mut r1, mut r2) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
        reduced.residual(&y, &yp, &mut r1);
        full.residual(&y, &yp, &mut r2);
        assert!(rel(&r1, &r2) < 1e-12, "residual {:e}", rel(&r1, &r2));
        let (mut j1, mut j2) = (DMatrix::zeros(2 * d, 2 * d), DMatrix::zeros(2 * d, 2 * d));
        reduced.jacobian(55.0, &y, &yp, &mut j1);
        full.jacobian(55.0, &y, &yp, &mut j2);
        assert!(rel(j1.as_slice(), j2.as_slice()) < 1e-12, "jacobian");
        let (mut m1, mut m2) = (DMatrix::zeros(d, d), DMatrix::zeros(d, d));
        reduced.mass_matrix(&y[..d], &mut m1);
        full.mass_matrix(&y[..d], &mut m2);
        assert!(rel(m1.as_slice(), m2.as_slice()) < 1e-12, "mass matrix");
        let (mut f1, mut f2) = (vec![0.0; d], vec![0.0; d]);
        reduced.forces(&y[..d], &y[d..], &mut f1);
        full.forces(&y[..d], &y[d..], &mut f2);
        assert!(rel(&f1, &f2) < 1e-12, "forces");
    }
}

#[test]
fn selection_picks_the_cheapest_cover() {
    let model = hanging(10);
    // Without a contact the plain set covers the model.
    let k = find_kernels(&model, required_terms(&model, false)).unwrap();
    assert_eq!(k.key.name(), "kernels-g4-plain");
    assert_eq!(
        solver_for_needs(&model, SolverKind::Generated, false)
            .unwrap()
            .name(),
        "generated n10-g4-uniform-gravity+damping (kernels-g4-plain)"
    );
    // A contact needs the full set; drag the next cheapest cover.
    assert!(solver_for(&model, SolverKind::Generated)
        .unwrap()
        .name()
        .ends_with("(kernels-g4-drag+rotinertia+contact)"));
    let mut dragged = model.clone();
    dragged.nu = 1e-5;
    assert!(solver_for_needs(&dragged, SolverKind::Generated, false)
        .unwrap()
        .name()
        .ends_with("(kernels-g4-drag)"));
    dragged.rho_i = 1e-13;
    assert!(solver_for_needs(&dragged, SolverKind::Generated, false)
        .unwrap()
        .name()
        .ends_with("(kernels-g4-drag+rotinertia+contact)"));
    assert_eq!(
        solver_for(&model, SolverKind::Handwritten).unwrap().name(),
        "handwritten"
    );
    // Each reduced set has fewer operations per residual kernel than the full one. (Between
    // the two reduced sets the optimiser's Horner search decides: plain has 1513, drag 1425.)
    let ops = |name: &str| {
        by_name(name)
            .ops
            .iter()
            .find(|(k, _)| *k == "fwd")
            .unwrap()
            .1
    };
    let full = ops("kernels-g4-drag+rotinertia+contact");
    assert!(ops("kernels-g4-plain") < full && ops("kernels-g4-drag") < full);
}

#[test]
fn reduced_solver_refuses_a_contact() {
    let model = hanging(10);
    let mut s = solver_for_needs(&model, SolverKind::Generated, false).unwrap();
    let err = s
        .set_contact(Some(hairhandle::dynamics::PointForce {
            s: 0.05,
            force: nalgebra::Vector3::new(0.0, 0.0, 1e-3),
        }))
        .unwrap_err();
    assert!(
        err.to_string().contains("without the contact term"),
        "{err}"
    );
    assert!(err.solver.contains("kernels-g4-plain"), "{}", err.solver);
    // Clearing is always fine, and the solver still works.
    s.set_contact(None).unwrap();
    // A haptic strand refuses such a solver at construction, not at the first touch.
    let d = model.dofs();
    let e = hairhandle::interaction::CoupledStrand::new(
        s,
        0.0,
        &vec![0.0; d],
        &vec![0.0; d],
        1e-6,
        1e-8,
    )
    .err()
    .expect("refused");
    assert!(e.to_string().contains("without the contact term"), "{e}");
}
