//! [`IdaError`], the typed SUNDIALS return flags ([`IdaFlag`], [`IdaLsFlag`]) and the one
//! place where SUNDIALS return flags become Rust errors.

use std::borrow::Cow;
use std::ffi::{c_char, c_int, c_long, CStr};

use sundials_sys as sys;

use super::handles::{Context, IdaMem};

/// Why an IDA operation failed.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum IdaError {
    /// A SUNDIALS function returned a negative flag.
    #[error("{function} failed with {flag} ({code}) at t = {t:e}, h = {h:e}: {message}", code = .flag.code())]
    Solver {
        /// The flag, typed by the family of `function` (e.g. [`IdaFlag::ConvFail`]); its
        /// SUNDIALS name is [`IdaFlag::name`], its raw value [`IdaFlag::code`].
        flag: IdaFlag,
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

/// Declares a flag enum from `Variant = SUNDIALS_CONSTANT` pairs, then (after `;`) variants
/// that carry a value, each with how to get its code and name. `code`, `name` and the
/// lookup from a value are generated from the one list, so no variant can lack its constant
/// or its name.
macro_rules! flag_enum {
    (
        $(#[$meta:meta])*
        pub enum $ty:ident {
            $( $(#[doc = $doc:literal])* $variant:ident = $constant:ident, )*
            ;
            $(
                $(#[doc = $xdoc:literal])*
                $xvariant:ident($xty:ty) { code: |$cb:ident| $code:expr, name: |$nb:ident| $name:expr },
            )*
        }
    ) => {
        $(#[$meta])*
        pub enum $ty {
            $( $(#[doc = $doc])* $variant, )*
            $( $(#[doc = $xdoc])* $xvariant($xty), )*
        }

        impl $ty {
            /// Every variant without a value, with its constant and the constant's name.
            #[cfg(test)]
            const KNOWN: &'static [($ty, c_int, &'static str)] =
                &[$( ($ty::$variant, sys::$constant, stringify!($constant)), )*];

            /// The variant of a known constant.
            fn from_known(code: c_int) -> Option<Self> {
                match code {
                    $( sys::$constant => Some($ty::$variant), )*
                    _ => None,
                }
            }

            /// The raw value SUNDIALS returned.
            pub fn code(self) -> i32 {
                match self {
                    $( $ty::$variant => sys::$constant, )*
                    $( $ty::$xvariant($cb) => $code, )*
                }
            }

            /// The SUNDIALS name of the flag: the constant's name (e.g. `"IDA_CONV_FAIL"`) for a
            /// variant without a value.
            pub fn name(self) -> Cow<'static, str> {
                match self {
                    $( $ty::$variant => Cow::Borrowed(stringify!($constant)), )*
                    $( $ty::$xvariant($nb) => $name, )*
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.name())
            }
        }
    };
}

flag_enum! {
    /// A negative return flag of a SUNDIALS function called by [`Ida`](super::Ida): an
    /// `IDA_*` flag (`ida.h`), or, for the linear solver interface and the SUNDIALS core, a
    /// flag of that family.
    ///
    /// The variant is chosen by the family of the function that returned the flag, because
    /// the families reuse values (`IDA_TOO_MUCH_WORK` and `IDALS_MEM_NULL` are both -1).
    #[non_exhaustive]
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum IdaFlag {
        /// `IDA_TOO_MUCH_WORK`: the step limit (`max_steps`) was reached before the output time.
        TooMuchWork = IDA_TOO_MUCH_WORK,
        /// `IDA_TOO_MUCH_ACC`: the requested accuracy cannot be met.
        TooMuchAcc = IDA_TOO_MUCH_ACC,
        /// `IDA_ERR_FAIL`: repeated error test failures, or one at the smallest step.
        ErrFail = IDA_ERR_FAIL,
        /// `IDA_CONV_FAIL`: repeated nonlinear convergence failures, or one at the smallest step.
        ConvFail = IDA_CONV_FAIL,
        /// `IDA_LINIT_FAIL`: the linear solver's initialisation failed.
        LinitFail = IDA_LINIT_FAIL,
        /// `IDA_LSETUP_FAIL`: the linear solver's setup failed unrecoverably (e.g. the Jacobian).
        LsetupFail = IDA_LSETUP_FAIL,
        /// `IDA_LSOLVE_FAIL`: the linear solve failed unrecoverably.
        LsolveFail = IDA_LSOLVE_FAIL,
        /// `IDA_RES_FAIL`: the residual failed unrecoverably.
        ResFail = IDA_RES_FAIL,
        /// `IDA_REP_RES_ERR`: the residual failed recoverably again and again.
        RepResErr = IDA_REP_RES_ERR,
        /// `IDA_RTFUNC_FAIL`: the root function failed.
        RtFuncFail = IDA_RTFUNC_FAIL,
        /// `IDA_CONSTR_FAIL`: the inequality constraints could not be met.
        ConstrFail = IDA_CONSTR_FAIL,
        /// `IDA_FIRST_RES_FAIL`: the first residual call failed recoverably (in `IDACalcIC`).
        FirstResFail = IDA_FIRST_RES_FAIL,
        /// `IDA_LINESEARCH_FAIL`: the line search of `IDACalcIC` failed.
        LineSearchFail = IDA_LINESEARCH_FAIL,
        /// `IDA_NO_RECOVERY`: a recoverable failure in `IDACalcIC` could not be recovered from.
        NoRecovery = IDA_NO_RECOVERY,
        /// `IDA_NLS_INIT_FAIL`: the nonlinear solver's initialisation failed.
        NlsInitFail = IDA_NLS_INIT_FAIL,
        /// `IDA_NLS_SETUP_FAIL`: the nonlinear solver's setup failed.
        NlsSetupFail = IDA_NLS_SETUP_FAIL,
        /// `IDA_NLS_FAIL`: the nonlinear solver failed unrecoverably.
        NlsFail = IDA_NLS_FAIL,
        /// `IDA_MEM_NULL`: the IDA memory was null.
        MemNull = IDA_MEM_NULL,
        /// `IDA_MEM_FAIL`: a memory allocation failed.
        MemFail = IDA_MEM_FAIL,
        /// `IDA_ILL_INPUT`: an input was illegal (SUNDIALS' message says which).
        IllInput = IDA_ILL_INPUT,
        /// `IDA_NO_MALLOC`: `IDAInit` has not been called.
        NoMalloc = IDA_NO_MALLOC,
        /// `IDA_BAD_EWT`: an error weight became non-positive.
        BadEwt = IDA_BAD_EWT,
        /// `IDA_BAD_K`: an illegal derivative order (`IDAGetDky`).
        BadK = IDA_BAD_K,
        /// `IDA_BAD_T`: a time outside the last step (`IDAGetDky`).
        BadT = IDA_BAD_T,
        /// `IDA_BAD_DKY`: a null output vector (`IDAGetDky`).
        BadDky = IDA_BAD_DKY,
        /// `IDA_VECTOROP_ERR`: a vector operation failed.
        VectorOpErr = IDA_VECTOROP_ERR,
        /// `IDA_CONTEXT_ERR`: the SUNDIALS context was missing or broken.
        ContextErr = IDA_CONTEXT_ERR,
        /// `IDA_UNRECOGNIZED_ERROR`: an error IDA could not classify.
        UnrecognizedError = IDA_UNRECOGNIZED_ERROR,
        ;
        /// A flag of IDA's linear solver interface (`IDASetLinearSolver`, `IDASetJacFn`,
        /// `IDAGetNumJacEvals`, `IDAGetNumLinResEvals`).
        Linear(IdaLsFlag) { code: |f| f.code(), name: |f| f.name() },
        /// A SUNDIALS core error code (`SUNErrCode`, `SUN_ERR_*`) from a `SUN*` function;
        /// kept raw, its name is SUNDIALS' description (`SUNGetErrMsg`).
        Core(i32) { code: |c| c, name: |c| sundials_name(Family::Core, c).into() },
        /// An `IDA_*` value this crate does not know (from another SUNDIALS version); its
        /// name is what `IDAGetReturnFlagName` says.
        Other(i32) { code: |c| c, name: |c| sundials_name(Family::Ida, c).into() },
    }
}

flag_enum! {
    /// A negative return flag of IDA's linear solver interface (`IDALS_*`, `ida_ls.h`).
    #[non_exhaustive]
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum IdaLsFlag {
        /// `IDALS_MEM_NULL`: the IDA memory was null.
        MemNull = IDALS_MEM_NULL,
        /// `IDALS_LMEM_NULL`: no linear solver is attached.
        LmemNull = IDALS_LMEM_NULL,
        /// `IDALS_ILL_INPUT`: an input was illegal (e.g. a matrix of the wrong size).
        IllInput = IDALS_ILL_INPUT,
        /// `IDALS_MEM_FAIL`: a memory allocation failed.
        MemFail = IDALS_MEM_FAIL,
        /// `IDALS_PMEM_NULL`: no preconditioner memory.
        PmemNull = IDALS_PMEM_NULL,
        /// `IDALS_JACFUNC_UNRECVR`: the Jacobian function failed unrecoverably.
        JacFuncUnrecvr = IDALS_JACFUNC_UNRECVR,
        /// `IDALS_JACFUNC_RECVR`: the Jacobian function failed recoverably.
        JacFuncRecvr = IDALS_JACFUNC_RECVR,
        /// `IDALS_SUNMAT_FAIL`: a matrix operation failed.
        SunMatFail = IDALS_SUNMAT_FAIL,
        /// `IDALS_SUNLS_FAIL`: a linear solver operation failed.
        SunLsFail = IDALS_SUNLS_FAIL,
        ;
        /// An `IDALS_*` value this crate does not know (from another SUNDIALS version); its
        /// name is what `IDAGetLinReturnFlagName` says.
        Other(i32) { code: |c| c, name: |c| sundials_name(Family::Linear, c).into() },
    }
}

impl IdaFlag {
    /// The `IDA_*` flag with value `code` (a known variant, else [`IdaFlag::Other`]).
    pub fn from_code(code: i32) -> Self {
        Self::from_known(code).unwrap_or(IdaFlag::Other(code))
    }
}

impl IdaLsFlag {
    /// The `IDALS_*` flag with value `code` (a known variant, else [`IdaLsFlag::Other`]).
    pub fn from_code(code: i32) -> Self {
        Self::from_known(code).unwrap_or(IdaLsFlag::Other(code))
    }
}

/// Which SUNDIALS module a function belongs to, and so which flag family it returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    /// `IDA_*` flags.
    Ida,
    /// `IDALS_*` flags.
    Linear,
    /// `SUNErrCode`s.
    Core,
}

/// IDA linear-solver-interface functions, whose flags are `IDALS_*` codes.
const IDALS_FUNCTIONS: &[&str] = &[
    "IDASetLinearSolver",
    "IDASetJacFn",
    "IDAGetNumJacEvals",
    "IDAGetNumLinResEvals",
];

fn family(function: &str) -> Family {
    if function.starts_with("SUN") {
        Family::Core
    } else if IDALS_FUNCTIONS.contains(&function) {
        Family::Linear
    } else {
        Family::Ida
    }
}

impl IdaFlag {
    /// The typed flag `flag` returned by `function`.
    fn returned_by(function: &str, flag: c_int) -> Self {
        match family(function) {
            Family::Ida => IdaFlag::from_code(flag),
            Family::Linear => IdaFlag::Linear(IdaLsFlag::from_code(flag)),
            Family::Core => IdaFlag::Core(flag),
        }
    }
}

/// What SUNDIALS calls `flag` of `family`: `IDAGetReturnFlagName`, `IDAGetLinReturnFlagName`
/// (both say `"NONE"` for a value they do not know) or `SUNGetErrMsg`.
fn sundials_name(family: Family, flag: c_int) -> String {
    let copy = |p: *const c_char| {
        // SAFETY: null or a NUL-terminated string, read before it is freed.
        (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    };
    let name = if family == Family::Core {
        // SAFETY: SUNGetErrMsg returns a static string (or null) for any code.
        copy(unsafe { sys::SUNGetErrMsg(flag) })
    } else {
        // SAFETY: both functions accept any value and return a malloc'ed string (or null)
        // that the caller must free.
        unsafe {
            let p = if family == Family::Linear {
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
        flag: IdaFlag::returned_by(function, flag),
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
        assert_eq!(
            sundials_name(Family::Ida, sys::IDA_CONV_FAIL),
            "IDA_CONV_FAIL"
        );
        assert_eq!(
            sundials_name(family("IDASetJacFn"), sys::IDALS_LMEM_NULL),
            "IDALS_LMEM_NULL"
        );
        assert!(!sundials_name(family("SUNContext_Create"), sys::SUN_ERR_MALLOC_FAIL).is_empty());
    }

    #[test]
    fn every_ida_constant_maps_to_its_variant_and_back() {
        // The SUNDIALS 7.1 lookup has no entry for these; the enum still names them.
        let mut unnamed_by_sundials = Vec::new();
        for &(variant, code, constant) in IdaFlag::KNOWN {
            assert_eq!(IdaFlag::from_code(code), variant, "{constant}");
            assert_eq!(
                IdaFlag::returned_by("IDASolve", code),
                variant,
                "{constant}"
            );
            assert_eq!(variant.code(), code, "{constant}");
            assert_eq!(variant.name(), constant);
            assert_eq!(variant.to_string(), constant);
            match sundials_name(Family::Ida, code).as_str() {
                "NONE" => unnamed_by_sundials.push(constant),
                name => assert_eq!(name, constant, "SUNDIALS disagrees"),
            }
        }
        assert_eq!(
            unnamed_by_sundials,
            [
                "IDA_NLS_INIT_FAIL",
                "IDA_BAD_K",
                "IDA_BAD_DKY",
                "IDA_VECTOROP_ERR",
                "IDA_CONTEXT_ERR",
                "IDA_UNRECOGNIZED_ERROR"
            ]
        );
        assert_eq!(IdaFlag::KNOWN.len(), 28);
        // Every negative flag SUNDIALS can name has a variant.
        for code in -200..0 {
            if sundials_name(Family::Ida, code) != "NONE" {
                assert_ne!(IdaFlag::from_code(code), IdaFlag::Other(code), "{code}");
            }
        }
    }

    #[test]
    fn every_idals_constant_maps_to_its_variant_and_back() {
        assert_eq!(IdaLsFlag::KNOWN.len(), 9);
        for &(variant, code, constant) in IdaLsFlag::KNOWN {
            assert_eq!(IdaLsFlag::from_code(code), variant, "{constant}");
            // Linear-solver functions' flags are IDALS ones although the values overlap.
            let flag = IdaFlag::returned_by("IDAGetNumJacEvals", code);
            assert_eq!(flag, IdaFlag::Linear(variant), "{constant}");
            assert_eq!((flag.code(), variant.code()), (code, code), "{constant}");
            assert_eq!(flag.name(), constant);
            assert_eq!(sundials_name(Family::Linear, code), constant);
        }
        for code in -200..0 {
            if sundials_name(Family::Linear, code) != "NONE" {
                assert_ne!(IdaLsFlag::from_code(code), IdaLsFlag::Other(code), "{code}");
            }
        }
    }

    #[test]
    fn unknown_flags_are_other() {
        let flag = IdaFlag::from_code(-55);
        assert_eq!(flag, IdaFlag::Other(-55));
        assert_eq!(flag.code(), -55);
        assert_eq!(flag.name(), "NONE", "what IDAGetReturnFlagName says");
        let flag = IdaFlag::returned_by("IDASetJacFn", -55);
        assert_eq!(flag, IdaFlag::Linear(IdaLsFlag::Other(-55)));
        assert_eq!((flag.code(), flag.name()), (-55, "NONE".into()));
        // Core codes stay raw; their name is SUNDIALS' description.
        let flag = IdaFlag::returned_by("SUNContext_Create", sys::SUN_ERR_MALLOC_FAIL);
        assert_eq!(flag, IdaFlag::Core(sys::SUN_ERR_MALLOC_FAIL));
        assert_eq!(flag.code(), sys::SUN_ERR_MALLOC_FAIL);
        assert_eq!(
            flag.name(),
            sundials_name(Family::Core, sys::SUN_ERR_MALLOC_FAIL)
        );
    }

    #[test]
    fn non_negative_flags_are_ok() {
        assert!(check(0, "IDASolve", None, None).is_ok());
        assert!(check(sys::IDA_TSTOP_RETURN, "IDASolve", None, None).is_ok());
        let err = check(sys::IDA_TOO_MUCH_WORK, "IDASolve", None, None).unwrap_err();
        assert!(
            matches!(
                err,
                IdaError::Solver {
                    flag: IdaFlag::TooMuchWork,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("IDA_TOO_MUCH_WORK (-1)"), "{err}");
        // The same value from a linear-solver function is another flag.
        let err = check(-1, "IDASetLinearSolver", None, None).unwrap_err();
        assert!(err.to_string().contains("IDALS_MEM_NULL (-1)"), "{err}");
    }
}
