//! RAII newtypes over SUNDIALS objects. Each one owns a non-null pointer and frees it in
//! `Drop`; nothing else. Construction turns a null pointer or error code into an [`IdaError`].

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::ptr::NonNull;

use sundials_sys as sys;

use super::error::check;
use super::IdaError;

/// Turns a constructor's result into a handle, or an error naming the constructor.
fn non_null<T>(ptr: *mut T, function: &'static str) -> Result<NonNull<T>, IdaError> {
    NonNull::new(ptr).ok_or(IdaError::NullPointer { function })
}

/// The last error message SUNDIALS reported through the context's error handler.
type ErrorLog = RefCell<Option<String>>;

/// A `SUNContext` whose error handler records messages instead of printing them.
///
/// The log is boxed (stable address) and freed after the context, which is the only holder
/// of a pointer to it.
pub(super) struct Context {
    raw: NonNull<sys::SUNContext_>,
    log: NonNull<ErrorLog>,
}

impl Context {
    pub(super) fn new() -> Result<Self, IdaError> {
        let mut raw: sys::SUNContext = std::ptr::null_mut();
        // SAFETY: `raw` is a valid out-pointer; SUN_COMM_NULL is the communicator of a
        // build without MPI.
        let flag = unsafe { sys::SUNContext_Create(sys::SUN_COMM_NULL, &mut raw) };
        check(flag, "SUNContext_Create", None, None)?;
        let raw = non_null(raw, "SUNContext_Create")?;
        let log = NonNull::from(Box::leak(Box::<ErrorLog>::default()));
        let ctx = Self { raw, log };
        // SAFETY: `ctx.raw` is a live context. `record_error` matches `SUNErrHandlerFn`, and
        // its data pointer (the log) lives until after `SUNContext_Free` (see `Drop`).
        unsafe {
            let flag = sys::SUNContext_ClearErrHandlers(ctx.raw());
            check(flag, "SUNContext_ClearErrHandlers", None, None)?;
            let data = ctx.log.as_ptr().cast::<c_void>();
            let flag = sys::SUNContext_PushErrHandler(ctx.raw(), Some(record_error), data);
            check(flag, "SUNContext_PushErrHandler", None, None)?;
        }
        Ok(ctx)
    }

    pub(super) fn raw(&self) -> sys::SUNContext {
        self.raw.as_ptr()
    }

    /// Takes (and clears) the last message SUNDIALS reported, if any.
    pub(super) fn take_message(&self) -> Option<String> {
        // SAFETY: the log lives as long as `self`; SUNDIALS only writes it during a C call,
        // and no C call is running while Rust code holds `&self` here.
        unsafe { self.log.as_ref() }.borrow_mut().take()
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        let mut raw = self.raw.as_ptr();
        // SAFETY: `raw` came from SUNContext_Create and is freed exactly once; all objects
        // created with it are dropped before (field order in `Ida`). The log is freed after
        // the context, so the handler can never see a dangling pointer.
        unsafe {
            sys::SUNContext_Free(&mut raw);
            drop(Box::from_raw(self.log.as_ptr()));
        }
    }
}

