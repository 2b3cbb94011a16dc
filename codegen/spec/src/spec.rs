//! Solver specifications and kernel keys: what a solver instance is for (segment count,
//! quadrature, lengths, terms) and what a generated kernel set is specialised for, their
//! canonical names and the command that regenerates a kernel set.
//!
//! `std` only: shared by the generator (which needs Symbolica) and the root crate.

use std::fmt;

/// Version of the code generator, written into every generated file (kept equal to the
/// `hairhandle-codegen` package version; a test checks it).
pub const CODEGEN_VERSION: &str = "0.1.0";

/// Default Gauss-Legendre order per segment.
pub const DEFAULT_QUADRATURE: usize = 4;

/// How segment lengths enter a solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Lengths {
    /// All segments have the same length (one run-time parameter).
    Uniform,
    /// Every segment has its own length (run-time parameters).
    Given,
}

/// The physical terms a solver contains. An absent term is absent from the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Terms {
    /// Gravity (`-sum w rhoA g.r` in U).
    pub gravity: bool,
    /// Air drag `-nu r'` per unit length.
    pub drag: bool,
    /// A point contact force `J(s_c)^T F_hap`.
    pub contact: bool,
    /// Rest curvature (`q - q_rest` in the elastic force; absent means `q_rest = 0`).
    pub rest: bool,
    /// Cross-section rotational inertia `rhoI`.
    pub rot_inertia: bool,
    /// Internal damping `gamma`.
    pub damping: bool,
}

/// Term names in canonical order, as used in solver names and on the command line.
pub const TERM_NAMES: [&str; 6] = [
    "gravity",
    "drag",
    "contact",
    "rest",
    "rotinertia",
    "damping",
];

impl Terms {
    /// Every term.
    pub const FULL: Terms = Terms {
        gravity: true,
        drag: true,
        contact: true,
        rest: true,
        rot_inertia: true,
        damping: true,
    };
    /// No term at all (inertia and elasticity only).
    pub const NONE: Terms = Terms {
        gravity: false,
        drag: false,
        contact: false,
        rest: false,
        rot_inertia: false,
        damping: false,
    };

    /// The flags in the order of [`TERM_NAMES`].
    pub fn flags(&self) -> [bool; 6] {
        [
            self.gravity,
            self.drag,
            self.contact,
            self.rest,
            self.rot_inertia,
            self.damping,
        ]
    }

    /// From flags in the order of [`TERM_NAMES`].
    pub fn from_flags(f: [bool; 6]) -> Self {
        Terms {
            gravity: f[0],
            drag: f[1],
            contact: f[2],
            rest: f[3],
            rot_inertia: f[4],
            damping: f[5],
        }
    }

    /// Whether every term of `other` is also in `self`.
    pub fn covers(&self, other: &Terms) -> bool {
        self.flags()
            .iter()
            .zip(other.flags())
            .all(|(&s, o)| s || !o)
    }

    /// Number of terms present.
    pub fn count(&self) -> usize {
        self.flags().iter().filter(|&&b| b).count()
    }

    /// `"full"`, `"none"` or the present terms joined by `+` (canonical order).
    pub fn label(&self) -> String {
        if *self == Terms::FULL {
            return "full".into();
        }
        let names: Vec<&str> = TERM_NAMES
            .iter()
            .zip(self.flags())
            .filter(|(_, b)| *b)
            .map(|(n, _)| *n)
            .collect();
        if names.is_empty() {
            "none".into()
        } else {
            names.join("+")
        }
    }

    /// Parses `"full"`, `"none"` or names separated by `+` or `,`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let s = s.trim();
        match s {
            "full" => return Ok(Terms::FULL),
            "none" => return Ok(Terms::NONE),
            _ => {}
        }
        let mut flags = [false; 6];
        for part in s.split(['+', ',']).map(str::trim).filter(|p| !p.is_empty()) {
            match TERM_NAMES.iter().position(|n| *n == part) {
                Some(i) => flags[i] = true,
                None => {
                    return Err(format!(
                        "unknown term `{part}` (known: {}, or `full`, `none`)",
                        TERM_NAMES.join(", ")
                    ))
                }
            }
        }
        Ok(Terms::from_flags(flags))
    }
}

/// Everything a generated solver is specialised for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SolverSpec {
    /// Number of segments `N`.
    pub segments: usize,
    /// Gauss-Legendre points per segment `G`.
    pub quadrature: usize,
    /// Uniform or given segment lengths.
    pub lengths: Lengths,
    /// The terms present.
    pub terms: Terms,
}

/// Largest segment count the command line accepts (a sanity bound, not a limit of the method).
pub const MAX_SEGMENTS: usize = 200;

