//! IDA on the scalar linear ODE y' = -lambda y, written as the DAE F = y' + lambda y = 0,
//! against its closed form y(t) = y0 exp(-lambda t).

use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaFlag, IdaOptions, Tolerance};
use nalgebra::DMatrixViewMut;

struct Decay {
    lambda: f64,
    analytic: bool,
}

impl DaeProblem for Decay {
    fn len(&self) -> usize {
        1
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        res[0] = yp[0] + self.lambda * y[0];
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
        jac[(0, 0)] = self.lambda + cj;
        Ok(())
    }
}

const LAMBDA: f64 = 2.0;

fn decay(analytic: bool, rtol: f64) -> Ida<Decay> {
    let opts = IdaOptions {
        rtol,
        atol: Tolerance::Scalar(1e-14),
        ..Default::default()
    };
    Ida::new(
        Decay {
            lambda: LAMBDA,
            analytic,
        },
        0.0,
        &[1.0],
        &[-LAMBDA],
        &opts,
    )
    .unwrap()
}

/// Largest relative errors of y and y' against the closed form over t = 0.25, 0.5, ..., 3.
fn max_rel_errors(ida: &mut Ida<Decay>) -> (f64, f64) {
    (1..=12).fold((0.0, 0.0), |(ey, eyp), k| {
        let t = 0.25 * k as f64;
        let s = ida.solve_to(t).unwrap();
        assert_eq!(s.t, t, "IDA_NORMAL returns at t_out");
        let exact = (-LAMBDA * t).exp();
        let (y, yp) = (s.y[0] / exact - 1.0, s.yp[0] / (-LAMBDA * exact) - 1.0);
        (ey.max(y.abs()), eyp.max(yp.abs()))
    })
}

#[test]
fn matches_exponential_and_converges_with_rtol() {
    for analytic in [false, true] {
        let rtols = [1e-3, 1e-5, 1e-7, 1e-9];
        let errors: Vec<(f64, f64)> = rtols
            .iter()
            .map(|&r| max_rel_errors(&mut decay(analytic, r)))
            .collect();
        println!("analytic = {analytic}: rtol {rtols:?} -> max rel errors (y, y') {errors:?}");
        for (r, (ey, eyp)) in rtols.iter().zip(&errors) {
            // IDA bounds the local error of each step by about rtol; the global error sums
            // those of the ~50-150 steps to t = 3, damped by the decay, so a few tens of rtol
            // are expected (measured: y <= 12 rtol). y' comes from differentiating IDA's
            // interpolating polynomial, one order less accurate (measured: <= 30 rtol).
            assert!(*ey < 50.0 * r, "rtol {r}: y error {ey}");
            assert!(*eyp < 100.0 * r, "rtol {r}: y' error {eyp}");
        }
        // Each 100x tighter rtol must buy at least 10x less error in y (measured: 40-60x).
        for w in errors.windows(2) {
            assert!(
                w[1].0 < w[0].0 / 10.0,
                "errors must decrease with rtol: {errors:?}"
            );
        }
    }
}

#[test]
fn analytic_jacobian_replaces_difference_quotients() {
    let mut dq = decay(false, 1e-6);
    let mut an = decay(true, 1e-6);
    dq.solve_to(3.0).unwrap();
    an.solve_to(3.0).unwrap();
    let (dq, an) = (dq.stats().unwrap(), an.stats().unwrap());
    assert!(dq.jacobian_residual_evals > 0, "{dq:?}");
    assert_eq!(an.jacobian_residual_evals, 0, "{an:?}");
    assert!(an.jacobian_evals > 0, "{an:?}");
}

#[test]
fn stats_are_populated() {
    let mut ida = decay(false, 1e-6);
    assert_eq!(ida.stats().unwrap().steps, 0);
    ida.solve_to(1.0).unwrap();
    let s = ida.stats().unwrap();
    println!("{s:?}");
    assert!(s.steps > 10, "{s:?}");
    assert!(
        s.residual_evals >= s.steps,
        "at least one Newton iteration per step: {s:?}"
    );
    assert!(s.jacobian_evals > 0 && s.linear_setups > 0, "{s:?}");
    assert!(s.nonlinear_iters >= s.steps, "{s:?}");
    assert!(s.total_residual_evals() > s.residual_evals, "{s:?}");
    assert!(s.last_step > 0.0 && s.current_step > 0.0, "{s:?}");
    assert!((1..=5).contains(&s.last_order), "{s:?}");
    // IDA steps past t_out and interpolates back.
    assert!(
        s.current_time >= 1.0 && s.current_time == ida.current_time().unwrap(),
        "{s:?}"
    );
}

#[test]
fn one_step_mode_with_interpolation_and_stop_time() {
    let mut ida = decay(true, 1e-8);
    // The real-time pattern of `Ida::step`: step past each frame time, interpolate back.
    for frame in 1..=10 {
        let t_frame = 0.1 * frame as f64;
        while ida.current_time().unwrap() < t_frame {
            let s = ida.step(t_frame).unwrap();
            assert!(s.t > 0.0 && s.t == ida.current_time().unwrap());
        }
        let s = ida.interpolate(t_frame).unwrap();
        assert_eq!(s.t, t_frame);
        // Same bound as in `matches_exponential_and_converges_with_rtol`.
        let exact = (-LAMBDA * t_frame).exp();
        assert!(
            (s.y[0] / exact - 1.0).abs() < 50.0 * 1e-8,
            "{} vs {exact}",
            s.y[0]
        );
    }
    assert!(ida.stats().unwrap().steps > 10);

    // A stop time makes one-step mode land exactly on it.
    let t_stop = ida.current_time().unwrap() + 0.3;
    ida.set_stop_time(t_stop).unwrap();
    while ida.state().t < t_stop {
        ida.step(10.0).unwrap();
    }
    assert_eq!(ida.state().t, t_stop);
    println!("{ida:?}");
}

