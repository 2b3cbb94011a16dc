//! `hairhandle-codegen`: derives Super-Helix kernel sets with Symbolica and writes them to
//! `generated/`.
//!
//! ```text
//! cargo run -p hairhandle-codegen --release -- --all                 # every kernel set
//! cargo run -p hairhandle-codegen --release -- --all --check         # exit 1 on any difference
//! cargo run -p hairhandle-codegen --release -- --quadrature 6 --terms drag,contact
//! cargo run -p hairhandle-codegen --release -- --model super-helix-3 --terms drag
//! ```
//! Only what changes the derived equations is generated: the quadrature and the in-segment
//! terms. Every segment count, lengths, gravity, rest curvature and damping are run-time data
//! of the one recursion in `src/solver/recursion.rs`. Symbolica runs restricted without a
//! licence key: one process at a time.

use hairhandle_codegen::spec::{shipped_sets, KernelKey, Model, SetKey, DEFAULT_QUADRATURE};
use std::path::{Path, PathBuf};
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

/// The command line, parsed.
struct Args {
    keys: Vec<SetKey>,
    check: bool,
    /// Run by [`derive_in_child`]: report a difference in the exit code.
    child: bool,
    out: PathBuf,
    stats: Option<PathBuf>,
}

fn run() -> Result<ExitCode, String> {
    let Some(args) = parse()? else {
        return Ok(ExitCode::SUCCESS);
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut differs = false;
    if let [key] = args.keys[..] {
        differs = derive(&key, &args)?;
        if args.child {
            return Ok(ExitCode::from(if differs { CHILD_DIFFERS } else { 0 }));
        }
    } else {
        // One process per kernel set, one after the other: Symbolica numbers symbols in the
        // order a process creates them, and that order shapes the optimised code, so a set
        // derived after another would come out different (equivalent, but not the same text).
        for key in &args.keys {
            differs |= derive_in_child(key, &args)?;
        }
    }
    if args.check {
        // A file in generated/ that no kernel set produces is drift too (e.g. a hand-made copy).
        for stray in strays(&args.out, &args.keys)? {
            eprintln!("{stray:<36} not produced by any kernel set: DIFFERS");
            differs = true;
        }
    }
    Ok(if args.check && differs {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// Derives `key` in this process; returns whether its file differs from the derivation.
fn derive(key: &SetKey, args: &Args) -> Result<bool, String> {
    let t0 = std::time::Instant::now();
    let g = hairhandle_codegen::generate(key)?;
    let secs = t0.elapsed().as_secs_f64();
    let path = args.out.join(key.file_name());
    let same = std::fs::read_to_string(&path).ok().as_deref() == Some(g.source.as_str());
    let ops: usize = g.stats.iter().map(|k| k.ops.total()).sum();
    eprintln!(
        "{:<36} {:>7.2} s  {:>8} bytes  {:>6} ops in {} kernels  {}",
        key.name(),
        secs,
        g.source.len(),
        ops,
        g.stats.len(),
        if same {
            "unchanged"
        } else if args.check {
            "DIFFERS"
        } else {
            "written"
        }
    );
    if let Some(file) = &args.stats {
        append_stats(file, key, secs, &g)?;
    }
    if !same && !args.check {
        std::fs::write(&path, &g.source)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(!same)
}

/// Exit code of a `--child` run whose file differs (written unless `--check`).
const CHILD_DIFFERS: u8 = 10;

/// Derives `key` in a child process of this program (see [`run`]); returns whether it differs.
fn derive_in_child(key: &SetKey, args: &Args) -> Result<bool, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("--child")
        .arg("--model")
        .arg(key.model.name())
        .arg("--quadrature")
        .arg(key.kernels.quadrature.to_string())
        .arg("--terms")
        .arg(key.kernels.terms_arg());
    cmd.arg("--out").arg(&args.out);
    if args.check {
        cmd.arg("--check");
    }
    if let Some(file) = &args.stats {
        cmd.arg("--stats").arg(file);
    }
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run the generator for {key}: {e}"))?;
    match status.code() {
        Some(0) => Ok(false),
        Some(c) if c == i32::from(CHILD_DIFFERS) => Ok(true),
        _ => Err(format!("deriving {key} failed ({status})")),
    }
}

fn parse() -> Result<Option<Args>, String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut quadrature = DEFAULT_QUADRATURE;
    let mut terms: Option<String> = None;
    let mut model = Model::SuperHelix2;
    let (mut all, mut check, mut child) = (false, false, false);
    let mut out = root.join("generated");
    let mut stats = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--quadrature" => {
                let v = value()?;
                quadrature = v.parse().map_err(|_| format!("--quadrature: `{v}` is not a whole number"))?;
            }
            "--terms" => terms = Some(value()?),
            "--model" => model = Model::parse(&value()?).map_err(|e| format!("--model: {e}"))?,
            "--all" => all = true,
            "--check" => check = true,
            "--child" => child = true,
            "--out" => out = PathBuf::from(value()?),
            "--stats" => stats = Some(PathBuf::from(value()?)),
            "--segments" | "--lengths" => {
                return Err(format!(
                    "{a} is no longer a generation option: every segment count and any lengths run \
                     with the generic recursion; generate kernel sets with --quadrature/--terms or --all"
                ))
            }
            "-h" | "--help" => {
                println!("{HELP}");
                return Ok(None);
            }
            other => return Err(format!("unknown argument `{other}` (see --help)")),
        }
    }
    let mut keys = Vec::new();
    if let Some(t) = &terms {
        let kernels = KernelKey::from_terms(quadrature, t).map_err(|e| format!("--terms: {e}"))?;
        keys.push(SetKey { model, kernels });
    }
    if all {
        keys.extend(shipped_sets());
        keys.extend(present(&out)?);
    }
    keys.sort();
    keys.dedup();
    if keys.is_empty() {
        return Err(
            "nothing to do: give --terms LIST (with --quadrature G) or --all (see --help)".into(),
        );
    }
    Ok(Some(Args {
        keys,
        check,
        child,
        out,
        stats,
    }))
}

