//! The stability suite's cases in their quick form (`hairhandle report stability --quick`),
//! one test per group. Each case carries its own expected outcome and checks (see
//! `src/report/stability.rs` and docs/stability.md); these tests also pin the outcome class so
//! that a change of behaviour is noticed even if the expectation were loosened.

use hairhandle::ida::IdaFlag;
use hairhandle::report::runner::{Method, OutcomeKind, RunSpec};
use hairhandle::report::scenes::tilted_strand;
use hairhandle::report::stability::{run_case, run_named, Case, CaseResult, Expect, Setup};
use hairhandle::solver::SolverKind;

fn run(name: &str) -> CaseResult {
    let r = run_named(name, true).unwrap_or_else(|| panic!("no case {name}"));
    assert!(!r.nan_seen, "{name}: NaN in a sample: {}", r.outcome);
    assert_ne!(r.outcome_label, "panic", "{name}: {}", r.outcome);
    r
}

fn assert_passes(name: &str, label: &str) -> CaseResult {
    let r = run(name);
    assert!(
        r.passed,
        "{name}: expected {}, got {} ({})",
        r.expected,
        r.outcome,
        r.notes.join("; ")
    );
    assert_eq!(r.outcome_label, label, "{name}: {}", r.outcome);
    r
}

#[test]
fn stiff_cases_finish_with_bounded_energy() {
    for name in [
        "stiff_ei_x1e3",
        "stiff_ei_x1e6",
        "stiff_rhoa_x1e-3",
        "stiff_damping_x1e5",
        "stiff_n50",
    ] {
        let r = assert_passes(name, "finished");
        // Passive strands: energy never rises by more than PASSIVE_SLACK of the scale.
        assert!(
            r.max_energy_gain <= 1e-4 * r.energy_scale,
            "{name}: gain {:e}",
            r.max_energy_gain
        );
        assert!(r.counters.steps > 0);
    }
}

#[test]
fn singular_mass_matrix_cases() {
    // Index 1 (internal friction on): finishes, and the twist follows the exact relaxation
    // (the case's own check, within 1e-4 of the rest twist).
    // Also from twist rate 0: the start settles the algebraic rates first.
    for name in [
        "singular_straight_damped",
        "near_singular_bend_1e-10",
        "singular_inconsistent_rate",
    ] {
        let r = assert_passes(name, "finished");
        assert!(
            r.notes.iter().any(|n| n.contains("exact relaxation")),
            "{name}: {:?}",
            r.notes
        );
    }
    assert_passes("singular_straight_rot_inertia", "finished");
    // Index 2 with the constraint satisfied: nothing moves, nothing fails.
    let r = assert_passes("singular_index2_inactive", "finished");
    assert_eq!(r.max_energy_change, 0.0);
    // Index 2 with the constraint violated: no consistent initial state; refused before
    // IDA runs, and the message names the cause.
    let r = assert_passes("singular_index2", "rejected");
    assert_eq!(r.kind, Some(OutcomeKind::InvalidInput));
    assert!(r.outcome.contains("index-2"), "{}", r.outcome);
}

#[test]
fn extreme_shapes_finish() {
    for name in ["shape_curl_500", "shape_twist_large", "shape_n1"] {
        assert_passes(name, "finished");
    }
}

#[test]
fn extreme_forcing() {
    assert_passes("force_gravity_x100", "finished");
    // 1e4 s at rest: a handful of steps and no drift (the case checks <= 1e-9 m).
    let r = assert_passes("force_long_rest_1e4s", "finished");
    assert!(r.counters.steps < 2000);
    assert_eq!(r.t_reached, 1e4);
    // 12 N on a 65 ug strand: IDA follows it with steps of ~1e-8 s until the step budget
    // ends the run, right after the switch at 1 ms; a clean, typed stop.
    let r = assert_passes("force_contact_12n_step", "step-budget");
    assert!(r.t_reached >= 1e-3 && r.t_reached < 2e-3, "{}", r.t_reached);
}

#[test]
fn conservative_strand_keeps_its_energy() {
    let r = assert_passes("energy_conservative", "finished");
    // rtol = 1e-8: the case bounds |dE| by 1e-5 E_s; measured about 1e-15.
    assert!(r.max_energy_change <= 1e-5 * r.energy_scale);
}

#[test]
fn bad_requests_are_typed_errors() {
    for name in [
        "request_zero_span",
        "request_backwards_after_advance",
        "request_nan_end_time",
        "request_zero_tolerances",
        "request_negative_tolerance",
        "request_nan_initial_state",
        "request_wrong_length",
    ] {
        let r = assert_passes(name, "typed-error");
        assert_eq!(r.kind, Some(OutcomeKind::InvalidInput), "{name}");
    }
    let r = assert_passes("request_nan_parameter", "typed-error");
    assert_eq!(r.kind, Some(OutcomeKind::Model));
    let r = assert_passes("request_nan_contact_force", "typed-error");
    assert!(
        matches!(r.kind, Some(OutcomeKind::Ida(f)) if f.name().starts_with("IDA_")),
        "{:?}",
        r.kind
    );
}

