//! The integrator's own contract, checked against a second way of doing the same thing: a
//! load's jump is an exact stop and a consistent restart (equal, bit for bit, to stopping a
//! free run there and starting a new one with the force on), a jump at an output time gives
//! its left limit, budgets count IDA's steps exactly, an interrupt stops before the next step,
//! and a refused load is a typed error at the start.

use hairhandle::dynamics::{ContactUnsupported, Load, NoLoad, PointForce, StrandDynamics};
use hairhandle::integrate::{BudgetScope, IntegrateError, Integrator, Settings, Tolerances};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A 0.1 m H1 strand of 4 segments released straight, its root tilted 17 degrees from the
/// vertical in the plane it bends in (x-z), so that gravity swings it.
fn model() -> StrandModel {
    let mut m = StrandModel::uniform(HairType::H1, 0.1, 4);
    let a = 17f64.to_radians();
    let n0 = Vector3::new(a.sin(), 0.0, -a.cos());
    m.root_frame = Matrix3::from_columns(&[n0, Vector3::y(), n0.cross(&Vector3::y())]);
    m
}

fn equations(contact: bool) -> Box<dyn StrandDynamics> {
    solver_for_needs(&model(), SolverKind::Generated, contact).unwrap()
}

fn settings() -> Settings {
    Settings::with_tolerances(Tolerances {
        rtol: 1e-8,
        atol: 1e-10,
        analytic_jacobian: true,
    })
}

/// 20 uN across the strand at 7 cm: 3x its weight, so the jump matters.
const PUSH: PointForce = PointForce {
    s: 0.07,
    force: Vector3::new(2e-5, 0.0, 0.0),
};

/// A constant force switched on at `t_on` (or on from the start).
struct Switch {
    t_on: Option<f64>,
}

impl Load for Switch {
    fn apply(
        &mut self,
        _t: f64,
        _y: &[f64],
        dynamics: &mut dyn StrandDynamics,
    ) -> Result<(), ContactUnsupported> {
        dynamics.set_contact(self.t_on.is_none().then_some(PUSH))
    }
    fn next_jump(&self) -> Option<f64> {
        self.t_on
    }
    fn pass_jump(&mut self, _t: f64) {
        self.t_on = None;
    }
}

/// The same motion in two runs: free up to `t_on` with a stop there, then a new integrator
/// started from that state with the force on. Returns the states at `outputs` and the steps.
fn two_runs(t_on: f64, outputs: &[f64]) -> (Vec<Vec<f64>>, i64) {
    let q0 = vec![0.0; model().dofs()];
    let v0 = q0.clone();
    let mut free = Integrator::start(equations(true), NoLoad, 0.0, &q0, &v0, &settings()).unwrap();
    let mut states = Vec::new();
    for &t in outputs.iter().filter(|&&t| t < t_on) {
        free.set_stop_time(t_on).unwrap();
        let (q, v) = free.advance_to(t).unwrap();
        states.push([q, v].concat());
    }
    free.set_stop_time(t_on).unwrap();
    let (q, v) = free.advance_to(t_on).unwrap();
    let (q, v) = (q.to_vec(), v.to_vec());
    if outputs.contains(&t_on) {
        states.push([q.clone(), v.clone()].concat());
    }
    let load = Switch { t_on: None };
    let mut pushed = Integrator::start(equations(true), load, t_on, &q, &v, &settings()).unwrap();
    for &t in outputs.iter().filter(|&&t| t > t_on) {
        let (q, v) = pushed.advance_to(t).unwrap();
        states.push([q, v].concat());
    }
    let steps = free.counters().unwrap().steps + pushed.counters().unwrap().steps;
    (states, steps)
}

/// The same motion in one run whose load jumps at `t_on`.
fn one_run(t_on: f64, outputs: &[f64]) -> (Vec<Vec<f64>>, i64) {
    let q0 = vec![0.0; model().dofs()];
    let load = Switch { t_on: Some(t_on) };
    let mut run = Integrator::start(equations(true), load, 0.0, &q0, &q0, &settings()).unwrap();
    let states = outputs
        .iter()
        .map(|&t| {
            let (q, v) = run.advance_to(t).unwrap();
            [q, v].concat()
        })
        .collect();
    (states, run.counters().unwrap().steps)
}

