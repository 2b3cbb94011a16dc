//! `hairhandle report work-precision --quick --scene hanging`: the properties the report
//! rests on, checked on its CI-sized run.

use hairhandle::report::runner::{
    error_norms, integrate, ContactScript, Method, Outcome, OutcomeKind, RunSpec,
};
use hairhandle::report::scenes::{scene, tilted_strand};
use hairhandle::report::work_precision::{tolerances, work_precision, Config, Family, Report, Row};
use hairhandle::report::ReportError;
use hairhandle::solver::SolverKind;
use nalgebra::Vector3;

fn quick_hanging() -> Report {
    work_precision(&Config {
        scenes: vec!["hanging".into()],
        quick: true,
        repeats: 1,
        progress: false,
        three_dof: true,
    })
    .unwrap()
}

fn sweep<'a>(report: &'a Report, equations: SolverKind, jacobian: &str) -> Vec<&'a Row> {
    report
        .rows_of("hanging", Family::Solver)
        .into_iter()
        .filter(|r| r.equations == equations && r.jacobian == Some(jacobian) && r.rtol.is_some())
        .collect()
}

#[test]
fn quick_report_properties_and_files() {
    let report = quick_hanging();
    let rtols = tolerances(true);

    // 1. Error decreases with tolerance. Every 100-fold tighter rtol must reduce the
    //    time-series error (measured: about 100-fold per step, BDF tracks the tolerance);
    //    overall at least 1e3 between rtol 1e-2 and 1e-8.
    for jacobian in ["analytic", "dq"] {
        let rows = sweep(&report, SolverKind::Handwritten, jacobian);
        assert_eq!(rows.len(), rtols.len(), "{jacobian}");
        let errs: Vec<f64> = rows
            .iter()
            .map(|r| r.errors.expect("finished").series_max)
            .collect();
        for w in errs.windows(2) {
            assert!(w[1] < w[0], "{jacobian}: error does not decrease: {errs:?}");
        }
        assert!(errs[0] / errs[errs.len() - 1] > 1e3, "{jacobian}: {errs:?}");
        // Positions are in metres on a 0.1 m strand: rtol 1e-2 is still sub-millimetre.
        assert!(errs[0] < 1e-3, "{errs:?}");
        for r in &rows {
            assert!(r.counters.steps > 0 && r.counters.jacobian_evals > 0);
            // The difference-quotient Jacobian costs 4N = 40 residuals per evaluation.
            if jacobian == "dq" {
                assert_eq!(
                    r.counters.jacobian_residual_evals,
                    40 * r.counters.jacobian_evals
                );
            } else {
                assert_eq!(r.counters.jacobian_residual_evals, 0);
            }
        }
    }

    // 2. Reference self-consistency: the G4 reference (rtol 1e-12) and its check (1e-13) agree
    //    to within a tenth of the smallest error the sweep measures, so every error in the
    //    table is the run's own to 10 %.
    let check = report
        .references
        .iter()
        .find(|r| r.quadrature == 4)
        .unwrap();
    let diff = check.difference.expect("both finished").series_max;
    let smallest = report
        .rows_of("hanging", Family::Solver)
        .iter()
        .filter_map(|r| r.errors.map(|e| e.series_max))
        .fold(f64::INFINITY, f64::min);
    assert!(
        diff <= 0.1 * smallest,
        "reference difference {diff:e} vs smallest error {smallest:e}"
    );

    // 3. Generated equations: unavailable (typed) or measured like the hand-written ones.
    for r in report
        .rows_of("hanging", Family::Solver)
        .iter()
        .filter(|r| r.equations == SolverKind::Generated)
    {
        match &r.outcome {
            Outcome::Rejected { kind, .. } => assert_eq!(kind, &OutcomeKind::Unavailable),
            o => assert!(o.finished() && r.errors.is_some(), "{o}"),
        }
    }

    // 4. Quadrature against the G8 reference: at the tightest tolerance the error is the
    //    quadrature's, and G = 2 is further from G = 8 than G = 6 is.
    let at = |g: usize| {
        report
            .rows_of("hanging", Family::Quadrature)
            .into_iter()
            .find(|r| r.quadrature == g && r.rtol == Some(1e-8))
            .and_then(|r| r.errors)
            .unwrap()
            .series_max
    };
    assert!(at(2) > 10.0 * at(6), "G2 {:e} G6 {:e}", at(2), at(6));

    // 5. Fixed-step schemes end clearly: finished with an error, or a reported blow-up.
    let fixed = report.rows_of("hanging", Family::FixedStep);
    assert_eq!(fixed.len(), 2);
    for r in &fixed {
        match &r.outcome {
            Outcome::Finished => assert!(r.errors.is_some()),
            Outcome::BlewUp { t, .. } => assert!(*t > 0.0 && r.errors.is_none()),
            o => panic!("{}: unexpected {o}", r.scheme),
        }
    }
    let implicit = fixed.iter().find(|r| r.scheme == "implicit-euler").unwrap();
    // Linearly implicit Euler is stable at 1 ms; first order, so about 0.1 mm here.
    assert!(implicit.outcome.finished() && implicit.errors.unwrap().series_max < 1e-3);

    // 6. The 3-DOF model of the same strand, against its own reference: its error follows
    //    the tolerance like the 2-DOF model's (item 1; measured about 100-fold per step), and
    //    the equal-error table finds a 3-DOF run for the loosest level.
    let three: Vec<&Row> = report
        .rows_of("hanging", Family::ThreeDof)
        .into_iter()
        .filter(|r| r.equations == SolverKind::Handwritten)
        .collect();
    assert_eq!(three.len(), rtols.len());
    let errs: Vec<f64> = three
        .iter()
        .map(|r| r.errors.expect("finished").series_max)
        .collect();
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "3-DOF error does not decrease: {errs:?}");
    }
    assert!(errs[0] / errs[errs.len() - 1] > 1e3, "{errs:?}");
    assert!(three.iter().all(|r| r.reference.starts_with("3-DOF")));
    let equal = report.equal_error_table();
    assert_eq!(equal.rows.len(), 4);
    assert!(!equal.rows[0][4].starts_with("none"), "{:?}", equal.rows[0]);

    // 7. Files.
    let dir = tempfile::tempdir().unwrap();
    let files = report
        .write(
            dir.path(),
            "hairhandle report work-precision --quick --scene hanging",
        )
        .unwrap();
    let csv = std::fs::read_to_string(dir.path().join("work_precision.csv")).unwrap();
    assert!(csv.starts_with("scene,family,scheme,equations,jacobian,quadrature,rtol"));
    assert_eq!(csv.lines().count(), 1 + report.rows.len());
    let md = std::fs::read_to_string(dir.path().join("work_precision.md")).unwrap();
    assert!(
        md.contains("## References")
            && md.contains("Fixed-step schemes")
            && md.contains("quadrature order")
    );
    let svg = std::fs::read_to_string(dir.path().join("work_precision.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    // The PNG's labels use the crate's bitmap font, so it is drawn on any machine.
    let png = dir.path().join("work_precision.png");
    assert!(files.contains(&png), "no PNG written: {files:?}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(!md.contains("PNG plot could not be drawn"));
}

#[test]
fn unknown_scene_is_a_typed_error() {
    let err = work_precision(&Config {
        scenes: vec!["bald".into()],
        quick: true,
        repeats: 1,
        progress: false,
        three_dof: true,
    })
    .unwrap_err();
    assert!(matches!(err, ReportError::UnknownScene(..)), "{err}");
    assert!(err.to_string().contains("hanging, curly, combing, long"));
}

fn short_spec(duration: f64, samples: usize) -> RunSpec {
    let model = tilted_strand(4);
    RunSpec {
        q0: vec![0.0; model.dofs()],
        v0: vec![0.0; model.dofs()],
        model,
        duration,
        samples,
        contact: None,
        equations: SolverKind::Handwritten,
        step_budget: 100_000,
        per_segment: 4,
    }
}

/// Linearly implicit Euler is first order: halving h halves the error (ratio 2 within 15 %,
/// the higher-order terms at these h).
#[test]
fn implicit_euler_is_first_order() {
    let spec = short_spec(0.01, 2);
    let reference = integrate(
        &spec,
        Method::Ida {
            rtol: 1e-11,
            atol: 1e-11,
            analytic_jacobian: true,
        },
    );
    let e = |h: f64| {
        error_norms(
            &integrate(&spec, Method::LinearlyImplicitEuler { h }),
            &reference,
        )
        .unwrap()
        .final_max
    };
    let ratio = e(2e-4) / e(1e-4);
    assert!((ratio - 2.0).abs() < 0.3, "ratio {ratio}");
}

/// A step force is switched on exactly at `t_on`: up to there the run equals the force-free
/// one (to the IDA tolerance), after it the force acts.
#[test]
fn step_contact_restarts_at_the_switch() {
    let mut spec = short_spec(0.004, 4);
    let free = integrate(
        &spec,
        Method::Ida {
            rtol: 1e-9,
            atol: 1e-9,
            analytic_jacobian: true,
        },
    );
    spec.contact = Some(ContactScript::Step {
        t_on: 0.002,
        s: 0.05,
        force: Vector3::new(5e-6, 0.0, 0.0),
    });
    let pushed = integrate(
        &spec,
        Method::Ida {
            rtol: 1e-9,
            atol: 1e-9,
            analytic_jacobian: true,
        },
    );
    assert!(free.outcome.finished() && pushed.outcome.finished());
    let tip =
        |traj: &hairhandle::report::runner::Trajectory, k: usize| *traj.points[k].last().unwrap();
    // Samples at 1, 2 ms: before and at the switch (1e-9 m: a few times the tolerance in m).
    for k in 1..=2 {
        assert!(
            (tip(&free, k) - tip(&pushed, k)).norm() < 1e-9,
            "sample {k}"
        );
    }
    // 2 ms after the switch the 5 uN force has moved the tip along +x by a visible amount.
    assert!(tip(&pushed, 4).x - tip(&free, 4).x > 1e-6);
}

/// The comb stroke: smooth in time, zero at both ends, moving root to tip.
#[test]
fn stroke_script() {
    let sc = scene("combing", true).unwrap();
    let script = sc.contact.unwrap();
    let d = sc.duration;
    assert_eq!(script.at(0.0).unwrap().force.norm(), 0.0);
    assert!(script.at(d).unwrap().force.norm() < 1e-20);
    assert!(script.at(2.0 * d).is_none());
    let mid = script.at(0.5 * d).unwrap();
    assert!((mid.force.x - 1e-5).abs() < 1e-18 && (mid.s - 0.055).abs() < 1e-12);
}

/// Bad run requests end as typed outcomes, never panics.
#[test]
fn runner_rejects_bad_specs() {
    let mut spec = short_spec(0.0, 2);
    assert!(matches!(
        integrate(
            &spec,
            Method::Ida {
                rtol: 1e-6,
                atol: 1e-6,
                analytic_jacobian: true
            }
        )
        .outcome,
        Outcome::Rejected { .. }
    ));
    spec.duration = 0.01;
    spec.q0[0] = f64::NAN;
    for m in [
        Method::Ida {
            rtol: 1e-6,
            atol: 1e-6,
            analytic_jacobian: true,
        },
        Method::SymplecticEuler { h: 1e-3 },
        Method::LinearlyImplicitEuler { h: 1e-3 },
    ] {
        assert!(
            matches!(integrate(&spec, m).outcome, Outcome::Rejected { .. }),
            "{m:?}"
        );
    }
    spec.q0[0] = 0.0;
    let o = integrate(
        &spec,
        Method::Ida {
            rtol: 0.0,
            atol: 0.0,
            analytic_jacobian: true,
        },
    )
    .outcome;
    assert!(
        matches!(&o, Outcome::Rejected { kind, .. } if *kind == OutcomeKind::InvalidInput),
        "{o}"
    );
    let o = integrate(&spec, Method::SymplecticEuler { h: -1.0 }).outcome;
    assert!(matches!(o, Outcome::Rejected { .. }));
    spec.contact = Some(ContactScript::Stroke {
        s0: 0.0,
        s1: 0.1,
        duration: 0.0,
        force: Vector3::new(1e-6, 0.0, 0.0),
    });
    let o = integrate(
        &spec,
        Method::Ida {
            rtol: 1e-6,
            atol: 1e-6,
            analytic_jacobian: true,
        },
    )
    .outcome;
    assert!(
        matches!(&o, Outcome::Rejected { kind, .. } if *kind == OutcomeKind::InvalidInput),
        "{o}"
    );
    spec.contact = Some(ContactScript::Step {
        t_on: 0.001,
        s: f64::NAN,
        force: Vector3::zeros(),
    });
    let o = integrate(&spec, Method::LinearlyImplicitEuler { h: 1e-3 }).outcome;
    assert!(
        matches!(&o, Outcome::Rejected { kind, .. } if *kind == OutcomeKind::InvalidInput),
        "{o}"
    );
    spec.contact = None;
    spec.model.ei = -1.0;
    let o = integrate(
        &spec,
        Method::Ida {
            rtol: 1e-6,
            atol: 1e-6,
            analytic_jacobian: true,
        },
    )
    .outcome;
    assert!(
        matches!(&o, Outcome::Rejected { kind, .. } if *kind == OutcomeKind::Model),
        "{o}"
    );
}
