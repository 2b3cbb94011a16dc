//! `hairhandle`: simulate scenes and produce the reports from the command line.

use clap::{Parser, Subcommand};
use hairhandle::output::{FrameWriter, StrandSummary, Summary};
use hairhandle::report::ReportCommand;
use hairhandle::scene::Scene;
use hairhandle::simulation::{StrandRun, Tolerances};
use hairhandle::solver::{solver_for_needs, SolverKind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(version, about = "Super-Helix hair strands on SUNDIALS IDA")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate a scene and write centrelines (CSV), energies (CSV) and a summary (JSON).
    Simulate {
        /// The scene file (TOML, see scenes/).
        scene: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Which equations: the generated solver for the scene, or the hand-written one.
        #[arg(long, default_value = "generated")]
        solver: SolverKind,
        /// Centreline points written per segment.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=100))]
        points_per_segment: u32,
    },
    /// Reports: error against run time, and the stability suite.
    Report {
        #[command(subcommand)]
        report: ReportCommand,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate { scene, out, solver, points_per_segment } => {
            simulate(&scene, &out, solver, points_per_segment as usize)
        }
        Command::Report { report } => hairhandle::report::run(report),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

type BoxError = Box<dyn std::error::Error>;

fn simulate(scene_path: &Path, out: &Path, kind: SolverKind, per_segment: usize) -> Result<(), BoxError> {
    let scene = Scene::load(scene_path)?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let tol = Tolerances { rtol: scene.rtol, atol: scene.atol, analytic_jacobian: true };
    let mut runs = Vec::with_capacity(scene.strands.len());
    let mut summaries = Vec::with_capacity(scene.strands.len());
    for (model, q0) in &scene.strands {
        let dynamics = solver_for_needs(model, kind, false)?;
        let name = dynamics.name();
        let run = StrandRun::new(dynamics, q0, tol)?;
        summaries.push(StrandSummary::new(model.segments(), name, run.energy().total(), &run.stats()));
        runs.push(run);
    }
    let mut writer = FrameWriter::create(out)?;
    let frames = (scene.duration / scene.output_interval).round() as usize;
    let start = Instant::now();
    let mut summary = Summary {
        scene: scene_path.display().to_string(),
        t_end: 0.0,
        frames: 0,
        wall_time_s: 0.0,
        outcome: "completed".into(),
        strands: summaries,
    };
    'frames: for frame in 0..=frames {
        let t = (frame as f64 * scene.output_interval).min(scene.duration);
        for (i, run) in runs.iter_mut().enumerate() {
            if frame > 0 {
                if let Err(e) = run.advance(t) {
                    summary.outcome = format!("strand {i}: {e}");
                    break 'frames;
                }
            }
            let e = run.energy();
            let s = &mut summary.strands[i];
            s.energy_final = e.total();
            s.energy_max_change = s.energy_max_change.max((e.total() - s.energy_initial).abs());
            s.set_stats(&run.stats());
            writer.strand(t, i, &run.centreline(per_segment), e)?;
        }
        writer.flush()?;
        summary.t_end = t;
        summary.frames = frame + 1;
    }
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.write(out)?;
    println!(
        "{}: {} strands, {} frames to t = {} s in {:.3} s wall; {} -> {}",
        scene_path.display(),
        runs.len(),
        summary.frames,
        summary.t_end,
        summary.wall_time_s,
        summary.outcome,
        out.display()
    );
    if summary.outcome != "completed" {
        return Err(format!("simulation stopped early ({}); frames so far are in {}", summary.outcome, out.display()).into());
    }
    Ok(())
}
