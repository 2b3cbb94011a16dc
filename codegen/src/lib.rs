//! Symbolic derivation of the Super-Helix equations of motion, emitted as Rust.
//!
//! Stages (as in bindgen/prost: a library in stages, the command line in `main.rs`):
//! 1. [`spec`]: what a solver is for (segment count, quadrature, lengths, terms), its name,
//!    the hash of its inputs and its regeneration command (crate `hairhandle-spec`, `std`
//!    only: shared with the root crate and its `build.rs`).
//! 2. [`model`]: the per-segment kinematics and loads derived with Symbolica (the `f_m(z)`
//!    entire functions stay opaque; the chain rule runs through `z`), and the directional
//!    derivatives the Jacobian needs.
//! 3. [`emit`]: every kernel's outputs optimised jointly by Symbolica (Horner schemes and
//!    common subexpression elimination), exported as an instruction list and printed as
//!    straight-line Rust.
//! 4. [`template`]: the O(N) recursion over segments (`driver.tmpl`), specialised so that
//!    absent terms leave no code.
//! 5. [`plan`]: which solvers the crate needs and whether the committed ones are fresh
//!    (also `hairhandle-spec`: used by `build.rs`).

pub mod emit;
pub mod model;
pub mod sym;
pub mod template;

pub use hairhandle_spec::{plan, spec};

use spec::SolverSpec;
use std::collections::HashMap;
use std::sync::Mutex;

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
    /// The Rust source of the solver module (`generated/<spec.file_name()>`).
    pub source: String,
    /// The Rust source of its kernel module (`generated/<spec.kernel_file()>`).
    pub kernels: String,
    /// Per-kernel statistics.
    pub stats: Stats,
}

/// Statistics of a generated solver.
#[derive(Clone, Debug)]
pub struct Stats {
    /// Per kernel.
    pub kernels: Vec<KernelStats>,
}

/// Kernel source and statistics per kernel key.
type KernelCache = HashMap<String, (String, Vec<KernelStats>)>;

/// Kernels depend on [`SolverSpec::kernel_key`] only, not on N: cache them per process.
static KERNELS: Mutex<Option<KernelCache>> = Mutex::new(None);

/// The `codegen/src` folder (for the inputs hash).
pub fn codegen_src() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Derives the solver for `spec` (and its kernel module) and returns their Rust sources.
pub fn generate(spec: &SolverSpec) -> Result<Generated, String> {
    spec.validate()?;
    let feat = model::Features {
        quadrature: spec.quadrature,
        drag: spec.terms.drag,
        rot_inertia: spec.terms.rot_inertia,
        contact: spec.terms.contact,
    };
    let key = spec.kernel_key();
    let cached = KERNELS.lock().map_err(|e| e.to_string())?.get_or_insert_with(HashMap::new).get(&key).cloned();
    let (kernels_src, stats) = match cached {
        Some(c) => c,
        None => {
            let mut src = String::new();
            let mut stats = Vec::new();
            for build in model::builders(&feat) {
                let t0 = std::time::Instant::now();
                let def = build();
                let (code, st) = emit::kernel(def, t0.elapsed().as_secs_f64())?;
                src += &code;
                stats.push(st);
            }
            KERNELS
                .lock()
                .map_err(|e| e.to_string())?
                .get_or_insert_with(HashMap::new)
                .insert(key.clone(), (src.clone(), stats.clone()));
            (src, stats)
        }
    };
    let khash = spec::input_hash(&key, &codegen_src())?;
    let kernels = emit::kernel_module(spec, khash, &kernels_src, &stats);
    let hash = spec::input_hash(&spec.name(), &codegen_src())?;
    let source = emit::module(spec, &feat, hash, &stats)?;
    Ok(Generated { source, kernels, stats: Stats { kernels: stats } })
}
