//! The generated recursion over every compiled-in kernel set (both models: each set runs on a
//! model with its coordinates per segment), at several segment counts,
//! both kinds of lengths and with and without the run-time terms, against the hand-written
//! oracle on random states.
//!
//! Both compute the same discrete equations (`docs/discretisation.md`) with exact derivatives,
//! by different algorithms (generated: Symbolica-derived per-segment kernels in the start
//! frame, `f_m` family inputs; hand-written: Taylor jets and duals in the world frame). They
//! agree up to rounding: measured worst 5.6e-13 relative (a Jacobian of N = 2 with given
//! lengths), residuals about 1e-14; the tolerance 1e-11 relative to the norm of each quantity
//! is 18 times the worst. A wrong term of any size relative to the others shows as 1e-3 or more.
//! The 3-DOF sets are held to `TOL_3DOF` (their Jacobians round to 3.3e-12).

mod common;

use common::{
    compare, contact_for, jacobian_vs_differences, model_with_terms, state, Rng, TOL_3DOF,
};
use hairhandle::solver::spec::{Lengths, Model, SolverSpec, Terms};
use hairhandle::solver::{generated_with, kernel_sets, kernel_sets_of, set_key, KernelSet};

/// Relative agreement demanded of a 2-DOF set (see the module documentation).
const TOL: f64 = 1e-11;

/// The generated Jacobian against central differences of the generated residual.
fn central_differences(case: &Case, seed: u64) {
    let spec = case.spec;
    let mut rng = Rng(seed);
    let coords = set_key(case.set).model.coords();
    let model = model_with_terms(
        coords,
        spec.segments,
        spec.lengths,
        spec.terms,
        true,
        &mut rng,
    );
    let mut gen = generated_with(case.set, &model, spec.terms.contact).unwrap();
    if spec.terms.contact {
        gen.set_contact(Some(contact_for(&model, &mut rng)))
            .unwrap();
    }
    let (y, yp) = state(&model, 0, &mut rng);
    // 1e-7 relative to the norm: the difference quotients are good to about 1e-9 of it (see
    // the step choice); an error in one derivative term is of the order of the term itself.
    let e = jacobian_vs_differences(gen.as_mut(), &y, &yp, 37.0);
    assert!(
        e < 1e-7,
        "{}: jacobian vs central differences: {e:e}",
        spec.name()
    );
}

/// One configuration of the recursion: a kernel set and what the run-time data make of it.
struct Case {
    set: &'static KernelSet,
    spec: SolverSpec,
}

/// Every kernel set at N = 1, 2, 5, 13 (prime, no committed file ever had it) and 24; with
/// all run-time terms (gravity, rest, damping) and uniform lengths, and with none of them and
/// given lengths.
fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    for set in kernel_sets() {
        for n in [1, 2, 5, 13, 24] {
            for (lengths, runtime) in [(Lengths::Uniform, true), (Lengths::Given, false)] {
                let terms = Terms {
                    gravity: runtime,
                    rest: runtime,
                    damping: runtime,
                    ..set.key.terms()
                };
                v.push(Case {
                    set,
                    spec: SolverSpec {
                        segments: n,
                        quadrature: set.key.quadrature,
                        lengths,
                        terms,
                    },
                });
            }
        }
    }
    v
}

#[test]
fn generated_jacobian_matches_central_differences() {
    for (i, case) in cases().iter().enumerate() {
        central_differences(case, 99 + i as u64);
    }
}

#[test]
fn every_kernel_set_matches_handwritten() {
    // The three shipped sets of each model; a test that found none would prove nothing.
    for model in Model::ALL {
        assert!(
            kernel_sets_of(model).len() >= 3,
            "{} kernel sets compiled in: {:?}",
            model.name(),
            kernel_sets()
        );
    }
    for (i, case) in cases().iter().enumerate() {
        let tol = match set_key(case.set).model {
            Model::SuperHelix2 => TOL,
            Model::SuperHelix3 => TOL_3DOF,
        };
        let a = compare(case.set, case.spec, true, 17 + i as u64, tol);
        let b = compare(case.set, case.spec, false, 1017 + i as u64, tol);
        let w: Vec<String> = a
            .iter()
            .zip(b)
            .map(|(x, y)| format!("{:.1e}", x.max(y)))
            .collect();
        eprintln!(
            "{:<44} {:<36} worst relative difference: residual {}, jacobian {}, mass {}, forces {}, placement {}",
            case.spec.name(),
            set_key(case.set).name(),
            w[0],
            w[1],
            w[2],
            w[3],
            w[4]
        );
    }
}
