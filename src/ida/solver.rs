//! [`Ida`]: an IDA integrator that owns its problem and all SUNDIALS objects.

use std::ffi::{c_int, c_long, c_void};

use sundials_sys as sys;

use super::callbacks::{jacobian, residual, UserDataBox};
use super::error::check;
use super::handles::{Context, DenseMatrix, IdaMem, LinearSolver, NVector};
use super::{DaeProblem, IdaError, IdaOptions, IdaStats, State, Tolerance};

/// An IDA integrator for the DAE `problem`, with a dense direct linear solver.
///
/// Output times must move strictly in one direction (set by the first
/// [`solve_to`](Ida::solve_to) or [`step`](Ida::step)); earlier times within the last step
/// are available through [`interpolate`](Ida::interpolate).
///
/// Errors from user callbacks reach the caller as [`IdaError::Solver`] (`IDA_RES_FAIL`,
/// `IDA_LSETUP_FAIL`, ..., see [`IdaFlag`](super::IdaFlag)); a panic in a callback is resumed in the calling method, after
/// which the integrator is still safe to drop (or to use again).
pub struct Ida<P: DaeProblem> {
    // Fields drop in declaration order:
    // 1. the IDA memory, which refers to the linear solver, matrix and user data;
    // 2. the linear solver, which refers to the matrix;
    // 3. the matrix and the output vectors;
    // 4. the user data (the problem), unreachable from C once IDA is gone;
    // 5. the context last: every SUNDIALS object above was created with it.
    mem: IdaMem,
    solver: LinearSolver,
    matrix: DenseMatrix,
    /// Output buffers: the state at `t_state`.
    y: NVector,
    yp: NVector,
    data: UserDataBox<P>,
    ctx: Context,
    /// Time the values in `y`, `yp` refer to.
    t_state: f64,
    /// Time IDA last returned at (or the initial time): the next output must lie beyond it.
    t_out: f64,
    /// `+1.0` or `-1.0` once the first output time fixed the integration direction.
    direction: Option<f64>,
}

// SAFETY: the SUNDIALS objects are owned exclusively by this value and reached only through
// it (no shared or thread-local state in serial SUNDIALS without profiling or MPI), so moving
// the whole integrator to another thread is sound when the problem itself may move there.
unsafe impl<P: DaeProblem + Send> Send for Ida<P> {}

impl<P: DaeProblem> std::fmt::Debug for Ida<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ida")
            .field("state", &self.state())
            .field("direction", &self.direction)
            .field("stats", &self.stats())
            .finish_non_exhaustive()
    }
}

