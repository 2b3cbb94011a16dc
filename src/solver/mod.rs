//! Solver selection: the generated recursion over a kernel set and the hand-written
//! reference, behind the one [`StrandDynamics`] trait.
//!
//! Only per-segment kernels are generated (`generated/kernels_*.rs`, one set per
//! [`SetKey`]: the model, 2 or 3 coordinates per segment, and its [`KernelKey`], quadrature
//! and the in-segment terms drag, rotational inertia and contact).
//! The recursion over segments (`recursion.rs`) is plain Rust and serves every segment count,
//! any lengths, and the run-time terms gravity, rest curvature and damping.
//!
//! [`solver_for_needs`] is the one place that picks the equations for a model: the cheapest
//! compiled kernel set whose terms cover what the model uses (drag if `nu > 0`, rotational
//! inertia if `rhoI > 0`, and the contact term unless the caller says it never sets a
//! contact). A model whose quadrature or terms no compiled set covers gets
//! [`SolverError::NotGenerated`], whose message is the command that generates the set; there is
//! no silent fallback, and every solver names its equations ([`StrandDynamics::name`]).

mod ffamily;
mod recursion;
pub use hairhandle_spec::spec;
pub use spec::FwdLayout;

use crate::dynamics::{Handwritten, ModelUnsupported, Recursive, StrandDynamics};
use crate::model::{ModelError, StrandModel};
use spec::{KernelKey, Lengths, Model, SetKey, SolverSpec, Terms};
use std::fmt;
use std::str::FromStr;

// The registry written by build.rs: one `#[rustfmt::skip] mod` per kernel file in
// `generated/` and `COMPILED: &[Compiled]`.
include!(concat!(env!("OUT_DIR"), "/kernel_sets.rs"));

/// A type that carries one generated kernel set (emitted as `Set` in each kernel file); the
/// recursion is generic over it, so each set gets its own compiled copy with constant widths.
pub trait Kernels: 'static {
    /// The strand model the set is derived for (the 2-DOF files, which predate the 3-DOF
    /// model, take this default; the 3-DOF ones state it).
    const MODEL: Model = Model::SuperHelix2;
    /// The set.
    const SET: KernelSet;
}

/// A kernel set compiled into the crate and the constructor of its recursion.
struct Compiled {
    model: Model,
    set: &'static KernelSet,
    make: fn(SolverSpec, StrandModel) -> Box<dyn StrandDynamics>,
}

/// A forward-type kernel: input, output.
pub type Kernel = fn(&[f64], &mut [f64]);

/// One generated kernel set: its key, its layout and its kernels (emitted by
/// `hairhandle-codegen` as the `SET` constant of its file). Every kernel takes slices of the
/// exact lengths its file states; a wrong length panics in the kernel's conversion.
#[derive(Clone, Copy)]
pub struct KernelSet {
    /// What the set is specialised for.
    pub key: KernelKey,
    /// Width of the forward state (12, or 15 with the contact force).
    pub state: usize,
    /// Constants per Gauss node (local arclength, rhoA w, then nu w, rhoI w as present).
    pub node: usize,
    /// Where each group sits in the forward kernels' input (from the derivation's own list).
    pub fwd_layout: FwdLayout,
    /// Operations per call of each kernel (additions + multiplications + others).
    pub ops: &'static [(&'static str, usize)],
    /// Forward kernel: own loads of a segment and its end state.
    pub fwd: Kernel,
    /// Forward kernel at rest (accelerations only, for the mass matrix).
    pub fwd_acc: Kernel,
    /// Forward kernel along the segment's own coordinates (4 directions), given `cj`.
    pub fwd_dk: fn(&[f64], f64, &mut [f64]),
    /// Forward kernel's tangent along 4 directions of its start state.
    pub fwd_jvp: fn(&[f64], &[f64], &mut [f64]),
    /// Backward kernel: generalized forces and the load passed to the previous segment.
    pub bwd: Kernel,
    /// Backward kernel along the segment's own curvatures.
    pub bwd_dk: Kernel,
    /// Placement at a local arclength: `P`, `E`, `dP/dk`, generators.
    pub place: Kernel,
    /// The contact kernels, in sets with the contact term.
    pub contact: Option<ContactKernels>,
}