#[test]
fn a_jump_is_an_exact_stop_and_a_consistent_restart() {
    // The jump lies inside the first output interval.
    let outputs = [0.004, 0.01, 0.02];
    let (one, steps_one) = one_run(0.0025, &outputs);
    let (two, steps_two) = two_runs(0.0025, &outputs);
    // Same steps, same restart: identical to the last bit, and the counters are summed over
    // the restart.
    assert_eq!(one, two);
    assert_eq!(steps_one, steps_two);
    // The force changed the motion (else the comparison would show nothing).
    let (free, _) = one_run(1.0, &outputs);
    let moved = (0..model().dofs())
        .map(|i| (free[2][i] - one[2][i]).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "the push changed the curvatures by only {moved:e} rad/m"
    );
}

#[test]
fn a_jump_at_an_output_time_gives_its_left_limit() {
    let outputs = [0.002, 0.005, 0.01];
    let (one, steps_one) = one_run(0.005, &outputs);
    let (two, steps_two) = two_runs(0.005, &outputs);
    assert_eq!(one, two);
    assert_eq!(steps_one, steps_two);
}

#[test]
fn budgets_count_ida_steps_exactly() {
    let q0 = vec![0.0; model().dofs()];
    let per = Settings {
        steps_per_advance: 7,
        ..settings()
    };
    let mut run = Integrator::start(equations(false), NoLoad, 0.0, &q0, &q0, &per).unwrap();
    match run.advance_to(1.0) {
        Err(IntegrateError::StepBudget {
            budget: 7,
            scope: BudgetScope::PerAdvance,
            steps: 7,
            reached,
            ..
        }) => assert!(reached > 0.0 && reached < 1.0, "{reached}"),
        other => panic!("expected the per-advance budget, got {other:?}"),
    }
    assert_eq!(run.counters().unwrap().steps, 7);

    let total = Settings {
        total_steps: Some(10),
        ..settings()
    };
    let mut run = Integrator::start(equations(false), NoLoad, 0.0, &q0, &q0, &total).unwrap();
    // Several short intervals first: the run's budget counts across them.
    let mut t = 0.0;
    let err = loop {
        t += 1e-4;
        if let Err(e) = run.advance_to(t) {
            break e;
        }
    };
    assert!(
        matches!(
            err,
            IntegrateError::StepBudget {
                scope: BudgetScope::Run,
                steps: 10,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(run.counters().unwrap().steps, 10);
}

#[test]
fn an_interrupt_stops_before_the_next_step() {
    let q0 = vec![0.0; model().dofs()];
    let mut run = Integrator::new(equations(false), &q0, settings().tol).unwrap();
    run.advance_to(0.001).unwrap();
    let before = run.counters().unwrap().steps;
    let stop = Arc::new(AtomicBool::new(true));
    run.set_interrupt(stop);
    let err = run.advance_to(0.01).unwrap_err();
    assert!(
        matches!(err, IntegrateError::Interrupted { target, .. } if target == 0.01),
        "{err:?}"
    );
    assert_eq!(run.counters().unwrap().steps, before);
}

#[test]
fn rewinding_goes_back_to_the_last_output_and_keeps_the_counters() {
    let q0 = vec![0.0; model().dofs()];
    let mut run = Integrator::new(equations(false), &q0, settings().tol).unwrap();
    let (q, v) = run.advance_to(0.0033).unwrap();
    let y = [q, v].concat();
    assert!(
        run.current_time().unwrap() > 0.0033,
        "IDA stepped exactly onto the output"
    );
    let steps = run.counters().unwrap().steps;
    run.rewind_to_output().unwrap();
    assert_eq!(run.current_time().unwrap(), 0.0033);
    let (q, v) = run.state();
    // The output and IDA's history agree at the output time to rounding (two interpolation
    // formulas; measured 0 to 1e-19 rad/m here).
    let gap = y
        .iter()
        .zip(q.iter().chain(v))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        gap <= 1e-12 * y.iter().fold(1.0, |m: f64, x| m.max(x.abs())),
        "{gap:e}"
    );
    assert_eq!(run.counters().unwrap().steps, steps);
    run.advance_to(0.005).unwrap();
    assert!(run.counters().unwrap().steps > steps);
}

#[test]
fn a_load_the_equations_cannot_take_is_refused_at_the_start() {
    let q0 = vec![0.0; model().dofs()];
    // Equations generated without the contact term, and a force from the start.
    let load = Switch { t_on: None };
    let err = Integrator::start(equations(false), load, 0.0, &q0, &q0, &settings())
        .err()
        .expect("refused");
    assert!(matches!(err, IntegrateError::Contact(_)), "{err:?}");
    assert!(
        err.to_string().contains("without the contact term"),
        "{err}"
    );
}
