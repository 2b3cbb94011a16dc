//! Fidelity of the 2-DOF assumption: the paper's Super-Helix (twist and bend about the major
//! axis) against the 3-DOF one (twist and both bends, `EI2 = e^2 EI`) of the same Table 1
//! fibre, on scenes where the assumption matters, and what the third coordinate costs.
//!
//! For every scene both models start from the same centreline (the 3-DOF model's `k2` is 0 at
//! rest and at the start) and are integrated by IDA at `rtol = atol = ` [`RTOL`] on the
//! fastest equations available for each ([`fastest_kind`]), and again on the dual-number
//! oracle for a run-time ratio of like with like. The **difference** at each sample is the
//! largest distance between the two centrelines, `max_s |r2(s, t) - r3(s, t)|` (m), at
//! [`POINTS_PER_SEGMENT`] points per segment plus the tip; the **numerical floor** of each
//! model is the same distance between its run and a run at [`CHECK_RTOL`], which bounds how
//! much of the difference is integration error. The control scene `combing-in-plane` stays in
//! the bending plane with rest curvature about the major axis only: there the 3-DOF model's
//! `k2` is never excited and the two models must agree to the floor.
//!
//! Units: SI (m, s, N); wall times in s (median of the repetitions, set-up and sampling
//! included).

use super::plot::{self, Curve, Panel};
use super::runner::{
    error_norms, fastest_kind, ContactScript, Counters, Method, Outcome, RunSpec, Trajectory,
};
use super::scenes::{tilted_frame, tilted_strand};
use super::table::{median, ms, raw, sci, Table};
use super::work_precision::timed;
use super::{create_dir, progress_bar, write_file, ReportError};
use crate::model::{Bending, HairType, StrandModel};
use crate::scene::{rest_curvature, RestShape};
use crate::solver::SolverKind;
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Scene names (empty: all of [`SCENES`]).
    pub scenes: Vec<String>,
    /// Short time spans (for CI).
    pub quick: bool,
    /// Timed repetitions per run (at least 1).
    pub repeats: usize,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// The scene names, in report order (the control first).
pub const SCENES: [&str; 4] = [
    "combing-in-plane",
    "combing-out-of-plane",
    "hanging-stiff-plane",
    "curly",
];
/// IDA's tolerance of the compared runs (`rtol = atol`; rad/m and rad/(m s)): the library's
/// default, where the 2-DOF centreline error is 1e-9 to 4e-8 m (`docs/work-precision.md`).
pub const RTOL: f64 = 1e-6;
/// Tolerance of the runs that measure the numerical floor: 10 times tighter, so their
/// distance estimates the error at [`RTOL`] to about 10 %.
pub const CHECK_RTOL: f64 = 1e-7;
/// Step budget of every run (IDA steps).
pub const STEP_BUDGET: i64 = 3_000_000;
/// Centreline points per segment (plus the tip) at which the models are compared.
pub const POINTS_PER_SEGMENT: usize = 4;

/// One scene: the same strand in both models, its start, time span and scripted contact.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short name (`--scene`).
    pub name: &'static str,
    /// One line for the report.
    pub description: String,
    /// The 2-DOF strand.
    pub two: StrandModel,
    /// The 3-DOF strand of the same fibre ([`three_dof`]).
    pub three: StrandModel,
    /// Start in the rest shape (else straight); rates start at 0.
    pub from_rest: bool,
    /// End time (s).
    pub duration: f64,
    /// Output intervals.
    pub samples: usize,
    /// Scripted contact force.
    pub contact: Option<ContactScript>,
}

/// The 3-DOF model of `model`'s fibre of type `hair`: `EI2 = e^2 EI` with the type's
/// ellipticity (its Table 1 section), rest `k2 = 0`.
pub fn three_dof(model: &StrandModel, hair: HairType) -> StrandModel {
    let e = hair.row().ellipticity;
    model.clone().with_bending(Bending::elliptic(model.ei, e))
}

