//! What a generated hairhandle solver is, and which ones a build needs, in `std` only.
//!
//! Shared by the code generator (`hairhandle-codegen`, which needs Symbolica), the root
//! crate's `build.rs` (which must decide without Symbolica whether the committed solvers in
//! `generated/` are usable) and the root crate itself (solver selection by specification).
//!
//! - [`spec`]: a solver specification, its canonical name, the hash of its inputs and its
//!   regeneration command.
//! - [`plan`]: the needed solvers and whether the committed files serve them.

pub mod plan;
pub mod spec;
