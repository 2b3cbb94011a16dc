//! `hairhandle-codegen`: derives Super-Helix solvers with Symbolica and writes them to
//! `generated/`.
//!
//! ```text
//! cargo run -p hairhandle-codegen --release -- --segments 24
//! cargo run -p hairhandle-codegen --release -- --segments 10 --terms gravity,damping
//! cargo run -p hairhandle-codegen --release -- --all          # everything the crate needs
//! cargo run -p hairhandle-codegen --release -- --all --check  # exit 1 if anything differs
//! ```
//! Options: `--quadrature G` (default 4), `--lengths uniform|given`, `--terms full|none|a,b,..`
//! (gravity, drag, contact, rest, rotinertia, damping), `--out DIR` (default: the workspace's
//! `generated/`), `--stats FILE` (append a CSV line per solver: name, seconds, bytes, ops).
//! Symbolica runs restricted without a licence key: one process at a time.

use hairhandle_codegen::plan::{self, Layout};
use hairhandle_codegen::spec::{Lengths, SolverSpec, Terms, DEFAULT_QUADRATURE};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hairhandle-codegen: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode, String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut segments: Vec<usize> = Vec::new();
    let mut quadrature = DEFAULT_QUADRATURE;
    let mut lengths = Lengths::Uniform;
    let mut terms = Terms::FULL;
    let mut all = false;
    let mut check = false;
    let mut out = root.join("generated");
    let mut stats: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--segments" => {
                for s in value()?.split(',') {
                    segments.push(s.trim().parse().map_err(|_| format!("bad segment count `{s}`"))?);
                }
            }
            "--quadrature" => quadrature = value()?.parse().map_err(|_| "bad --quadrature")?,
            "--lengths" => {
                lengths = match value()?.as_str() {
                    "uniform" => Lengths::Uniform,
                    "given" => Lengths::Given,
                    other => return Err(format!("--lengths must be uniform or given, not `{other}`")),
                }
            }
            "--terms" => terms = Terms::parse(&value()?)?,
            "--all" => all = true,
            "--check" => check = true,
            "--out" => out = PathBuf::from(value()?),
            "--stats" => stats = Some(PathBuf::from(value()?)),
            "-h" | "--help" => {
                println!("{}", HELP);
                return Ok(ExitCode::SUCCESS);
            }
            other => return Err(format!("unknown argument `{other}` (see --help)")),
        }
    }
    let mut specs: Vec<SolverSpec> = segments
        .iter()
        .map(|&n| SolverSpec { segments: n, quadrature, lengths, terms })
        .collect();
    if all {
        specs.extend(plan::needed(&Layout::at(&root))?.into_iter().map(|n| n.spec));
    }
    specs.sort();
    specs.dedup();
    if specs.is_empty() {
        return Err("nothing to do: give --segments N or --all (see --help)".into());
    }
    for s in &specs {
        s.validate()?;
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut differs = false;
    for spec in &specs {
        let t0 = std::time::Instant::now();
        let g = hairhandle_codegen::generate(spec)?;
        let secs = t0.elapsed().as_secs_f64();
        let path = out.join(spec.file_name());
        let kpath = out.join(spec.kernel_file());
        let same = std::fs::read_to_string(&path).ok().as_deref() == Some(g.source.as_str())
            && std::fs::read_to_string(&kpath).ok().as_deref() == Some(g.kernels.as_str());
        let ops: usize = g.stats.kernels.iter().map(|k| k.ops.total()).sum();
        eprintln!(
            "{:<34} {:>7.2} s  {:>8} bytes  {:>6} ops in {} kernels  {}",
            spec.name(),
            secs,
            g.source.len() + g.kernels.len(),
            ops,
            g.stats.kernels.len(),
            if same { "unchanged" } else if check { "DIFFERS" } else { "written" }
        );
        if let Some(file) = &stats {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(file)
                .map_err(|e| e.to_string())?;
            let per: Vec<String> = g.stats.kernels.iter().map(|k| format!("{}={}", k.name, k.ops.total())).collect();
            writeln!(f, "{},{secs:.3},{},{},{ops},{}", spec.name(), g.source.len(), g.kernels.len(), per.join(" ")).map_err(|e| e.to_string())?;
        }
        if !same {
            differs = true;
            if !check {
                std::fs::write(&path, &g.source).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                std::fs::write(&kpath, &g.kernels).map_err(|e| format!("cannot write {}: {e}", kpath.display()))?;
            }
        }
    }
    Ok(if check && differs { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

const HELP: &str = "hairhandle-codegen: derive Super-Helix solvers with Symbolica into generated/

  --segments N[,M..]   segment counts to generate (full-feature unless --terms)
  --quadrature G       Gauss points per segment (default 4)
  --lengths KIND       uniform (default) or given (per-segment run-time lengths)
  --terms LIST         full (default), none, or a comma list of
                       gravity, drag, contact, rest, rotinertia, damping
  --all                every solver the crate needs (generated/solvers.toml, scenes, files)
  --check              do not write; exit 1 if a file would change
  --out DIR            output folder (default: the workspace's generated/)
  --stats FILE         append one CSV line per solver (name, seconds, bytes, ops, per kernel)

Symbolica runs without a licence key in restricted mode (one thread, one process at a
time); regenerating needs a Symbolica licence unless for personal hobbyist use.";