/// Checks `t0`, `y0`, `yp0` against a problem of `n` equations.
fn validate_initial(n: usize, t0: f64, y0: &[f64], yp0: &[f64]) -> Result<(), IdaError> {
    let bad = |msg: String| Err(IdaError::InvalidInput(msg));
    if n == 0 {
        return bad("the problem has no equations (len() == 0)".to_owned());
    }
    if !t0.is_finite() {
        return bad(format!("t0 = {t0} must be finite"));
    }
    for (name, v) in [("y0", y0), ("yp0", yp0)] {
        if v.len() != n {
            return bad(format!(
                "{name} has length {} but the problem has {n} equations",
                v.len()
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return bad(format!("{name}[{i}] = {} is not finite", v[i]));
        }
    }
    Ok(())
}

impl<P: DaeProblem> Ida<P> {
    /// Builds an integrator for `problem` starting at time `t0` from `y(t0) = y0` and
    /// `y'(t0) = yp0` (both of length `problem.len()`).
    ///
    /// The initial values should be consistent (`F(t0, y0, yp0) = 0`); if they are not,
    /// call [`calc_ic`](Ida::calc_ic) before the first step.
    pub fn new(
        problem: P,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        opts: &IdaOptions,
    ) -> Result<Self, IdaError> {
        let n = problem.len();
        validate_initial(n, t0, y0, yp0)?;
        opts.validate(n)?;
        // The dense matrix holds n^2 values; refuse sizes whose byte count overflows.
        if n.checked_mul(n)
            .and_then(|nn| nn.checked_mul(8))
            .is_none_or(|b| b > isize::MAX as usize)
        {
            return Err(IdaError::InvalidInput(format!(
                "{n} equations is too many for a dense matrix"
            )));
        }
        let analytic = opts.use_analytic_jacobian && problem.has_jacobian();

        let ctx = Context::new()?;
        let data = UserDataBox::new(problem, n);
        let y = NVector::from_slice(y0, &ctx)?;
        let yp = NVector::from_slice(yp0, &ctx)?;
        let matrix = DenseMatrix::new(n, &ctx)?;
        let solver = LinearSolver::dense(&y, &matrix, &ctx)?;
        let mem = IdaMem::new(&ctx)?;
        let ida = Self {
            mem,
            solver,
            matrix,
            y,
            yp,
            data,
            ctx,
            t_state: t0,
            t_out: t0,
            direction: None,
        };
        ida.configure(t0, opts, analytic)?;
        Ok(ida)
    }

    /// `IDAInit` and the options; `opts` has been validated.
    fn configure(&self, t0: f64, opts: &IdaOptions, analytic: bool) -> Result<(), IdaError> {
        let m = self.mem.raw();
        // SAFETY: `m`, the vectors, matrix and solver are live and belong to `self.ctx`.
        // IDAInit and IDASVtolerances copy the vectors they are given. The residual and
        // Jacobian trampolines are instantiated for `P`, the type behind the user data.
        unsafe {
            let f = sys::IDAInit(m, Some(residual::<P>), t0, self.y.raw(), self.yp.raw());
            self.check(f, "IDAInit")?;
            self.check(
                sys::IDASetUserData(m, self.data.as_c_ptr()),
                "IDASetUserData",
            )?;
            match &opts.atol {
                Tolerance::Scalar(a) => {
                    self.check(sys::IDASStolerances(m, opts.rtol, *a), "IDASStolerances")?
                }
                Tolerance::Vector(v) => {
                    let atol = NVector::from_slice(v, &self.ctx)?;
                    let f = sys::IDASVtolerances(m, opts.rtol, atol.raw());
                    self.check(f, "IDASVtolerances")?;
                }
            }
            let f = sys::IDASetLinearSolver(m, self.solver.raw(), self.matrix.raw());
            self.check(f, "IDASetLinearSolver")?;
            if analytic {
                self.check(sys::IDASetJacFn(m, Some(jacobian::<P>)), "IDASetJacFn")?;
            }
            if let Some(k) = opts.max_steps {
                let k = c_long::try_from(k).map_err(|_| {
                    IdaError::InvalidInput(format!("max_steps = {k} does not fit in a C long"))
                })?;
                self.check(sys::IDASetMaxNumSteps(m, k), "IDASetMaxNumSteps")?;
            }
            if let Some(h) = opts.max_step {
                self.check(sys::IDASetMaxStep(m, h), "IDASetMaxStep")?;
            }
            if let Some(h) = opts.init_step {
                self.check(sys::IDASetInitStep(m, h), "IDASetInitStep")?;
            }
            if let Some(k) = opts.max_order {
                self.check(sys::IDASetMaxOrd(m, k), "IDASetMaxOrd")?;
            }
        }
        Ok(())
    }

    /// [`check`] with this integrator's context (for the message) and memory (for `t`, `h`).
    fn check(&self, flag: c_int, function: &'static str) -> Result<(), IdaError> {
        check(flag, function, Some(&self.ctx), Some(&self.mem))
    }

    fn n(&self) -> usize {
        self.y.as_slice().len()
    }

    /// Rejects a non-finite output time, or one that does not lie strictly beyond the last
    /// output time in the integration direction.
    fn validate_t_out(&self, t: f64, what: &str) -> Result<(), IdaError> {
        let bad = |msg: String| Err(IdaError::InvalidInput(msg));
        let last = self.t_out;
        if !t.is_finite() {
            return bad(format!("{what} = {t} must be finite"));
        }
        if t == last {
            return bad(format!(
                "{what} = {t} equals the current time; it must differ"
            ));
        }
        match self.direction {
            Some(d) if (t - last) * d < 0.0 => bad(format!(
                "{what} = {t} lies behind the last output time {last} (integration runs towards \
                 {}); use interpolate() for earlier times",
                if d > 0.0 { "+inf" } else { "-inf" }
            )),
            _ => Ok(()),
        }
    }

    /// Marks differential (`true`) and algebraic (`false`) components (`IDASetId`), as used
    /// by [`calc_ic`](Ida::calc_ic). `differential.len()` must be `problem.len()`.
    pub fn set_id(&mut self, differential: &[bool]) -> Result<(), IdaError> {
        if differential.len() != self.n() {
            return Err(IdaError::InvalidInput(format!(
                "differential has length {} but the problem has {} equations",
                differential.len(),
                self.n()
            )));
        }
        let ids: Vec<f64> = differential
            .iter()
            .map(|&d| if d { 1.0 } else { 0.0 })
            .collect();
        let id = NVector::from_slice(&ids, &self.ctx)?;
        // SAFETY: live memory and vector; IDASetId copies the vector.
        self.check(
            unsafe { sys::IDASetId(self.mem.raw(), id.raw()) },
            "IDASetId",
        )
    }

    /// Makes the initial values consistent (`IDACalcIC` with `IDA_YA_YDP_INIT`): given the
    /// differential components of `y0`, computes the algebraic components of `y0` and all of
    /// `y0'`. `differential[i]` says whether component `i` is differential (`true`) or
    /// algebraic. `t_first` is the first intended output time; it gives IDA the direction
    /// and time scale and must differ from `t0`.
    ///
    /// Call it after [`new`](Ida::new) or [`reinit`](Ida::reinit), before the first step.
    /// Afterwards [`state`](Ida::state) returns the corrected values.
    pub fn calc_ic(&mut self, differential: &[bool], t_first: f64) -> Result<(), IdaError> {
        if self.direction.is_some() {
            return Err(IdaError::InvalidInput(
                "calc_ic must be called before the first solve_to/step (or after reinit)"
                    .to_owned(),
            ));
        }
        self.validate_t_out(t_first, "t_first")?;
        self.set_id(differential)?;
        // SAFETY: live memory; the residual may run, reaching the user data through the
        // pointer IDA holds while `&mut self` keeps Rust code away from it.
        let flag = unsafe { sys::IDACalcIC(self.mem.raw(), sys::IDA_YA_YDP_INIT, t_first) };
        self.data.resume_panic();
        self.check(flag, "IDACalcIC")?;
        // SAFETY: live memory and output vectors of length n; valid right after IDACalcIC.
        let flag = unsafe { sys::IDAGetConsistentIC(self.mem.raw(), self.y.raw(), self.yp.raw()) };
        self.check(flag, "IDAGetConsistentIC")
    }

    /// Runs `IDASolve` in mode `task` and records where it stopped.
    fn solve(&mut self, t_out: f64, task: c_int) -> Result<State<'_>, IdaError> {
        self.validate_t_out(t_out, "t_out")?;
        self.call_solve(t_out, task)
    }

    /// `IDASolve` without the checks of `solve`.
    fn call_solve(&mut self, t_out: f64, task: c_int) -> Result<State<'_>, IdaError> {
        let mut tret = self.t_state;
        // SAFETY: live memory and output vectors of length n. Callbacks reach the user data
        // through IDA's pointer while `&mut self` keeps Rust code away from it.
        let flag = unsafe {
            sys::IDASolve(
                self.mem.raw(),
                t_out,
                &mut tret,
                self.y.raw(),
                self.yp.raw(),
                task,
            )
        };
        // IDA has written the last reached solution to y, yp even if it failed. The direction
        // is fixed once IDA has accepted an output time or moved.
        if flag >= 0 || tret != self.t_out {
            self.direction.get_or_insert((t_out - self.t_out).signum());
        }
        self.t_state = tret;
        self.t_out = tret;
        self.data.resume_panic();
        self.check(flag, "IDASolve")?;
        Ok(self.state())
    }

    /// Integrates to `t_out` (`IDASolve` in `IDA_NORMAL` mode) and returns the solution there,
    /// interpolated by IDA within its last step. Returns earlier, at the stop time, if one set
    /// with [`set_stop_time`](Ida::set_stop_time) is reached first.
    pub fn solve_to(&mut self, t_out: f64) -> Result<State<'_>, IdaError> {
        self.solve(t_out, sys::IDA_NORMAL)
    }

    /// Takes one internal step towards `t_out` (`IDA_ONE_STEP`) and returns the solution at
    /// the step's end, which may lie beyond `t_out` unless a stop time is set.
    ///
    /// For real-time use, per frame: `while ida.current_time()? < t_frame { ida.step(t_frame)?; }`
    /// (checking a time budget between steps if needed), then
    /// [`interpolate`](Ida::interpolate) at `t_frame`.
    pub fn step(&mut self, t_out: f64) -> Result<State<'_>, IdaError> {
        self.solve(t_out, sys::IDA_ONE_STEP)
    }

    /// The solution at `t`, which must lie within the last step (at or before
    /// [`current_time`](Ida::current_time)), as `IDA_NORMAL` mode returns it (`IDASolve`
    /// interpolates there with `IDAGetSolution` and takes no step). Unlike
    /// [`solve_to`](Ida::solve_to) it may lie before the last output of
    /// [`step`](Ida::step).
    pub fn output_at(&mut self, t: f64) -> Result<State<'_>, IdaError> {
        let tn = self.current_time()?;
        if !(t.is_finite() && t <= tn) {
            return Err(IdaError::InvalidInput(format!(
                "output time t = {t} must be finite and not after IDA's time {tn}"
            )));
        }
        self.call_solve(t, sys::IDA_NORMAL)
    }

    /// The solution at `t` interpolated from IDA's history (`IDAGetDky`); `t` must lie within
    /// the last step, `[current_time - last_step, current_time]` (see [`stats`](Ida::stats)).
    pub fn interpolate(&mut self, t: f64) -> Result<State<'_>, IdaError> {
        if !t.is_finite() {
            return Err(IdaError::InvalidInput(format!("t = {t} must be finite")));
        }
        // SAFETY: live memory and output vectors of length n; no callback runs.
        unsafe {
            self.check(
                sys::IDAGetDky(self.mem.raw(), t, 0, self.y.raw()),
                "IDAGetDky",
            )?;
            self.check(
                sys::IDAGetDky(self.mem.raw(), t, 1, self.yp.raw()),
                "IDAGetDky",
            )?;
        }
        self.t_state = t;
        Ok(self.state())
    }

    /// The most recent output: from [`new`](Ida::new), [`calc_ic`](Ida::calc_ic),
    /// [`solve_to`](Ida::solve_to), [`step`](Ida::step) or [`interpolate`](Ida::interpolate).
    pub fn state(&self) -> State<'_> {
        State {
            t: self.t_state,
            y: self.y.as_slice(),
            yp: self.yp.as_slice(),
        }
    }

    /// Restarts from new initial values at `t0` (`IDAReInit`), keeping the problem, the
    /// tolerances, the options and the ids; resets the statistics and the direction.
    pub fn reinit(&mut self, t0: f64, y0: &[f64], yp0: &[f64]) -> Result<(), IdaError> {
        validate_initial(self.n(), t0, y0, yp0)?;
        self.y.as_mut_slice().copy_from_slice(y0);
        self.yp.as_mut_slice().copy_from_slice(yp0);
        (self.t_state, self.t_out, self.direction) = (t0, t0, None);
        // SAFETY: live memory and vectors of length n, which IDAReInit copies.
        let flag = unsafe { sys::IDAReInit(self.mem.raw(), t0, self.y.raw(), self.yp.raw()) };
        self.check(flag, "IDAReInit")
    }

    /// Makes [`solve_to`](Ida::solve_to) and [`step`](Ida::step) stop exactly at `t_stop`
    /// (`IDASetStopTime`); IDA forgets the stop time once it has been reached.
    pub fn set_stop_time(&mut self, t_stop: f64) -> Result<(), IdaError> {
        if !t_stop.is_finite() {
            return Err(IdaError::InvalidInput(format!(
                "t_stop = {t_stop} must be finite"
            )));
        }
        // SAFETY: live memory.
        self.check(
            unsafe { sys::IDASetStopTime(self.mem.raw(), t_stop) },
            "IDASetStopTime",
        )
    }

    /// Sets the largest allowed step `|h|` (units of `t`, `> 0`; `f64::INFINITY` removes it).
    pub fn set_max_step(&mut self, max_step: f64) -> Result<(), IdaError> {
        if max_step.is_nan() || max_step <= 0.0 {
            return Err(IdaError::InvalidInput(format!(
                "max_step = {max_step} must be > 0"
            )));
        }
        let h = if max_step.is_finite() { max_step } else { 0.0 }; // 0 means "no limit" to IDA.
                                                                   // SAFETY: live memory.
        self.check(
            unsafe { sys::IDASetMaxStep(self.mem.raw(), h) },
            "IDASetMaxStep",
        )
    }

    /// IDA's internal time `t_n` (`IDAGetCurrentTime`); after [`solve_to`](Ida::solve_to) it
    /// may lie beyond the returned time.
    pub fn current_time(&self) -> Result<f64, IdaError> {
        self.get(sys::IDAGetCurrentTime, "IDAGetCurrentTime")
    }

    /// Internal steps taken since [`new`](Ida::new) or the last [`reinit`](Ida::reinit)
    /// (`IDAGetNumSteps`), without reading the other counters.
    pub fn steps(&self) -> Result<i64, IdaError> {
        #[allow(clippy::useless_conversion)] // c_long is i32 on Windows, i64 here.
        self.get(sys::IDAGetNumSteps, "IDAGetNumSteps")
            .map(i64::from)
    }

    /// Counters and step sizes since [`new`](Ida::new) or the last [`reinit`](Ida::reinit).
    ///
    /// Every getter's flag is checked: a value that cannot be read is an error, not a 0 or a
    /// NaN that would look like data. (On a constructed integrator the getters only reject
    /// null memory or a missing linear solver, which `new` excludes.)
    pub fn stats(&self) -> Result<IdaStats, IdaError> {
        type LongGetter = unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int;
        #[allow(clippy::useless_conversion)] // c_long is i32 on Windows, i64 here.
        let long = |get: LongGetter, name| self.get(get, name).map(i64::from);
        Ok(IdaStats {
            steps: long(sys::IDAGetNumSteps, "IDAGetNumSteps")?,
            residual_evals: long(sys::IDAGetNumResEvals, "IDAGetNumResEvals")?,
            jacobian_residual_evals: long(sys::IDAGetNumLinResEvals, "IDAGetNumLinResEvals")?,
            jacobian_evals: long(sys::IDAGetNumJacEvals, "IDAGetNumJacEvals")?,
            linear_setups: long(sys::IDAGetNumLinSolvSetups, "IDAGetNumLinSolvSetups")?,
            error_test_fails: long(sys::IDAGetNumErrTestFails, "IDAGetNumErrTestFails")?,
            nonlinear_iters: long(sys::IDAGetNumNonlinSolvIters, "IDAGetNumNonlinSolvIters")?,
            nonlinear_conv_fails: long(
                sys::IDAGetNumNonlinSolvConvFails,
                "IDAGetNumNonlinSolvConvFails",
            )?,
            last_step: self.get(sys::IDAGetLastStep, "IDAGetLastStep")?,
            current_step: self.get(sys::IDAGetCurrentStep, "IDAGetCurrentStep")?,
            last_order: self.get(sys::IDAGetLastOrder, "IDAGetLastOrder")?,
            current_time: self.current_time()?,
        })
    }

    /// One optional output of IDA through `getter` (called `name`), or the getter's error.
    fn get<T: Default>(
        &self,
        getter: unsafe extern "C" fn(*mut c_void, *mut T) -> c_int,
        name: &'static str,
    ) -> Result<T, IdaError> {
        let mut value = T::default(); // only storage: never returned if the getter fails
                                      // SAFETY: live memory (with a linear solver attached) and a valid out-pointer of the
                                      // type the getter writes.
        let flag = unsafe { getter(self.mem.raw(), &mut value) };
        self.check(flag, name)?;
        Ok(value)
    }

    /// The problem, e.g. to read parameters or counters it keeps.
    pub fn problem(&self) -> &P {
        &self.data.get().problem
    }

    /// The problem, e.g. to change a parameter between steps. `len()` was read once by
    /// [`new`](Ida::new); the callbacks keep receiving slices of that length.
    pub fn problem_mut(&mut self) -> &mut P {
        &mut self.data.get_mut().problem
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ida::{CallbackError, IdaFlag};

    struct Decay;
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
            res[0] = yp[0] + y[0];
            Ok(())
        }
    }

    /// A getter that refuses, as IDA's do for null memory.
    unsafe extern "C" fn refuses(_mem: *mut c_void, _out: *mut c_long) -> c_int {
        sys::IDA_MEM_NULL
    }

    #[test]
    fn a_counter_that_cannot_be_read_is_an_error_not_a_zero() {
        let mut ida = Ida::new(Decay, 0.0, &[1.0], &[-1.0], &IdaOptions::default()).unwrap();
        ida.solve_to(1.0).unwrap();
        match ida.get(refuses, "IDAGetNumSteps") {
            Err(IdaError::Solver {
                flag: IdaFlag::MemNull,
                function: "IDAGetNumSteps",
                ..
            }) => {}
            other => panic!("expected IDA_MEM_NULL from IDAGetNumSteps, got {other:?}"),
        }
        // The real getters succeed, and read real values.
        let stats = ida.stats().unwrap();
        assert!(stats.steps > 0 && stats.residual_evals > 0, "{stats:?}");
        assert_eq!(ida.current_time().unwrap(), stats.current_time);
        assert!(stats.current_time >= 1.0);
    }
}
