//! Safe wrapper around the SUNDIALS IDA DAE solver (variable-order BDF, dense direct linear algebra).
//!
//! IDA integrates fully implicit differential-algebraic systems `F(t, y, y') = 0` of `n`
//! equations. Describe the system with a [`DaeProblem`], then build an [`Ida`] integrator from
//! it, an initial time and initial values `y0`, `y0'`:
//!
//! ```
//! use hairhandle::ida::{CallbackError, DaeProblem, Ida, IdaOptions};
//!
//! /// y' = -y, written as the residual F = y' + y.
//! struct Decay;
//! impl DaeProblem for Decay {
//!     fn len(&self) -> usize { 1 }
//!     fn residual(&mut self, _t: f64, y: &[f64], yp: &[f64], res: &mut [f64])
//!         -> Result<(), CallbackError> {
//!         res[0] = yp[0] + y[0];
//!         Ok(())
//!     }
//! }
//!
//! let mut ida = Ida::new(Decay, 0.0, &[1.0], &[-1.0], &IdaOptions::default())?;
//! let state = ida.solve_to(1.0)?;
//! assert!((state.y[0] - (-1.0f64).exp()).abs() < 1e-5);
//! # Ok::<(), hairhandle::ida::IdaError>(())
//! ```
//!
//! Design (see `shared/design/style-anchors.md`, section 3):
//! - every SUNDIALS object is owned by an RAII newtype whose only job is `Drop` (`handles.rs`);
//! - every return flag goes through one `check` helper (`error.rs`) and becomes an
//!   [`IdaError`] carrying the typed flag ([`IdaFlag`], which also gives its SUNDIALS name)
//!   and the message SUNDIALS produced; that includes the getters behind [`Ida::stats`], so
//!   a counter that cannot be read is an error, never a 0;
//! - SUNDIALS' default error handler (which prints to stderr) is replaced by one that only
//!   records the message, so failures surface as typed errors and nothing is printed;
//! - user callbacks run inside `catch_unwind` (`callbacks.rs`); a panic is stored, IDA is told
//!   the failure is unrecoverable, and the panic is resumed in the caller once IDA has returned.
//!
//! This is the only module of the crate that contains `unsafe` code for SUNDIALS.
#![allow(unsafe_code)] // FFI to SUNDIALS; every unsafe block carries a `// SAFETY:` comment.

mod callbacks;
mod error;
mod handles;
mod options;
mod output;
mod problem;
mod solver;

pub use self::error::{IdaError, IdaFlag, IdaLsFlag};
pub use self::options::{IdaOptions, Tolerance};
pub use self::output::{IdaStats, State};
pub use self::problem::{CallbackError, DaeProblem};
pub use self::solver::Ida;
