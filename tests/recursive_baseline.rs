//! The recursive hand-written solver (`Recursive`, plain f64) against the dual-number oracle
//! (`Handwritten`) and the generated solver on random states, and its Jacobian against central
//! differences of its own residual, for the 2-DOF and the 3-DOF Super-Helix.
//!
//! All three compute the same discrete equations (`docs/discretisation.md`) with exact
//! derivatives, by different algorithms (recursive: start-frame Newton-Euler with hand-derived
//! tangents; oracle: Taylor jets and duals in the world frame; generated: Symbolica-derived
//! kernels), so they agree up to rounding. A wrong term of any size relative to the others
//! shows as 1e-3 or more.
//!
//! Measured worst relative differences (residual, Jacobian, mass matrix, forces, placement),
//! over every configuration of `configs`, unit and real parameters, four kinds of state,
//! contact on and off, 2-DOF model:
//!
//! | N  | vs handwritten                          | vs generated                            |
//! |----|-----------------------------------------|-----------------------------------------|
//! | 1  | 1.8e-15 2.5e-15 9.1e-16 1.4e-15 1.2e-15 | 1.9e-15 3.1e-14 3.2e-15 1.9e-15 6.2e-15 |
//! | 2  | 1.1e-15 2.9e-15 9.6e-16 1.4e-15 4.5e-15 | 1.5e-15 1.1e-14 6.2e-15 1.7e-15 8.5e-15 |
//! | 5  | 3.2e-15 6.8e-15 1.4e-15 2.9e-15 7.5e-15 | 5.5e-15 1.6e-13 6.3e-15 4.1e-15 5.2e-15 |
//! | 13 | 3.0e-15 2.2e-15 5.0e-15 2.8e-15 1.1e-14 | 3.8e-15 1.1e-13 1.7e-15 3.7e-15 1.1e-14 |
//! | 24 | 8.4e-15 3.7e-15 4.5e-15 8.5e-15 1.1e-14 | 9.3e-16 7.4e-15 1.3e-15 1.2e-15 5.8e-15 |
//!
//! The 3-DOF model against the 3-DOF oracle, the same configurations:
//!
//! | N  | vs handwritten                          |
//! |----|-----------------------------------------|
//! | 1  | 1.4e-15 1.5e-15 7.8e-16 1.4e-15 2.3e-15 |
//! | 2  | 1.3e-15 2.2e-15 7.2e-16 1.3e-15 4.7e-15 |
//! | 5  | 3.7e-15 1.8e-15 1.4e-15 1.5e-15 4.9e-15 |
//! | 10 | 4.5e-15 5.1e-15 3.3e-15 1.6e-15 6.4e-15 |
//! | 20 | 3.8e-15 3.8e-15 4.7e-15 3.5e-15 1.4e-14 |
//! | 50 | 5.0e-15 1.1e-14 1.7e-14 4.7e-15 3.6e-14 |
//!
//! The Jacobian against central differences, both models: worst 2.1e-9 relative (the
//! quotients' own error). With `k2 = 0` the 3-DOF recursion gives the 2-DOF one to 2e-16.
//! Under IDA, the recursive solver's motion matches the others' to the integrator's tolerance.

mod common;

use common::{
    assert_within, at_k2_zero, contact_for, differences, jacobian_vs_differences, model_for,
    planar_differences, planar_quantities, rel, state, worst_of, Config, Rng, Worst,
};
use hairhandle::dynamics::{Handwritten, PointForce, Recursive, StrandDynamics};
use hairhandle::integrate::{Integrator, Settings, Tolerances};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::Vector3;

/// Relative agreement demanded of the oracle: 18 times the worst measured (1.1e-14).
const TOL_HANDWRITTEN: f64 = 2e-13;
/// Relative agreement demanded of the generated solver: 12 times the worst measured (1.6e-13,
/// its Jacobians; the rest is as close as the oracle).
const TOL_GENERATED: f64 = 2e-12;
/// Jacobian against central differences: 48 times the worst measured (2.1e-9).
const TOL_DIFFERENCES: f64 = 1e-7;

/// Agreement demanded of the 3-DOF recursion with the 3-DOF oracle: 14 times the worst
/// measured (3.6e-14, a placement at N = 50; see the module documentation).
const TOL_3DOF: f64 = 5e-13;

/// The configurations tested at every N: all terms on a curly GA1 strand with contact; no
/// rotational inertia (singular-capable mass matrix) with contact; rotational inertia without
/// drag, damping or contact; nothing but inertia and elasticity with given lengths; other
/// quadratures (against the oracle only: the generated sets are 4-point).
fn configs(three: bool) -> Vec<Config> {
    let all = Config {
        three,
        ..Config::ALL
    };
    vec![
        all,
        Config {
            hair: HairType::H1,
            rot_inertia: false,
            ..all
        },
        Config {
            hair: HairType::H2,
            drag: false,
            damping: false,
            contact: false,
            given_lengths: true,
            ..all
        },
        Config {
            hair: HairType::GC3,
            gravity: false,
            drag: false,
            rest: false,
            damping: false,
            rot_inertia: false,
            contact: false,
            given_lengths: true,
            ..all
        },
        Config {
            quadrature: 2,
            ..all
        },
        Config {
            hair: HairType::H2,
            quadrature: 7,
            rot_inertia: false,
            ..all
        },
    ]
}