#[test]
fn backward_integration() {
    // y' = -lambda y backwards from t = 0: y(t) = exp(-lambda t) grows as t decreases.
    let mut ida = decay(false, 1e-8);
    let s = ida.solve_to(-1.0).unwrap();
    let exact = LAMBDA.exp();
    assert!(
        (s.y[0] / exact - 1.0).abs() < 50.0 * 1e-8,
        "{} vs {exact}",
        s.y[0]
    );
    assert!(
        ida.solve_to(-0.5).is_err(),
        "direction is fixed by the first output"
    );
}

#[test]
fn reinit_and_problem_mut() {
    let mut ida = decay(false, 1e-8);
    ida.solve_to(2.0).unwrap();
    let before = ida.stats().unwrap().steps;
    // New parameter and initial value: y(t) = 3 exp(-0.5 t), now from t = 1.
    ida.problem_mut().lambda = 0.5;
    ida.reinit(1.0, &[3.0], &[-1.5]).unwrap();
    assert_eq!(ida.stats().unwrap().steps, 0, "reinit resets the counters");
    assert_eq!(ida.state().t, 1.0);
    let s = ida.solve_to(2.0).unwrap();
    let exact = 3.0 * (-0.5f64).exp();
    assert!(
        (s.y[0] / exact - 1.0).abs() < 50.0 * 1e-8,
        "{} vs {exact}",
        s.y[0]
    );
    assert!(ida.stats().unwrap().steps > 0 && before > 0);
    assert_eq!(ida.problem().lambda, 0.5);
}

#[test]
fn vector_tolerances_and_step_options() {
    let opts = IdaOptions {
        rtol: 1e-6,
        atol: Tolerance::Vector(vec![1e-12]),
        max_steps: Some(10_000),
        max_step: Some(0.01),
        init_step: Some(1e-4),
        use_analytic_jacobian: false,
        ..Default::default()
    };
    let problem = Decay {
        lambda: LAMBDA,
        analytic: true,
    };
    let mut ida = Ida::new(problem, 0.0, &[1.0], &[-LAMBDA], &opts).unwrap();
    let s = ida.solve_to(1.0).unwrap();
    // Same bound as in `matches_exponential_and_converges_with_rtol`.
    assert!(
        (s.y[0] / (-LAMBDA).exp() - 1.0).abs() < 50.0 * 1e-6,
        "{}",
        s.y[0]
    );
    let st = ida.stats().unwrap();
    assert!(st.steps >= 100, "max_step 0.01 over t in [0, 1]: {st:?}");
    assert!(
        st.jacobian_residual_evals > 0,
        "use_analytic_jacobian = false: {st:?}"
    );
    // Without the cap IDA's own choice at rtol 1e-6 is about 0.05 (see `stats_are_populated`).
    ida.set_max_step(f64::INFINITY).unwrap();
    ida.solve_to(3.0).unwrap();
    assert!(
        ida.stats().unwrap().last_step > 0.01,
        "{:?}",
        ida.stats().unwrap()
    );
}

#[test]
fn max_order_and_max_steps() {
    let opts = IdaOptions {
        max_order: Some(2),
        ..Default::default()
    };
    let problem = Decay {
        lambda: LAMBDA,
        analytic: false,
    };
    let mut ida = Ida::new(problem, 0.0, &[1.0], &[-LAMBDA], &opts).unwrap();
    for k in 1..=10 {
        ida.solve_to(0.1 * k as f64).unwrap();
        assert!(
            ida.stats().unwrap().last_order <= 2,
            "{:?}",
            ida.stats().unwrap()
        );
    }

    let opts = IdaOptions {
        max_steps: Some(5),
        ..Default::default()
    };
    let problem = Decay {
        lambda: LAMBDA,
        analytic: false,
    };
    let mut ida = Ida::new(problem, 0.0, &[1.0], &[-LAMBDA], &opts).unwrap();
    match ida.solve_to(3.0) {
        Err(hairhandle::ida::IdaError::Solver {
            flag, function, t, ..
        }) => {
            assert_eq!((flag, function), (IdaFlag::TooMuchWork, "IDASolve"));
            assert!(t > 0.0 && t < 3.0, "t = {t}");
        }
        other => panic!("expected IDA_TOO_MUCH_WORK, got {other:?}"),
    }
    assert_eq!(ida.stats().unwrap().steps, 5);
    // The state is left at the last step reached, and integration can go on, 5 steps a call.
    assert_eq!(ida.state().t, ida.current_time().unwrap());
    let mut calls = 1;
    while ida.solve_to(3.0).is_err() {
        calls += 1;
        assert!(calls < 1000, "no progress");
    }
    let exact = (-3.0 * LAMBDA).exp();
    assert!(
        (ida.state().y[0] / exact - 1.0).abs() < 50.0 * 1e-6,
        "{}",
        ida.state().y[0]
    );
    assert!(calls > 2, "{calls}");
}

#[test]
fn integrator_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Ida<Decay>>();
    let mut ida = decay(false, 1e-6);
    let y = std::thread::spawn(move || ida.solve_to(1.0).unwrap().y[0])
        .join()
        .unwrap();
    assert!((y - (-LAMBDA).exp()).abs() < 1e-4);
}
