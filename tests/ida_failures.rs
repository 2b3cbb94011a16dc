//! Failing and panicking callbacks: typed errors, no hang, panics resumed in the caller,
//! and an integrator that stays safe to use and to drop.

use std::panic::{catch_unwind, AssertUnwindSafe};

use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaError, IdaFlag, IdaOptions};
use nalgebra::DMatrixViewMut;

/// y' = -y, with configurable misbehaviour.
#[derive(Default)]
struct Faulty {
    /// Write NaN into the residual for t > nan_after.
    nan_after: Option<f64>,
    /// Return this error for t > fail_after.
    fail_after: Option<(f64, CallbackError)>,
    /// Panic on this residual call (1-based).
    panic_on_call: Option<usize>,
    /// Panic in the Jacobian.
    jacobian_panics: bool,
    /// Make the Jacobian fail recoverably.
    jacobian_fails: bool,
    calls: usize,
}

impl DaeProblem for Faulty {
    fn len(&self) -> usize {
        1
    }
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        self.calls += 1;
        if self.panic_on_call == Some(self.calls) {
            panic!("boom in residual call {}", self.calls);
        }
        if let Some((after, err)) = self.fail_after {
            if t > after {
                return Err(err);
            }
        }
        res[0] = yp[0] + y[0];
        if self.nan_after.is_some_and(|after| t > after) {
            res[0] = f64::NAN;
        }
        Ok(())
    }
    fn has_jacobian(&self) -> bool {
        self.jacobian_panics || self.jacobian_fails
    }
    fn jacobian(
        &mut self,
        _t: f64,
        cj: f64,
        _y: &[f64],
        _yp: &[f64],
        mut jac: DMatrixViewMut<'_, f64>,
    ) -> Result<(), CallbackError> {
        if self.jacobian_panics {
            panic!("boom in jacobian");
        }
        if self.jacobian_fails {
            return Err(CallbackError::Recoverable);
        }
        jac[(0, 0)] = 1.0 + cj;
        Ok(())
    }
}

fn faulty(problem: Faulty) -> Ida<Faulty> {
    Ida::new(problem, 0.0, &[1.0], &[-1.0], &IdaOptions::default()).unwrap()
}

fn solver_error(result: Result<impl std::fmt::Debug, IdaError>) -> (IdaFlag, f64, String) {
    match result {
        Err(IdaError::Solver {
            flag,
            function,
            t,
            message,
            ..
        }) => {
            assert_eq!(function, "IDASolve");
            (flag, t, message)
        }
        other => panic!("expected a solver error, got {other:?}"),
    }
}

#[test]
fn nan_residual_forever_is_an_error_not_a_hang() {
    let mut ida = faulty(Faulty {
        nan_after: Some(-1.0),
        ..Default::default()
    });
    let (flag, t, message) = solver_error(ida.solve_to(1.0));
    println!(
        "{flag} at t = {t}: {message}; {} residual calls",
        ida.problem().calls
    );
    // Every residual is recoverable-failed, so IDA shrinks h until its retry limits stop it.
    assert!(
        [IdaFlag::RepResErr, IdaFlag::ConvFail, IdaFlag::ErrFail].contains(&flag),
        "{flag}"
    );
    assert_eq!(t, 0.0, "no step can succeed");
    assert!(
        ida.problem().calls < 1000,
        "bounded work: {} calls",
        ida.problem().calls
    );
}

#[test]
fn nan_after_some_time_reports_where_it_failed() {
    let mut ida = faulty(Faulty {
        nan_after: Some(0.5),
        ..Default::default()
    });
    let (flag, t, _) = solver_error(ida.solve_to(1.0));
    assert!(t <= 0.5 && t > 0.3, "{flag} at t = {t}");
    // The output buffers hold the last good state.
    let s = ida.state();
    assert_eq!(s.t, t);
    assert!((s.y[0] - (-t).exp()).abs() < 1e-4, "y({t}) = {}", s.y[0]);
}

