//! Error against run time (work-precision): what each unit of run time buys.
//!
//! For every scene ([`super::scenes`]):
//! 1. **References** (hand-written equations, analytic Jacobian): `rtol = atol = 1e-12` at the
//!    scene's quadrature `G = 4`, checked against a tighter run at `rtol = atol = 1e-13` (the
//!    report gives their distance, which bounds the reference's own error); and a `G = 8` run
//!    at `1e-12`, the reference for the quadrature comparison (the quadrature order changes the
//!    discrete model, so the `G = 4` reference cannot judge it).
//! 2. **IDA sweeps** over `rtol = 1e-2 .. 1e-10` with `atol = rtol` (rad/m and rad/(m s)):
//!    generated and hand-written equations, each with the analytic and the difference-quotient
//!    Jacobian, at `G = 4`; and `G = 2, 3, 4, 6` with the hand-written equations (which serve
//!    every `G`).
//! 3. **Fixed-step schemes** at 1 ms and 0.1 ms: symplectic Euler and linearly implicit
//!    Euler (see [`Method`]), on the preferred equations.
//! 4. **The 3-DOF model** of the same strand, with [`Config::three_dof`] (`EI2 = e^2 EI` of its Table 1 fibre,
//!    [`super::fidelity::three_dof`]): its own reference (oracle, `1e-12`, `G = 4`) and an IDA
//!    sweep with the analytic Jacobian on the fastest equations that serve it
//!    ([`fastest_kind`]) and on the oracle, for the time to simulate 1 s at equal error
//!    against the 2-DOF runs of item 2 ([`Report::equal_error_table`]).
//!
//! Each run records its wall time (median of `repeats` runs; set-up and sampling included),
//! IDA's counters, and the distance of its centreline from the reference's (m): largest
//! point distance at the final time, over all samples, and the RMS over all samples and points
//! (4 points per segment plus the tip). Counters are deterministic; wall times are not.

use super::fidelity::{lift_to_three, three_dof};
use super::plot::{self, Curve, Panel};
use super::runner::fastest_kind;
use super::runner::{
    error_norms, integrate, Counters, ErrorNorms, Method, Outcome, OutcomeKind, RunSpec, Trajectory,
};
use super::scenes::{self, Scene, SCENES};
use super::table::{median, ms, raw, sci, Table};
use super::{create_dir, progress_bar, write_file, ReportError};
use crate::solver::preferred_kind;
use crate::solver::{solver_for_needs, SolverError, SolverKind};
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Scene names (empty: all of [`SCENES`]).
    pub scenes: Vec<String>,
    /// Short time spans and fewer tolerances.
    pub quick: bool,
    /// Timed repetitions per run (at least 1).
    pub repeats: usize,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Also the 3-DOF model of every scene (item 4 of the module documentation).
    pub three_dof: bool,
}

/// Reference tolerance (`rtol = atol`).
pub const REFERENCE_RTOL: f64 = 1e-12;
/// Tolerance of the run that checks the reference.
pub const CHECK_RTOL: f64 = 1e-13;
/// Quadrature order of the reference for the quadrature comparison.
pub const HIGH_QUADRATURE: usize = 8;
/// Quadrature orders compared.
pub const QUADRATURES: [usize; 4] = [2, 3, 4, 6];
/// Step budget of each run (IDA steps; references too).
pub const STEP_BUDGET: i64 = 3_000_000;
/// Centreline points per segment used for the errors.
pub const POINTS_PER_SEGMENT: usize = 4;

/// The tolerances swept.
pub fn tolerances(quick: bool) -> Vec<f64> {
    if quick {
        vec![1e-2, 1e-4, 1e-6, 1e-8]
    } else {
        (2..=10).map(|k| 10f64.powi(-k)).collect()
    }
}

/// Fixed steps (s).
pub fn fixed_steps(quick: bool) -> Vec<f64> {
    if quick {
        vec![1e-3]
    } else {
        vec![1e-3, 1e-4]
    }
}

/// Which comparison a row belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Generated vs hand-written, analytic vs difference-quotient Jacobian (`G = 4`).
    Solver,
    /// Quadrature order (against the `G = 8` reference).
    Quadrature,
    /// Fixed-step schemes (against the `G = 4` reference).
    FixedStep,
    /// The 3-DOF model of the same strand (against its own `G = 4` reference).
    ThreeDof,
}

impl Family {
    /// `solver`, `quadrature`, `fixed-step`.
    pub fn label(self) -> &'static str {
        match self {
            Family::Solver => "solver",
            Family::Quadrature => "quadrature",
            Family::FixedStep => "fixed-step",
            Family::ThreeDof => "3-dof",
        }
    }
}

