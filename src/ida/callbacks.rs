//! The `extern "C"` trampolines IDA calls, and the boxed user data they reach the problem by.
//!
//! Each trampoline runs the user method inside `catch_unwind`. A panic is stored in the user
//! data and reported to IDA as an unrecoverable failure (-1); [`Ida`](super::Ida) resumes it
//! once the C call has returned (as git2 does). Unwinding never crosses the C frames.

use std::any::Any;
use std::ffi::{c_int, c_void};
use std::marker::PhantomData;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::ptr::NonNull;

use nalgebra::DMatrixViewMut;
use sundials_sys as sys;

use super::{CallbackError, DaeProblem};

/// What IDA's `user_data` pointer points to.
pub(super) struct UserData<P> {
    pub(super) problem: P,
    /// Number of equations; the length of every vector IDA passes.
    n: usize,
    /// A panic caught in a callback, waiting to be resumed.
    panic: Option<Box<dyn Any + Send>>,
}

/// Owns a heap-allocated [`UserData`] at a stable address handed to IDA.
///
/// Held as a raw pointer rather than a `Box` so that callbacks may form `&mut UserData`
/// while the `Ida` that owns this handle is itself mutably borrowed by a C call.
pub(super) struct UserDataBox<P> {
    ptr: NonNull<UserData<P>>,
    _owns: PhantomData<UserData<P>>,
}

impl<P: DaeProblem> UserDataBox<P> {
    pub(super) fn new(problem: P, n: usize) -> Self {
        let data = Box::new(UserData {
            problem,
            n,
            panic: None,
        });
        Self {
            ptr: NonNull::from(Box::leak(data)),
            _owns: PhantomData,
        }
    }

    /// The pointer to register with `IDASetUserData`.
    pub(super) fn as_c_ptr(&self) -> *mut c_void {
        self.ptr.as_ptr().cast()
    }

    pub(super) fn get(&self) -> &UserData<P> {
        // SAFETY: the allocation lives as long as `self`. Callbacks (the only other users of
        // the pointer) run only inside C calls made through `&mut Ida`, never while this
        // shared borrow exists.
        unsafe { self.ptr.as_ref() }
    }

    pub(super) fn get_mut(&mut self) -> &mut UserData<P> {
        // SAFETY: as in `get`; `&mut self` makes the borrow unique on the Rust side.
        unsafe { self.ptr.as_mut() }
    }

    /// Resumes a panic caught during the last C call, if there was one.
    pub(super) fn resume_panic(&mut self) {
        if let Some(payload) = self.get_mut().panic.take() {
            resume_unwind(payload);
        }
    }
}

impl<P> Drop for UserDataBox<P> {
    fn drop(&mut self) {
        // SAFETY: the pointer came from `Box::leak` in `new` and is freed exactly once, after
        // the IDA memory that referred to it (field order in `Ida`).
        drop(unsafe { Box::from_raw(self.ptr.as_ptr()) });
    }
}

/// Runs `f` on the problem, catching panics; maps the outcome to IDA's convention
/// (0 success, 1 recoverable, -1 unrecoverable).
fn guarded<P>(
    data: &mut UserData<P>,
    f: impl FnOnce(&mut P) -> Result<(), CallbackError>,
) -> c_int {
    if data.panic.is_some() {
        return -1; // Already failed; IDA is on its way out.
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut data.problem))) {
        Ok(Ok(())) => 0,
        Ok(Err(CallbackError::Recoverable)) => 1,
        Ok(Err(CallbackError::Unrecoverable)) => -1,
        Err(payload) => {
            data.panic = Some(payload);
            -1
        }
    }
}

/// `Ok` if every value is finite, else a recoverable failure (IDA retries a smaller step).
fn all_finite(values: &[f64]) -> Result<(), CallbackError> {
    match values.iter().all(|v| v.is_finite()) {
        true => Ok(()),
        false => Err(CallbackError::Recoverable),
    }
}

/// Borrows the `n` values of a serial vector.
///
/// # Safety
/// `v` must be a live serial `N_Vector` of length `n` that nothing writes during `'a`.
unsafe fn values<'a>(v: sys::N_Vector, n: usize) -> &'a [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(v), n) }
}

/// `IDAResFn`: `res = F(t, y, y')`.
pub(super) unsafe extern "C" fn residual<P: DaeProblem>(
    t: f64,
    y: sys::N_Vector,
    yp: sys::N_Vector,
    res: sys::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: `user_data` is the `UserData<P>` registered by `Ida::new`; IDA calls this only
    // during a C call made through `&mut Ida`, so no other reference to it is live. The three
    // vectors are distinct serial vectors of length `n`.
    unsafe {
        let data = &mut *user_data.cast::<UserData<P>>();
        let n = data.n;
        let (y, yp) = (values(y, n), values(yp, n));
        let res = std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(res), n);
        guarded(data, |p| {
            p.residual(t, y, yp, res)?;
            all_finite(res)
        })
    }
}

/// `IDALsJacFn`: `jac = dF/dy + cj dF/dy'` into IDA's (zeroed) dense matrix.
pub(super) unsafe extern "C" fn jacobian<P: DaeProblem>(
    t: f64,
    cj: f64,
    y: sys::N_Vector,
    yp: sys::N_Vector,
    _res: sys::N_Vector,
    jac: sys::SUNMatrix,
    user_data: *mut c_void,
    _tmp1: sys::N_Vector,
    _tmp2: sys::N_Vector,
    _tmp3: sys::N_Vector,
) -> c_int {
    // SAFETY: as in `residual`; `jac` is the dense n x n matrix attached in `Ida::new`,
    // whose storage is n*n contiguous values in column-major order.
    unsafe {
        let data = &mut *user_data.cast::<UserData<P>>();
        let n = data.n;
        let (y, yp) = (values(y, n), values(yp, n));
        let storage = std::slice::from_raw_parts_mut(sys::SUNDenseMatrix_Data(jac), n * n);
        guarded(data, |p| {
            p.jacobian(t, cj, y, yp, DMatrixViewMut::from_slice(storage, n, n))?;
            all_finite(storage)
        })
    }
}
