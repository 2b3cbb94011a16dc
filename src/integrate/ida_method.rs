//! The IDA method: one strand problem integrated by SUNDIALS IDA.

use super::{initial_state, BudgetScope, Counters, IntegrateError, Settings, Tolerances};
use crate::dynamics::{
    energy, ContactUnsupported, Energy, Load, NoLoad, StrandDynamics, StrandProblem,
};
use crate::ida::{Ida, IdaError, IdaOptions, IdaStats, Tolerance};
use crate::model::StrandModel;
use nalgebra::Vector3;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// One strand problem under IDA.
///
/// IDA is driven one internal step at a time (`IDA_ONE_STEP`), so that budgets, the
/// interrupt and the load's jumps are checked between steps; an output is IDA's own
/// `IDA_NORMAL` interpolation at the asked time, so the steps and outputs are those of
/// `IDASolve` in normal mode.
pub struct Integrator<L: Load = NoLoad> {
    ida: Ida<StrandProblem<L>>,
    dofs: usize,
    settings: Settings,
    /// Counters of the legs before the last restart (IDA resets its own at a restart).
    earlier: Counters,
    /// A stop time asked for with [`set_stop_time`](Self::set_stop_time), until reached.
    stop: Option<f64>,
    /// The stop time IDA holds (it forgets it once reached).
    ida_stop: Option<f64>,
    /// A jump of the load reached at the last output time, to pass before going on.
    restart_due: Option<f64>,
    /// The interrupt flag of [`set_interrupt`](Self::set_interrupt).
    interrupt: Option<Arc<AtomicBool>>,
    solver: String,
}

impl Integrator<NoLoad> {
    /// A free strand at `t = 0` from curvatures `q0` at rest (but for the rates the algebraic
    /// rows fix where the mass matrix is singular, see [`start`](Self::start)).
    pub fn new(
        dynamics: Box<dyn StrandDynamics>,
        q0: &[f64],
        tol: Tolerances,
    ) -> Result<Self, IntegrateError> {
        let dofs = dynamics.model().dofs();
        if q0.len() != dofs {
            return Err(IntegrateError::InvalidInput(format!(
                "q0 has {} entries, the strand has {dofs}",
                q0.len()
            )));
        }
        let v0 = vec![0.0; dofs];
        Self::start(
            dynamics,
            NoLoad,
            0.0,
            q0,
            &v0,
            &Settings::with_tolerances(tol),
        )
    }
}

impl<L: Load> Integrator<L> {
    /// Starts `dynamics` under `load` at time `t0` (s) from `(q, v)`. The load is applied at
    /// `(t0, y)` first (a solver without the contact term it needs is refused here); where the
    /// mass matrix is singular, the components of `v` fixed by the algebraic rows are
    /// replaced by their consistent values ([`StrandProblem::consistent_start`]); a start
    /// without one is an [`IntegrateError::Start`] that says why.
    pub fn start(
        dynamics: Box<dyn StrandDynamics>,
        load: L,
        t0: f64,
        q: &[f64],
        v: &[f64],
        settings: &Settings,
    ) -> Result<Self, IntegrateError> {
        let y = initial_state(dynamics.model().dofs(), q, v)?;
        let budgets = [Some(settings.steps_per_advance), settings.total_steps];
        if let Some(steps) = budgets.into_iter().flatten().find(|&s| s < 1) {
            return Err(IntegrateError::InvalidInput(format!(
                "step budget {steps} must be at least 1"
            )));
        }
        let solver = dynamics.name();
        let mut problem = StrandProblem::with_load(dynamics, load);
        // A jump at or before the start is already passed.
        while let Some(tj) = problem.load.next_jump().filter(|&tj| tj <= t0) {
            problem.load.pass_jump(tj);
        }
        let (y, yp) = problem.consistent_start(t0, &y)?;
        let opts = IdaOptions {
            rtol: settings.tol.rtol,
            atol: match settings.rate_atol {
                Some(rate) => Tolerance::Vector(
                    (0..2 * q.len())
                        .map(|i| if i < q.len() { settings.tol.atol } else { rate })
                        .collect(),
                ),
                None => Tolerance::Scalar(settings.tol.atol),
            },
            // Budgets are counted here between steps; IDA's own limit only backs them up.
            max_steps: Some(settings.steps_per_advance),
            use_analytic_jacobian: settings.tol.analytic_jacobian,
            ..IdaOptions::default()
        };
        Ok(Integrator {
            ida: Ida::new(problem, t0, &y, &yp, &opts)?,
            dofs: q.len(),
            settings: *settings,
            earlier: Counters::default(),
            stop: None,
            ida_stop: None,
            restart_due: None,
            interrupt: None,
            solver,
        })
    }