const SEGMENTS: [usize; 5] = [1, 2, 5, 13, 24];

/// Worst differences against both references over every configuration, unit and real
/// parameters, four kinds of state and contact on and off, at `n` segments (the generated
/// solver only where a kernel set covers the model: 2-DOF, 4 Gauss points; the 3-DOF model
/// to `TOL_3DOF`).
fn worst_at(n: usize, three: bool) -> (Worst, Worst) {
    let tol = if three { TOL_3DOF } else { TOL_HANDWRITTEN };
    let (mut vs_oracle, mut vs_generated) = ([0.0f64; 5], [0.0f64; 5]);
    for (ci, base) in configs(three).iter().enumerate() {
        for unit in [true, false] {
            let c = Config { unit, ..*base };
            let mut rng = Rng(1 + 1000 * n as u64 + 10 * ci as u64 + unit as u64);
            let model = model_for(n, &c, &mut rng);
            let mut rec = Recursive::new(model.clone()).expect("a recursion for both models");
            let mut hw = Handwritten::new(model.clone());
            let mut gen = (c.quadrature == 4 && !three).then(|| {
                solver_for_needs(&model, SolverKind::Generated, true).expect("a g4 kernel set")
            });
            for kind in 0..4 {
                for trial in 0..2 {
                    let (y, yp) = state(&model, kind, &mut rng);
                    let contact = (c.contact && trial == 1).then(|| contact_for(&model, &mut rng));
                    let what = format!("N={n} {c:?} kind={kind} trial={trial}");
                    let e = differences(&mut rec, &mut hw, &model, &y, &yp, contact, &mut rng);
                    assert_within(&e, tol, &format!("{what} vs handwritten"));
                    worst_of(&mut vs_oracle, e);
                    if let Some(g) = gen.as_mut() {
                        let e =
                            differences(&mut rec, g.as_mut(), &model, &y, &yp, contact, &mut rng);
                        assert_within(&e, TOL_GENERATED, &format!("{what} vs generated"));
                        worst_of(&mut vs_generated, e);
                    }
                }
            }
        }
    }
    (vs_oracle, vs_generated)
}

fn show(w: Worst) -> String {
    w.map(|x| format!("{x:.1e}")).join(" ")
}

#[test]
fn recursive_matches_handwritten_and_generated() {
    for n in SEGMENTS {
        let (a, b) = worst_at(n, false);
        eprintln!("N={n:<3} worst relative difference (residual jacobian mass forces placement): vs handwritten {}, vs generated {}", show(a), show(b));
    }
}

/// The 3-DOF model at N = 1 .. 50 against the 3-DOF oracle, every configuration of `configs`.
#[test]
fn recursive_3dof_matches_the_oracle() {
    for n in [1, 2, 5, 10, 20, 50] {
        let (a, _) = worst_at(n, true);
        eprintln!("3-DOF N={n:<3} worst relative difference (residual jacobian mass forces placement) vs handwritten: {}", show(a));
    }
}

/// Central differences of the recursive residual against the recursive Jacobian.
fn central_differences(n: usize, c: &Config, kind: usize, seed: u64) -> f64 {
    let mut rng = Rng(seed);
    let model = model_for(n, c, &mut rng);
    let mut rec = Recursive::new(model.clone()).expect("a recursion for both models");
    if c.contact {
        rec.set_contact(Some(contact_for(&model, &mut rng)))
            .unwrap();
    }
    let (y, yp) = state(&model, kind, &mut rng);
    jacobian_vs_differences(&mut rec, &y, &yp, 37.0)
}

#[test]
fn recursive_jacobian_matches_central_differences() {
    // Relative to the norm: the difference quotients are good to about 1e-9 of it (see the step
    // choice); an error in one derivative term is of the order of the term itself.
    let mut worst = 0.0f64;
    for (n, three) in SEGMENTS.iter().flat_map(|&n| [(n, false), (n, true)]) {
        for (ci, c) in configs(three).iter().enumerate() {
            let c = Config { unit: true, ..*c };
            for kind in [0, 1, 3] {
                let e = central_differences(n, &c, kind, 99 + 7 * n as u64 + ci as u64);
                worst = worst.max(e);
                assert!(e < TOL_DIFFERENCES, "N={n} {c:?} kind={kind}: {e:e}");
            }
        }
    }
    eprintln!("jacobian vs central differences: worst relative difference {worst:.1e}");
}

