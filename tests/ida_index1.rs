//! An index-1 semi-explicit DAE with a closed form, started from inconsistent values and
//! made consistent by `calc_ic`:
//!
//!   y1' = y2,   0 = y2 - cos t,   y1(0) = 0   =>   y1 = sin t, y2 = cos t.

use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaError, IdaOptions, Tolerance};
use nalgebra::DMatrixViewMut;

struct SinCos {
    analytic: bool,
}

impl DaeProblem for SinCos {
    fn len(&self) -> usize {
        2
    }
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        res[0] = yp[0] - y[1];
        res[1] = y[1] - t.cos();
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        self.analytic
    }
    fn jacobian(
        &mut self,
        _t: f64,
        cj: f64,
        _y: &[f64],
        _yp: &[f64],
        mut jac: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        // dF/dy + cj dF/dy'; the matrix arrives zeroed.
        jac[(0, 0)] = cj;
        jac[(0, 1)] = -1.0;
        jac[(1, 1)] = 1.0;
        Ok(())
    }
}

const RTOL: f64 = 1e-8;

fn inconsistent(analytic: bool) -> Ida<SinCos> {
    // y1(0) = 0 is right; y2(0) = 0.3 and y' = (-2, 5) are wrong (consistent: y2 = 1, y1' = 1).
    let opts = IdaOptions {
        rtol: RTOL,
        atol: Tolerance::Scalar(1e-10),
        ..Default::default()
    };
    Ida::new(SinCos { analytic }, 0.0, &[0.0, 0.3], &[-2.0, 5.0], &opts).unwrap()
}

#[test]
fn calc_ic_repairs_inconsistent_start_and_solution_matches_closed_form() {
    for analytic in [false, true] {
        let mut ida = inconsistent(analytic);
        ida.calc_ic(&[true, false], 0.1).unwrap();
        let s = ida.state();
        // IDACalcIC solves F = 0 by Newton to a tolerance far below rtol; this problem is
        // linear in the unknowns (y2, y1'), so the answer is exact to rounding.
        assert_eq!(s.t, 0.0);
        assert_eq!(s.y[0], 0.0, "differential component must be kept");
        assert!((s.y[1] - 1.0).abs() < 1e-10, "y2(0) = {}", s.y[1]);
        assert!((s.yp[0] - 1.0).abs() < 1e-10, "y1'(0) = {}", s.yp[0]);

        let mut worst: f64 = 0.0;
        for k in 1..=20 {
            let t = 0.5 * k as f64;
            let s = ida.solve_to(t).unwrap();
            // y2 is algebraic, cos t to Newton accuracy; y1 = sin t accumulates the BDF
            // error of integrating cos over up to 1.6 periods.
            assert!((s.y[1] - t.cos()).abs() < 1e-7, "t = {t}: y2 = {}", s.y[1]);
            worst = worst.max((s.y[0] - t.sin()).abs());
        }
        println!(
            "analytic = {analytic}: max |y1 - sin t| = {worst:e}, {:?}",
            ida.stats().unwrap()
        );
        // Absolute error of an O(1) solution after ~370 steps, each with a local error below
        // ~rtol; the errors of a periodic integrand largely cancel (measured 8e-9).
        assert!(worst < 10.0 * RTOL, "max error {worst}");
    }
}

#[test]
fn without_calc_ic_the_inconsistent_start_is_a_typed_error() {
    // The contrast: IDA does not repair the start itself. With y2(0) off by 0.7 the first
    // step's error test fails down to h ~ 1e-16 (IDA_ERR_FAIL with SUNDIALS 7.1.1).
    let mut ida = inconsistent(true);
    let err = ida.solve_to(1e-3).unwrap_err();
    println!("without calc_ic: {err}");
    assert!(
        matches!(
            err,
            IdaError::Solver {
                function: "IDASolve",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn calc_ic_is_refused_after_stepping_and_allowed_after_reinit() {
    let mut ida = inconsistent(false);
    ida.calc_ic(&[true, false], 0.1).unwrap();
    ida.solve_to(0.5).unwrap();
    let err = ida.calc_ic(&[true, false], 1.0).unwrap_err();
    assert!(
        matches!(err, IdaError::InvalidInput(ref m) if m.contains("before the first")),
        "{err}"
    );

    ida.reinit(0.0, &[0.0, -4.0], &[0.0, 0.0]).unwrap();
    ida.calc_ic(&[true, false], 0.1).unwrap();
    assert!((ida.state().y[1] - 1.0).abs() < 1e-10);
    let s = ida.solve_to(1.0).unwrap();
    assert!((s.y[0] - 1f64.sin()).abs() < 10.0 * RTOL);
}
