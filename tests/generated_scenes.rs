//! The example scenes integrated with IDA: generated solver against the hand-written one.
//!
//! Both solvers compute the same equations to ~1e-14 (tests/generated_agreement.rs), so IDA
//! takes (nearly) the same steps; rounding differences can only change step-size decisions,
//! and each run's global error is then of the order of the tolerances. Measured at t = 0.02 s
//! (relative to |q|): cantilever 2.3e-7 (0.23 rtol), long 1.2e-8, curly 3e-10, hanging 4e-10,
//! wisp 1e-13. The trajectories must agree within 3 (rtol |q| + atol): 13 times the worst.

use hairhandle::integrate::{Integrator, Tolerances};
use hairhandle::scene::Scene;
use hairhandle::solver::{solver_for_needs, SolverKind};
use std::path::Path;

#[test]
fn scenes_agree_with_handwritten() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for file in files
        .iter()
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
    {
        let scene = Scene::load(file).unwrap_or_else(|e| panic!("{e}"));
        let (model, q0) = scene.strands[0].clone();
        let tol = Tolerances {
            rtol: 1e-6,
            atol: 1e-8,
            analytic_jacobian: true,
        };
        let t_end = scene.duration.min(0.02);
        let mut ends = Vec::new();
        for kind in [SolverKind::Generated, SolverKind::Handwritten] {
            let dynamics = solver_for_needs(&model, kind, false).unwrap_or_else(|e| panic!("{e}"));
            let mut run = Integrator::new(dynamics, &q0, tol).unwrap();
            let (q, _) = run.advance_to(t_end).unwrap();
            ends.push(q.to_vec());
        }
        let diff: f64 = ends[0]
            .iter()
            .zip(&ends[1])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm: f64 = ends[1].iter().map(|b| b * b).sum::<f64>().sqrt();
        let bound = 3.0 * (tol.rtol * norm + tol.atol);
        eprintln!(
            "{}: |q_gen - q_hw| = {diff:.2e} (bound {bound:.2e}) at t = {t_end}",
            file.display()
        );
        assert!(
            diff <= bound,
            "{}: trajectories differ by {diff:e} > {bound:e}",
            file.display()
        );
    }
}