impl SolverSpec {
    /// The full-feature solver for `n` uniform segments and the default quadrature.
    pub fn full(n: usize) -> Self {
        SolverSpec {
            segments: n,
            quadrature: DEFAULT_QUADRATURE,
            lengths: Lengths::Uniform,
            terms: Terms::FULL,
        }
    }

    /// Checks the ranges (1..=MAX_SEGMENTS segments, 1..=8 Gauss points).
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_SEGMENTS).contains(&self.segments) {
            return Err(format!(
                "segments = {} must be in 1..={MAX_SEGMENTS}",
                self.segments
            ));
        }
        if !(1..=8).contains(&self.quadrature) {
            return Err(format!("quadrature = {} must be in 1..=8", self.quadrature));
        }
        Ok(())
    }

    /// Canonical name, e.g. `n10-g4-uniform-full` or `n10-g4-uniform-gravity+damping`.
    pub fn name(&self) -> String {
        let lengths = match self.lengths {
            Lengths::Uniform => "uniform",
            Lengths::Given => "given",
        };
        format!(
            "n{}-g{}-{}-{}",
            self.segments,
            self.quadrature,
            lengths,
            self.terms.label()
        )
    }

    /// Rust module name, e.g. `n10_g4_uniform_full`.
    pub fn module_name(&self) -> String {
        self.name().replace(['-', '+'], "_")
    }

    /// File name inside `generated/`.
    pub fn file_name(&self) -> String {
        format!("{}.rs", self.module_name())
    }

    /// The kernel set this solver's recursion calls: the quadrature and the terms that live
    /// inside a segment (drag, rotational inertia, contact). Gravity, rest curvature, damping,
    /// lengths and N are run-time data of the one generic recursion.
    pub fn kernels(&self) -> KernelKey {
        KernelKey::for_terms(self.quadrature, &self.terms)
    }

    /// Parses a canonical name (the inverse of [`SolverSpec::name`]).
    pub fn parse(name: &str) -> Result<Self, String> {
        let bad = || format!("`{name}` is not a solver name like `n10-g4-uniform-full`");
        let mut parts = name.trim().splitn(4, '-');
        let (n, g, l, t) = match (parts.next(), parts.next(), parts.next(), parts.next()) {
            (Some(n), Some(g), Some(l), Some(t)) => (n, g, l, t),
            _ => return Err(bad()),
        };
        let segments = n
            .strip_prefix('n')
            .and_then(|x| x.parse().ok())
            .ok_or_else(bad)?;
        let quadrature = g
            .strip_prefix('g')
            .and_then(|x| x.parse().ok())
            .ok_or_else(bad)?;
        let lengths = match l {
            "uniform" => Lengths::Uniform,
            "given" => Lengths::Given,
            _ => return Err(bad()),
        };
        let spec = SolverSpec {
            segments,
            quadrature,
            lengths,
            terms: Terms::parse(t)?,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// The command that (re)generates the kernel set this solver needs into `generated/`.
    pub fn regenerate_command(&self) -> String {
        self.kernels().regenerate_command()
    }
}

impl fmt::Display for SolverSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// What a generated kernel set is specialised for: everything that changes the derived
/// per-segment equations. One file `generated/<module>.rs` per key serves every segment count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KernelKey {
    /// Gauss-Legendre points per segment.
    pub quadrature: usize,
    /// Air drag.
    pub drag: bool,
    /// Cross-section rotational inertia.
    pub rot_inertia: bool,
    /// A point contact force.
    pub contact: bool,
}

/// The kernel sets the crate ships (`--all` derives these and every other set in
/// `generated/`): no in-segment term, drag only (hanging strands in air), and everything.
pub const SHIPPED_KERNELS: [KernelKey; 3] = [
    KernelKey {
        quadrature: DEFAULT_QUADRATURE,
        drag: false,
        rot_inertia: false,
        contact: false,
    },
    KernelKey {
        quadrature: DEFAULT_QUADRATURE,
        drag: true,
        rot_inertia: false,
        contact: false,
    },
    KernelKey {
        quadrature: DEFAULT_QUADRATURE,
        drag: true,
        rot_inertia: true,
        contact: true,
    },
];

impl KernelKey {
    /// The set with `quadrature` Gauss points and exactly the in-segment terms of `terms`
    /// (drag, rotational inertia, contact; the run-time terms play no part).
    pub fn for_terms(quadrature: usize, terms: &Terms) -> Self {
        KernelKey {
            quadrature,
            drag: terms.drag,
            rot_inertia: terms.rot_inertia,
            contact: terms.contact,
        }
    }

