//! `hairhandle`: simulate scenes and produce the reports from the command line.

use clap::{Parser, Subcommand};
use hairhandle::dynamics::Energy;
use hairhandle::export;
use hairhandle::integrate::{IntegrateError, Integrator, Tolerances};
use hairhandle::output::{FrameWriter, StrandSummary, Summary};
use hairhandle::report::ReportCommand;
use hairhandle::scene::Scene;
use hairhandle::solver::{solver_for_needs, SolverKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Exit status of a run stopped by Ctrl-C: 128 + SIGINT, as shells report it.
const EXIT_INTERRUPTED: u8 = 130;
/// Default IDA steps per strand per output interval. The shipped scenes take under 20 per
/// 10 ms frame, a strand at 100 g about 110; this budget ends a runaway frame after seconds
/// (10 segments, about 25 us a step) to an hour (200 segments, 40 ms a step) instead of
/// never, and Ctrl-C ends it at once.
const DEFAULT_STEP_BUDGET: u32 = 100_000;
/// How often a run whose stderr is not a terminal prints a progress line.
const PROGRESS_LINE_EVERY: Duration = Duration::from_secs(5);

#[derive(Parser)]
#[command(version, about = "Super-Helix hair strands on SUNDIALS IDA")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate a scene and write centrelines (CSV), energies (CSV) and a summary (JSON).
    ///
    /// Ctrl-C stops the run within one residual evaluation, keeps every complete frame (the
    /// one being computed is dropped) and exits with status 130; a second Ctrl-C quits at
    /// once. Other failures exit with status 1.
    Simulate {
        /// The scene file (TOML, see scenes/).
        scene: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Which equations: the generated solver for the scene, the hand-written recursive
        /// baseline, or the hand-written dual-number oracle.
        #[arg(long, default_value = "generated")]
        solver: SolverKind,
        /// Centreline points written per segment.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=100))]
        points_per_segment: u32,
        /// IDA steps allowed per strand per output interval; spending them stops the run
        /// with an error that names the time reached.
        #[arg(long, default_value_t = DEFAULT_STEP_BUDGET, value_parser = clap::value_parser!(u32).range(1..))]
        step_budget: u32,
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
        Command::Simulate {
            scene,
            out,
            solver,
            points_per_segment,
            step_budget,
        } => simulate(
            &scene,
            &out,
            solver,
            points_per_segment as usize,
            step_budget.into(),
        ),
        Command::Report { report } => hairhandle::report::run(report).map(|()| Ended::Completed),
    };
    match result {
        Ok(Ended::Completed) => ExitCode::SUCCESS,
        Ok(Ended::Interrupted) => ExitCode::from(EXIT_INTERRUPTED),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

type BoxError = Box<dyn std::error::Error>;

/// How a command that did not fail ended.
enum Ended {
    Completed,
    Interrupted,
}

/// Progress of a run: an indicatif bar when stderr is a terminal, otherwise a line on
/// stderr every [`PROGRESS_LINE_EVERY`], so that a long run in a log still shows it moves.
struct Progress {
    bar: ProgressBar,
    tty: bool,
    frames: usize,
    start: Instant,
    last_line: Instant,
}

impl Progress {
    /// For `frames` frames (counting the one at t = 0).
    fn new(frames: usize) -> Self {
        let tty = std::io::stderr().is_terminal();
        let bar = if tty {
            ProgressBar::with_draw_target(Some(frames as u64), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        if let Ok(style) =
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} frames, {msg}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        let now = Instant::now();
        Progress {
            bar,
            tty,
            frames,
            start: now,
            last_line: now,
        }
    }

    /// `done` frames written, the last at simulated time `t` (s).
    fn frame(&mut self, done: usize, t: f64) {
        let rate = t / self.start.elapsed().as_secs_f64().max(1e-9);
        let text = format!("t = {t:.4} s, {rate:.3} simulated s per wall s");
        if self.tty {
            self.bar.set_position(done as u64);
            self.bar.set_message(text);
        } else if self.last_line.elapsed() >= PROGRESS_LINE_EVERY {
            self.last_line = Instant::now();
            eprintln!("progress: {done}/{} frames, {text}", self.frames);
        }
    }
}

/// First Ctrl-C: set `stop`, which makes the strands' next residual fail so that IDA
/// returns. Second: quit at once (frames are written whole, so the CSV files still hold
/// every frame completed; summary.json is not written).
fn install_interrupt(stop: Arc<AtomicBool>, bar: ProgressBar) -> Result<(), ctrlc::Error> {
    ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::SeqCst) {
            bar.suspend(|| eprintln!("second Ctrl-C: quitting now; the CSV files hold every frame completed, there is no summary.json"));
            std::process::exit(EXIT_INTERRUPTED.into());
        }
        bar.suspend(|| eprintln!("Ctrl-C: stopping (Ctrl-C again to quit at once)"));
    })
}

