//! The build decision: which solvers the crate needs, and which committed files serve them.
//!
//! Used by the root crate's `build.rs` (`std` only) and by its tests.
//! Needed solvers are the union of
//! - the list in `generated/solvers.toml` (`solvers = ["n10-g4-uniform-full", ...]`),
//! - what `scenes/*.toml` require: for every `[[strand]]` (or `[strand]`) table with
//!   `segments = N`, the full-feature solver for N (with `quadrature = G` if given, and `given`
//!   lengths if the table has `lengths = [...]`),
//! - every solver file already in `generated/` (so that a freshly generated N = 24 is built).
//!
//! A needed solver is *fresh* when `generated/<module>.rs` and the kernel file it uses
//! (`generated/kernels_*.rs`, shared by solvers with the same [`SolverSpec::kernel_key`]) exist
//! and their headers carry the hash of their current inputs ([`crate::spec::input_hash`]).

use crate::spec::{input_hash, read_hash, Lengths, SolverSpec};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a solver is needed (for messages).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Need {
    /// The solver.
    pub spec: SolverSpec,
    /// Where the need comes from (`generated/solvers.toml`, `scenes/x.toml`, ...).
    pub because: Vec<String>,
}

/// State of one needed solver.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// The committed file is up to date.
    Fresh(PathBuf),
    /// No file.
    Missing,
    /// A file whose header hash differs from the current inputs (or has none).
    Stale {
        /// The file.
        path: PathBuf,
        /// The hash in its header, if any.
        found: Option<u64>,
    },
}

/// A generated file and its state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Artifact {
    /// File name inside `generated/`.
    pub file: String,
    /// The hash the file must carry.
    pub hash: u64,
    /// What is there.
    pub status: Status,
}

/// One line of the plan: a needed solver, its file and the kernel file it uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// What is needed and why.
    pub need: Need,
    /// The solver file.
    pub solver: Artifact,
    /// The shared kernel file (see [`SolverSpec::kernel_key`]).
    pub kernels: Artifact,
}

impl Entry {
    /// Whether both files are fresh.
    pub fn fresh(&self) -> bool {
        matches!(self.solver.status, Status::Fresh(_)) && matches!(self.kernels.status, Status::Fresh(_))
    }
}

/// Directory layout of the workspace root the plan looks at.
#[derive(Clone, Debug)]
pub struct Layout {
    /// `generated/`.
    pub generated: PathBuf,
    /// `scenes/`.
    pub scenes: PathBuf,
    /// `codegen/src/`.
    pub codegen_src: PathBuf,
}

impl Layout {
    /// The layout under the workspace root `root`.
    pub fn at(root: &Path) -> Self {
        Layout {
            generated: root.join("generated"),
            scenes: root.join("scenes"),
            codegen_src: root.join("codegen").join("src"),
        }
    }
}

/// The needed solvers, in name order, with their reasons.
pub fn needed(layout: &Layout) -> Result<Vec<Need>, String> {
    let mut needs: BTreeMap<String, Need> = BTreeMap::new();
    let mut add = |spec: SolverSpec, because: String| {
        needs.entry(spec.name()).or_insert_with(|| Need { spec, because: Vec::new() }).because.push(because);
    };
    let list = layout.generated.join("solvers.toml");
    if list.exists() {
        let text = read(&list)?;
        for name in solver_list(&text).map_err(|e| format!("{}: {e}", list.display()))? {
            let spec = SolverSpec::parse(&name).map_err(|e| format!("{}: {e}", list.display()))?;
            add(spec, "generated/solvers.toml".into());
        }
    }
    if layout.scenes.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&layout.scenes)
            .map_err(|e| format!("cannot read {}: {e}", layout.scenes.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for file in files {
            let text = read(&file)?;
            let label = format!("scenes/{}", file.file_name().and_then(|n| n.to_str()).unwrap_or("?"));
            for spec in scene_needs(&text).map_err(|e| format!("{label}: {e}"))? {
                add(spec, label.clone());
            }
        }
    }
    if layout.generated.is_dir() {
        for entry in std::fs::read_dir(&layout.generated).map_err(|e| e.to_string())? {
            let path = entry.map_err(|e| e.to_string())?.path();
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else { continue };
            if path.extension().is_some_and(|x| x == "rs") {
                if let Some(spec) = spec_of_module(stem) {
                    add(spec, format!("generated/{stem}.rs exists"));
                }
            }
        }
    }
    Ok(needs.into_values().collect())
}

/// The full plan: every needed solver with the status of its files.
pub fn plan(layout: &Layout) -> Result<Vec<Entry>, String> {
    let check = |artifact: &str, file: String| -> Result<Artifact, String> {
        let hash = input_hash(artifact, &layout.codegen_src)?;
        let path = layout.generated.join(&file);
        let status = if !path.exists() {
            Status::Missing
        } else {
            let found = read_hash(&read(&path)?);
            if found == Some(hash) {
                Status::Fresh(path)
            } else {
                Status::Stale { path, found }
            }
        };
        Ok(Artifact { file, hash, status })
    };
    needed(layout)?
        .into_iter()
        .map(|need| {
            let solver = check(&need.spec.name(), need.spec.file_name())?;
            let kernels = check(&need.spec.kernel_key(), need.spec.kernel_file())?;
            Ok(Entry { need, solver, kernels })
        })
        .collect()
}