#[test]
fn callback_errors_map_to_flags() {
    let unrecoverable = Faulty {
        fail_after: Some((0.2, CallbackError::Unrecoverable)),
        ..Default::default()
    };
    let (flag, t, _) = solver_error(faulty(unrecoverable).solve_to(1.0));
    assert_eq!(flag, IdaFlag::ResFail);
    assert_eq!(flag.name(), "IDA_RES_FAIL");
    assert!(t <= 0.2);

    let recoverable = Faulty {
        fail_after: Some((0.2, CallbackError::Recoverable)),
        ..Default::default()
    };
    let (flag, _, _) = solver_error(faulty(recoverable).solve_to(1.0));
    assert_ne!(
        flag,
        IdaFlag::ResFail,
        "recoverable failures are retried first"
    );

    let jac = Faulty {
        jacobian_fails: true,
        ..Default::default()
    };
    let (flag, t, _) = solver_error(faulty(jac).solve_to(1.0));
    println!("recoverable jacobian failure: {flag} at {t}");
    assert_eq!(t, 0.0);
}

#[test]
#[should_panic(expected = "boom in residual call 3")]
fn residual_panic_is_resumed_in_caller() {
    let mut ida = faulty(Faulty {
        panic_on_call: Some(3),
        ..Default::default()
    });
    let _ = ida.solve_to(1.0);
}

#[test]
fn after_a_resumed_panic_the_integrator_can_go_on_and_be_dropped() {
    let mut ida = faulty(Faulty {
        panic_on_call: Some(20),
        ..Default::default()
    });
    let payload = catch_unwind(AssertUnwindSafe(|| ida.solve_to(1.0).map(|s| s.t))).unwrap_err();
    assert_eq!(
        payload.downcast_ref::<String>().map(String::as_str),
        Some("boom in residual call 20")
    );
    // The output buffers hold the last good step, as after any failed solve.
    let s = ida.state();
    assert!(
        s.t > 0.0 && s.t < 1.0 && s.t == ida.current_time().unwrap(),
        "t = {}",
        s.t
    );
    assert!((s.y[0] - (-s.t).exp()).abs() < 1e-4, "{}", s.y[0]);
    // The panic counts as an unrecoverable residual failure; IDA's memory is intact and
    // integration resumes from the last good step.
    let s = ida.solve_to(1.0).unwrap();
    assert!((s.y[0] - (-1.0f64).exp()).abs() < 1e-4, "{}", s.y[0]);
    assert!(ida.stats().unwrap().steps > 0);
    drop(ida);
}

#[test]
fn jacobian_and_calc_ic_panics_are_resumed() {
    let mut ida = faulty(Faulty {
        jacobian_panics: true,
        ..Default::default()
    });
    let payload = catch_unwind(AssertUnwindSafe(|| ida.solve_to(1.0).map(|_| ()))).unwrap_err();
    assert_eq!(payload.downcast_ref::<&str>(), Some(&"boom in jacobian"));
    drop(ida);

    let mut ida = faulty(Faulty {
        panic_on_call: Some(1),
        ..Default::default()
    });
    let payload = catch_unwind(AssertUnwindSafe(|| ida.calc_ic(&[true], 1.0))).unwrap_err();
    assert!(payload.downcast_ref::<String>().unwrap().contains("boom"));
}

#[test]
fn sundials_detected_errors_carry_its_message() {
    // rtol > 0 but atol = 0 with y0 = 0: the error weight 1 / (rtol |y| + atol) is infinite,
    // which only IDA can see (at the first step).
    let opts = IdaOptions {
        atol: hairhandle::ida::Tolerance::Scalar(0.0),
        ..Default::default()
    };
    let mut ida = Ida::new(Faulty::default(), 0.0, &[0.0], &[0.0], &opts).unwrap();
    let err = ida.solve_to(1.0).unwrap_err();
    println!("{err}");
    let (flag, _, message) = solver_error(Err::<(), _>(err));
    assert_eq!(flag, IdaFlag::IllInput);
    assert!(message.contains("ewt"), "{message}");

    // Interpolating outside the last step.
    let mut ida = faulty(Faulty::default());
    ida.solve_to(1.0).unwrap();
    match ida.interpolate(-5.0) {
        Err(IdaError::Solver {
            flag,
            function: "IDAGetDky",
            message,
            ..
        }) => {
            assert_eq!(flag, IdaFlag::BadT, "{message}");
            assert_eq!(flag.code(), -26);
        }
        other => panic!("expected IDA_BAD_T, got {other:?}"),
    }
}