/// The kernels of a point contact force.
#[derive(Clone, Copy)]
pub struct ContactKernels {
    /// Own loads of the contact force.
    pub eval: Kernel,
    /// Their derivatives along the segment's curvatures.
    pub dk: Kernel,
}

impl fmt::Debug for KernelSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("KernelSet")
            .field("key", &self.key.name())
            .field("ops", &self.ops)
            .finish()
    }
}

/// Which implementation of the strand equations to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// The solver generated for the model's specification.
    #[default]
    Generated,
    /// The hand-written reference ([`Handwritten`]).
    Handwritten,
    /// The hand-written recursive baseline in plain `f64` ([`Recursive`]).
    Recursive,
}

impl FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "generated" => Ok(SolverKind::Generated),
            "handwritten" => Ok(SolverKind::Handwritten),
            "recursive" => Ok(SolverKind::Recursive),
            _ => Err(format!(
                "unknown solver `{s}` (expected `generated`, `handwritten` or `recursive`)"
            )),
        }
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SolverKind::Generated => "generated",
            SolverKind::Handwritten => "handwritten",
            SolverKind::Recursive => "recursive",
        })
    }
}

/// Why no solver could be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The model is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The solver kind does not implement the model (the 2-DOF-only recursive baseline and a
    /// 3-DOF model).
    #[error(transparent)]
    Unsupported(#[from] ModelUnsupported),
    /// No compiled kernel set covers the model's quadrature and terms.
    #[error(
        "no generated kernel set {wanted} (the model needs terms: {needs}); generate it with\n    {command}\nthen rebuild (or run with --solver handwritten). Compiled in: {available}"
    )]
    NotGenerated {
        /// The kernel set that would serve the model.
        wanted: String,
        /// The terms the model needs.
        needs: String,
        /// The regeneration command.
        command: String,
        /// Kernel sets compiled in (or "none").
        available: String,
    },
    /// A kernel set asked for by name does not fit the model.
    #[error(
        "kernel set {set} does not serve a {model} model with {quadrature} Gauss points and terms {needs}"
    )]
    Mismatch {
        /// The kernel set.
        set: String,
        /// The model's name ([`crate::model::Bending::name`]).
        model: &'static str,
        /// The model's quadrature.
        quadrature: usize,
        /// The terms the model needs.
        needs: String,
    },
}

/// Every kernel set compiled into the crate (both models).
pub fn kernel_sets() -> Vec<&'static KernelSet> {
    COMPILED.iter().map(|c| c.set).collect()
}

/// The compiled kernel sets of `model`.
pub fn kernel_sets_of(model: Model) -> Vec<&'static KernelSet> {
    COMPILED
        .iter()
        .filter(|c| c.model == model)
        .map(|c| c.set)
        .collect()
}

/// The registry entry of a compiled set (the same static, not merely an equal key: the
/// two models' sets share their [`KernelKey`]s).
fn compiled(set: &KernelSet) -> Option<&'static Compiled> {
    COMPILED.iter().find(|c| std::ptr::eq(c.set, set))
}

/// The full key (model and kernel key) of a compiled set, e.g. for its name.
pub fn set_key(set: &KernelSet) -> SetKey {
    SetKey {
        model: compiled(set).map_or(Model::SuperHelix2, |c| c.model),
        kernels: set.key,
    }
}

/// The kernel-set model of a strand model: its coordinates per segment.
fn model_of(model: &StrandModel) -> Option<Model> {
    Model::with_coords(model.coords_per_segment())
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

/// The cheapest compiled kernel set with the model's quadrature whose terms cover `needs`
/// (fewest in-segment terms: a set computes its terms even when their coefficient is zero).
pub fn find_kernels(model: &StrandModel, needs: Terms) -> Option<&'static KernelSet> {
    find_compiled(model, needs).map(|c| c.set)
}

/// The registry entry of [`find_kernels`]: a set of the model's coordinates per segment.
fn find_compiled(model: &StrandModel, needs: Terms) -> Option<&'static Compiled> {
    let wanted = model_of(model)?;
    COMPILED
        .iter()
        .filter(|c| c.model == wanted)
        .filter(|c| c.set.key.quadrature == model.quadrature && c.set.key.covers(&needs))
        .min_by_key(|c| (c.set.key.terms().count(), c.set.key))
}