    /// [`start`](Self::start) with [`Settings::with_tolerances`] and a per-advance budget.
    pub fn with_step_budget(
        dynamics: Box<dyn StrandDynamics>,
        load: L,
        q0: &[f64],
        tol: Tolerances,
        steps: i64,
    ) -> Result<Self, IntegrateError> {
        let settings = Settings {
            steps_per_advance: steps,
            ..Settings::with_tolerances(tol)
        };
        Self::start(dynamics, load, 0.0, q0, &vec![0.0; q0.len()], &settings)
    }

    /// Advances to `t` (s), which must lie after the current output time, and returns
    /// `(q, v)` there. Stops and restarts at the load's jumps on the way (a jump at `t` itself
    /// is passed at the start of the next call, so that this output is its left limit). A
    /// spent budget, a set interrupt flag or an IDA failure end the call with a typed error;
    /// the state is then IDA's last step.
    pub fn advance_to(&mut self, t: f64) -> Result<(&[f64], &[f64]), IntegrateError> {
        let now = self.ida.state().t;
        // IDA would integrate backwards (unstable for a damped strand) or stop at once.
        if t.is_nan() || t <= now {
            return Err(IntegrateError::InvalidInput(format!(
                "end time t = {t} s must be after the current time {now} s"
            )));
        }
        if let Some(tj) = self.restart_due.take() {
            self.restart_at_jump(tj)?;
        }
        let mut taken = 0;
        loop {
            let tn = self.ida.current_time()?;
            if tn >= t {
                break;
            }
            self.check_budgets(t, tn, taken)?;
            if self.interrupted() {
                return Err(IntegrateError::Interrupted {
                    target: t,
                    reached: tn,
                });
            }
            let jump = self.pending_jump(tn);
            self.sync_stop_time(jump)?;
            let tout = jump.unwrap_or(self.settings.horizon.unwrap_or(t).max(t));
            let stepped = self.ida.step(tout).map(|_| ());
            self.on_error(stepped, t)?;
            let after = self.ida.current_time()?;
            // A call right after an output returns IDA's last step without taking one.
            if after > tn {
                taken += 1;
            }
            if self.ida_stop.is_some_and(|ts| after >= ts) {
                self.ida_stop = None;
                self.stop = self.stop.filter(|&ts| after < ts);
            }
            match jump.filter(|&tj| after >= tj) {
                Some(tj) if tj < t => self.restart_at_jump(tj)?,
                Some(tj) => self.restart_due = Some(tj),
                None => {}
            }
        }
        // IDA_NORMAL's output at `t`: a normal-mode call whose target lies within the last
        // step interpolates without stepping (unless the last step ended exactly at `t`).
        if self.ida.state().t != t {
            let reached = self.ida.output_at(t).map(|_| ());
            self.on_error(reached, t)?;
        }
        Ok(self.ida.state().y.split_at(self.dofs))
    }

    /// Makes the integrator stop exactly at `t` (s): it will not step beyond it (e.g. where the
    /// load is not known yet). Forgotten once reached.
    pub fn set_stop_time(&mut self, t: f64) -> Result<(), IntegrateError> {
        if !t.is_finite() {
            return Err(IntegrateError::InvalidInput(format!(
                "stop time t = {t} s must be finite"
            )));
        }
        self.stop = Some(t);
        Ok(())
    }