/// One measured run (or one unavailable variant).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Scene name.
    pub scene: String,
    /// Comparison.
    pub family: Family,
    /// `ida`, `symplectic-euler` or `implicit-euler`.
    pub scheme: &'static str,
    /// SolverKind.
    pub equations: SolverKind,
    /// `analytic` or `dq` (IDA only).
    pub jacobian: Option<&'static str>,
    /// Gauss-Legendre points per segment.
    pub quadrature: usize,
    /// IDA's `rtol` (= `atol`).
    pub rtol: Option<f64>,
    /// Fixed step (s).
    pub h: Option<f64>,
    /// Median wall time (s).
    pub wall_median_s: f64,
    /// Shortest wall time (s).
    pub wall_min_s: f64,
    /// Timed repetitions.
    pub repeats: usize,
    /// Counters (of the first repetition; all repetitions agree, see `deterministic`).
    pub counters: Counters,
    /// Whether every repetition gave the same counters.
    pub deterministic: bool,
    /// Distance from the reference (m), if the run finished.
    pub errors: Option<ErrorNorms>,
    /// Which reference.
    pub reference: String,
    /// How the run ended.
    pub outcome: Outcome,
}

impl Row {
    /// A label for plots and tables, e.g. `IDA handwritten analytic G4` (`... G4 3-DOF` for
    /// the 3-DOF model).
    pub fn variant(&self) -> String {
        if self.family == Family::ThreeDof {
            return format!(
                "IDA {} {} G{} 3-DOF",
                self.equations,
                self.jacobian.unwrap_or("?"),
                self.quadrature
            );
        }
        match self.scheme {
            "ida" => format!(
                "IDA {} {} G{}",
                self.equations,
                self.jacobian.unwrap_or("?"),
                self.quadrature
            ),
            s => format!("{s} {} G{}", self.equations, self.quadrature),
        }
    }

    /// [`variant`](Self::variant), marked `(vs G8)` in the quadrature comparison.
    pub fn sweep_label(&self) -> String {
        match self.family {
            Family::Quadrature => format!("{} (vs G8)", self.variant()),
            _ => self.variant(),
        }
    }
}

/// The reference and its check for one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceCheck {
    /// Scene name.
    pub scene: String,
    /// Quadrature of the reference.
    pub quadrature: usize,
    /// Reference tolerance.
    pub rtol: f64,
    /// The check's tolerance (None: no check run).
    pub check_rtol: Option<f64>,
    /// Distance between reference and check (m).
    pub difference: Option<ErrorNorms>,
    /// Reference counters.
    pub counters: Counters,
    /// Reference wall time (s).
    pub wall_s: f64,
    /// Check counters.
    pub check_counters: Option<Counters>,
    /// Whether this is the reference of the 3-DOF model (else of the scene's 2-DOF strand).
    pub three_dof: bool,
}

/// A scene as run.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSummary {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Segments.
    pub segments: usize,
    /// Time span (s).
    pub duration: f64,
    /// Output intervals.
    pub samples: usize,
    /// Strand length (m).
    pub length: f64,
}

/// The whole report.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Quick mode?
    pub quick: bool,
    /// Repetitions.
    pub repeats: usize,
    /// Scenes.
    pub scenes: Vec<SceneSummary>,
    /// References and their checks.
    pub references: Vec<ReferenceCheck>,
    /// Every measured run.
    pub rows: Vec<Row>,
    /// Things the reader should know (unavailable solvers, failed plots, ...).
    pub warnings: Vec<String>,
}

fn spec(scene: &Scene, quadrature: usize, equations: SolverKind) -> RunSpec {
    let mut model = scene.model.clone();
    model.quadrature = quadrature;
    RunSpec {
        q0: scene.q0.clone(),
        v0: vec![0.0; model.dofs()],
        model,
        duration: scene.duration,
        samples: scene.samples,
        contact: scene.contact,
        equations,
        step_budget: STEP_BUDGET,
        per_segment: POINTS_PER_SEGMENT,
    }
}

fn ida(rtol: f64, analytic: bool) -> Method {
    Method::Ida {
        rtol,
        atol: rtol,
        analytic_jacobian: analytic,
    }
}

/// Columns of the fastest-run table that are chosen or written from wall times.
const FASTEST_TIMED: [&str; 3] = [
    "fastest run",
    "fastest IDA handwritten analytic G4",
    "symplectic Euler 1 ms",
];

/// Columns of the equal-error table chosen or computed from wall times.
const EQUAL_ERROR_TIMED: [&str; 4] = [
    "2-DOF fastest",
    "3-DOF fastest",
    "3-DOF / 2-DOF",
    "oracle 3-DOF / 2-DOF",
];

/// Whether a column of this report's tables (Markdown or CSV) holds a wall time or something
/// derived from one (which run was fastest, how often a run was timed). Those cells differ
/// from run to run; every other cell is deterministic (`tests/docs_current.rs` masks exactly
/// these columns when it compares a fresh run with the committed tables).
pub fn is_timing_column(header: &str) -> bool {
    header.contains("(ms")
        || matches!(header, "wall_median_s" | "wall_min_s" | "repeats")
        || FASTEST_TIMED.contains(&header)
        || EQUAL_ERROR_TIMED.contains(&header)
}