/// An end time before the start is refused (backwards, the damped strand is unstable).
#[test]
fn negative_time_span_is_a_typed_error() {
    let r = assert_passes("request_negative_span", "typed-error");
    assert_eq!(r.kind, Some(OutcomeKind::InvalidInput));
}

/// The result of a case built by `build`, expecting `expect`.
fn refused(expect: Expect, build: fn(bool) -> Setup) -> CaseResult {
    let case = Case {
        name: "synthetic",
        group: "test",
        checked: "a typed expectation against a given outcome",
        expect,
        build,
    };
    run_case(&case, true)
}

#[test]
fn a_typed_expectation_misses_any_other_kind() {
    fn conv_fail() -> Setup {
        Setup::Request(Box::new(|| {
            Err((OutcomeKind::Ida(IdaFlag::ConvFail), "m".into()))
        }))
    }
    // The positive control: the same outcome is met by its own kind.
    let r = refused(
        Expect::Typed(vec![OutcomeKind::Ida(IdaFlag::ConvFail)]),
        |_| conv_fail(),
    );
    assert!(r.passed, "{r:?}");
    assert_eq!(r.kind, Some(OutcomeKind::Ida(IdaFlag::ConvFail)));
    // Another IDA flag, another family, or a non-IDA kind: all misses.
    for expect in [
        vec![OutcomeKind::Ida(IdaFlag::ErrFail)],
        vec![OutcomeKind::Ida(IdaFlag::Other(IdaFlag::ConvFail.code()))],
        vec![OutcomeKind::InvalidInput, OutcomeKind::StepBudget],
    ] {
        let r = refused(Expect::Typed(expect.clone()), |_| conv_fail());
        assert!(!r.passed, "{expect:?} met by {:?}", r.kind);
        assert_eq!(r.outcome_label, "typed-error");
    }
    // An accepted request is no typed outcome at all.
    let r = refused(Expect::Typed(vec![OutcomeKind::Model]), |_| {
        Setup::Request(Box::new(|| Ok("accepted".into())))
    });
    assert!(!r.passed && r.kind.is_none(), "{r:?}");
    // Two refusals that disagree never meet an expectation of either kind.
    let r = refused(Expect::Typed(vec![OutcomeKind::Model]), |_| {
        let kind = OutcomeKind::agreed(OutcomeKind::Model, OutcomeKind::Unavailable);
        Setup::Request(Box::new(move || Err((kind, "m".into()))))
    });
    assert!(!r.passed, "{r:?}");
    assert_eq!(
        r.kind.map(|k| k.to_string()).as_deref(),
        Some("Model/Unavailable")
    );
}

#[test]
fn a_run_with_another_outcome_is_a_miss() {
    // q0 of the wrong length: the run is rejected with InvalidInput before IDA starts.
    let bad_run = |_: bool| {
        let model = tilted_strand(2);
        Setup::Run {
            spec: RunSpec {
                q0: vec![0.0; model.dofs() + 1],
                v0: vec![0.0; model.dofs()],
                model,
                duration: 1e-3,
                samples: 2,
                contact: None,
                equations: SolverKind::Handwritten,
                step_budget: 100,
                per_segment: 2,
            },
            method: Method::Ida {
                rtol: 1e-6,
                atol: 1e-6,
                analytic_jacobian: true,
            },
            extra: None,
        }
    };
    let r = refused(Expect::Typed(vec![OutcomeKind::InvalidInput]), bad_run);
    assert!(r.passed, "{r:?}");
    assert_eq!(r.outcome_label, "rejected");
    for expect in [
        Expect::Typed(vec![OutcomeKind::StepBudget]),
        Expect::Typed(vec![OutcomeKind::Ida(IdaFlag::IllInput)]),
        Expect::FinishPassive,
    ] {
        let r = refused(expect.clone(), bad_run);
        assert!(!r.passed, "{expect:?} met by {:?}", r.kind);
        assert_eq!(r.kind, Some(OutcomeKind::InvalidInput));
    }
}

#[test]
fn expected_kinds_are_written_as_before() {
    // The report text is rendered from the enum: the labels are the former strings.
    let expect = Expect::Typed(vec![
        OutcomeKind::InvalidInput,
        OutcomeKind::StepBudget,
        OutcomeKind::Ida(IdaFlag::RepResErr),
    ]);
    assert_eq!(
        expect.to_string(),
        "stops with a typed outcome: InvalidInput or StepBudget or IDA_REP_RES_ERR"
    );
}