/// SUNDIALS error handler: stores `"func: msg"` in the context's log; prints nothing.
unsafe extern "C" fn record_error(
    _line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    code: sys::SUNErrCode,
    data: *mut c_void,
    _ctx: sys::SUNContext,
) {
    let text = |p: *const c_char| {
        // SAFETY: SUNDIALS passes null or a NUL-terminated string valid during this call.
        (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    };
    let message = match (text(func), text(msg)) {
        (Some(f), Some(m)) => format!("{f}: {m}"),
        (None, Some(m)) => m,
        (f, None) => format!("{}: error code {code}", f.unwrap_or_default()),
    };
    // SAFETY: `data` is the `ErrorLog` registered in `Context::new`, alive while the context
    // is; it is not borrowed elsewhere while SUNDIALS runs (see `take_message`).
    if let Ok(mut slot) = unsafe { &*data.cast::<ErrorLog>() }.try_borrow_mut() {
        *slot = Some(message);
    }
}

/// A serial `N_Vector` of length `len` with its own data.
pub(super) struct NVector {
    raw: NonNull<sys::_generic_N_Vector>,
    len: usize,
}

impl NVector {
    /// A new vector holding a copy of `values`.
    pub(super) fn from_slice(values: &[f64], ctx: &Context) -> Result<Self, IdaError> {
        // Lengths come from slices, so they fit in isize and therefore in i64.
        // SAFETY: `ctx` is a live context.
        let raw = unsafe { sys::N_VNew_Serial(values.len() as sys::sunindextype, ctx.raw()) };
        let mut v = Self {
            raw: non_null(raw, "N_VNew_Serial")?,
            len: values.len(),
        };
        v.as_mut_slice().copy_from_slice(values);
        Ok(v)
    }

    pub(super) fn raw(&self) -> sys::N_Vector {
        self.raw.as_ptr()
    }

    pub(super) fn as_slice(&self) -> &[f64] {
        // SAFETY: a serial vector owns `len` contiguous f64 values; the borrow of `self`
        // keeps them alive and SUNDIALS does not write them while Rust code holds it.
        unsafe { std::slice::from_raw_parts(sys::N_VGetArrayPointer(self.raw()), self.len) }
    }

    pub(super) fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: as in `as_slice`, and `&mut self` makes the borrow unique.
        unsafe { std::slice::from_raw_parts_mut(sys::N_VGetArrayPointer(self.raw()), self.len) }
    }
}

impl Drop for NVector {
    fn drop(&mut self) {
        // SAFETY: created by N_VNew_Serial, destroyed exactly once.
        unsafe { sys::N_VDestroy(self.raw()) }
    }
}

/// A dense `n x n` `SUNMatrix`.
pub(super) struct DenseMatrix(NonNull<sys::_generic_SUNMatrix>);

impl DenseMatrix {
    pub(super) fn new(n: usize, ctx: &Context) -> Result<Self, IdaError> {
        let n = n as sys::sunindextype;
        // SAFETY: `ctx` is a live context.
        let raw = unsafe { sys::SUNDenseMatrix(n, n, ctx.raw()) };
        Ok(Self(non_null(raw, "SUNDenseMatrix")?))
    }

    pub(super) fn raw(&self) -> sys::SUNMatrix {
        self.0.as_ptr()
    }
}

impl Drop for DenseMatrix {
    fn drop(&mut self) {
        // SAFETY: created by SUNDenseMatrix, destroyed exactly once.
        unsafe { sys::SUNMatDestroy(self.raw()) }
    }
}

/// A dense LU `SUNLinearSolver`.
pub(super) struct LinearSolver(NonNull<sys::_generic_SUNLinearSolver>);

impl LinearSolver {
    /// A dense solver for `matrix`; `template` gives the vector type and length.
    pub(super) fn dense(
        template: &NVector,
        matrix: &DenseMatrix,
        ctx: &Context,
    ) -> Result<Self, IdaError> {
        // SAFETY: all three objects are live and belong to `ctx`.
        let raw = unsafe { sys::SUNLinSol_Dense(template.raw(), matrix.raw(), ctx.raw()) };
        Ok(Self(non_null(raw, "SUNLinSol_Dense")?))
    }

    pub(super) fn raw(&self) -> sys::SUNLinearSolver {
        self.0.as_ptr()
    }
}

impl Drop for LinearSolver {
    fn drop(&mut self) {
        // SAFETY: created by SUNLinSol_Dense, freed exactly once. The returned code only
        // reports a null argument, which cannot happen.
        unsafe { sys::SUNLinSolFree(self.raw()) };
    }
}

/// The IDA integrator memory block.
pub(super) struct IdaMem(NonNull<c_void>);

impl IdaMem {
    pub(super) fn new(ctx: &Context) -> Result<Self, IdaError> {
        // SAFETY: `ctx` is a live context.
        let raw = unsafe { sys::IDACreate(ctx.raw()) };
        Ok(Self(non_null(raw, "IDACreate")?))
    }

    pub(super) fn raw(&self) -> *mut c_void {
        self.0.as_ptr()
    }
}

impl Drop for IdaMem {
    fn drop(&mut self) {
        let mut raw = self.raw();
        // SAFETY: created by IDACreate, freed exactly once. IDAFree does not touch the user's
        // linear solver, matrix or user data, which are dropped after it.
        unsafe { sys::IDAFree(&mut raw) }
    }
}
