//! Solver selection: the generated solvers (one per committed specification) and the
//! hand-written reference, behind the one [`StrandDynamics`] trait.
//!
//! [`solver_for`] picks, for a [`StrandModel`], the cheapest generated solver whose terms cover
//! what the model uses (gravity if `g != 0`, drag if `nu > 0`, rest curvature if any rest value
//! is non-zero, rotational inertia if `rhoI > 0`, internal damping if `gamma > 0`, and the
//! contact term unless the caller says it never sets a contact). A model with no committed
//! solver gets [`SolverError::NotGenerated`], whose message is the command that generates one.
//!
//! The generated code lives in `generated/` (committed, `@generated` by `hairhandle-codegen`);
//! `build.rs` checks it against its inputs and writes the registry included below.

pub mod ffamily;
pub use hairhandle_spec::spec;

use crate::dynamics::{Handwritten, StrandDynamics};
use crate::model::{ModelError, StrandModel};
use spec::{Lengths, SolverSpec, Terms};
use std::fmt;
use std::str::FromStr;

// The registry written by build.rs: `mod` items for every generated solver (declared
// `#[rustfmt::skip]`) and `GENERATED: &[Entry]`.
include!(concat!(env!("OUT_DIR"), "/solvers.rs"));

/// Which implementation of the strand equations to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// The solver generated for the model's specification.
    #[default]
    Generated,
    /// The hand-written reference ([`Handwritten`]).
    Handwritten,
}

impl FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "generated" => Ok(SolverKind::Generated),
            "handwritten" => Ok(SolverKind::Handwritten),
            _ => Err(format!("unknown solver `{s}` (expected `generated` or `handwritten`)")),
        }
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SolverKind::Generated => "generated",
            SolverKind::Handwritten => "handwritten",
        })
    }
}

/// One generated solver compiled into the crate.
#[derive(Clone, Copy)]
pub struct Entry {
    /// Its specification.
    pub spec: SolverSpec,
    /// Operation counts of its kernels, as in its file header.
    pub ops: &'static [(&'static str, usize)],
    /// Constructor.
    pub make: fn(StrandModel) -> Box<dyn StrandDynamics>,
}

impl fmt::Debug for Entry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Entry").field("spec", &self.spec.name()).field("ops", &self.ops).finish()
    }
}

/// Why no solver could be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The model is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// No generated solver covers the model.
    #[error(
        "no generated solver for {wanted} (the model needs terms: {needs}); generate it with\n    {command}\nthen rebuild (or run with --solver handwritten). Compiled in for N = {segments}: {available}"
    )]
    NotGenerated {
        /// The specification that would serve the model.
        wanted: String,
        /// The terms the model needs.
        needs: String,
        /// The regeneration command.
        command: String,
        /// The segment count asked for.
        segments: usize,
        /// Solvers compiled in for that segment count (or "none").
        available: String,
    },
}

/// Every generated solver compiled into the crate.
pub fn generated() -> &'static [Entry] {
    GENERATED
}

/// The terms `model` uses; `contact` adds the contact term.
pub fn required_terms(model: &StrandModel, contact: bool) -> Terms {
    Terms {
        gravity: model.gravity.iter().any(|&g| g != 0.0),
        drag: model.nu > 0.0,
        contact,
        rest: model.rest.iter().any(|&r| r != 0.0),
        rot_inertia: model.rho_i > 0.0,
        damping: model.gamma > 0.0,
    }
}

/// Whether the model's segments all have exactly the same length.
pub fn is_uniform(model: &StrandModel) -> bool {
    model.lengths.windows(2).all(|w| w[0] == w[1])
}

/// The cheapest generated solver for `model` whose terms cover `needs`, if compiled in.
pub fn find_generated(model: &StrandModel, needs: Terms) -> Option<&'static Entry> {
    let uniform = is_uniform(model);
    GENERATED
        .iter()
        .filter(|e| {
            e.spec.segments == model.segments()
                && e.spec.quadrature == model.quadrature
                && (e.spec.lengths == Lengths::Given || uniform)
                && e.spec.terms.covers(&needs)
        })
        .min_by_key(|e| (e.spec.terms.count(), e.spec.lengths == Lengths::Given))
}

/// A solver for `model` that also supports a contact force (see [`solver_for_needs`]).
pub fn solver_for(model: &StrandModel, kind: SolverKind) -> Result<Box<dyn StrandDynamics>, SolverError> {
    solver_for_needs(model, kind, true)
}

/// A solver for `model`: the hand-written one, or the cheapest generated solver that covers
/// the model's terms (`contact`: whether [`StrandDynamics::set_contact`] will be called with a
/// force; a solver generated without the contact term refuses one with
/// [`crate::dynamics::ContactUnsupported`]).
pub fn solver_for_needs(
    model: &StrandModel,
    kind: SolverKind,
    contact: bool,
) -> Result<Box<dyn StrandDynamics>, SolverError> {
    model.validate()?;
    match kind {
        SolverKind::Handwritten => Ok(Box::new(Handwritten::new(model.clone()))),
        SolverKind::Generated => {
            let needs = required_terms(model, contact);
            match find_generated(model, needs) {
                Some(e) => Ok((e.make)(model.clone())),
                None => Err(not_generated(model, needs)),
            }
        }
    }
}

fn not_generated(model: &StrandModel, needs: Terms) -> SolverError {
    let lengths = if is_uniform(model) { Lengths::Uniform } else { Lengths::Given };
    // Suggest the full-feature solver: it serves every model of that size.
    let wanted =
        SolverSpec { segments: model.segments(), quadrature: model.quadrature, lengths, terms: Terms::FULL };
    let available: Vec<String> =
        GENERATED.iter().filter(|e| e.spec.segments == model.segments()).map(|e| e.spec.name()).collect();
    SolverError::NotGenerated {
        wanted: wanted.name(),
        needs: needs.label(),
        command: wanted.regenerate_command(),
        segments: model.segments(),
        available: if available.is_empty() { "none".into() } else { available.join(", ") },
    }
}