#[test]
fn recursive_is_selectable_by_name() {
    let kind: SolverKind = "recursive".parse().unwrap();
    assert_eq!(kind, SolverKind::Recursive);
    assert_eq!(kind.to_string(), "recursive");
    let model = StrandModel::uniform(HairType::GA1, 0.1, 7);
    let s = solver_for_needs(&model, kind, true).unwrap();
    assert_eq!(s.name(), "recursive");
    // Any quadrature and term: no kernel set is needed.
    let mut m = model;
    m.quadrature = 8;
    m.rho_i = 1e-13;
    assert!(solver_for_needs(&m, SolverKind::Recursive, true).is_ok());
    let err = "recursiv".parse::<SolverKind>().unwrap_err();
    assert!(err.contains("`recursive`"), "{err}");
}

/// A constant push across the strand (a few times its weight).
const PUSH: PointForce = PointForce {
    s: 0.07,
    force: Vector3::new(2e-5, -1e-5, 0.0),
};

/// The final state of a 6-segment H1 strand with every term (of the 3-DOF model if `three`),
/// released from rest in its curly rest shape with its root tilted, pushed for 0.05 s, under
/// IDA (rtol 1e-10) with `kind`'s analytic Jacobian.
fn pushed_strand(kind: SolverKind, three: bool) -> Vec<f64> {
    let mut rng = Rng(5);
    let c = Config {
        hair: HairType::H1,
        ..configs(three)[0]
    };
    let model = model_for(6, &c, &mut rng);
    let q0 = model.rest.clone();
    let v0 = vec![0.0; model.dofs()];
    let settings = Settings::with_tolerances(Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
        analytic_jacobian: true,
    });
    let eq = solver_for_needs(&model, kind, true).unwrap();
    let mut run = Integrator::start(eq, PUSH, 0.0, &q0, &v0, &settings).unwrap();
    let (q, v) = run.advance_to(0.05).unwrap();
    [q, v].concat()
}

#[test]
fn recursive_integrates_like_generated_and_handwritten() {
    // The same equations to rounding; what remains is the integrator's: rounding-level
    // differences change IDA's step sequence. Measured at rtol 1e-10: recursive vs generated
    // 4.0e-11, vs handwritten 4.0e-11 (generated vs handwritten 4.6e-11, the same size);
    // the tolerance 1e-9 is 25 times that. A wrong term shows as its share of the motion.
    let rec = pushed_strand(SolverKind::Recursive, false);
    for kind in [SolverKind::Generated, SolverKind::Handwritten] {
        let e = rel(&rec, &pushed_strand(kind, false));
        eprintln!("recursive vs {kind} after 0.05 s under IDA: {e:.1e} relative");
        assert!(e < 1e-9, "{kind}: {e:e}");
    }
}

#[test]
fn recursive_3dof_integrates_like_the_oracle() {
    // As above for the 3-DOF model (no generated 3-DOF solver to compare with here). Measured
    // at rtol 1e-10: 4.7e-11 relative; the tolerance 1e-9 is the 2-DOF test's.
    let e = rel(
        &pushed_strand(SolverKind::Recursive, true),
        &pushed_strand(SolverKind::Handwritten, true),
    );
    eprintln!("3-DOF recursive vs handwritten after 0.05 s under IDA: {e:.1e} relative");
    assert!(e < 1e-9, "{e:e}");
}

/// The exact limit in the recursion itself: at states with `k2 = k2' = k2'' = 0` the 3-DOF
/// recursion's residual, iteration matrix, mass matrix and forces restricted to `(k0, k1)`
/// are the 2-DOF recursion's (its own planar closed forms and tangents), with every term and
/// a contact, at N = 1, 2, 5, 13.
#[test]
fn recursive_3dof_with_k2_zero_is_the_2dof_recursion() {
    let mut worst = [0.0f64; 4];
    for n in [1, 2, 5, 13] {
        let mut rng = Rng(77 + n as u64);
        let c = Config {
            unit: true,
            ..Config::ALL
        };
        let m2 = model_for(n, &c, &mut rng);
        // The minor-axis stiffness does not enter at k2 = 0 rows; any positive value.
        let m3 = m2.clone().with_bending(Bending::Both { ei2: 3.1 });
        let (mut r2s, mut r3s) = (
            Recursive::new(m2.clone()).unwrap(),
            Recursive::new(m3.clone()).unwrap(),
        );
        let contact = Some(contact_for(&m2, &mut rng));
        r2s.set_contact(contact).unwrap();
        r3s.set_contact(contact).unwrap();
        let (y, yp) = state(&m2, 0, &mut rng);
        let e = planar_differences(
            &at_k2_zero(&mut r3s, &y, &yp, 321.0),
            &planar_quantities(&mut r2s, &y, &yp, 321.0),
            rel,
        );
        for (w, e) in worst.iter_mut().zip(e) {
            *w = w.max(e);
        }
    }
    eprintln!("3-DOF recursion at k2 = 0 vs the 2-DOF recursion: residual {:.1e}, Jacobian {:.1e}, mass matrix {:.1e}, forces {:.1e}", worst[0], worst[1], worst[2], worst[3]);
    // Different closed forms of the same quantities (the spatial ones with exact zeros for
    // every k2 term): rounding only, measured at most 2.1e-16 (the Jacobian); 1e-14 demanded.
    assert!(worst.iter().all(|&w| w < 1e-14), "{worst:?}");
}