/// The 3-DOF state of a 2-DOF one: `(k0, k1)` of every segment followed by `k2 = 0`.
pub fn lift_to_three(q: &[f64]) -> Vec<f64> {
    q.chunks(2).flat_map(|c| [c[0], c[1], 0.0]).collect()
}

impl Scene {
    /// The initial curvatures of `model` (its rest shape or straight).
    pub fn q0(&self, model: &StrandModel) -> Vec<f64> {
        if self.from_rest {
            model.rest.clone()
        } else {
            vec![0.0; model.dofs()]
        }
    }

    /// The run of `model` on `equations`.
    pub fn spec(&self, model: &StrandModel, equations: SolverKind) -> RunSpec {
        RunSpec {
            model: model.clone(),
            q0: self.q0(model),
            v0: vec![0.0; model.dofs()],
            duration: self.duration,
            samples: self.samples,
            contact: self.contact,
            equations,
            step_budget: STEP_BUDGET,
            per_segment: POINTS_PER_SEGMENT,
        }
    }
}

/// The comb stroke of the work-precision scene `combing` with the peak force `force` (N).
fn stroke(duration: f64, force: Vector3<f64>) -> ContactScript {
    ContactScript::Stroke {
        s0: 0.01,
        s1: 0.1,
        duration,
        force,
    }
}

/// The scene called `name`; `quick` shortens the time span to 0.1 s and the strands to
/// N = 5 segments (for CI: the 3-DOF oracle's Jacobian costs O(N^2)).
pub fn scene(name: &str, quick: bool) -> Option<Scene> {
    let duration = if quick { 0.1 } else { 1.0 };
    let samples = if quick { 20 } else { 100 };
    let n = if quick { 5 } else { 10 };
    let make = |name, description: String, two: StrandModel, hair, from_rest, contact| Scene {
        name,
        description,
        three: three_dof(&two, hair),
        two,
        from_rest,
        duration,
        samples,
        contact,
    };
    // The tilted strand: root 17 deg from the downward vertical towards +x, major axis n1 = y,
    // so its soft bending plane is the vertical plane y = 0, the plane of gravity.
    let combing = |force: Vector3<f64>, across: &str| {
        format!(
            "H1, L = 0.1 m, N = {n}, root tilted 17 deg in the plane y = 0, major axis n1 = y (bending plane y = 0): \
             released straight, it swings in its bending plane while a contact moves from s = 0.01 to 0.1 m over \
             {duration} s with a force of up to {:.0} uN along {across}, sin^2 in time",
            force.norm() * 1e6
        )
    };
    Some(match name {
        "combing-in-plane" => {
            let f = Vector3::new(1e-5, 0.0, 0.0);
            make(
                "combing-in-plane",
                combing(
                    f,
                    "+x (in the bending plane: the control, k2 is never excited)",
                ),
                tilted_strand(n),
                HairType::H1,
                false,
                Some(stroke(duration, f)),
            )
        }
        "combing-out-of-plane" => {
            let f = Vector3::new(0.0, 1e-5, 0.0);
            make(
                "combing-out-of-plane",
                combing(f, "+y (across the bending plane, along n1)"),
                tilted_strand(n),
                HairType::H1,
                false,
                Some(stroke(duration, f)),
            )
        }
        "hanging-stiff-plane" => {
            let mut two = tilted_strand(n);
            two.root_frame = stiff_plane_frame(17.0);
            make(
                "hanging-stiff-plane",
                format!(
                    "H1, L = 0.1 m, N = {n}, root tilted 17 deg in the plane y = 0 with the major axis n1 in that \
                     plane (n2 = -y), released straight: gravity loads only the stiff bend k2"
                ),
                two,
                HairType::H1,
                false,
                None,
            )
        }
        "curly" => {
            // The work-precision scene's strand (its time span and samples are this report's).
            let mut two = StrandModel::uniform(HairType::GC3, 0.1, n);
            two.rest = rest_curvature(RestShape::Curly, n, Some(40.0), Some(200.0));
            two.gamma = 2e-11;
            make(
                "curly",
                format!(
                    "GC3, L = 0.1 m, N = {n}, rest twist 40 and bend 200 rad/m about the major axis (helix radius \
                     4.8 mm), released in its rest shape from a vertical root: bounces under gravity"
                ),
                two,
                HairType::GC3,
                true,
                None,
            )
        }
        _ => return None,
    })
}

