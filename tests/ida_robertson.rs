//! Robertson's chemical kinetics DAE, as in SUNDIALS' example `idaRoberts_dns`:
//!
//!   y1' = -0.04 y1 + 1e4 y2 y3
//!   y2' =  0.04 y1 - 1e4 y2 y3 - 3e7 y2^2
//!     0 =  y1 + y2 + y3 - 1,         y(0) = (1, 0, 0), y'(0) = (-0.04, 0.04, 0),
//!
//! with rtol = 1e-4 and atol = (1e-8, 1e-6, 1e-6), dense LU, outputs at 0.4, 4, ..., 4e10.
//!
//! References:
//! - `PUBLISHED`: the example's published output, file `examples/ida/serial/idaRoberts_dns.out`
//!   of LLNL/sundials (commit 201d92bb9d7eee54d65494f7a8ea50c1791616cb), printed to 5
//!   significant digits ("Tolerance parameters: rtol = 0.0001 atol = 1e-08 1e-06 1e-06").
//!   That run also locates roots (y1 = 1e-4, y3 = 0.01); IDA finds roots by interpolation,
//!   which does not change the steps it takes.
//! - `AT_4E10`: the high-accuracy solution at t = 4e10 (rtol 1e-8, atol 1e-14) hard-coded in
//!   the same example's `check_ans` (examples/ida/serial/idaRoberts_dns.c), which accepts a
//!   weighted RMS error below 1 with weights `rtol |ref| + 10 atol`.

use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaOptions, Tolerance};
use nalgebra::DMatrixViewMut;

struct Robertson {
    analytic: bool,
}

impl DaeProblem for Robertson {
    fn len(&self) -> usize {
        3
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        let rate = -0.04 * y[0] + 1e4 * y[1] * y[2];
        res[0] = rate - yp[0];
        res[1] = -rate - 3e7 * y[1] * y[1] - yp[1];
        res[2] = y[0] + y[1] + y[2] - 1.0;
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        self.analytic
    }
    fn jacobian(
        &mut self,
        _t: f64,
        cj: f64,
        y: &[f64],
        _yp: &[f64],
        mut j: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        // Rows: equations; columns: unknowns. dF/dy + cj dF/dy' with dF/dy' = -I on rows 0, 1.
        j[(0, 0)] = -0.04 - cj;
        j[(0, 1)] = 1e4 * y[2];
        j[(0, 2)] = 1e4 * y[1];
        j[(1, 0)] = 0.04;
        j[(1, 1)] = -1e4 * y[2] - 6e7 * y[1] - cj;
        j[(1, 2)] = -1e4 * y[1];
        j.row_mut(2).fill(1.0);
        Ok(())
    }
}

const RTOL: f64 = 1e-4;
const ATOL: [f64; 3] = [1e-8, 1e-6, 1e-6];

/// (t, y) rows of the published output used here.
const PUBLISHED: [(f64, [f64; 3]); 2] = [
    (0.4, [9.8517e-01, 3.3864e-05, 1.4794e-02]),
    (4e5, [4.9369e-03, 1.9842e-08, 9.9506e-01]),
];
#[allow(clippy::excessive_precision)] // Digits as written in the example.
const AT_4E10: [f64; 3] = [
    5.2083474251394888e-08,
    2.0833390772616859e-13,
    9.9999994791631752e-01,
];

fn robertson(analytic: bool) -> Ida<Robertson> {
    let opts = IdaOptions {
        rtol: RTOL,
        atol: Tolerance::Vector(ATOL.to_vec()),
        ..Default::default()
    };
    Ida::new(
        Robertson { analytic },
        0.0,
        &[1.0, 0.0, 0.0],
        &[-0.04, 0.04, 0.0],
        &opts,
    )
    .unwrap()
}

/// Largest componentwise error in units of `rtol |ref_i| + atol_scale * atol_i`.
fn weighted_error(y: &[f64], reference: &[f64; 3], atol_scale: f64) -> f64 {
    (0..3)
        .map(|i| (y[i] - reference[i]).abs() / (RTOL * reference[i].abs() + atol_scale * ATOL[i]))
        .fold(0.0, f64::max)
}

/// Runs through the example's output times 0.4, 4, ... up to `t_end`; returns the weighted
/// errors against `PUBLISHED`, the step count at each output, and the integrator.
fn run(analytic: bool, t_end: f64) -> (Vec<f64>, Vec<i64>, Ida<Robertson>) {
    let mut ida = robertson(analytic);
    let (mut errors, mut steps) = (Vec::new(), Vec::new());
    for t in (0..12)
        .map(|k| 0.4 * 10f64.powi(k))
        .take_while(|&t| t <= t_end)
    {
        let y = ida.solve_to(t).unwrap().y.to_vec();
        steps.push(ida.stats().unwrap().steps);
        // The algebraic equation holds to Newton accuracy, far below atol.
        assert!(
            (y.iter().sum::<f64>() - 1.0).abs() < 1e-10,
            "mass conservation: {y:?}"
        );
        if let Some((_, r)) = PUBLISHED.iter().find(|(tp, _)| *tp == t) {
            println!("analytic = {analytic}: t = {t:e}: y = {y:?}, published {r:?}");
            errors.push(weighted_error(&y, r, 1.0));
        }
    }
    (errors, steps, ida)
}

