//! Symbolic derivation of the Super-Helix equations of motion, emitted as Rust.
//!
//! Stages (as in bindgen/prost: a library in stages, the command line in `main.rs`):
//! 1. [`spec`]: what a kernel set is specialised for ([`spec::SetKey`]: the model, 2 or 3
//!    coordinates per segment, and its [`spec::KernelKey`], quadrature and the in-segment terms), its name and regeneration command (crate `hairhandle-spec`, `std`
//!    only: shared with the root crate).
//! 2. [`model`]: the per-segment kinematics and loads derived with Symbolica (the `f_m(z)`
//!    entire functions stay opaque; the chain rule runs through `z`), and the directional
//!    derivatives the Jacobian needs.
//! 3. [`emit`]: every kernel's outputs optimised jointly by Symbolica (Horner schemes and
//!    common subexpression elimination), exported as an instruction list and printed as
//!    straight-line Rust, with the set's layout as a `KernelSet` constant.
//!
//! Only kernels are generated. The O(N) recursion over segments is plain Rust in the root
//! crate (`src/solver/recursion.rs`), generic over the kernel set, for every segment count.

pub mod emit;
pub mod model;
pub mod sym;

pub use hairhandle_spec::spec;

use spec::SetKey;

/// Operation counts of one kernel call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ops {
    /// Additions and subtractions.
    pub add: usize,
    /// Multiplications.
    pub mul: usize,
    /// Anything else (divisions, powers).
    pub other: usize,
}

impl Ops {
    /// All arithmetic operations.
    pub fn total(&self) -> usize {
        self.add + self.mul + self.other
    }
}

/// Statistics of one generated kernel.
#[derive(Clone, Debug)]
pub struct KernelStats {
    /// Kernel name.
    pub name: String,
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// Operations per call after optimisation.
    pub ops: Ops,
    /// Seconds spent deriving (building and differentiating the expressions).
    pub derive_secs: f64,
    /// Seconds spent optimising (evaluator construction, Horner, CSE).
    pub optimise_secs: f64,
}

/// What [`generate`] returns.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The Rust source of the kernel module (`generated/<key.file_name()>`).
    pub source: String,
    /// Per-kernel statistics.
    pub stats: Vec<KernelStats>,
}

/// Derives the kernel set `set` and returns its Rust source.
pub fn generate(set: &SetKey) -> Result<Generated, String> {
    let key = &set.kernels;
    let feat = model::Features {
        coords: set.model.coords(),
        quadrature: key.quadrature,
        drag: key.drag,
        rot_inertia: key.rot_inertia,
        contact: key.contact,
    };
    let mut src = String::new();
    let mut stats = Vec::new();
    for build in model::builders(&feat) {
        let t0 = std::time::Instant::now();
        let def = build();
        let (code, st) = emit::kernel(def, t0.elapsed().as_secs_f64())?;
        src += &code;
        stats.push(st);
    }
    let source = emit::kernel_module(set, &feat, &src, &stats);
    Ok(Generated { source, stats })
}
