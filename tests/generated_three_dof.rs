//! The generated 3-DOF Super-Helix (`kernels-sh3-*`: twist and both curvatures per segment,
//! derived by the same Symbolica pipeline as the 2-DOF sets) against the hand-written dual
//! oracle (`Handwritten`, the general segment map `segment_map_w`): residual, Jacobian, mass
//! matrix, forces, centreline and J(s) at N = 1, 2, 5, 10, 20 on random states, the gravity
//! and contact generalized forces on their own, and a short IDA run.
//!
//! The k2 = 0 limit of the generated 3-DOF solver against the generated 2-DOF one is in
//! `tests/three_dof.rs` (`k2_held_at_zero_gives_the_2dof_equations`), next to the oracle's.

mod common;

use common::{compare, model_with_terms, rel, state, Rng, TOL_3DOF as TOL};
use hairhandle::dynamics::{Handwritten, PointForce, StrandDynamics};
use hairhandle::integrate::{Integrator, Tolerances};
use hairhandle::model::kinematics::{centreline, point_jacobian};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::spec::{Lengths, Model, SolverSpec, Terms};
use hairhandle::solver::{kernel_sets_of, set_key, solver_for, solver_for_needs, SolverKind};
use nalgebra::{DVector, Vector3};

#[test]
fn every_3dof_set_matches_the_oracle() {
    let sets = kernel_sets_of(Model::SuperHelix3);
    // The three shipped 3-DOF sets (plain, drag, full): a run that found none proves nothing.
    assert!(sets.len() >= 3, "3-DOF sets compiled in: {}", sets.len());
    let mut worst = [0.0f64; 5];
    for (i, &set) in sets.iter().enumerate() {
        for n in [1, 2, 5, 10, 20] {
            for (lengths, runtime) in [(Lengths::Uniform, true), (Lengths::Given, false)] {
                let spec = SolverSpec {
                    segments: n,
                    quadrature: set.key.quadrature,
                    lengths,
                    terms: Terms {
                        gravity: runtime,
                        rest: runtime,
                        damping: runtime,
                        ..set.key.terms()
                    },
                };
                let seed = 7 + 100 * i as u64 + n as u64;
                for unit in [true, false] {
                    let w = compare(set, spec, unit, seed + unit as u64, TOL);
                    for (a, b) in worst.iter_mut().zip(w) {
                        *a = a.max(b);
                    }
                }
            }
        }
        eprintln!(
            "{}: worst relative difference so far: residual {:.1e}, jacobian {:.1e}, mass {:.1e}, forces {:.1e}, placement {:.1e}",
            set_key(set),
            worst[0],
            worst[1],
            worst[2],
            worst[3],
            worst[4]
        );
    }
}

/// A real 3-DOF hair with gravity only (no drag, damping, rest curvature or rotational
/// inertia), so that the forces at rest are the gravity and contact terms alone.
fn gravity_only(n: usize, rng: &mut Rng) -> StrandModel {
    let terms = Terms {
        gravity: true,
        ..Terms::NONE
    };
    model_with_terms(3, n, Lengths::Uniform, terms, false, rng)
}