/// The error levels (m) of the fastest-run and equal-error tables.
pub const ERROR_LEVELS: [f64; 4] = [1e-3, 1e-5, 1e-7, 1e-9];

/// Runs longer than this (s) are timed once: their timing noise is small anyway.
pub const RETIME_BELOW_S: f64 = 20.0;

/// Runs `repeats` times (only once if the first run does not finish or takes longer than
/// [`RETIME_BELOW_S`]).
pub(crate) fn timed(
    spec: &RunSpec,
    method: Method,
    repeats: usize,
    bar: &indicatif::ProgressBar,
) -> (Trajectory, Vec<f64>, bool) {
    let first = integrate(spec, method);
    bar.inc(1);
    let mut walls = vec![first.wall_s];
    let mut deterministic = true;
    if first.outcome.finished() && first.wall_s < RETIME_BELOW_S {
        for _ in 1..repeats {
            let again = integrate(spec, method);
            bar.inc(1);
            walls.push(again.wall_s);
            deterministic &= again.counters == first.counters;
        }
    } else {
        bar.inc(repeats.saturating_sub(1) as u64);
    }
    (first, walls, deterministic)
}

/// Runs the report.
pub fn work_precision(config: &Config) -> Result<Report, ReportError> {
    let names: Vec<String> = if config.scenes.is_empty() {
        SCENES.iter().map(|s| s.to_string()).collect()
    } else {
        config.scenes.clone()
    };
    let mut list = Vec::new();
    for n in &names {
        list.push(
            scenes::scene(n, config.quick)
                .ok_or_else(|| ReportError::UnknownScene(n.clone(), SCENES.join(", ")))?,
        );
    }
    let repeats = config.repeats.max(1);
    let rtols = tolerances(config.quick);
    let steps = fixed_steps(config.quick);
    // Runs per scene: 3 references + (4 solver variants + 3 extra quadratures) x tolerances
    // + 2 schemes x steps; with the 3-DOF model one more reference and up to 2 solvers.
    let three = usize::from(config.three_dof);
    let per_scene = 3
        + three
        + (4 + 2 * three + QUADRATURES.len() - 1) * rtols.len() * repeats
        + 2 * steps.len() * repeats;
    let bar = progress_bar((per_scene * list.len()) as u64, config.progress);
    let mut report = Report {
        quick: config.quick,
        repeats,
        scenes: Vec::new(),
        references: Vec::new(),
        rows: Vec::new(),
        warnings: Vec::new(),
    };
    for scene in &list {
        run_scene(scene, repeats, &rtols, &steps, &bar, &mut report)?;
        if config.three_dof {
            run_three_dof(scene, repeats, &rtols, &bar, &mut report)?;
        }
    }
    bar.finish_and_clear();
    Ok(report)
}

fn reference(
    scene: &Scene,
    quadrature: usize,
    rtol: f64,
    bar: &indicatif::ProgressBar,
) -> Result<Trajectory, ReportError> {
    bar.set_message(format!(
        "{}: reference G{quadrature} rtol {rtol:e}",
        scene.name
    ));
    let r = integrate(
        &spec(scene, quadrature, SolverKind::Handwritten),
        ida(rtol, true),
    );
    bar.inc(1);
    if r.outcome.finished() {
        Ok(r)
    } else {
        Err(ReportError::Reference {
            scene: scene.name.into(),
            why: format!("G{quadrature} rtol {rtol:e}: {}", r.outcome),
        })
    }
}