/// Root frame `degrees` from the downward vertical towards `+x` with the major axis `n1` in
/// the tilt plane `y = 0` (perpendicular to `n0`), so that `n2 = n0 x n1 = -y`: the plane of
/// gravity is the plane of the stiff bend.
pub fn stiff_plane_frame(degrees: f64) -> Matrix3<f64> {
    let n0 = tilted_frame(degrees).column(0).into_owned();
    let a = degrees.to_radians();
    let n1 = Vector3::new(a.cos(), 0.0, a.sin());
    Matrix3::from_columns(&[n0, n1, n0.cross(&n1)])
}

/// One timed run of one model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelRun {
    /// `super-helix-2` or `super-helix-3`.
    pub model: &'static str,
    /// Which kind of equations.
    pub kind: SolverKind,
    /// The equations' own name ([`crate::dynamics::StrandDynamics::name`]).
    pub solver: String,
    /// Median wall time (s).
    pub wall_median_s: f64,
    /// Timed repetitions.
    pub repeats: usize,
    /// IDA's counters.
    pub counters: Counters,
    /// How the run ended.
    pub outcome: Outcome,
}

impl ModelRun {
    fn of(model: &StrandModel, kind: SolverKind, traj: &Trajectory, walls: &[f64]) -> Self {
        ModelRun {
            model: model.bending.name(),
            kind,
            solver: traj.solver.clone(),
            wall_median_s: median(walls),
            repeats: walls.len(),
            counters: traj.counters,
            outcome: traj.outcome.clone(),
        }
    }
}

/// Both models of one scene compared.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Scene name.
    pub scene: String,
    /// Its description.
    pub description: String,
    /// Strand length `L` (m).
    pub length: f64,
    /// Time span (s).
    pub duration: f64,
    /// `EI2 / EI` of the 3-DOF model.
    pub stiffness_ratio: f64,
    /// Sample times (s).
    pub times: Vec<f64>,
    /// `max_s |r2(s, t) - r3(s, t)|` (m) at each sample, fastest runs (None: a run failed).
    pub difference: Option<Vec<f64>>,
    /// The same distance between each model's run and its run at [`CHECK_RTOL`] (m), per
    /// sample: the numerical floor, `[2-DOF, 3-DOF]`.
    pub floors: [Option<Vec<f64>>; 2],
    /// Largest tip displacement from the start (m), `[2-DOF, 3-DOF]`.
    pub tip_motion: [Option<f64>; 2],
    /// Largest `|k2|` (rad/m) of the 3-DOF run over its samples: the bend the 2-DOF model
    /// leaves out (0 to rounding where the third curvature is never excited).
    pub max_k2: Option<f64>,
    /// The fastest run of each model, `[2-DOF, 3-DOF]`.
    pub fastest: [ModelRun; 2],
    /// The oracle's run of each model (the fastest one again when that is the oracle).
    pub oracle: [ModelRun; 2],
}

fn series_max(v: &Option<Vec<f64>>) -> Option<f64> {
    v.as_ref().map(|v| v.iter().copied().fold(0.0, f64::max))
}

impl Comparison {
    /// Largest difference over the run (m).
    pub fn max_difference(&self) -> Option<f64> {
        series_max(&self.difference)
    }

    /// Time of the largest difference (s).
    pub fn time_of_max(&self) -> Option<f64> {
        let d = self.difference.as_ref()?;
        let k = (0..d.len()).max_by(|&a, &b| d[a].total_cmp(&d[b]))?;
        Some(self.times[k])
    }

    /// Difference at the last sample (m).
    pub fn final_difference(&self) -> Option<f64> {
        self.difference.as_ref()?.last().copied()
    }