/// Gravity's generalized force `sum w rhoA J(s)^T g` at rest, and a contact's `J(s_c)^T F`,
/// from the generated solver: against the oracle's forces and, for the contact, against the
/// oracle's point Jacobian (an independent kinematic derivation: duals through the segment
/// maps).
#[test]
fn gravity_and_contact_forces_match_the_oracle() {
    let mut rng = Rng(4242);
    let (mut worst_g, mut worst_c) = (0.0f64, 0.0f64);
    for n in [1, 2, 5, 10, 20] {
        let m = gravity_only(n, &mut rng);
        let d = m.dofs();
        let mut gen = solver_for(&m, SolverKind::Generated).unwrap();
        let mut hw = Handwritten::new(m.clone());
        for kind in 0..3 {
            let (y, _) = state(&m, kind, &mut rng);
            let (q, rest) = (&y[..d], vec![0.0; d]);
            let (mut fg, mut fh) = (vec![0.0; d], vec![0.0; d]);
            gen.forces(q, &rest, &mut fg);
            hw.forces(q, &rest, &mut fh);
            // Minus the elastic force, which both add the same way: gravity alone.
            let k = m.stiffness();
            let grav = |f: &[f64]| (0..d).map(|i| f[i] + k[i] * q[i]).collect::<Vec<_>>();
            worst_g = worst_g.max(rel(&grav(&fg), &grav(&fh)));
            let contact = PointForce {
                s: m.length() * (0.05 + 0.9 * rng.next()),
                force: Vector3::new(rng.sym(1e-4), rng.sym(1e-4), rng.sym(1e-4)),
            };
            gen.set_contact(Some(contact)).unwrap();
            let mut fc = vec![0.0; d];
            gen.forces(q, &rest, &mut fc);
            gen.set_contact(None).unwrap();
            let jtf = point_jacobian(&m, q, contact.s).transpose() * contact.force;
            let only: Vec<f64> = (0..d).map(|i| fc[i] - fg[i]).collect();
            worst_c = worst_c.max(rel(&only, jtf.as_slice()));
        }
    }
    println!("3-DOF generated forces: gravity {worst_g:e}, contact J^T F {worst_c:e} (relative)");
    // Rounding only: measured 1.6e-14 (gravity) and 6.2e-15 (contact, the difference of two
    // force vectors); bounds 60 and 80 times above.
    assert!(worst_g < 1e-12, "gravity: {worst_g:e}");
    assert!(worst_c < 5e-13, "contact: {worst_c:e}");
}

/// A short IDA run of the generated 3-DOF solver against the oracle's: a curly GC3 strand
/// with rest curvature in both planes, drag, damping and rotational inertia, released at
/// its rest shape so that gravity sets all three coordinates moving; centrelines compared
/// every 2 ms for 50 ms.
#[test]
fn ida_run_agrees_with_the_oracle() {
    let n = 6;
    let hair = HairType::GC3;
    let p = hair.properties();
    let mut m = StrandModel::uniform(hair, 0.06, n).with_bending(Bending::Both { ei2: p.ei2 });
    m.rest = (0..n).flat_map(|_| [30.0, 120.0, -60.0]).collect();
    m.rho_i = p.rho_i;
    let q0 = DVector::from_vec(m.rest.clone());
    let tol = Tolerances {
        rtol: 1e-9,
        atol: 1e-11,
        analytic_jacobian: true,
    };
    let gen = solver_for_needs(&m, SolverKind::Generated, false).unwrap();
    assert!(gen.name().contains("kernels-sh3-"), "{}", gen.name());
    let mut run_g = Integrator::new(gen, q0.as_slice(), tol).unwrap();
    let mut run_h =
        Integrator::new(Box::new(Handwritten::new(m.clone())), q0.as_slice(), tol).unwrap();
    let (mut gap, mut moved) = (0.0f64, 0.0f64);
    for i in 1..=25 {
        let t = i as f64 * 2e-3;
        let qg = run_g.advance_to(t).unwrap().0.to_vec();
        let qh = run_h.advance_to(t).unwrap().0.to_vec();
        for k in 0..=12 {
            let s = m.length() * k as f64 / 12.0;
            let (a, b) = (centreline(&m, &qg, s).0, centreline(&m, &qh, s).0);
            gap = gap.max((a - b).norm());
            moved = moved.max((b - centreline(&m, q0.as_slice(), s).0).norm());
        }
    }
    println!(
        "3-DOF IDA, generated vs oracle over 50 ms: centreline gap {gap:e} m, motion {moved:e} m"
    );
    assert!(moved > 1e-4, "the strand must move: {moved:e} m");
    // Two IDA runs at rtol 1e-9 of the same equations (rounding differences only): measured
    // 5.8e-13 m against 3.2e-3 m of motion, 1.8e-10 of it; bound 1e-8 of the motion, 55 times
    // above.
    assert!(gap < 1e-8 * moved, "{gap:e} vs {moved:e}");
}
