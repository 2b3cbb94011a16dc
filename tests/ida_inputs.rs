//! Bad inputs are rejected before SUNDIALS sees them, as `IdaError::InvalidInput` with a
//! message that names the offending argument.

use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaError, IdaOptions, Tolerance};

/// Two decoupled decays y' = -y; `n` is configurable to test a zero-length problem.
struct Decay2 {
    n: usize,
}

impl DaeProblem for Decay2 {
    fn len(&self) -> usize {
        self.n
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), CallbackError> {
        for i in 0..y.len() {
            res[i] = yp[i] + y[i];
        }
        Ok(())
    }
}

const Y0: [f64; 2] = [1.0, 2.0];
const YP0: [f64; 2] = [-1.0, -2.0];

/// The message of an `InvalidInput` error; fails the test on anything else.
fn invalid<T>(result: Result<T, IdaError>) -> String {
    match result {
        Err(IdaError::InvalidInput(msg)) => {
            let shown = IdaError::InvalidInput(msg.clone()).to_string();
            assert!(shown.starts_with("invalid input: "), "{shown}");
            msg
        }
        Err(other) => panic!("expected InvalidInput, got {other}"),
        Ok(_) => panic!("expected InvalidInput, got Ok"),
    }
}

fn new(y0: &[f64], yp0: &[f64], opts: IdaOptions) -> Result<Ida<Decay2>, IdaError> {
    Ida::new(Decay2 { n: 2 }, 0.0, y0, yp0, &opts)
}

fn assert_mentions(msg: &str, words: &[&str]) {
    for w in words {
        assert!(msg.contains(w), "message {msg:?} should mention {w:?}");
    }
}

#[test]
fn wrong_lengths() {
    let m = invalid(new(&[1.0], &YP0, IdaOptions::default()));
    assert_mentions(&m, &["y0", "length 1", "2 equations"]);
    let m = invalid(new(&Y0, &[0.0; 3], IdaOptions::default()));
    assert_mentions(&m, &["yp0", "length 3"]);
    let m = invalid(Ida::new(
        Decay2 { n: 0 },
        0.0,
        &[],
        &[],
        &IdaOptions::default(),
    ));
    assert_mentions(&m, &["no equations"]);
    let opts = IdaOptions {
        atol: Tolerance::Vector(vec![1e-8]),
        ..Default::default()
    };
    assert_mentions(&invalid(new(&Y0, &YP0, opts)), &["atol", "length 1"]);

    let mut ida = new(&Y0, &YP0, IdaOptions::default()).unwrap();
    assert_mentions(
        &invalid(ida.calc_ic(&[true], 1.0)),
        &["differential", "length 1"],
    );
    assert_mentions(
        &invalid(ida.set_id(&[true; 3])),
        &["differential", "length 3"],
    );
    assert_mentions(&invalid(ida.reinit(0.0, &[1.0], &YP0)), &["y0", "length 1"]);
}

#[test]
fn non_finite_values() {
    assert_mentions(
        &invalid(new(&[1.0, f64::NAN], &YP0, IdaOptions::default())),
        &["y0[1]", "NaN"],
    );
    assert_mentions(
        &invalid(new(&Y0, &[f64::INFINITY, 0.0], IdaOptions::default())),
        &["yp0[0]", "inf"],
    );
    let m = invalid(Ida::new(
        Decay2 { n: 2 },
        f64::NAN,
        &Y0,
        &YP0,
        &IdaOptions::default(),
    ));
    assert_mentions(&m, &["t0", "finite"]);

    let mut ida = new(&Y0, &YP0, IdaOptions::default()).unwrap();
    assert_mentions(&invalid(ida.solve_to(f64::NAN)), &["t_out", "finite"]);
    assert_mentions(&invalid(ida.step(f64::INFINITY)), &["t_out", "finite"]);
    assert_mentions(&invalid(ida.interpolate(f64::NAN)), &["finite"]);
    assert_mentions(&invalid(ida.set_stop_time(f64::NAN)), &["t_stop"]);
    assert_mentions(
        &invalid(ida.reinit(0.0, &Y0, &[0.0, f64::NEG_INFINITY])),
        &["yp0[1]"],
    );
}