    /// The larger of the two models' numerical floors over the run (m).
    pub fn floor(&self) -> Option<f64> {
        let [a, b] = [series_max(&self.floors[0]), series_max(&self.floors[1])];
        Some(a?.max(b?))
    }

    /// Wall time of the 3-DOF run over the 2-DOF one: fastest equations, and oracle on both.
    pub fn time_ratios(&self) -> (f64, f64) {
        let r = |runs: &[ModelRun; 2]| runs[1].wall_median_s / runs[0].wall_median_s;
        (r(&self.fastest), r(&self.oracle))
    }
}

/// `max_s |a(s) - b(s)|` at each sample of two finished runs on the same samples.
pub fn pointwise_max(a: &Trajectory, b: &Trajectory) -> Option<Vec<f64>> {
    // error_norms checks the outcomes, the sample times and the point counts.
    error_norms(a, b)?;
    Some(
        a.points
            .iter()
            .zip(&b.points)
            .map(|(p, q)| {
                p.iter()
                    .zip(q)
                    .map(|(x, y)| (x - y).norm())
                    .fold(0.0, f64::max)
            })
            .collect(),
    )
}

/// Largest distance of the tip from where it started (m), if the run finished.
fn tip_motion(t: &Trajectory) -> Option<f64> {
    let start = t.points.first()?.last()?;
    t.outcome.finished().then(|| {
        t.points
            .iter()
            .filter_map(|p| p.last())
            .map(|p| (p - start).norm())
            .fold(0.0, f64::max)
    })
}

/// Largest `|k2|` (rad/m) over the samples of a finished 3-DOF run.
fn max_third_curvature(model: &StrandModel, t: &Trajectory) -> Option<f64> {
    let per = model.coords_per_segment();
    (per == 3 && t.outcome.finished()).then(|| {
        t.states
            .iter()
            .flat_map(|y| y[..model.dofs()].iter().skip(2).step_by(3))
            .fold(0.0f64, |m, k| m.max(k.abs()))
    })
}

fn ida(rtol: f64) -> Method {
    Method::Ida {
        rtol,
        atol: rtol,
        analytic_jacobian: true,
    }
}

/// Runs of one scene: per model its fastest run (timed), the oracle's (timed, unless it is
/// the fastest) and a check at [`CHECK_RTOL`].
pub const RUNS_PER_MODEL: usize = 3;

/// Compares the two models of `scene` (see the module documentation).
pub fn compare(scene: &Scene, repeats: usize, bar: &indicatif::ProgressBar) -> Comparison {
    let contact = scene.contact.is_some();
    let mut fastest = Vec::new();
    let mut oracle = Vec::new();
    let mut floors = Vec::new();
    let mut trajectories = Vec::new();
    for model in [&scene.two, &scene.three] {
        let name = model.bending.name();
        let kind = fastest_kind(model, contact);
        bar.set_message(format!("{}: {name} {kind}", scene.name));
        let (traj, walls, _) = timed(&scene.spec(model, kind), ida(RTOL), repeats, bar);
        let run = ModelRun::of(model, kind, &traj, &walls);
        if kind == SolverKind::Handwritten {
            oracle.push(run.clone());
            bar.inc(repeats as u64);
        } else {
            bar.set_message(format!("{}: {name} oracle", scene.name));
            let spec = scene.spec(model, SolverKind::Handwritten);
            let (o, walls, _) = timed(&spec, ida(RTOL), repeats, bar);
            oracle.push(ModelRun::of(model, SolverKind::Handwritten, &o, &walls));
        }
        bar.set_message(format!("{}: {name} check", scene.name));
        let check = super::runner::integrate(&scene.spec(model, kind), ida(CHECK_RTOL));
        bar.inc(1);
        floors.push(pointwise_max(&traj, &check));
        fastest.push(run);
        trajectories.push(traj);
    }
    let [two, three] = [&trajectories[0], &trajectories[1]];
    let ratio = match scene.three.bending {
        Bending::Both { ei2 } => ei2 / scene.three.ei,
        Bending::MajorAxis => f64::INFINITY,
    };
    let pair = |mut v: Vec<ModelRun>| {
        let b = v.pop().expect("two runs");
        [v.pop().expect("two runs"), b]
    };
    Comparison {
        scene: scene.name.into(),
        description: scene.description.clone(),
        length: scene.two.length(),
        duration: scene.duration,
        stiffness_ratio: ratio,
        times: two.times.clone(),
        difference: pointwise_max(two, three),
        floors: [floors[0].clone(), floors[1].clone()],
        tip_motion: [tip_motion(two), tip_motion(three)],
        max_k2: max_third_curvature(&scene.three, three),
        fastest: pair(fastest),
        oracle: pair(oracle),
    }
}

