//! Reports: error against run time (`work-precision`), the stability suite (`stability`) and
//! the fidelity of the 2-DOF model against the 3-DOF one (`fidelity`).
//!
//! They are reachable from the command line as `hairhandle report work-precision`,
//! `hairhandle report stability` and `hairhandle report fidelity` through [`ReportCommand`]
//! and [`run`], and from code through [`work_precision::work_precision`],
//! [`stability::stability`] and [`fidelity::fidelity`] (the tests call those in their `quick`
//! form). Everything is in SI units: time in s, positions in m, energies in J,
//! curvatures in rad/m.
//!
//! Every integration of both reports goes through [`runner`], a configuration of
//! [`crate::integrate`] (the same integrator as `hairhandle simulate` and the haptic coupling)
//! that adds what a report needs: a contact force scripted in time, a step budget for the run
//! (so that a hopeless run ends with a clear outcome in bounded time), samples of the
//! centreline and the energy, and the fixed-step schemes.
//!
//! Solvers come from [`crate::solver::solver_for_needs`]; [`crate::solver::preferred_kind`]
//! says which kind a report uses by default ([`runner::fastest_kind`]: the fastest kind that
//! serves a model, for the comparisons of models), and every run records the equations' name.

pub mod fidelity;
pub mod plot;
pub mod runner;
pub mod scenes;
pub mod stability;
pub mod table;
pub mod work_precision;

use crate::solver::SolverError;
use clap::Subcommand;
use std::path::PathBuf;

/// `hairhandle report ...`.
#[derive(Subcommand, Debug, Clone, PartialEq)]
pub enum ReportCommand {
    /// Error against run time: IDA's tolerance sweep (generated and hand-written equations,
    /// analytic and difference-quotient Jacobian, quadrature orders) and fixed-step schemes,
    /// against a tight reference; writes Markdown, CSV and a log-log plot.
    WorkPrecision {
        /// Output folder (created if missing). `--out docs/work-precision` (the full run)
        /// writes the committed tables, which `tests/docs_current.rs` checks.
        #[arg(long, default_value = "out/work-precision")]
        out: PathBuf,
        /// Scenes to run (repeat the option or separate by commas): hanging, curly,
        /// combing, long. Default: all.
        #[arg(long, value_delimiter = ',')]
        scene: Vec<String>,
        /// A CI-sized run (short time spans, fewer tolerances; about a minute).
        #[arg(long)]
        quick: bool,
        /// Timed repetitions of every run; the wall time reported is their median.
        /// Default 3, or 1 with --quick.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=50))]
        repeats: Option<u32>,
        /// Also the 3-DOF model of every scene (its own reference and an IDA sweep on the
        /// fastest equations that serve it and on the oracle) and the time to simulate 1 s at
        /// equal error, 2-DOF against 3-DOF.
        #[arg(long)]
        three_dof: bool,
    },
    /// Fidelity of the 2-DOF assumption: the 2-DOF and 3-DOF Super-Helix of the same fibre on
    /// scenes where bending about the minor axis matters (centreline difference over time,
    /// run-time ratio, which solver ran each model); writes Markdown, CSV and a plot.
    Fidelity {
        /// Output folder (created if missing). `--out docs/fidelity` writes the committed tables.
        #[arg(long, default_value = "out/fidelity")]
        out: PathBuf,
        /// Scenes to run (repeat or separate by commas): combing-in-plane,
        /// combing-out-of-plane, hanging-stiff-plane, curly. Default: all.
        #[arg(long, value_delimiter = ',')]
        scene: Vec<String>,
        /// A CI-sized run (0.1 s instead of 1 s per scene).
        #[arg(long)]
        quick: bool,
        /// Timed repetitions of every run; the wall time reported is their median.
        /// Default 3, or 1 with --quick.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=50))]
        repeats: Option<u32>,
    },
    /// The stability suite: stiff, singular, extreme and invalid cases, each with what was
    /// checked and its outcome; writes Markdown and CSV.
    Stability {
        /// Output folder (created if missing). `--out docs` writes the committed tables,
        /// which `tests/docs_current.rs` checks.
        #[arg(long, default_value = "out/stability")]
        out: PathBuf,
        /// Cases to run (repeat or separate by commas). Default: all.
        #[arg(long, value_delimiter = ',')]
        case: Vec<String>,
        /// Shorter time spans (for CI).
        #[arg(long)]
        quick: bool,
    },
}

