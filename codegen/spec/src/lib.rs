//! What a hairhandle solver and a generated kernel set are, in `std` only.
//!
//! Shared by the code generator (`hairhandle-codegen`, which needs Symbolica) and the root
//! crate (solver selection and naming). [`spec::SolverSpec`] describes one solver instance
//! (segment count, quadrature, lengths, terms); [`spec::KernelKey`] the per-segment kernel set
//! it calls, the only thing that is generated.

pub mod spec;
