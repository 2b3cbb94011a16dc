//! The stability suite's cases in their quick form (`hairhandle report stability --quick`),
//! one test per group. Each case carries its own expected outcome and checks (see
//! `src/report/stability.rs` and docs/stability.md); these tests also pin the outcome class so
//! that a change of behaviour is noticed even if the expectation were loosened.

use hairhandle::report::stability::{run_named, CaseResult};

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
    assert_eq!(r.kind.as_deref(), Some("InvalidInput"));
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
        assert_eq!(r.kind.as_deref(), Some("InvalidInput"), "{name}");
    }
    let r = assert_passes("request_nan_parameter", "typed-error");
    assert_eq!(r.kind.as_deref(), Some("Model"));
    let r = assert_passes("request_nan_contact_force", "typed-error");
    assert!(
        r.kind.as_deref().is_some_and(|k| k.starts_with("IDA_")),
        "{:?}",
        r.kind
    );
}

/// An end time before the start is refused (backwards, the damped strand is unstable).
#[test]
fn negative_time_span_is_a_typed_error() {
    let r = assert_passes("request_negative_span", "typed-error");
    assert_eq!(r.kind.as_deref(), Some("InvalidInput"));
}
