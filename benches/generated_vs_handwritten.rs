//! Generated against hand-written strand dynamics, 2-DOF and 3-DOF Super-Helix, per segment
//! count N = 1, 2, 5, 10, 20, 50: residual, Jacobian and one IDA step (the mean over `STEPS`
//! consecutive steps, so that Jacobian evaluations and LU factorisations enter at IDA's own
//! cadence). Three solvers per model: the generated recursion (`generated`), the plain-f64
//! recursive baseline (`recursive`) and the dual-number oracle (`handwritten`). Benchmark ids
//! are `GROUP/MODEL-SOLVER/N`, e.g. `jacobian/3dof-recursive/10`.
//!
//! `cargo bench --bench generated_vs_handwritten` (add `-- 3dof` or `-- residual/2dof` to
//! filter). `HAIRHANDLE_BENCH_QUICK=1` runs the whole set with short settings (10 samples,
//! 0.2 s warm-up, 0.5 s measurement, 50 IDA steps per batch instead of 200): 16 minutes on
//! the 2-vCPU machine at load 8, most of it the oracle at N >= 20 (README, "Generated against
//! hand-written, 2-DOF and 3-DOF"). The model is a
//! full-feature GA1 strand (gravity, drag, rest curvature, rotational inertia, internal
//! damping; 3-DOF: `EI2 = e^2 EI` from Table 1) with a contact force, in a moderately curved
//! state; the generated 2-DOF solver is the recursion over
//! `kernels-g4-drag+rotinertia+contact`. The generated 3-DOF solver comes through the same
//! constructor (`solver_for_needs`); a build without it prints that it is not compiled in and
//! measures the other two.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use hairhandle::dynamics::{Handwritten, PointForce, Recursive, StrandDynamics, StrandProblem};
use hairhandle::ida::{Ida, IdaOptions, Tolerance};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::{DMatrix, Vector3};
use std::hint::black_box;
use std::time::Duration;

/// Segment counts of the comparison.
const SEGMENTS: [usize; 6] = [1, 2, 5, 10, 20, 50];

/// Whether `HAIRHANDLE_BENCH_QUICK` asks for the short run.
fn quick() -> bool {
    std::env::var_os("HAIRHANDLE_BENCH_QUICK").is_some()
}

/// The two models, by the label of their benchmark ids.
const MODELS: [(&str, bool); 2] = [("2dof", false), ("3dof", true)];

/// The full-feature strand of `n` segments, 3-DOF if `three`.
fn model(n: usize, three: bool) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GA1, 0.1, n);
    if three {
        let bending = Bending::elliptic(m.ei, HairType::GA1.row().ellipticity);
        m = m.with_bending(bending);
    }
    m.rho_i = 1e-13;
    m.rest = (0..m.dofs())
        .map(|i| 20.0 * ((i as f64) * 0.7).sin())
        .collect();
    m
}

/// A moderately curved moving state `(y, y')` of `dofs` coordinates.
fn state(dofs: usize) -> (Vec<f64>, Vec<f64>) {
    let f = |i: usize, s: f64| s * ((i as f64 * 1.37 + s).sin());
    let y: Vec<f64> = (0..2 * dofs)
        .map(|i| if i < dofs { f(i, 30.0) } else { f(i, 5.0) })
        .collect();
    let yp: Vec<f64> = (0..2 * dofs).map(|i| f(i, 50.0)).collect();
    (y, yp)
}

/// The solver names of the comparison, in the order of [`solvers`].
const SOLVERS: [&str; 3] = ["generated", "recursive", "handwritten"];

/// The solvers of [`SOLVERS`] for `model(n, three)` with the contact force set, or the
/// reason one does not exist for this model.
fn solvers(n: usize, three: bool) -> [Result<Box<dyn StrandDynamics>, String>; 3] {
    let m = model(n, three);
    let mut all: [Result<Box<dyn StrandDynamics>, String>; 3] = [
        solver_for_needs(&m, SolverKind::Generated, true).map_err(|e| e.to_string()),
        Ok(Box::new(
            Recursive::new(m.clone()).expect("a recursion for both models"),
        )),
        Ok(Box::new(Handwritten::new(m.clone()))),
    ];
    let c = Some(PointForce {
        s: 0.6 * m.length(),
        force: Vector3::new(1e-4, -2e-4, 5e-5),
    });
    for s in all.iter_mut().flatten() {
        s.set_contact(c)
            .expect("every solver here has the contact term");
    }
    all
}