/// The whole report.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Quick mode?
    pub quick: bool,
    /// Repetitions.
    pub repeats: usize,
    /// One comparison per scene.
    pub comparisons: Vec<Comparison>,
}

/// Runs the report.
pub fn fidelity(config: &Config) -> Result<Report, ReportError> {
    let names: Vec<String> = if config.scenes.is_empty() {
        SCENES.iter().map(|s| s.to_string()).collect()
    } else {
        config.scenes.clone()
    };
    let mut list = Vec::new();
    for n in &names {
        list.push(
            scene(n, config.quick)
                .ok_or_else(|| ReportError::UnknownScene(n.clone(), SCENES.join(", ")))?,
        );
    }
    let repeats = config.repeats.max(1);
    let per_scene = 2 * (2 * repeats + 1);
    let bar = progress_bar((per_scene * list.len()) as u64, config.progress);
    let comparisons = list.iter().map(|s| compare(s, repeats, &bar)).collect();
    bar.finish_and_clear();
    Ok(Report {
        quick: config.quick,
        repeats,
        comparisons,
    })
}

/// Fractions of the time span at which the difference is tabulated.
const AT_FRACTIONS: [f64; 4] = [0.1, 0.25, 0.5, 1.0];

fn solver_label(run: &ModelRun) -> String {
    match &run.outcome {
        Outcome::Finished => run.solver.clone(),
        o => format!("{} ({o})", run.solver),
    }
}