fn run_scene(
    scene: &Scene,
    repeats: usize,
    rtols: &[f64],
    steps: &[f64],
    bar: &indicatif::ProgressBar,
    report: &mut Report,
) -> Result<(), ReportError> {
    let contact = scene.contact.is_some();
    report.scenes.push(SceneSummary {
        name: scene.name.into(),
        description: scene.description.clone(),
        segments: scene.model.segments(),
        duration: scene.duration,
        samples: scene.samples,
        length: scene.model.length(),
    });
    let g4 = scene.model.quadrature;
    let reference4 = reference(scene, g4, REFERENCE_RTOL, bar)?;
    let check = reference(scene, g4, CHECK_RTOL, bar)?;
    report.references.push(ReferenceCheck {
        scene: scene.name.into(),
        quadrature: g4,
        rtol: REFERENCE_RTOL,
        check_rtol: Some(CHECK_RTOL),
        difference: error_norms(&check, &reference4),
        counters: reference4.counters,
        wall_s: reference4.wall_s,
        check_counters: Some(check.counters),
        three_dof: false,
    });
    let reference8 = reference(scene, HIGH_QUADRATURE, REFERENCE_RTOL, bar)?;
    report.references.push(ReferenceCheck {
        scene: scene.name.into(),
        quadrature: HIGH_QUADRATURE,
        rtol: REFERENCE_RTOL,
        check_rtol: None,
        difference: None,
        counters: reference8.counters,
        wall_s: reference8.wall_s,
        check_counters: None,
        three_dof: false,
    });
    let ref4_label = format!("G{g4} rtol {REFERENCE_RTOL:e}");
    let ref8_label = format!("G{HIGH_QUADRATURE} rtol {REFERENCE_RTOL:e}");
    let row = |family,
               scheme,
               equations,
               jacobian,
               quadrature,
               rtol,
               h,
               traj: &Trajectory,
               walls: &[f64],
               det,
               reference: &Trajectory,
               label: &str| Row {
        scene: scene.name.into(),
        family,
        scheme,
        equations,
        jacobian,
        quadrature,
        rtol,
        h,
        wall_median_s: median(walls),
        wall_min_s: walls.iter().copied().fold(f64::INFINITY, f64::min),
        repeats: walls.len(),
        counters: traj.counters,
        deterministic: det,
        errors: error_norms(traj, reference),
        reference: label.to_string(),
        outcome: traj.outcome.clone(),
    };
    let unavailable = |family, equations, jacobian, quadrature, e: &SolverError| Row {
        scene: scene.name.into(),
        family,
        scheme: "ida",
        equations,
        jacobian,
        quadrature,
        rtol: None,
        h: None,
        wall_median_s: f64::NAN,
        wall_min_s: f64::NAN,
        repeats: 0,
        counters: Counters::default(),
        deterministic: true,
        errors: None,
        reference: String::new(),
        outcome: Outcome::Rejected {
            kind: OutcomeKind::Unavailable,
            message: e.to_string(),
        },
    };
    // Solver and Jacobian variants at the scene's quadrature.
    for equations in [SolverKind::Generated, SolverKind::Handwritten] {
        let available = solver_for_needs(&scene.model, equations, contact);
        if let Err(e) = &available {
            report.warnings.push(format!(
                "{}: {equations} equations unavailable: {e}",
                scene.name
            ));
        }
        for (jacobian, analytic) in [("analytic", true), ("dq", false)] {
            if let Err(e) = &available {
                report.rows.push(unavailable(
                    Family::Solver,
                    equations,
                    Some(jacobian),
                    g4,
                    e,
                ));
                bar.inc((rtols.len() * repeats) as u64);
                continue;
            }
            for &rtol in rtols {
                bar.set_message(format!(
                    "{}: IDA {equations} {jacobian} rtol {rtol:e}",
                    scene.name
                ));
                let s = spec(scene, g4, equations);
                let (traj, walls, det) = timed(&s, ida(rtol, analytic), repeats, bar);
                report.rows.push(row(
                    Family::Solver,
                    "ida",
                    equations,
                    Some(jacobian),
                    g4,
                    Some(rtol),
                    None,
                    &traj,
                    &walls,
                    det,
                    &reference4,
                    &ref4_label,
                ));
                if equations == SolverKind::Handwritten && analytic {
                    // The same run judged against the high-quadrature reference.
                    report.rows.push(row(
                        Family::Quadrature,
                        "ida",
                        equations,
                        Some(jacobian),
                        g4,
                        Some(rtol),
                        None,
                        &traj,
                        &walls,
                        det,
                        &reference8,
                        &ref8_label,
                    ));
                }
            }
        }
    }
    // Other quadrature orders (hand-written equations serve every order).
    for &g in QUADRATURES.iter().filter(|&&g| g != g4) {
        for &rtol in rtols {
            bar.set_message(format!(
                "{}: IDA handwritten G{g} rtol {rtol:e}",
                scene.name
            ));
            let s = spec(scene, g, SolverKind::Handwritten);
            let (traj, walls, det) = timed(&s, ida(rtol, true), repeats, bar);
            report.rows.push(row(
                Family::Quadrature,
                "ida",
                SolverKind::Handwritten,
                Some("analytic"),
                g,
                Some(rtol),
                None,
                &traj,
                &walls,
                det,
                &reference8,
                &ref8_label,
            ));
        }
    }
    // Fixed-step schemes.
    let equations = preferred_kind(&scene.model, contact);
    for &h in steps {
        for method in [
            Method::SymplecticEuler { h },
            Method::LinearlyImplicitEuler { h },
        ] {
            bar.set_message(format!("{}: {} h {h:e}", scene.name, method.scheme()));
            let s = spec(scene, g4, equations);
            let (traj, walls, det) = timed(&s, method, repeats, bar);
            report.rows.push(row(
                Family::FixedStep,
                method.scheme(),
                equations,
                None,
                g4,
                None,
                traj.fixed_step,
                &traj,
                &walls,
                det,
                &reference4,
                &ref4_label,
            ));
        }
    }
    Ok(())
}