/// Kernel sets whose files are already in `dir` (so that a user's extra set is kept fresh).
fn present(dir: &Path) -> Result<Vec<SetKey>, String> {
    Ok(rust_files(dir)?
        .iter()
        .filter_map(|f| SetKey::parse(f.trim_end_matches(".rs")).ok())
        .collect())
}

/// `.rs` files in `dir` that none of `keys` writes.
fn strays(dir: &Path, keys: &[SetKey]) -> Result<Vec<String>, String> {
    let made: Vec<String> = keys.iter().map(SetKey::file_name).collect();
    Ok(rust_files(dir)?
        .into_iter()
        .filter(|f| !made.contains(f))
        .collect())
}

fn rust_files(dir: &Path) -> Result<Vec<String>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut files = Vec::new();
    for entry in rd {
        let name = entry
            .map_err(|e| e.to_string())?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name.ends_with(".rs") {
            files.push(name);
        }
    }
    files.sort();
    Ok(files)
}

fn append_stats(
    file: &Path,
    key: &SetKey,
    secs: f64,
    g: &hairhandle_codegen::Generated,
) -> Result<(), String> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(file)
        .map_err(|e| e.to_string())?;
    let ops: usize = g.stats.iter().map(|k| k.ops.total()).sum();
    let per: Vec<String> = g
        .stats
        .iter()
        .map(|k| format!("{}={}", k.name, k.ops.total()))
        .collect();
    writeln!(
        f,
        "{},{secs:.3},{},{ops},{}",
        key.name(),
        g.source.len(),
        per.join(" ")
    )
    .map_err(|e| e.to_string())
}

const HELP: &str =
    "hairhandle-codegen: derive Super-Helix kernel sets with Symbolica into generated/

  --terms LIST         in-segment terms of one kernel set: none, full, or a comma list of
                       drag, rotinertia, contact
  --quadrature G       Gauss points per segment of that set (default 4)
  --model M            the strand model of that set: super-helix-2 (default; twist and one
                       bend) or super-helix-3 (twist and both bends)
  --all                the shipped kernel sets of both models and every set already in the
                       output folder
  --check              do not write; exit 1 if a file would change or a stray file is there
  --out DIR            output folder (default: the workspace's generated/)
  --stats FILE         append one CSV line per kernel set (name, seconds, bytes, ops, per kernel)

Segment counts, lengths, gravity, rest curvature and damping need no generation: they are
run-time data of the recursion. Symbolica runs without a licence key in restricted mode (one
thread, one process at a time); regenerating needs a Symbolica licence unless for personal
hobbyist use.";