impl Report {
    /// One row per scene: the difference, its floor, the motion, the solvers and run times.
    pub fn summary(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "EI2/EI",
            "max difference (m)",
            "max difference / L",
            "at t (s)",
            "final difference (m)",
            "numerical floor (m)",
            "tip motion 2-DOF (m)",
            "tip motion 3-DOF (m)",
            "max |k2| (rad/m)",
            "2-DOF solver",
            "3-DOF solver",
        ]);
        for c in &self.comparisons {
            t.push(vec![
                c.scene.clone(),
                format!("{:.4}", c.stiffness_ratio),
                sci(c.max_difference()),
                sci(c.max_difference().map(|d| d / c.length)),
                c.time_of_max()
                    .map(|t| format!("{t:.3}"))
                    .unwrap_or_else(|| "-".into()),
                sci(c.final_difference()),
                sci(c.floor()),
                sci(c.tip_motion[0]),
                sci(c.tip_motion[1]),
                sci(c.max_k2),
                solver_label(&c.fastest[0]),
                solver_label(&c.fastest[1]),
            ]);
        }
        t
    }

    /// The difference (m and relative to `L`) at fractions of each scene's time span.
    pub fn over_time(&self) -> Table {
        let mut header = vec!["scene".to_string()];
        for f in AT_FRACTIONS {
            header.push(format!("{f} T (m)"));
        }
        for f in AT_FRACTIONS {
            header.push(format!("{f} T / L"));
        }
        let mut t = Table {
            header,
            rows: Vec::new(),
        };
        for c in &self.comparisons {
            let at = |f: f64| {
                let k = ((c.times.len().saturating_sub(1)) as f64 * f).round() as usize;
                c.difference.as_ref().and_then(|d| d.get(k).copied())
            };
            let mut row = vec![c.scene.clone()];
            row.extend(AT_FRACTIONS.iter().map(|&f| sci(at(f))));
            row.extend(
                AT_FRACTIONS
                    .iter()
                    .map(|&f| sci(at(f).map(|d| d / c.length))),
            );
            t.push(row);
        }
        t
    }

    /// Run times: fastest equations of each model, and the oracle on both.
    pub fn timing(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "2-DOF solver",
            "2-DOF (ms)",
            "3-DOF solver",
            "3-DOF (ms)",
            "3-DOF / 2-DOF",
            "oracle 2-DOF (ms)",
            "oracle 3-DOF (ms)",
            "oracle 3-DOF / 2-DOF",
            "steps 2-DOF",
            "steps 3-DOF",
            "Jacobians 2-DOF",
            "Jacobians 3-DOF",
            "Newton failures 2-DOF",
            "Newton failures 3-DOF",
        ]);
        for c in &self.comparisons {
            let (fast, oracle) = c.time_ratios();
            t.push(vec![
                c.scene.clone(),
                c.fastest[0].solver.clone(),
                ms(c.fastest[0].wall_median_s),
                c.fastest[1].solver.clone(),
                ms(c.fastest[1].wall_median_s),
                format!("{fast:.2}"),
                ms(c.oracle[0].wall_median_s),
                ms(c.oracle[1].wall_median_s),
                format!("{oracle:.2}"),
                c.fastest[0].counters.steps.to_string(),
                c.fastest[1].counters.steps.to_string(),
                c.fastest[0].counters.jacobian_evals.to_string(),
                c.fastest[1].counters.jacobian_evals.to_string(),
                c.fastest[0].counters.nonlinear_conv_fails.to_string(),
                c.fastest[1].counters.nonlinear_conv_fails.to_string(),
            ]);
        }
        t
    }

    /// Every run, at full precision.
    pub fn csv(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "model",
            "role",
            "equations",
            "solver",
            "rtol",
            "wall_median_s",
            "repeats",
            "steps",
            "residual_evals",
            "jacobian_evals",
            "error_test_fails",
            "nonlinear_conv_fails",
            "outcome",
            "ei2_over_ei",
            "max_difference_m",
            "max_difference_over_l",
            "final_difference_m",
            "numerical_floor_m",
            "tip_motion_m",
            "max_k2_rad_per_m",
        ]);
        for c in &self.comparisons {
            for (i, runs) in [&c.fastest, &c.oracle].into_iter().enumerate() {
                for (m, r) in runs.iter().enumerate() {
                    t.push(vec![
                        c.scene.clone(),
                        r.model.into(),
                        ["fastest", "oracle"][i].into(),
                        r.kind.to_string(),
                        r.solver.clone(),
                        raw(Some(RTOL)),
                        raw(Some(r.wall_median_s)),
                        r.repeats.to_string(),
                        r.counters.steps.to_string(),
                        r.counters.residual_evals.to_string(),
                        r.counters.jacobian_evals.to_string(),
                        r.counters.error_test_fails.to_string(),
                        r.counters.nonlinear_conv_fails.to_string(),
                        r.outcome.to_string(),
                        raw(Some(c.stiffness_ratio)),
                        raw(c.max_difference()),
                        raw(c.max_difference().map(|d| d / c.length)),
                        raw(c.final_difference()),
                        raw(series_max(&c.floors[m])),
                        raw(c.tip_motion[m]),
                        raw(c.max_k2.filter(|_| m == 1)),
                    ]);
                }
            }
        }
        t
    }

    /// The difference and the floors at every sample.
    pub fn series_csv(&self) -> Table {
        let mut t = Table::new(&[
            "scene",
            "t_s",
            "difference_m",
            "difference_over_l",
            "floor_2dof_m",
            "floor_3dof_m",
        ]);
        for c in &self.comparisons {
            let get = |v: &Option<Vec<f64>>, k: usize| v.as_ref().and_then(|v| v.get(k).copied());
            for (k, &time) in c.times.iter().enumerate() {
                let d = get(&c.difference, k);
                t.push(vec![
                    c.scene.clone(),
                    raw(Some(time)),
                    raw(d),
                    raw(d.map(|d| d / c.length)),
                    raw(get(&c.floors[0], k)),
                    raw(get(&c.floors[1], k)),
                ]);
            }
        }
        t
    }

    /// One panel per scene: the difference and both floors against time (log-log; the
    /// sample at `t = 0`, where all are 0, is left out).
    pub fn panels(&self) -> Vec<Panel> {
        self.comparisons
            .iter()
            .map(|c| {
                let curve = |label: &str, v: &Option<Vec<f64>>| Curve {
                    label: label.into(),
                    points: v
                        .iter()
                        .flat_map(|v| c.times.iter().copied().zip(v.iter().copied()))
                        .filter(|&(t, d)| t > 0.0 && d > 0.0)
                        .collect(),
                    markers_only: false,
                };
                Panel {
                    title: format!("{} (L = {:.3} m)", c.scene, c.length),
                    curves: vec![
                        curve("2-DOF vs 3-DOF", &c.difference),
                        curve(
                            &format!("2-DOF floor (vs rtol {CHECK_RTOL:e})"),
                            &c.floors[0],
                        ),
                        curve(
                            &format!("3-DOF floor (vs rtol {CHECK_RTOL:e})"),
                            &c.floors[1],
                        ),
                    ],
                }
            })
            .collect()
    }

    /// The Markdown report.
    pub fn markdown(&self, command: &str) -> String {
        let mut md = String::from("# Fidelity of the 2-DOF assumption\n\n");
        md += &format!(
            "Produced by `{command}`{}.\n\n",
            if self.quick { " (quick mode)" } else { "" }
        );
        md += &format!(
            "Both models of the same Table 1 fibre (the 3-DOF one with `EI2 = e^2 EI`), started from the same \
             centreline, integrated by IDA at `rtol = atol = {RTOL:e}` with the analytic Jacobian. Difference: \
             `max_s |r2(s, t) - r3(s, t)|` at {POINTS_PER_SEGMENT} points per segment plus the tip. Numerical floor: \
             the larger of each model's distance to its own run at `rtol = {CHECK_RTOL:e}` (largest over the run). \
             Wall times are the median of {} run(s) (set-up and sampling included) on this machine.\n\n",
            self.repeats
        );
        md += "## Scenes\n\n";
        for c in &self.comparisons {
            md += &format!(
                "- **{}**: {} (t = 0 .. {} s)\n",
                c.scene, c.description, c.duration
            );
        }
        md += "\n## Centreline difference\n\n";
        md += &self.summary().markdown();
        md += "\n## Difference over time (T = the scene's time span)\n\n";
        md += &self.over_time().markdown();
        md += "\n## Run time\n\nThe 3-DOF / 2-DOF ratio on each model's fastest equations, and on the dual-number oracle \
               for both (like with like).\n\n";
        md += &self.timing().markdown();
        md
    }

    /// Writes `fidelity.md`, `fidelity.csv`, `fidelity_series.csv`, `fidelity.svg` and
    /// `fidelity.png` into `dir`; returns the files written.
    pub fn write(&self, dir: &Path, command: &str) -> Result<Vec<PathBuf>, ReportError> {
        create_dir(dir)?;
        let mut files = Vec::new();
        for (name, table) in [
            ("fidelity.csv", self.csv()),
            ("fidelity_series.csv", self.series_csv()),
        ] {
            let path = dir.join(name);
            write_file(&path, &table.csv())?;
            files.push(path);
        }
        let plots = plot::write(
            dir,
            "fidelity",
            &self.panels(),
            "centreline difference (m)",
            "time (s)",
        )?;
        files.extend(plots.files);
        let mut md = self.markdown(command);
        md += &format!(
            "\n## Plot\n\n![2-DOF against 3-DOF over time]({})\n\n(also `fidelity.svg`)\n",
            plots.image
        );
        for n in plots.notes {
            md += &format!("\n> Note: {n}\n");
        }
        let path = dir.join("fidelity.md");
        write_file(&path, &md)?;
        files.push(path);
        Ok(files)
    }
}