/// The 3-DOF model of `scene`'s strand: its own reference and the IDA sweep of item 4.
fn run_three_dof(
    scene: &Scene,
    repeats: usize,
    rtols: &[f64],
    bar: &indicatif::ProgressBar,
    report: &mut Report,
) -> Result<(), ReportError> {
    let (contact, g4) = (scene.contact.is_some(), scene.model.quadrature);
    // The 3-DOF model of the same strand against its own reference.
    let scene3 = Scene {
        model: three_dof(&scene.model, scene.hair),
        q0: lift_to_three(&scene.q0),
        ..scene.clone()
    };
    let reference3 = reference(&scene3, g4, REFERENCE_RTOL, bar)?;
    report.references.push(ReferenceCheck {
        scene: scene.name.into(),
        quadrature: g4,
        rtol: REFERENCE_RTOL,
        check_rtol: None,
        difference: None,
        counters: reference3.counters,
        wall_s: reference3.wall_s,
        check_counters: None,
        three_dof: true,
    });
    let ref3_label = format!("3-DOF G{g4} rtol {REFERENCE_RTOL:e}");
    let fastest3 = fastest_kind(&scene3.model, contact);
    let kinds3 = if fastest3 == SolverKind::Handwritten {
        vec![fastest3]
    } else {
        vec![fastest3, SolverKind::Handwritten]
    };
    bar.inc(((2 - kinds3.len()) * rtols.len() * repeats) as u64);
    for equations in kinds3 {
        for &rtol in rtols {
            bar.set_message(format!(
                "{}: IDA {equations} 3-DOF rtol {rtol:e}",
                scene.name
            ));
            let s = spec(&scene3, g4, equations);
            let (traj, walls, det) = timed(&s, ida(rtol, true), repeats, bar);
            report.rows.push(Row {
                scene: scene.name.into(),
                family: Family::ThreeDof,
                scheme: "ida",
                equations,
                jacobian: Some("analytic"),
                quadrature: g4,
                rtol: Some(rtol),
                h: None,
                wall_median_s: median(&walls),
                wall_min_s: walls.iter().copied().fold(f64::INFINITY, f64::min),
                repeats: walls.len(),
                counters: traj.counters,
                deterministic: det,
                errors: error_norms(&traj, &reference3),
                reference: ref3_label.clone(),
                outcome: traj.outcome.clone(),
            });
        }
    }
    Ok(())
}

impl Report {
    /// The rows of one scene and family.
    pub fn rows_of(&self, scene: &str, family: Family) -> Vec<&Row> {
        self.rows
            .iter()
            .filter(|r| r.scene == scene && r.family == family)
            .collect()
    }