/// The error message for entries that are not fresh (None if all are), naming each solver,
/// why it is needed, and the exact command that regenerates it.
pub fn failure_message(entries: &[Entry]) -> Option<String> {
    let bad: Vec<&Entry> = entries.iter().filter(|e| !e.fresh()).collect();
    if bad.is_empty() {
        return None;
    }
    let describe = |a: &Artifact| match &a.status {
        Status::Fresh(_) => None,
        Status::Missing => Some(format!("{} is missing", a.file)),
        Status::Stale { found: Some(h), .. } => {
            Some(format!("{} is stale (file hash {h:016x}, inputs hash {:016x})", a.file, a.hash))
        }
        Status::Stale { found: None, .. } => Some(format!("{} is stale (no inputs-hash in its header)", a.file)),
    };
    let mut msg = String::from("hairhandle: generated solvers are missing or stale, and code generation is off.\n");
    for e in &bad {
        let what: Vec<String> = [describe(&e.solver), describe(&e.kernels)].into_iter().flatten().collect();
        msg += &format!(
            "  solver {}: {}; needed by {}.\n    regenerate: {}\n",
            e.need.spec,
            what.join(", "),
            e.need.because.join(", "),
            e.need.spec.regenerate_command()
        );
    }
    msg += "Or regenerate everything listed with `cargo run -p hairhandle-codegen --release -- --all`,\n";
    msg += "or build with `--features codegen` to derive them into OUT_DIR (Symbolica; needs a licence\n";
    msg += "unless for personal hobbyist use).\n";
    Some(msg)
}

/// The quoted names of `solvers = [ ... ]` (a string array, possibly over several lines).
pub fn solver_list(text: &str) -> Result<Vec<String>, String> {
    let body = strip_comments(text);
    let Some(start) = body.find("solvers") else { return Ok(Vec::new()) };
    let rest = &body[start..];
    let open = rest.find('[').ok_or("`solvers` must be an array of strings")?;
    let close = rest.find(']').ok_or("unterminated `solvers` array")?;
    Ok(quoted_strings(&rest[open + 1..close]))
}

/// The solvers a scene file requires (see the module documentation): one per `[strand]` or
/// `[[strand]]` table that has `segments = N`.
pub fn scene_needs(text: &str) -> Result<Vec<SolverSpec>, String> {
    #[derive(Default)]
    struct Table {
        segments: Option<usize>,
        quadrature: Option<usize>,
        given: bool,
    }
    let body = strip_comments(text);
    let mut tables: Vec<Table> = Vec::new();
    let mut in_strand = false;
    for line in body.lines().map(str::trim) {
        if line.starts_with('[') {
            in_strand = line.trim_matches(|c| c == '[' || c == ']').trim() == "strand";
            if in_strand {
                tables.push(Table::default());
            }
            continue;
        }
        let (Some(t), true) = (tables.last_mut(), in_strand) else { continue };
        let Some((key, value)) = line.split_once('=') else { continue };
        let (key, value) = (key.trim(), value.trim());
        match key {
            "segments" => t.segments = Some(parse_int(value).ok_or("strand: segments must be an integer")?),
            "quadrature" => t.quadrature = Some(parse_int(value).ok_or("strand: quadrature must be an integer")?),
            "lengths" => t.given = value.starts_with('['),
            _ => {}
        }
    }
    let mut out = Vec::new();
    for t in tables {
        if let Some(n) = t.segments {
            let mut spec = SolverSpec::full(n);
            if let Some(g) = t.quadrature {
                spec.quadrature = g;
            }
            if t.given {
                spec.lengths = Lengths::Given;
            }
            spec.validate()?;
            out.push(spec);
        }
    }
    Ok(out)
}

/// The spec of a generated module file stem (`n10_g4_uniform_full`), if it is one.
pub fn spec_of_module(stem: &str) -> Option<SolverSpec> {
    if stem.starts_with("kernels_") {
        return None;
    }
    // Module names replace `-` and `+` by `_`; the first three parts are fixed.
    let mut parts = stem.splitn(4, '_');
    let (n, g, l, t) = (parts.next()?, parts.next()?, parts.next()?, parts.next()?);
    SolverSpec::parse(&format!("{n}-{g}-{l}-{}", t.replace('_', "+"))).ok()
}

fn read(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

fn strip_comments(text: &str) -> String {
    // Good enough for these files: `#` does not occur inside their strings.
    text.lines().map(|l| l.split('#').next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

fn quoted_strings(s: &str) -> Vec<String> {
    s.split('"').skip(1).step_by(2).map(str::to_owned).collect()
}

fn parse_int(s: &str) -> Option<usize> {
    s.trim().replace('_', "").parse().ok()
}