/// The kind of equations to use by default for `model`: generated when a compiled-in kernel
/// set covers its terms (and `contact`), else hand-written. The choice is not silent: every
/// solver names itself ([`StrandDynamics::name`]) and the runs record it.
pub fn preferred_kind(model: &StrandModel, contact: bool) -> SolverKind {
    if model.validate().is_ok() && find_kernels(model, required_terms(model, contact)).is_some() {
        SolverKind::Generated
    } else {
        SolverKind::Handwritten
    }
}

/// A solver for `model` that also supports a contact force (see [`solver_for_needs`]).
pub fn solver_for(
    model: &StrandModel,
    kind: SolverKind,
) -> Result<Box<dyn StrandDynamics>, SolverError> {
    solver_for_needs(model, kind, true)
}

/// A solver for `model`: the hand-written one, or the generated recursion over the cheapest
/// kernel set that covers the model's terms (`contact`: whether
/// [`StrandDynamics::set_contact`] will be called with a force; a solver without the contact
/// term refuses one with [`crate::dynamics::ContactUnsupported`]).
pub fn solver_for_needs(
    model: &StrandModel,
    kind: SolverKind,
    contact: bool,
) -> Result<Box<dyn StrandDynamics>, SolverError> {
    model.validate()?;
    match kind {
        SolverKind::Handwritten => Ok(Box::new(Handwritten::new(model.clone()))),
        SolverKind::Recursive => Ok(Box::new(Recursive::new(model.clone())?)),
        SolverKind::Generated => {
            let needs = required_terms(model, contact);
            match find_compiled(model, needs) {
                Some(compiled) => Ok(recursion_over(compiled, model, needs)),
                None => Err(not_generated(model, needs)),
            }
        }
    }
}

/// The generated solver of `model` over the kernel set `set`, bypassing the choice of the
/// cheapest set (for comparisons of sets; `contact` as in [`solver_for_needs`]).
pub fn generated_with(
    set: &'static KernelSet,
    model: &StrandModel,
    contact: bool,
) -> Result<Box<dyn StrandDynamics>, SolverError> {
    model.validate()?;
    let needs = required_terms(model, contact);
    match compiled(set) {
        Some(c)
            if model_of(model) == Some(c.model)
                && set.key.quadrature == model.quadrature
                && set.key.covers(&needs) =>
        {
            Ok(recursion_over(c, model, needs))
        }
        _ => Err(SolverError::Mismatch {
            set: set_key(set).name(),
            model: model.bending.name(),
            quadrature: model.quadrature,
            needs: needs.label(),
        }),
    }
}

/// The recursion over `compiled` for a valid `model` whose terms the set covers: its
/// specification evaluates the model's run-time terms and all of the set's own.
fn recursion_over(
    compiled: &Compiled,
    model: &StrandModel,
    needs: Terms,
) -> Box<dyn StrandDynamics> {
    let key = compiled.set.key;
    let terms = Terms {
        drag: key.drag,
        rot_inertia: key.rot_inertia,
        contact: key.contact,
        ..needs
    };
    let lengths = if is_uniform(model) {
        Lengths::Uniform
    } else {
        Lengths::Given
    };
    let spec = SolverSpec {
        segments: model.segments(),
        quadrature: model.quadrature,
        lengths,
        terms,
    };
    (compiled.make)(spec, model.clone())
}

fn not_generated(model: &StrandModel, needs: Terms) -> SolverError {
    let wanted = SetKey {
        model: model_of(model).unwrap_or_default(),
        kernels: KernelKey::for_terms(model.quadrature, &needs),
    };
    let available: Vec<String> = COMPILED.iter().map(|c| set_key(c.set).name()).collect();
    SolverError::NotGenerated {
        wanted: wanted.name(),
        needs: needs.label(),
        command: wanted.regenerate_command(),
        available: if available.is_empty() {
            "none".into()
        } else {
            available.join(", ")
        },
    }
}