    /// All rows as a CSV table.
    pub fn csv(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "family",
            "scheme",
            "equations",
            "jacobian",
            "quadrature",
            "rtol",
            "atol",
            "h_s",
            "reference",
            "wall_median_s",
            "wall_min_s",
            "repeats",
            "steps",
            "residual_evals",
            "jacobian_residual_evals",
            "jacobian_evals",
            "linear_setups",
            "error_test_fails",
            "nonlinear_conv_fails",
            "err_final_max_m",
            "err_series_max_m",
            "err_series_rms_m",
            "deterministic",
            "outcome",
        ]);
        for r in &self.rows {
            let c = &r.counters;
            t.push(vec![
                r.scene.clone(),
                r.family.label().into(),
                r.scheme.into(),
                r.equations.to_string(),
                r.jacobian.unwrap_or("").into(),
                r.quadrature.to_string(),
                raw(r.rtol),
                raw(r.rtol),
                raw(r.h),
                r.reference.clone(),
                raw(Some(r.wall_median_s).filter(|x| x.is_finite())),
                raw(Some(r.wall_min_s).filter(|x| x.is_finite())),
                r.repeats.to_string(),
                c.steps.to_string(),
                c.residual_evals.to_string(),
                c.jacobian_residual_evals.to_string(),
                c.jacobian_evals.to_string(),
                c.linear_setups.to_string(),
                c.error_test_fails.to_string(),
                c.nonlinear_conv_fails.to_string(),
                raw(r.errors.map(|e| e.final_max)),
                raw(r.errors.map(|e| e.series_max)),
                raw(r.errors.map(|e| e.series_rms)),
                r.deterministic.to_string(),
                r.outcome.to_string(),
            ]);
        }
        t
    }

    fn reference_table(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "reference",
            "steps",
            "residual evals",
            "wall (ms)",
            "check",
            "check steps",
            "difference final (m)",
            "difference series max (m)",
            "difference series RMS (m)",
        ]);
        for r in &self.references {
            t.push(vec![
                r.scene.clone(),
                format!(
                    "{}G{} rtol {:e}",
                    if r.three_dof { "3-DOF " } else { "" },
                    r.quadrature,
                    r.rtol
                ),
                r.counters.steps.to_string(),
                r.counters.residual_evals.to_string(),
                ms(r.wall_s),
                r.check_rtol
                    .map(|c| format!("rtol {c:e}"))
                    .unwrap_or_else(|| "-".into()),
                r.check_counters
                    .map(|c| c.steps.to_string())
                    .unwrap_or_else(|| "-".into()),
                sci(r.difference.map(|d| d.final_max)),
                sci(r.difference.map(|d| d.series_max)),
                sci(r.difference.map(|d| d.series_rms)),
            ]);
        }
        t
    }

    fn family_table(rows: &[&Row]) -> Table {
        let mut t = Table::new(&[
            "variant",
            "rtol / h",
            "wall (ms)",
            "steps",
            "res evals",
            "DQ res evals",
            "Jac evals",
            "err final (m)",
            "err series max (m)",
            "err series RMS (m)",
            "outcome",
        ]);
        for r in rows {
            let c = &r.counters;
            let setting = match (r.rtol, r.h) {
                (Some(x), _) => format!("{x:.0e}"),
                (None, Some(h)) => format!("h = {h:.0e} s"),
                _ => "-".into(),
            };
            let outcome = match &r.outcome {
                Outcome::Finished => "finished".to_string(),
                o => o.to_string(),
            };
            t.push(vec![
                r.variant(),
                setting,
                if r.wall_median_s.is_finite() {
                    ms(r.wall_median_s)
                } else {
                    "-".into()
                },
                c.steps.to_string(),
                c.residual_evals.to_string(),
                c.jacobian_residual_evals.to_string(),
                c.jacobian_evals.to_string(),
                sci(r.errors.map(|e| e.final_max)),
                sci(r.errors.map(|e| e.series_max)),
                sci(r.errors.map(|e| e.series_rms)),
                outcome,
            ]);
        }
        t
    }

    /// The IDA sweeps of `scene` as two matrices, one row per variant and one column per
    /// tolerance: the time-series error (m; the outcome where there is none), and the median
    /// wall time (ms).
    pub fn sweep_tables(&self, scene: &str) -> (Table, Table) {
        let rows: Vec<&Row> = self
            .rows
            .iter()
            .filter(|r| r.scene == scene && r.scheme == "ida" && r.rtol.is_some())
            .collect();
        let (mut variants, mut rtols): (Vec<String>, Vec<f64>) = (Vec::new(), Vec::new());
        for r in &rows {
            let v = r.sweep_label();
            if !variants.contains(&v) {
                variants.push(v);
            }
            let x = r.rtol.unwrap_or(f64::NAN);
            if !rtols.contains(&x) {
                rtols.push(x);
            }
        }
        let header = |unit: &str| {
            let mut h = vec!["variant".to_string()];
            h.extend(rtols.iter().map(|x| format!("{x:.0e}{unit}")));
            h
        };
        let (mut errors, mut walls) = (Table::default(), Table::default());
        errors.header = header("");
        walls.header = header(" (ms)");
        for v in &variants {
            let (mut e, mut w) = (vec![v.clone()], vec![v.clone()]);
            for &x in &rtols {
                let r = rows
                    .iter()
                    .find(|r| r.rtol == Some(x) && r.sweep_label() == *v);
                e.push(match r {
                    Some(r) => match r.errors {
                        Some(err) => sci(Some(err.series_max)),
                        None => r.outcome.label().into(),
                    },
                    None => "-".into(),
                });
                w.push(match r {
                    Some(r) if r.wall_median_s.is_finite() => ms(r.wall_median_s),
                    _ => "-".into(),
                });
            }
            errors.push(e);
            walls.push(w);
        }
        (errors, walls)
    }

    /// For each scene and error level, the fastest run whose time-series error is below it.
    pub fn fastest_table(&self) -> Table {
        let [fastest, handwritten, symplectic] = FASTEST_TIMED;
        let mut t = Table::new(&[
            "scene",
            "series error <= (m)",
            fastest,
            "wall (ms)",
            handwritten,
            symplectic,
        ]);
        for s in &self.scenes {
            for level in ERROR_LEVELS {
                let ok = |r: &&Row| {
                    r.errors.is_some_and(|e| e.series_max <= level)
                        && !matches!(r.family, Family::Quadrature | Family::ThreeDof)
                };
                let rows: Vec<&Row> = self
                    .rows
                    .iter()
                    .filter(|r| r.scene == s.name)
                    .filter(ok)
                    .collect();
                let best = rows
                    .iter()
                    .min_by(|a, b| a.wall_median_s.total_cmp(&b.wall_median_s));
                let hw = rows
                    .iter()
                    .filter(|r| {
                        r.scheme == "ida"
                            && r.equations == SolverKind::Handwritten
                            && r.jacobian == Some("analytic")
                    })
                    .min_by(|a, b| a.wall_median_s.total_cmp(&b.wall_median_s));
                let se = self.rows.iter().find(|r| {
                    r.scene == s.name
                        && r.scheme == "symplectic-euler"
                        && r.h.is_some_and(|h| (h - 1e-3).abs() < 1e-12)
                });
                let se_text = match se {
                    Some(r) => match r.errors {
                        Some(e) => {
                            format!("error {:.2e} m in {} ms", e.series_max, ms(r.wall_median_s))
                        }
                        None => r.outcome.label().into(),
                    },
                    None => "-".into(),
                };
                t.push(vec![
                    s.name.clone(),
                    format!("{level:.0e}"),
                    best.map(|r| {
                        format!(
                            "{} {}",
                            r.variant(),
                            r.rtol
                                .map(|x| format!("rtol {x:.0e}"))
                                .or(r.h.map(|h| format!("h {h:.0e} s")))
                                .unwrap_or_default()
                        )
                    })
                    .unwrap_or_else(|| "none".into()),
                    best.map(|r| ms(r.wall_median_s))
                        .unwrap_or_else(|| "-".into()),
                    hw.map(|r| {
                        format!(
                            "rtol {:.0e}: {} ms",
                            r.rtol.unwrap_or(f64::NAN),
                            ms(r.wall_median_s)
                        )
                    })
                    .unwrap_or_else(|| "-".into()),
                    se_text,
                ]);
            }
        }
        t
    }

    /// For each scene and error level, the wall time per simulated second of the fastest 2-DOF
    /// IDA run (`G = 4`, any equations and Jacobian) and of the fastest 3-DOF run whose
    /// time-series error against its own model's reference is at most the level; then the same
    /// on the oracle with the analytic Jacobian for both models (like with like).
    pub fn equal_error_table(&self) -> Table {
        let [f2, f3, ratio, oracle_ratio] = EQUAL_ERROR_TIMED;
        let mut t = Table::new(&[
            "scene",
            "series error <= (m)",
            f2,
            "2-DOF (ms per s)",
            f3,
            "3-DOF (ms per s)",
            ratio,
            "oracle 2-DOF (ms per s)",
            "oracle 3-DOF (ms per s)",
            oracle_ratio,
        ]);
        for s in &self.scenes {
            for level in ERROR_LEVELS {
                let best = |family: Family, oracle: bool| {
                    self.rows
                        .iter()
                        .filter(|r| {
                            r.scene == s.name
                                && r.family == family
                                && r.errors.is_some_and(|e| e.series_max <= level)
                                && (!oracle
                                    || (r.equations == SolverKind::Handwritten
                                        && r.jacobian == Some("analytic")))
                        })
                        .min_by(|a, b| a.wall_median_s.total_cmp(&b.wall_median_s))
                };
                let (two, three) = (best(Family::Solver, false), best(Family::ThreeDof, false));
                let (oracle2, oracle3) = (best(Family::Solver, true), best(Family::ThreeDof, true));
                let label = |r: Option<&Row>| match r {
                    Some(r) => format!("{} rtol {:.0e}", r.variant(), r.rtol.unwrap_or(f64::NAN)),
                    None => "none".into(),
                };
                let per_second = |r: Option<&Row>| match r {
                    Some(r) => ms(r.wall_median_s / s.duration),
                    None => "-".into(),
                };
                let quotient = |a: Option<&Row>, b: Option<&Row>| match (a, b) {
                    (Some(a), Some(b)) => format!("{:.1}", b.wall_median_s / a.wall_median_s),
                    _ => "-".into(),
                };
                t.push(vec![
                    s.name.clone(),
                    format!("{level:.0e}"),
                    label(two),
                    per_second(two),
                    label(three),
                    per_second(three),
                    quotient(two, three),
                    per_second(oracle2),
                    per_second(oracle3),
                    quotient(oracle2, oracle3),
                ]);
            }
        }
        t
    }

    /// The section of [`Report::equal_error_table`], with what it measures.
    fn equal_error_section(&self) -> String {
        let mut md = String::from(
            "\n## Time to simulate 1 s at equal error: 2-DOF against 3-DOF\n\n\
               The 3-DOF model of the same strand (`EI2 = e^2 EI`), each model against its own reference \
               (G4, rtol 1e-12, oracle). Wall time per simulated second (`long` runs 0.2 s: its times are \
               scaled by 5) of the fastest IDA run at G4 whose time-series error is at most the level, and \
               the same on the dual-number oracle with the analytic Jacobian for both models.\n\n",
        );
        md += &self.equal_error_table().markdown();
        md
    }

    /// The Markdown report.
    pub fn markdown(&self, command: &str) -> String {
        let mut md = String::from("# Work-precision report\n\n");
        md += &format!(
            "Produced by `{command}`{}.\n\n",
            if self.quick { " (quick mode)" } else { "" }
        );
        md += &format!(
            "Wall times are the median of {} run(s) on this machine (set-up and output sampling included); \
             counters are deterministic. Errors are distances (m) between the run's centreline and the \
             reference's, at {} points per segment plus the tip: largest at the final time, largest over all \
             samples, and RMS over all samples and points. IDA runs use `atol = rtol` (rad/m and rad/(m s)).\n\n",
            self.repeats, POINTS_PER_SEGMENT
        );
        for w in &self.warnings {
            md += &format!("> Note: {w}\n\n");
        }
        md += "## Scenes\n\n";
        for s in &self.scenes {
            md += &format!(
                "- **{}**: {} (t = 0 .. {} s, {} samples)\n",
                s.name,
                s.description,
                s.duration,
                s.samples + 1
            );
        }
        md += "\n## References\n\nHand-written equations, analytic Jacobian. The check run is tighter; \
               their difference bounds the reference's own error.\n\n";
        md += &self.reference_table().markdown();
        md += "\n## Fastest run per error level\n\n";
        md += &self.fastest_table().markdown();
        if self.rows.iter().any(|r| r.family == Family::ThreeDof) {
            md += &self.equal_error_section();
        }
        for s in &self.scenes {
            md += &format!("\n## Scene `{}`\n", s.name);
            let (errors, walls) = self.sweep_tables(&s.name);
            if !errors.rows.is_empty() {
                md += "\n### IDA: time-series error (m) by rtol (= atol)\n\n";
                md += &errors.markdown();
                md += "\n### IDA: median wall time (ms) by rtol (= atol)\n\n";
                md += &walls.markdown();
            }
            for (family, title) in [
                (Family::Solver, "IDA: generated vs hand-written, analytic vs difference-quotient Jacobian (against the G4 reference)"),
                (Family::Quadrature, "IDA: quadrature order (against the G8 reference)"),
                (Family::FixedStep, "Fixed-step schemes (against the G4 reference)"),
                (Family::ThreeDof, "IDA: the 3-DOF model of the same strand (against its own G4 reference)"),
            ] {
                let rows = self.rows_of(&s.name, family);
                if !rows.is_empty() {
                    md += &format!("\n### {title}\n\n");
                    md += &Self::family_table(&rows).markdown();
                }
            }
        }
        md
    }

    /// One panel per scene: series error against median wall time.
    pub fn panels(&self) -> Vec<Panel> {
        let mut panels = Vec::new();
        for s in &self.scenes {
            let mut curves: Vec<Curve> = Vec::new();
            for r in self.rows.iter().filter(|r| r.scene == s.name) {
                if let Outcome::BlewUp { t, .. } = r.outcome {
                    // Nothing to plot: say so in the legend.
                    let h = r.h.map(|h| format!(" h {h:.0e} s")).unwrap_or_default();
                    curves.push(Curve {
                        label: format!("{}{h}: blew up at t = {t:.1e} s", r.variant()),
                        points: Vec::new(),
                        markers_only: true,
                    });
                    continue;
                }
                let Some(e) = r.errors else { continue };
                if !(r.wall_median_s > 0.0 && e.series_max > 0.0) {
                    continue;
                }
                // Quadrature rows at G4 repeat the solver rows: plot only G != 4 there.
                if r.family == Family::Quadrature && r.quadrature == 4 {
                    continue;
                }
                let label = match r.h {
                    Some(h) => format!("{} h {h:.0e} s", r.variant()),
                    None => r.sweep_label(),
                };
                let point = (r.wall_median_s, e.series_max);
                match curves.iter_mut().find(|c| c.label == label) {
                    Some(c) => c.points.push(point),
                    None => curves.push(Curve {
                        label,
                        points: vec![point],
                        markers_only: r.scheme != "ida",
                    }),
                }
            }
            panels.push(Panel {
                title: format!("{} (N = {}, {} s)", s.name, s.segments, s.duration),
                curves,
            });
        }
        panels
    }

    /// Writes `work_precision.md`, `work_precision.csv`, `work_precision.png` and
    /// `work_precision.svg` into `dir`; returns the files written. A plot that cannot be drawn
    /// (a plotters failure; the labels need no system font) is a warning in the Markdown, not
    /// an error.
    pub fn write(&self, dir: &Path, command: &str) -> Result<Vec<PathBuf>, ReportError> {
        create_dir(dir)?;
        let mut files = Vec::new();
        let csv = dir.join("work_precision.csv");
        write_file(&csv, &self.csv().csv())?;
        files.push(csv);
        let plots = plot::write(
            dir,
            "work_precision",
            &self.panels(),
            "time-series error (m)",
            "wall time (s)",
        )?;
        files.extend(plots.files);
        let (image, notes) = (plots.image, plots.notes);
        let mut md = self.markdown(command);
        md += &format!(
            "\n## Plot\n\n![error against wall time]({image})\n\n(also `work_precision.svg`)\n"
        );
        for n in notes {
            md += &format!("\n> Note: {n}\n");
        }
        let mdp = dir.join("work_precision.md");
        write_file(&mdp, &md)?;
        files.push(mdp);
        Ok(files)
    }
}
