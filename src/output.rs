//! Writing simulation results: centreline CSV, energy CSV and a JSON summary.
//!
//! Rows are kept in memory until the frame is complete and then written in one go, so a run
//! that stops early (an IDA failure, Ctrl-C, even a kill between frames) leaves every frame
//! written so far readable and no partial one; the summary records how the run ended.

use crate::ida::IdaStats;
use nalgebra::Vector3;
use serde::Serialize;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An output file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct OutputError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

/// One CSV file and the rows of the frame being assembled.
struct Csv {
    path: PathBuf,
    file: File,
    frame: Vec<u8>,
}

/// CSV writer for frames of every strand.
pub struct FrameWriter {
    centreline: Csv,
    energy: Csv,
}

fn create(dir: &Path, name: &str, header: &str) -> Result<Csv, OutputError> {
    let path = dir.join(name);
    let mut file = File::create(&path).map_err(|source| OutputError {
        path: path.clone(),
        source,
    })?;
    writeln!(file, "{header}").map_err(|source| OutputError {
        path: path.clone(),
        source,
    })?;
    Ok(Csv {
        path,
        file,
        frame: Vec::new(),
    })
}

impl FrameWriter {
    /// Creates `centrelines.csv` and `energy.csv` in `dir` (which must exist).
    pub fn create(dir: &Path) -> Result<Self, OutputError> {
        Ok(FrameWriter {
            centreline: create(dir, "centrelines.csv", "t_s,strand,point,x_m,y_m,z_m")?,
            energy: create(
                dir,
                "energy.csv",
                "t_s,strand,kinetic_J,elastic_J,gravity_J,total_J",
            )?,
        })
    }

    /// Adds one strand's centreline and energies at time `t` to the current frame.
    pub fn strand(
        &mut self,
        t: f64,
        strand: usize,
        points: &[Vector3<f64>],
        e: crate::dynamics::Energy,
    ) -> Result<(), OutputError> {
        let c = &mut self.centreline;
        for (i, p) in points.iter().enumerate() {
            writeln!(c.frame, "{t},{strand},{i},{:e},{:e},{:e}", p.x, p.y, p.z).map_err(
                |source| OutputError {
                    path: c.path.clone(),
                    source,
                },
            )?;
        }
        let w = &mut self.energy;
        writeln!(
            w.frame,
            "{t},{strand},{:e},{:e},{:e},{:e}",
            e.kinetic,
            e.elastic,
            e.gravity,
            e.total()
        )
        .map_err(|source| OutputError {
            path: w.path.clone(),
            source,
        })
    }

    /// Writes the current frame to both files (called after every frame).
    pub fn flush(&mut self) -> Result<(), OutputError> {
        for csv in [&mut self.centreline, &mut self.energy] {
            csv.file
                .write_all(&csv.frame)
                .map_err(|source| OutputError {
                    path: csv.path.clone(),
                    source,
                })?;
            csv.frame.clear();
        }
        Ok(())
    }
}

/// Per-strand part of the summary.
#[derive(Debug, Serialize)]
pub struct StrandSummary {
    /// Segments.
    pub segments: usize,
    /// Solver name.
    pub solver: String,
    /// Energy at t = 0 (J).
    pub energy_initial: f64,
    /// Energy at the last frame (J).
    pub energy_final: f64,
    /// Largest |E(t) - E(0)| over the frames (J).
    pub energy_max_change: f64,
    /// IDA counters.
    pub steps: i64,
    /// Residual evaluations (including those for difference-quotient Jacobians).
    pub residual_evals: i64,
    /// Jacobian evaluations.
    pub jacobian_evals: i64,
    /// Error-test failures.
    pub error_test_fails: i64,
    /// Nonlinear convergence failures.
    pub convergence_fails: i64,
}

impl StrandSummary {
    /// Fills the counters from IDA's statistics.
    pub fn new(segments: usize, solver: String, e0: f64, stats: &IdaStats) -> Self {
        StrandSummary {
            segments,
            solver,
            energy_initial: e0,
            energy_final: e0,
            energy_max_change: 0.0,
            steps: stats.steps,
            residual_evals: stats.total_residual_evals(),
            jacobian_evals: stats.jacobian_evals,
            error_test_fails: stats.error_test_fails,
            convergence_fails: stats.nonlinear_conv_fails,
        }
    }

    /// Updates the counters.
    pub fn set_stats(&mut self, stats: &IdaStats) {
        self.steps = stats.steps;
        self.residual_evals = stats.total_residual_evals();
        self.jacobian_evals = stats.jacobian_evals;
        self.error_test_fails = stats.error_test_fails;
        self.convergence_fails = stats.nonlinear_conv_fails;
    }
}

/// `summary.json`.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// The scene file.
    pub scene: String,
    /// Time reached (s).
    pub t_end: f64,
    /// Frames written.
    pub frames: usize,
    /// Wall time of the integration (s).
    pub wall_time_s: f64,
    /// How the run ended: "completed" or the error.
    pub outcome: String,
    /// Per strand.
    pub strands: Vec<StrandSummary>,
}

impl Summary {
    /// Writes `summary.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), OutputError> {
        let path = dir.join("summary.json");
        let text = serde_json::to_string_pretty(self).expect("summary is plain data");
        std::fs::write(&path, text).map_err(|source| OutputError { path, source })
    }
}