#[test]
fn analytic_jacobian_reproduces_published_output() {
    let (errors, steps, ida) = run(true, 4e10);
    // Same problem, tolerances, solver and (pinned) SUNDIALS 7.1.1 as the published run, so
    // IDA takes the very same steps (column "nst" of the published table) ...
    assert_eq!(
        steps,
        [29, 43, 68, 95, 126, 161, 202, 250, 293, 325, 348, 362]
    );
    // ... and the values agree up to the 5-digit rounding of the printout: at most half a
    // unit in the 5th digit, 5e-5 |ref| <= 0.5 (rtol |ref| + atol) in these weighted units.
    println!("weighted errors vs published {errors:?}");
    assert!(errors.iter().all(|&e| e <= 0.5), "{errors:?}");
    // At t = 4e10, against the example's own high-accuracy reference and acceptance test
    // (weights rtol |ref| + 10 atol; the max norm used here is stricter than its RMS norm).
    let e = weighted_error(ida.state().y, &AT_4E10, 10.0);
    println!("weighted error vs the 4e10 reference {e}");
    assert!(e < 1.0, "weighted error at 4e10: {e}");
    // The published "Final Run Statistics": steps, residual evaluations (nre + nreLS),
    // Jacobian evaluations, nonlinear iterations, error test and convergence failures.
    let s = ida.stats().unwrap();
    let published = (362, 537, 60, 537, 15, 5);
    let ours = (
        s.steps,
        s.total_residual_evals(),
        s.jacobian_evals,
        s.nonlinear_iters,
        s.error_test_fails,
        s.nonlinear_conv_fails,
    );
    assert_eq!(ours, published, "{s:?}");
    // Last step size, published as h = 7.5480e+09 in the t = 4e10 row.
    assert!((s.last_step / 7.5480e9 - 1.0).abs() < 1e-4, "{s:?}");
}

#[test]
fn difference_quotient_jacobian_agrees_but_costs_more() {
    let (dq_errors, _, dq) = run(false, 4e5);
    let (_, _, an) = run(true, 4e5);
    let (dq, an) = (dq.stats().unwrap(), an.stats().unwrap());
    println!("weighted errors vs published: {dq_errors:?}");
    println!("difference quotients: {dq:?}\nanalytic:             {an:?}");
    // A different Jacobian gives a different step sequence, hence an independent numerical
    // solution: its global error may be a few weighted units, since IDA keeps each step's
    // local error below about one unit (measured: 2.4 at t = 4e5, from y1).
    assert!(dq_errors.iter().all(|&e| e < 10.0), "{dq_errors:?}");
    // The difference-quotient Jacobian perturbs y2 ~ 1e-8 by 1/ewt ~ atol = 1e-6, so it is
    // inaccurate where y2 matters; Newton fails more often and IDA needs more, shorter steps.
    assert!(
        dq.steps > an.steps,
        "steps: dq {} vs analytic {}",
        dq.steps,
        an.steps
    );
    assert!(
        dq.nonlinear_conv_fails > an.nonlinear_conv_fails,
        "conv fails: {dq:?} {an:?}"
    );
    assert_eq!(an.jacobian_residual_evals, 0);
    assert!(
        dq.jacobian_residual_evals >= 3 * dq.jacobian_evals,
        "one residual per column"
    );
}

#[test]
fn difference_quotient_jacobian_stalls_later_as_a_typed_error() {
    // Beyond t ~ 1e6 the difference-quotient run settles at order 1 with a convergence
    // failure every other step (measured: 20 000 steps reach only t = 9e7), so IDA's default
    // limit of 500 steps per output ends it with IDA_TOO_MUCH_WORK, not a hang.
    let opts = IdaOptions {
        rtol: RTOL,
        atol: Tolerance::Vector(ATOL.to_vec()),
        ..Default::default()
    };
    let problem = Robertson { analytic: false };
    let mut ida = Ida::new(problem, 0.0, &[1.0, 0.0, 0.0], &[-0.04, 0.04, 0.0], &opts).unwrap();
    let err = (0..12).find_map(|k| ida.solve_to(0.4 * 10f64.powi(k)).err());
    match err {
        Some(hairhandle::ida::IdaError::Solver { flag, t, .. }) => {
            assert_eq!(flag, hairhandle::ida::IdaFlag::TooMuchWork);
            assert!(t > 4e5 && t < 4e7, "t = {t}");
        }
        other => panic!("expected IDA_TOO_MUCH_WORK, got {other:?}"),
    }
}