    /// The in-segment terms present, in canonical order.
    fn term_names(&self) -> Vec<&'static str> {
        [
            (self.drag, "drag"),
            (self.rot_inertia, "rotinertia"),
            (self.contact, "contact"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect()
    }

    /// Canonical name, e.g. `kernels-g4-plain` or `kernels-g4-drag+rotinertia+contact`.
    pub fn name(&self) -> String {
        let t = self.term_names();
        let inner = if t.is_empty() {
            "plain".to_string()
        } else {
            t.join("+")
        };
        format!("kernels-g{}-{inner}", self.quadrature)
    }

    /// Rust module name, e.g. `kernels_g4_drag_rotinertia_contact`.
    pub fn module_name(&self) -> String {
        self.name().replace(['-', '+'], "_")
    }

    /// File name inside `generated/`.
    pub fn file_name(&self) -> String {
        format!("{}.rs", self.module_name())
    }

    /// The set with `quadrature` Gauss points and the in-segment terms of `list`: `none`,
    /// `full`, or names (`drag`, `rotinertia`, `contact`) separated by `,` or `+`.
    pub fn from_terms(quadrature: usize, list: &str) -> Result<Self, String> {
        if !(1..=8).contains(&quadrature) {
            return Err(format!("quadrature = {quadrature} must be in 1..=8"));
        }
        let mut key = KernelKey {
            quadrature,
            drag: false,
            rot_inertia: false,
            contact: false,
        };
        for t in list
            .split([',', '+'])
            .map(str::trim)
            .filter(|t| !t.is_empty())
        {
            match t {
                "drag" => key.drag = true,
                "rotinertia" => key.rot_inertia = true,
                "contact" => key.contact = true,
                "full" => (key.drag, key.rot_inertia, key.contact) = (true, true, true),
                "none" | "plain" => {}
                "gravity" | "rest" | "damping" => {
                    return Err(format!(
                        "`{t}` is a run-time term of the recursion, not generated"
                    ))
                }
                _ => {
                    return Err(format!(
                        "unknown term `{t}` (drag, rotinertia, contact, full, none)"
                    ))
                }
            }
        }
        Ok(key)
    }

    /// Parses a canonical name or a module name (the inverse of [`KernelKey::name`] and
    /// [`KernelKey::module_name`]).
    pub fn parse(name: &str) -> Result<Self, String> {
        let bad = || format!("`{name}` is not a kernel set name like `kernels-g4-drag`");
        let n = name.trim().replace('_', "-");
        let rest = n.strip_prefix("kernels-g").ok_or_else(bad)?;
        let (g, terms) = rest.split_once('-').ok_or_else(bad)?;
        let quadrature: usize = g.parse().map_err(|_| bad())?;
        let key = KernelKey::from_terms(quadrature, &terms.replace('-', "+"))?;
        // Only canonical names: the terms in canonical order, `plain` for none.
        if key.name().replace('+', "-") != n.replace('+', "-") {
            return Err(bad());
        }
        Ok(key)
    }

    /// The terms this set provides (the run-time terms of the recursion are not included).
    pub fn terms(&self) -> Terms {
        Terms {
            drag: self.drag,
            rot_inertia: self.rot_inertia,
            contact: self.contact,
            ..Terms::NONE
        }
    }

    /// Whether this set provides every in-segment term of `needs`.
    pub fn covers(&self, needs: &Terms) -> bool {
        (self.drag || !needs.drag)
            && (self.rot_inertia || !needs.rot_inertia)
            && (self.contact || !needs.contact)
    }

    /// The generator's `--terms` value that selects this set (`none`, or e.g. `drag,contact`).
    pub fn terms_arg(&self) -> String {
        let t = self.term_names();
        if t.is_empty() {
            "none".into()
        } else {
            t.join(",")
        }
    }

    /// The command that (re)generates this kernel set into `generated/`.
    pub fn regenerate_command(&self) -> String {
        let mut cmd = String::from(GENERATOR);
        if self.quadrature != DEFAULT_QUADRATURE {
            cmd += &format!(" --quadrature {}", self.quadrature);
        }
        cmd + &format!(" --terms {}", self.terms_arg())
    }
}

/// The strand model a kernel set is derived for: how many coordinates a segment has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum Model {
    /// Twist and bending about the major axis, `w = (k0, k1, 0)` (the paper's model).
    #[default]
    SuperHelix2,
    /// Twist and both curvatures, `w = (k0, k1, k2)` (the original Super-Helices).
    SuperHelix3,
}

impl Model {
    /// Both models.
    pub const ALL: [Model; 2] = [Model::SuperHelix2, Model::SuperHelix3];