fn bench(c: &mut Criterion) {
    for (label, three) in MODELS {
        // Said once per model, before its rows, when a solver is missing.
        if let Err(why) = &solvers(1, three)[0] {
            eprintln!(
                "generated {label} solver is not compiled in ({why}): its rows are not measured"
            );
        }
        for n in SEGMENTS {
            let mut all = solvers(n, three);
            let d = model(n, three).dofs();
            let (y, yp) = state(d);
            let mut res = vec![0.0; 2 * d];
            let mut group = c.benchmark_group("residual");
            for (name, s) in SOLVERS.iter().zip(all.iter_mut()) {
                let Ok(s) = s else { continue };
                group.bench_function(BenchmarkId::new(format!("{label}-{name}"), n), |b| {
                    b.iter(|| s.residual(black_box(&y), black_box(&yp), &mut res))
                });
            }
            group.finish();
            let mut jac = DMatrix::zeros(2 * d, 2 * d);
            let mut group = c.benchmark_group("jacobian");
            for (name, s) in SOLVERS.iter().zip(all.iter_mut()) {
                let Ok(s) = s else { continue };
                group.bench_function(BenchmarkId::new(format!("{label}-{name}"), n), |b| {
                    b.iter(|| s.jacobian(black_box(120.0), black_box(&y), black_box(&yp), &mut jac))
                });
            }
            group.finish();
            ida_steps(c, label, n, three);
        }
    }
}

/// Internal IDA steps per measured batch (divide the batch time by this for one step).
fn steps() -> usize {
    if quick() {
        50
    } else {
        200
    }
}

/// Steps taken before measuring, so that the batch sees IDA's steady order and step size.
const WARM_STEPS: usize = 50;

/// An integrator for the released strand, advanced by `WARM_STEPS` steps.
fn warm_ida(dynamics: Box<dyn StrandDynamics>) -> Ida<StrandProblem> {
    let d = dynamics.model().dofs();
    let mut problem = StrandProblem::new(dynamics);
    let (y, _) = state(d);
    let q0: Vec<f64> = y[..d]
        .iter()
        .chain(std::iter::repeat_n(&0.0, d))
        .copied()
        .collect();
    let (y0, yp0) = problem
        .consistent_start(0.0, &q0)
        .expect("consistent start");
    let opts = IdaOptions {
        rtol: 1e-6,
        atol: Tolerance::Scalar(1e-8),
        use_analytic_jacobian: true,
        ..IdaOptions::default()
    };
    let mut ida = Ida::new(problem, 0.0, &y0, &yp0, &opts).expect("IDA set-up");
    for _ in 0..WARM_STEPS {
        ida.step(10.0).expect("warm-up step");
    }
    ida
}

/// `steps()` consecutive IDA steps from the same warmed state (BDF predictor, Newton
/// iterations with residuals, Jacobian and LU when IDA asks for them); the criterion time is
/// per batch, and the counters printed say how many residuals and Jacobians a batch holds.
fn ida_steps(c: &mut Criterion, label: &str, n: usize, three: bool) {
    let steps = steps();
    let mut group = c.benchmark_group(format!("ida_{steps}_steps"));
    for (index, which) in SOLVERS.iter().enumerate() {
        let make = || {
            let dynamics = solvers(n, three)
                .into_iter()
                .nth(index)
                .and_then(Result::ok);
            dynamics.map(warm_ida)
        };
        // The same work for all: counters of one batch, for the README.
        let Some(mut probe) = make() else { continue };
        let before = probe.stats().expect("stats");
        for _ in 0..steps {
            probe.step(10.0).expect("step");
        }
        let after = probe.stats().expect("stats");
        eprintln!(
            "ida {label}-{which} N={n}: per {steps} steps {} residuals, {} Jacobians, h = {:.2e} s",
            after.residual_evals - before.residual_evals,
            after.jacobian_evals - before.jacobian_evals,
            after.last_step
        );
        group.bench_function(BenchmarkId::new(format!("{label}-{which}"), n), |b| {
            b.iter_batched(
                || make().expect("made once already"),
                |mut ida| {
                    for _ in 0..steps {
                        ida.step(10.0).expect("step");
                    }
                    ida
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// Criterion settings: the default run, or the quick one of `HAIRHANDLE_BENCH_QUICK`.
fn config() -> Criterion {
    let c = Criterion::default();
    if quick() {
        c.sample_size(10)
            .warm_up_time(Duration::from_millis(200))
            .measurement_time(Duration::from_millis(500))
    } else {
        c.sample_size(20)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2))
    }
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench
}
criterion_main!(benches);