/// One strand's energy and centreline at a frame.
type FrameOfStrand = (Energy, Vec<Vector3<f64>>);

fn simulate(
    scene_path: &Path,
    out: &Path,
    kind: SolverKind,
    per_segment: usize,
    step_budget: i64,
) -> Result<Ended, BoxError> {
    let scene = Scene::load(scene_path)?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let tol = Tolerances {
        rtol: scene.rtol,
        atol: scene.atol,
        analytic_jacobian: true,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let mut runs = Vec::with_capacity(scene.strands.len());
    let mut summaries = Vec::with_capacity(scene.strands.len());
    for (i, (model, q0)) in scene.strands.iter().enumerate() {
        let dynamics = solver_for_needs(model, kind, false)?;
        let name = dynamics.name();
        // A scene with a head: every strand touches the scalp (loads::ScalpContact).
        let scalp = scene.scalp_contact(i)?;
        let mut run = Integrator::with_step_budget(dynamics, scalp, q0, tol, step_budget)?;
        run.set_interrupt(stop.clone());
        summaries.push(StrandSummary::new(
            model.segments(),
            name,
            run.energy().total(),
            &run.ida_stats()?,
        ));
        runs.push(run);
    }
    let mut writer = FrameWriter::create(out)?;
    let frames = scene.frames();
    let mut progress = Progress::new(frames + 1);
    install_interrupt(stop.clone(), progress.bar.clone())
        .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    let start = Instant::now();
    let mut summary = Summary {
        scene: scene_path.display().to_string(),
        t_end: 0.0,
        frames: 0,
        wall_time_s: 0.0,
        outcome: "completed".into(),
        strands: summaries,
    };
    let mut interrupted = false;
    let mut budget_spent = false;
    // A frame is committed (rows written, summary updated) only once every strand reached it.
    let mut frame_energies = Vec::with_capacity(runs.len());
    // The centrelines of the frame being assembled and of the last committed one (exported).
    let mut frame_curves: Vec<Vec<Vector3<f64>>> = Vec::with_capacity(runs.len());
    let mut committed: Vec<Vec<Vector3<f64>>> = Vec::new();
    'frames: for frame in 0..=frames {
        let t = (frame as f64 * scene.output_interval).min(scene.duration);
        frame_energies.clear();
        frame_curves.clear();
        // The strands are independent: integrate them on all cores, then commit in order.
        let stopped = stop.load(Ordering::SeqCst);
        let committed_t = summary.t_end;
        let reached: Vec<Result<FrameOfStrand, IntegrateError>> = runs
            .par_iter_mut()
            .map(|run| {
                if stopped {
                    return Err(IntegrateError::Interrupted {
                        target: t,
                        reached: committed_t,
                    });
                }
                if frame > 0 {
                    run.advance_to(t)?;
                }
                Ok((run.energy(), run.centreline(per_segment)))
            })
            .collect();
        for (i, result) in reached.into_iter().enumerate() {
            match result {
                Ok((e, curve)) => {
                    frame_energies.push(e.total());
                    writer.strand(t, i, &curve, e)?;
                    frame_curves.push(curve);
                }
                Err(IntegrateError::Interrupted { .. }) => {
                    interrupted = true;
                    summary.outcome = format!(
                        "interrupted by Ctrl-C; the last complete frame is at t = {} s",
                        summary.t_end
                    );
                    break 'frames;
                }
                Err(e) => {
                    budget_spent = matches!(e, IntegrateError::StepBudget { .. });
                    summary.outcome = format!("strand {i}: {e}");
                    break 'frames;
                }
            }
        }
        writer.flush()?;
        std::mem::swap(&mut committed, &mut frame_curves);
        for ((s, run), e) in summary.strands.iter_mut().zip(&runs).zip(&frame_energies) {
            s.energy_final = *e;
            s.energy_max_change = s.energy_max_change.max((e - s.energy_initial).abs());
            s.set_stats(&run.ida_stats()?);
        }
        summary.t_end = t;
        summary.frames = frame + 1;
        progress.frame(summary.frames, t);
    }
    progress.bar.finish_and_clear();
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.write(out)?;
    // The last complete frame for DCC tools (a hair fibre is about 70 um thick).
    export::write_atomically(&out.join("final.obj"), &export::obj_text(&committed))?;
    export::write_atomically(
        &out.join("final.usda"),
        &export::usda_text(&committed, 70e-6),
    )?;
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
    if interrupted {
        eprintln!(
            "interrupted: {} of {} frames written, up to t = {} s, in {}",
            summary.frames,
            frames + 1,
            summary.t_end,
            out.display()
        );
        return Ok(Ended::Interrupted);
    }
    if summary.outcome != "completed" {
        let hint = if budget_spent {
            "; --step-budget raises the budget"
        } else {
            ""
        };
        return Err(format!(
            "simulation stopped early ({}); frames so far are in {}{hint}",
            summary.outcome,
            out.display()
        )
        .into());
    }
    Ok(Ended::Completed)
}