/// Runs a report command, with a progress bar on stderr, and prints where the results went.
/// A stability case that misses its expected outcome is an error (after the files are written).
pub fn run(cmd: ReportCommand) -> Result<(), Box<dyn std::error::Error>> {
    match cmd {
        ReportCommand::WorkPrecision {
            out,
            scene,
            quick,
            repeats,
            three_dof,
        } => {
            let config = work_precision::Config {
                scenes: scene,
                quick,
                repeats: repeats
                    .map(|r| r as usize)
                    .unwrap_or(if quick { 1 } else { 3 }),
                progress: true,
                three_dof,
            };
            let report = work_precision::work_precision(&config)?;
            let files = report.write(&out, &command_line())?;
            for f in files {
                println!("wrote {}", f.display());
            }
            for w in &report.warnings {
                eprintln!("warning: {w}");
            }
        }
        ReportCommand::Fidelity {
            out,
            scene,
            quick,
            repeats,
        } => {
            let config = fidelity::Config {
                scenes: scene,
                quick,
                repeats: repeats
                    .map(|r| r as usize)
                    .unwrap_or(if quick { 1 } else { 3 }),
                progress: true,
            };
            let report = fidelity::fidelity(&config)?;
            for f in report.write(&out, &command_line())? {
                println!("wrote {}", f.display());
            }
        }
        ReportCommand::Stability { out, case, quick } => {
            let config = stability::Config {
                cases: case,
                quick,
                progress: true,
            };
            let report = stability::stability(&config)?;
            let files = report.write(&out, &command_line())?;
            for f in files {
                println!("wrote {}", f.display());
            }
            let failed: Vec<&str> = report
                .cases
                .iter()
                .filter(|c| !c.passed)
                .map(|c| c.name.as_str())
                .collect();
            if failed.is_empty() {
                println!(
                    "stability: all {} cases met their expected outcome",
                    report.cases.len()
                );
            } else {
                // The files are written; the exit status tells a script that a case regressed.
                return Err(format!(
                    "stability: {} of {} cases did not meet their expected outcome: {} (details in {})",
                    failed.len(),
                    report.cases.len(),
                    failed.join(", "),
                    out.display()
                )
                .into());
            }
        }
    }
    Ok(())
}

/// The command line as typed (for the reports' headers).
fn command_line() -> String {
    let args: Vec<String> = std::env::args().collect();
    let mut parts = vec!["hairhandle".to_string()];
    parts.extend(args.into_iter().skip(1));
    parts.join(" ")
}

/// Why a report could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or folder could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An unknown scene name.
    #[error("unknown scene `{0}` (known: {1})")]
    UnknownScene(String, String),
    /// An unknown stability case.
    #[error("unknown stability case `{0}` (known: {1})")]
    UnknownCase(String, String),
    /// A reference solution could not be computed, so no error can be measured.
    #[error("reference for scene {scene} failed: {why}")]
    Reference {
        /// The scene.
        scene: String,
        /// What went wrong.
        why: String,
    },
    /// A solver could not be made for a scene's model.
    #[error("scene {scene}: {source}")]
    Solver {
        /// The scene.
        scene: String,
        /// The cause.
        source: SolverError,
    },
}

/// Writes `text` to `path`, as a [`ReportError::Io`] on failure.
pub(crate) fn write_file(path: &std::path::Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Creates `dir` (and parents).
pub(crate) fn create_dir(dir: &std::path::Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// A progress bar on stderr, or a hidden one.
pub(crate) fn progress_bar(len: u64, visible: bool) -> indicatif::ProgressBar {
    if !visible {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
