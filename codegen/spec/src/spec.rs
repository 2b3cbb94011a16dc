//! Solver specifications: what a generated solver is for, its canonical name, the hash of its
//! inputs and the command that regenerates it.
//!
//! `std` only, so that deciding whether a committed solver is usable never needs Symbolica.

use std::fmt;
use std::path::Path;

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
pub const TERM_NAMES: [&str; 6] = ["gravity", "drag", "contact", "rest", "rotinertia", "damping"];

impl Terms {
    /// Every term.
    pub const FULL: Terms =
        Terms { gravity: true, drag: true, contact: true, rest: true, rot_inertia: true, damping: true };
    /// No term at all (inertia and elasticity only).
    pub const NONE: Terms =
        Terms { gravity: false, drag: false, contact: false, rest: false, rot_inertia: false, damping: false };

    /// The flags in the order of [`TERM_NAMES`].
    pub fn flags(&self) -> [bool; 6] {
        [self.gravity, self.drag, self.contact, self.rest, self.rot_inertia, self.damping]
    }

    /// From flags in the order of [`TERM_NAMES`].
    pub fn from_flags(f: [bool; 6]) -> Self {
        Terms { gravity: f[0], drag: f[1], contact: f[2], rest: f[3], rot_inertia: f[4], damping: f[5] }
    }

    /// Whether every term of `other` is also in `self`.
    pub fn covers(&self, other: &Terms) -> bool {
        self.flags().iter().zip(other.flags()).all(|(&s, o)| s || !o)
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
        let names: Vec<&str> =
            TERM_NAMES.iter().zip(self.flags()).filter(|(_, b)| *b).map(|(n, _)| *n).collect();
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
        SolverSpec { segments: n, quadrature: DEFAULT_QUADRATURE, lengths: Lengths::Uniform, terms: Terms::FULL }
    }

    /// Checks the ranges (1..=MAX_SEGMENTS segments, 1..=8 Gauss points).
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_SEGMENTS).contains(&self.segments) {
            return Err(format!("segments = {} must be in 1..={MAX_SEGMENTS}", self.segments));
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
        format!("n{}-g{}-{}-{}", self.segments, self.quadrature, lengths, self.terms.label())
    }

    /// Rust module name, e.g. `n10_g4_uniform_full`.
    pub fn module_name(&self) -> String {
        self.name().replace(['-', '+'], "_")
    }

    /// File name inside `generated/`.
    pub fn file_name(&self) -> String {
        format!("{}.rs", self.module_name())
    }

    /// What the per-segment kernels depend on: the quadrature and the terms that live inside
    /// a segment (drag, rotational inertia, contact). Solvers with the same key share one
    /// kernel file; gravity, rest curvature, damping, lengths and N live in the driver.
    pub fn kernel_key(&self) -> String {
        let t = &self.terms;
        let mut parts = Vec::new();
        for (on, name) in [(t.drag, "drag"), (t.rot_inertia, "rotinertia"), (t.contact, "contact")] {
            if on {
                parts.push(name);
            }
        }
        let inner = if parts.is_empty() { "plain".to_string() } else { parts.join("+") };
        format!("kernels-g{}-{inner}", self.quadrature)
    }

    /// Rust module name of the kernel file, e.g. `kernels_g4_drag_rotinertia_contact`.
    pub fn kernel_module(&self) -> String {
        self.kernel_key().replace(['-', '+'], "_")
    }

    /// File name of the kernel file inside `generated/`.
    pub fn kernel_file(&self) -> String {
        format!("{}.rs", self.kernel_module())
    }

    /// Parses a canonical name (the inverse of [`SolverSpec::name`]).
    pub fn parse(name: &str) -> Result<Self, String> {
        let bad = || format!("`{name}` is not a solver name like `n10-g4-uniform-full`");
        let mut parts = name.trim().splitn(4, '-');
        let (n, g, l, t) = match (parts.next(), parts.next(), parts.next(), parts.next()) {
            (Some(n), Some(g), Some(l), Some(t)) => (n, g, l, t),
            _ => return Err(bad()),
        };
        let segments = n.strip_prefix('n').and_then(|x| x.parse().ok()).ok_or_else(bad)?;
        let quadrature = g.strip_prefix('g').and_then(|x| x.parse().ok()).ok_or_else(bad)?;
        let lengths = match l {
            "uniform" => Lengths::Uniform,
            "given" => Lengths::Given,
            _ => return Err(bad()),
        };
        let spec = SolverSpec { segments, quadrature, lengths, terms: Terms::parse(t)? };
        spec.validate()?;
        Ok(spec)
    }

    /// The command that (re)generates this solver into `generated/`.
    pub fn regenerate_command(&self) -> String {
        let mut cmd = format!("cargo run -p hairhandle-codegen --release -- --segments {}", self.segments);
        if self.quadrature != DEFAULT_QUADRATURE {
            cmd += &format!(" --quadrature {}", self.quadrature);
        }
        if self.lengths == Lengths::Given {
            cmd += " --lengths given";
        }
        if self.terms != Terms::FULL {
            cmd += &format!(" --terms {}", self.terms.label().replace('+', ","));
        }
        cmd
    }
}