    /// Coordinates per segment.
    pub const fn coords(self) -> usize {
        match self {
            Model::SuperHelix2 => 2,
            Model::SuperHelix3 => 3,
        }
    }

    /// The scene and command-line name, `super-helix-2` or `super-helix-3`.
    pub fn name(self) -> &'static str {
        match self {
            Model::SuperHelix2 => "super-helix-2",
            Model::SuperHelix3 => "super-helix-3",
        }
    }

    /// The model with `coords` coordinates per segment.
    pub fn with_coords(coords: usize) -> Option<Self> {
        Model::ALL.into_iter().find(|m| m.coords() == coords)
    }

    /// Parses [`Model::name`].
    pub fn parse(s: &str) -> Result<Self, String> {
        Model::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("unknown model `{s}` (super-helix-2, super-helix-3)"))
    }
}

/// A generated kernel set: the model it is derived for and its [`KernelKey`] (quadrature and
/// in-segment terms). The 2-DOF sets keep the names of their key (`kernels-g4-drag`); the
/// 3-DOF ones carry the model in front (`kernels-sh3-g4-drag`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SetKey {
    /// The strand model.
    pub model: Model,
    /// Quadrature and in-segment terms.
    pub kernels: KernelKey,
}

/// The generator's command line up to its options.
const GENERATOR: &str = "cargo run -p hairhandle-codegen --release --";

/// Name prefix of the 3-DOF kernel sets.
const SH3_PREFIX: &str = "kernels-sh3-";

/// The kernel sets the generator ships: [`SHIPPED_KERNELS`] for each model.
pub fn shipped_sets() -> Vec<SetKey> {
    Model::ALL
        .into_iter()
        .flat_map(|model| {
            SHIPPED_KERNELS
                .into_iter()
                .map(move |kernels| SetKey { model, kernels })
        })
        .collect()
}

impl SetKey {
    /// The 2-DOF set of `kernels`.
    pub fn two(kernels: KernelKey) -> Self {
        SetKey {
            model: Model::SuperHelix2,
            kernels,
        }
    }

    /// Canonical name: `kernels-g4-drag` (2-DOF) or `kernels-sh3-g4-drag` (3-DOF).
    pub fn name(&self) -> String {
        let k = self.kernels.name();
        match self.model {
            Model::SuperHelix2 => k,
            Model::SuperHelix3 => k.replacen("kernels-", SH3_PREFIX, 1),
        }
    }

    /// Rust module name, e.g. `kernels_sh3_g4_drag`.
    pub fn module_name(&self) -> String {
        self.name().replace(['-', '+'], "_")
    }

    /// File name inside `generated/`.
    pub fn file_name(&self) -> String {
        format!("{}.rs", self.module_name())
    }

    /// Parses a canonical or module name of either model (the inverse of [`SetKey::name`]
    /// and [`SetKey::module_name`]).
    pub fn parse(name: &str) -> Result<Self, String> {
        let n = name.trim().replace('_', "-");
        match n.strip_prefix(SH3_PREFIX) {
            Some(rest) => Ok(SetKey {
                model: Model::SuperHelix3,
                kernels: KernelKey::parse(&format!("kernels-{rest}"))?,
            }),
            None => KernelKey::parse(name).map(SetKey::two),
        }
    }

    /// The command that (re)generates this kernel set into `generated/`.
    pub fn regenerate_command(&self) -> String {
        let cmd = self.kernels.regenerate_command();
        match (self.model, cmd.strip_prefix(GENERATOR)) {
            (Model::SuperHelix3, Some(options)) => {
                format!("{GENERATOR} --model {}{options}", self.model.name())
            }
            _ => cmd,
        }
    }
}

impl fmt::Display for SetKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// Offsets of the groups in the forward kernels' input `p`: `k0 k1 k0' k1' k0'' k1''` from 0,
/// then the start state, the length, the node constants, the node `f` families and the end
/// `f` family. The generator counts them from the variables its derivation declares
/// (`codegen/src/model.rs`) and emits them with each kernel set; the recursion reads them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FwdLayout {
    /// Start of the segment's start state.
    pub state: usize,
    /// The segment length `l`.
    pub length: usize,
    /// Start of the node constants (Gauss nodes times constants per node).
    pub nodes: usize,
    /// Start of the `f` families at the nodes (Gauss nodes x 10).
    pub node_f: usize,
    /// Start of the `f` family at the segment's end (10).
    pub end_f: usize,
    /// Length of `p`.
    pub inputs: usize,
    /// Outputs of `fwd`: own loads (8) and the end state.
    pub outputs: usize,
}

impl fmt::Display for KernelKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}
