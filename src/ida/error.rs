//! [`IdaError`] and the one place where SUNDIALS return flags become Rust errors.

use std::ffi::{c_char, c_int, c_long, CStr};

use sundials_sys as sys;

use super::handles::{Context, IdaMem};

/// Why an IDA operation failed.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum IdaError {
    /// A SUNDIALS function returned a negative flag.
    #[error("{function} failed with {name} ({flag}) at t = {t:e}, h = {h:e}: {message}")]
    Solver {
        /// The raw return flag (e.g. -4).
        flag: i32,
        /// Its SUNDIALS name (e.g. `"IDA_CONV_FAIL"`), from `IDAGetReturnFlagName`,
        /// `IDAGetLinReturnFlagName` or `SUNGetErrMsg` depending on `function`.
        name: String,
        /// The SUNDIALS function that failed (e.g. `"IDASolve"`).
        function: &'static str,
        /// IDA's internal time when it failed (`NaN` if not yet initialised).
        t: f64,
        /// The step size IDA was attempting (`NaN` if not yet initialised).
        h: f64,
        /// The message SUNDIALS reported, or a note that it gave none.
        message: String,
    },
    /// A SUNDIALS constructor returned a null pointer (usually out of memory).
    #[error("{function} returned a null pointer (out of memory?)")]
    NullPointer {
        /// The constructor, e.g. `"SUNDenseMatrix"`.
        function: &'static str,
    },
    /// An argument was rejected before calling SUNDIALS; the text says which and why.
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// IDA linear-solver-interface functions, whose flags are `IDALS_*` codes.
const IDALS_FUNCTIONS: &[&str] = &[
    "IDASetLinearSolver",
    "IDASetJacFn",
    "IDAGetNumJacEvals",
    "IDAGetNumLinResEvals",
];

/// The SUNDIALS name of `flag` as returned by `function`.
fn flag_name(function: &str, flag: c_int) -> String {
    let copy = |p: *const c_char| {
        // SAFETY: null or a NUL-terminated string, read before it is freed.
        (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    };
    let name = if function.starts_with("SUN") {
        // SAFETY: SUNGetErrMsg returns a static string (or null) for any code.
        copy(unsafe { sys::SUNGetErrMsg(flag) })
    } else {
        // SAFETY: both functions accept any value and return a malloc'ed string (or null)
        // that the caller must free.
        unsafe {
            let p = if IDALS_FUNCTIONS.contains(&function) {
                sys::IDAGetLinReturnFlagName(c_long::from(flag))
            } else {
                sys::IDAGetReturnFlagName(c_long::from(flag))
            };
            let name = copy(p);
            sys::free(p.cast());
            name
        }
    };
    name.unwrap_or_else(|| format!("flag {flag}"))
}

/// Maps a SUNDIALS return flag to `Ok` (`flag >= 0`) or [`IdaError::Solver`].
///
/// `ctx` supplies the message recorded by the error handler (always cleared, so a stale
/// message never sticks to a later error); `mem`, once `IDAInit` has run, supplies the time
/// and step size at the failure.
pub(super) fn check(
    flag: c_int,
    function: &'static str,
    ctx: Option<&Context>,
    mem: Option<&IdaMem>,
) -> Result<(), IdaError> {
    let message = ctx.and_then(Context::take_message);
    if flag >= 0 {
        return Ok(());
    }
    let (mut t, mut h) = (f64::NAN, f64::NAN);
    if let Some(mem) = mem {
        // SAFETY: `mem` is live; the getters only read fields (zeroed by IDACreate). Their
        // flags can only report a null `mem`, which `IdaMem` excludes.
        unsafe {
            sys::IDAGetCurrentTime(mem.raw(), &mut t);
            sys::IDAGetCurrentStep(mem.raw(), &mut h);
        }
    }
    Err(IdaError::Solver {
        flag,
        name: flag_name(function, flag),
        function,
        t,
        h,
        message: message.unwrap_or_else(|| "SUNDIALS gave no message".to_owned()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_names_come_from_sundials() {
        assert_eq!(flag_name("IDASolve", sys::IDA_CONV_FAIL), "IDA_CONV_FAIL");
        assert_eq!(
            flag_name("IDASetJacFn", sys::IDALS_LMEM_NULL),
            "IDALS_LMEM_NULL"
        );
        assert!(!flag_name("SUNContext_Create", sys::SUN_ERR_MALLOC_FAIL).is_empty());
    }

    #[test]
    fn non_negative_flags_are_ok() {
        assert!(check(0, "IDASolve", None, None).is_ok());
        assert!(check(sys::IDA_TSTOP_RETURN, "IDASolve", None, None).is_ok());
        let err = check(sys::IDA_TOO_MUCH_WORK, "IDASolve", None, None).unwrap_err();
        assert!(err.to_string().contains("IDA_TOO_MUCH_WORK"), "{err}");
    }
}