    /// Continues from IDA's solution at the last output time, when IDA has stepped beyond it
    /// and the load changes from that time on (a tool that starts touching the strand there).
    /// The solution there is consistent with the load before the change, which must be
    /// continuous in time. Does nothing if IDA has not stepped beyond it.
    pub fn rewind_to_output(&mut self) -> Result<(), IntegrateError> {
        let t = self.ida.state().t;
        // Within rounding of the output time there is nothing to go back over.
        if self.ida.current_time()? <= t + 1e-12 {
            return Ok(());
        }
        let (y, yp) = {
            let s = self.ida.interpolate(t)?;
            (s.y.to_vec(), s.yp.to_vec())
        };
        self.earlier = self.counters()?;
        self.ida.reinit(t, &y, &yp)?;
        self.ida_stop = None;
        Ok(())
    }

    /// Restarts IDA at the last output time from its state there, with `y'` made consistent
    /// with the load as it is now ([`StrandProblem::consistent_start`]): for a load that
    /// jumps there (a tooth that already overlaps the strand when it is handed over). Call
    /// [`rewind_to_output`](Self::rewind_to_output) first if IDA may have stepped beyond it.
    pub fn restart_at_output(&mut self) -> Result<(), IntegrateError> {
        let t = self.ida.state().t;
        let y = self.ida.state().y.to_vec();
        self.earlier = self.counters()?;
        let (y, yp) = self.ida.problem_mut().consistent_start(t, &y)?;
        self.ida.reinit(t, &y, &yp)?;
        self.ida_stop = None;
        Ok(())
    }

    /// Applies the load at the last output `(t, y)` (as an evaluation there would), e.g. to
    /// read the force it exerts in the output state.
    pub fn apply_load_at_output(&mut self) -> Result<(), ContactUnsupported> {
        let t = self.ida.state().t;
        let y = self.ida.state().y.to_vec();
        self.ida.problem_mut().apply_load(t, &y)
    }

    /// The last output time and state, with the equations and the load, e.g. to evaluate what
    /// the load exerts in the output state.
    pub fn at_output(&mut self) -> (f64, Vec<f64>, &mut dyn StrandDynamics, &mut L) {
        let t = self.ida.state().t;
        let y = self.ida.state().y.to_vec();
        let p = self.ida.problem_mut();
        (t, y, &mut *p.dynamics, &mut p.load)
    }

    /// Once `stop` is set, the next step (or residual evaluation) ends
    /// [`advance_to`](Self::advance_to) with [`IntegrateError::Interrupted`]; the numbers of
    /// an uninterrupted run are unchanged.
    pub fn set_interrupt(&mut self, stop: Arc<AtomicBool>) {
        self.ida.problem_mut().set_stop(stop.clone());
        self.interrupt = Some(stop);
    }

    /// Time (s) of [`state`](Self::state): the last output.
    pub fn time(&self) -> f64 {
        self.ida.state().t
    }

    /// IDA's internal time (s), which may lie beyond [`time`](Self::time).
    pub fn current_time(&self) -> Result<f64, IdaError> {
        self.ida.current_time()
    }

    /// The current `(q, v)`.
    pub fn state(&self) -> (&[f64], &[f64]) {
        self.ida.state().y.split_at(self.dofs)
    }

    /// `y' = (q', v')` at [`time`](Self::time): the rates IDA holds with
    /// [`state`](Self::state) (e.g. to evaluate the iteration matrix there).
    pub fn state_rates(&self) -> &[f64] {
        self.ida.state().yp
    }

    /// Work done since the start, summed over restarts; an unreadable counter is an error.
    pub fn counters(&self) -> Result<Counters, IdaError> {
        Ok(self.earlier.plus(&self.ida.stats()?))
    }