#[test]
fn bad_tolerances_and_options() {
    let opts = IdaOptions {
        rtol: 0.0,
        atol: Tolerance::Scalar(0.0),
        ..Default::default()
    };
    assert_mentions(
        &invalid(new(&Y0, &YP0, opts)),
        &["rtol = 0", "atol[0] = 0", "positive"],
    );
    let opts = IdaOptions {
        rtol: 0.0,
        atol: Tolerance::Vector(vec![1e-8, 0.0]),
        ..Default::default()
    };
    assert_mentions(&invalid(new(&Y0, &YP0, opts)), &["atol[1] = 0"]);
    // rtol = 0 is fine when every absolute tolerance is positive.
    let opts = IdaOptions {
        rtol: 0.0,
        atol: Tolerance::Vector(vec![1e-8, 1e-8]),
        ..Default::default()
    };
    assert!(new(&Y0, &YP0, opts).is_ok());

    let cases: [(IdaOptions, &[&str]); 7] = [
        (
            IdaOptions {
                rtol: -1e-6,
                ..Default::default()
            },
            &["rtol = -0.000001", ">= 0"],
        ),
        (
            IdaOptions {
                rtol: f64::NAN,
                ..Default::default()
            },
            &["rtol = NaN"],
        ),
        (
            IdaOptions {
                atol: Tolerance::Scalar(-1.0),
                ..Default::default()
            },
            &["atol[0] = -1"],
        ),
        (
            IdaOptions {
                max_step: Some(0.0),
                ..Default::default()
            },
            &["max_step = 0", "> 0"],
        ),
        (
            IdaOptions {
                init_step: Some(0.0),
                ..Default::default()
            },
            &["init_step = 0", "non-zero"],
        ),
        (
            IdaOptions {
                init_step: Some(f64::NAN),
                ..Default::default()
            },
            &["init_step = NaN"],
        ),
        (
            IdaOptions {
                max_order: Some(6),
                ..Default::default()
            },
            &["max_order = 6", "1 and 5"],
        ),
    ];
    for (opts, words) in cases {
        assert_mentions(&invalid(new(&Y0, &YP0, opts)), words);
    }

    let mut ida = new(&Y0, &YP0, IdaOptions::default()).unwrap();
    assert_mentions(&invalid(ida.set_max_step(-1.0)), &["max_step = -1"]);
    assert_mentions(&invalid(ida.set_max_step(f64::NAN)), &["max_step = NaN"]);
}

#[test]
fn output_times() {
    let mut ida = new(&Y0, &YP0, IdaOptions::default()).unwrap();
    assert_mentions(
        &invalid(ida.solve_to(0.0)),
        &["t_out = 0", "equals the current time"],
    );
    assert_mentions(&invalid(ida.step(0.0)), &["t_out = 0"]);
    assert_mentions(&invalid(ida.calc_ic(&[true, true], 0.0)), &["t_first = 0"]);
    // Nothing above reached IDA.
    assert_eq!(ida.stats().unwrap().steps, 0);

    ida.solve_to(1.0).unwrap();
    assert_mentions(&invalid(ida.solve_to(1.0)), &["t_out = 1", "equals"]);
    let m = invalid(ida.solve_to(0.5));
    assert_mentions(
        &m,
        &[
            "t_out = 0.5",
            "behind the last output time 1",
            "interpolate",
        ],
    );
    // Within the last step, interpolation serves earlier times.
    let t_back = ida.current_time().unwrap() - 0.5 * ida.stats().unwrap().last_step;
    let s = ida.interpolate(t_back).unwrap();
    assert!((s.y[0] - (-t_back).exp()).abs() < 1e-4);
    // The failed calls left the integrator usable.
    let s = ida.solve_to(2.0).unwrap();
    assert!((s.y[1] - 2.0 * (-2.0f64).exp()).abs() < 1e-4);
}

#[test]
fn error_display_is_informative() {
    let mut ida = new(
        &Y0,
        &YP0,
        IdaOptions {
            max_steps: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let err = ida.solve_to(10.0).unwrap_err();
    let shown = err.to_string();
    println!("{shown}");
    assert_mentions(
        &shown,
        &["IDASolve", "IDA_TOO_MUCH_WORK", "(-1)", "at t = ", "mxstep"],
    );
    let err: Box<dyn std::error::Error + Send + Sync> = Box::new(err);
    assert!(err.source().is_none());
}