impl fmt::Display for SolverSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// 64-bit FNV-1a, enough to notice a changed input (not a security measure).
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// Files of `codegen/src` that do not influence the generated code (the command line and
/// the build decision); every other `.rs` file there is an input of every solver.
pub const NOT_INPUTS: [&str; 1] = ["main.rs"];

/// The hash of everything a generated file depends on: the generator version, the
/// artifact's name (a solver name or a kernel key) and the derivation sources
/// (`codegen/src/*.{rs,tmpl}` except [`NOT_INPUTS`], and this file, which fixes names and
/// layouts; line endings normalised). `codegen_src` is the `codegen/src` folder.
pub fn input_hash(artifact: &str, codegen_src: &Path) -> Result<u64, String> {
    let mut h = FNV_OFFSET;
    h = fnv1a(b"hairhandle-codegen\0", h);
    h = fnv1a(CODEGEN_VERSION.as_bytes(), h);
    h = fnv1a(b"\0", h);
    h = fnv1a(artifact.as_bytes(), h);
    for (name, text) in derivation_sources(codegen_src)? {
        h = fnv1a(b"\0", h);
        h = fnv1a(name.as_bytes(), h);
        h = fnv1a(b"\0", h);
        h = fnv1a(text.replace("\r\n", "\n").as_bytes(), h);
    }
    Ok(h)
}

/// `(file name, contents)` of the derivation sources, sorted by name.
pub fn derivation_sources(codegen_src: &Path) -> Result<Vec<(String, String)>, String> {
    let rd = std::fs::read_dir(codegen_src)
        .map_err(|e| format!("cannot read {}: {e}", codegen_src.display()))?;
    let mut out = Vec::new();
    for entry in rd {
        let path = entry.map_err(|e| e.to_string())?.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).map(str::to_owned) else { continue };
        let source = name.ends_with(".rs") || name.ends_with(".tmpl");
        if !source || NOT_INPUTS.contains(&name.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        out.push((name, text));
    }
    out.push(("spec.rs".into(), include_str!("spec.rs").to_owned()));
    out.sort();
    Ok(out)
}

/// The header line that carries the hash, as written into generated files.
pub fn hash_line(hash: u64) -> String {
    format!("// inputs-hash: {hash:016x}")
}

/// Reads the inputs hash from a generated file's header (first 40 lines), if any.
pub fn read_hash(text: &str) -> Option<u64> {
    text.lines()
        .take(40)
        .find_map(|l| l.trim().strip_prefix("// inputs-hash: "))
        .and_then(|h| u64::from_str_radix(h.trim(), 16).ok())
}