    /// IDA's own statistics since the start or the last restart (step sizes, order).
    pub fn ida_stats(&self) -> Result<IdaStats, IdaError> {
        self.ida.stats()
    }

    /// The equations' name (e.g. `generated n10-... (kernels-g4-drag)` or `handwritten`).
    pub fn solver(&self) -> &str {
        &self.solver
    }

    /// The model.
    pub fn model(&self) -> &StrandModel {
        self.ida.problem().dynamics.model()
    }

    /// The equations (to read the model or evaluate kinematics).
    pub fn dynamics(&mut self) -> &mut dyn StrandDynamics {
        self.ida.problem_mut().dynamics.as_mut()
    }

    /// The load.
    pub fn load(&self) -> &L {
        &self.ida.problem().load
    }

    /// The load, to change it between calls (e.g. the tool's motion over the next frame).
    pub fn load_mut(&mut self) -> &mut L {
        &mut self.ida.problem_mut().load
    }

    /// Energies of the current state.
    pub fn energy(&self) -> Energy {
        let (q, v) = self.state();
        energy(self.model(), q, v)
    }

    /// Centreline at `per_segment` points per segment plus the tip (m), from the solver's
    /// own kinematics.
    pub fn centreline(&mut self, per_segment: usize) -> Vec<Vector3<f64>> {
        let q = self.state().0.to_vec();
        self.ida.problem_mut().dynamics.centreline(&q, per_segment)
    }

    fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Fails if taking another step would exceed a budget (`taken`: steps of this call).
    fn check_budgets(&self, target: f64, tn: f64, taken: i64) -> Result<(), IntegrateError> {
        let spent = |budget: i64, scope: BudgetScope, steps: i64| {
            (steps >= budget).then_some(IntegrateError::StepBudget {
                budget,
                scope,
                steps,
                target,
                reached: tn,
            })
        };
        let run = match self.settings.total_steps {
            Some(b) => spent(b, BudgetScope::Run, self.earlier.steps + self.ida.steps()?),
            None => None,
        };
        let per = spent(
            self.settings.steps_per_advance,
            BudgetScope::PerAdvance,
            taken,
        );
        match run.or(per) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The load's next jump if it lies after `tn` and before the horizon (a jump beyond the
    /// run's end is never reached).
    fn pending_jump(&self, tn: f64) -> Option<f64> {
        let horizon = self.settings.horizon;
        self.ida
            .problem()
            .load
            .next_jump()
            .filter(|&tj| tj > tn && horizon.is_none_or(|h| tj < h))
    }

    /// Gives IDA the earliest of the asked stop time and the load's next jump.
    fn sync_stop_time(&mut self, jump: Option<f64>) -> Result<(), IntegrateError> {
        let want = match (self.stop, jump) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        if let Some(ts) = want.filter(|&ts| Some(ts) != self.ida_stop) {
            self.ida.set_stop_time(ts)?;
            self.ida_stop = Some(ts);
        }
        Ok(())
    }

    /// Turns an IDA failure into [`IntegrateError::Interrupted`] when the interrupt caused it.
    fn on_error(&self, result: Result<(), IdaError>, target: f64) -> Result<(), IntegrateError> {
        match result {
            Ok(()) => Ok(()),
            Err(IdaError::Solver { t: reached, .. }) if self.ida.problem().stopped() => {
                Err(IntegrateError::Interrupted { target, reached })
            }
            Err(e) => Err(e.into()),
        }
    }

    /// At a jump of the load at `t`: switches the load and restarts from consistent values.
    fn restart_at_jump(&mut self, t: f64) -> Result<(), IntegrateError> {
        let y = self.ida.interpolate(t)?.y.to_vec();
        self.earlier = self.counters()?;
        let problem = self.ida.problem_mut();
        problem.load.pass_jump(t);
        let (y, yp) = problem.consistent_start(t, &y)?;
        self.ida.reinit(t, &y, &yp)?;
        self.ida_stop = None;
        Ok(())
    }
}
