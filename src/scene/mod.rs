//! Scenes: TOML files that describe strands, environment, time span and tolerances.
//!
//! Parsing is strict: an unknown field, a wrong type or an out-of-range value is an error
//! that names the field, the file and the line. See `scenes/*.toml` for examples and the
//! README for the format.

use crate::model::{HairType, ModelError, StrandModel};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

/// A scene as written in the file (field names are the TOML keys).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Time span, output rate and tolerances.
    pub simulation: SimulationSection,
    /// Gravity and air.
    #[serde(default)]
    pub environment: EnvironmentSection,
    /// Strand groups.
    #[serde(rename = "strand")]
    pub strands: Vec<StrandSection>,
}

/// `[simulation]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// End time (s); the simulation starts at 0.
    pub duration: Spanned<f64>,
    /// Interval between written frames (s).
    pub output_interval: Spanned<f64>,
    /// IDA relative tolerance.
    #[serde(default = "default_rtol")]
    pub rtol: Spanned<f64>,
    /// IDA absolute tolerance (rad/m and rad/(m s)).
    #[serde(default = "default_atol")]
    pub atol: Spanned<f64>,
}

fn default_rtol() -> Spanned<f64> {
    Spanned::new(0..0, 1e-6)
}
fn default_atol() -> Spanned<f64> {
    Spanned::new(0..0, 1e-8)
}

/// `[environment]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    /// Gravitational acceleration (m/s^2).
    #[serde(default = "default_gravity")]
    pub gravity: Spanned<[f64; 3]>,
    /// Air drag coefficient `nu` (N s/m^2).
    #[serde(default = "default_drag")]
    pub air_drag: Spanned<f64>,
}

impl Default for EnvironmentSection {
    fn default() -> Self {
        EnvironmentSection { gravity: default_gravity(), air_drag: default_drag() }
    }
}
fn default_gravity() -> Spanned<[f64; 3]> {
    Spanned::new(0..0, [0.0, 0.0, -9.81])
}
fn default_drag() -> Spanned<f64> {
    Spanned::new(0..0, 1e-5)
}

/// Rest shape of a strand.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum RestShape {
    /// No rest curvature.
    Straight,
    /// Bend alternating in sign from segment to segment.
    Wavy,
    /// Constant twist and bend: a helix.
    Curly,
}

/// Initial shape.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum InitialShape {
    /// The rest shape, at rest.
    #[default]
    Rest,
    /// Straight (`q = 0`), at rest.
    Straight,
}

/// One `[[strand]]` group: `count` identical strands with roots `spacing` apart.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrandSection {
    /// How many strands (default 1).
    #[serde(default = "one")]
    pub count: Spanned<usize>,
    /// Offset between consecutive roots (m).
    #[serde(default)]
    pub spacing: Option<Spanned<[f64; 3]>>,
    /// Hair type of Table 1 (H1, H2, GA1, GC3); explicit values below override it.
    pub hair: Spanned<String>,
    /// Length (m).
    pub length: Spanned<f64>,
    /// Number of segments.
    pub segments: Spanned<usize>,
    /// Segment lengths (m), root to tip, summing to `length`; uniform when absent.
    #[serde(default)]
    pub lengths: Option<Spanned<Vec<f64>>>,
    /// Gauss-Legendre points per segment.
    #[serde(default = "four")]
    pub quadrature: Spanned<usize>,
    /// Root position of the first strand (m).
    #[serde(default)]
    pub root: Option<Spanned<[f64; 3]>>,
    /// Tangent `n0` at the root (normalised).
    #[serde(default)]
    pub direction: Option<Spanned<[f64; 3]>>,
    /// Major axis `n1` at the root (made orthogonal to `direction`).
    #[serde(default)]
    pub major_axis: Option<Spanned<[f64; 3]>>,
    /// Rest shape.
    #[serde(default = "straight")]
    pub rest: RestShape,
    /// Rest twist for `curly` (rad/m).
    #[serde(default)]
    pub rest_twist: Option<Spanned<f64>>,
    /// Rest bend for `wavy` and `curly` (rad/m).
    #[serde(default)]
    pub rest_bend: Option<Spanned<f64>>,
    /// Initial shape.
    #[serde(default)]
    pub initial: InitialShape,
    /// Override: mass per length (kg/m).
    #[serde(default)]
    pub rho_a: Option<Spanned<f64>>,
    /// Override: bending stiffness (N m^2).
    #[serde(default)]
    pub ei: Option<Spanned<f64>>,
    /// Override: torsional stiffness (N m^2).
    #[serde(default)]
    pub gj: Option<Spanned<f64>>,
    /// Internal friction `gamma` (N m^2 s).
    #[serde(default)]
    pub internal_friction: Option<Spanned<f64>>,
    /// Give the cross-section its rotational inertia (removes the singular twist inertia).
    #[serde(default)]
    pub rotational_inertia: bool,
}

fn one() -> Spanned<usize> {
    Spanned::new(0..0, 1)
}
fn four() -> Spanned<usize> {
    Spanned::new(0..0, 4)
}
fn straight() -> RestShape {
    RestShape::Straight
}

/// A scene ready to run.
#[derive(Clone, Debug)]
pub struct Scene {
    /// End time (s).
    pub duration: f64,
    /// Output interval (s).
    pub output_interval: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Every strand, with its initial state `q(0)` (velocities start at zero).
    pub strands: Vec<(StrandModel, Vec<f64>)>,
}

/// A scene file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Syntax, type or unknown-field error, with toml's position report.
    #[error("scene {origin}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// toml's message (it names the line, column and field).
        message: String,
    },
    /// A value is out of range.
    #[error("scene {origin}, line {line}: {field}: {why}")]
    Invalid {
        /// The file.
        origin: String,
        /// 1-based line of the value (0 when the value is a default).
        line: usize,
        /// The field, e.g. `strand[1].segments`.
        field: String,
        /// What is wrong.
        why: String,
    },
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| SceneError::Io { path: path.display().to_string(), source })?;
        Scene::parse(&text, &path.display().to_string())
    }

    /// Parses and validates scene text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text)
            .map_err(|e| SceneError::Parse { origin: origin.into(), message: e.to_string() })?;
        Checker { text, origin }.scene(&file)
    }
}

/// Validation with positions.
struct Checker<'a> {
    text: &'a str,
    origin: &'a str,
}

impl Checker<'_> {
    fn line<T>(&self, s: &Spanned<T>) -> usize {
        let start = s.span().start;
        if s.span().end == 0 {
            return 0;
        }
        self.text[..start.min(self.text.len())].matches('\n').count() + 1
    }

    fn err<T>(&self, s: &Spanned<T>, field: impl Into<String>, why: impl Into<String>) -> SceneError {
        SceneError::Invalid { origin: self.origin.into(), line: self.line(s), field: field.into(), why: why.into() }
    }

    /// A finite number, `> 0` when `positive`, else `>= 0`.
    fn number(&self, s: &Spanned<f64>, field: &str, positive: bool) -> Result<f64, SceneError> {
        let v = *s.get_ref();
        let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
        if ok {
            Ok(v)
        } else {
            Err(self.err(s, field, format!("{v} must be finite and {}", if positive { "> 0" } else { ">= 0" })))
        }
    }

    fn vector(&self, s: &Spanned<[f64; 3]>, field: &str, nonzero: bool) -> Result<Vector3<f64>, SceneError> {
        let v = Vector3::from(*s.get_ref());
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.err(s, field, "components must be finite"));
        }
        if nonzero && v.norm() == 0.0 {
            return Err(self.err(s, field, "must not be the zero vector"));
        }
        Ok(v)
    }

    fn scene(&self, f: &SceneFile) -> Result<Scene, SceneError> {
        let sim = &f.simulation;
        let duration = self.number(&sim.duration, "simulation.duration", true)?;
        let output_interval = self.number(&sim.output_interval, "simulation.output_interval", true)?;
        if output_interval > duration {
            return Err(self.err(&sim.output_interval, "simulation.output_interval", "is longer than the duration"));
        }
        let rtol = self.number(&sim.rtol, "simulation.rtol", true)?;
        let atol = self.number(&sim.atol, "simulation.atol", true)?;
        let gravity = self.vector(&f.environment.gravity, "environment.gravity", false)?;
        let nu = self.number(&f.environment.air_drag, "environment.air_drag", false)?;
        if f.strands.is_empty() {
            return Err(SceneError::Invalid { origin: self.origin.into(), line: 0, field: "strand".into(), why: "a scene needs at least one [[strand]]".into() });
        }
        let mut strands = Vec::new();
        for (i, s) in f.strands.iter().enumerate() {
            strands.extend(self.strand_group(s, &format!("strand[{i}]"), gravity, nu)?);
        }
        Ok(Scene { duration, output_interval, rtol, atol, strands })
    }

    /// Given segment lengths: one per segment, each finite and positive, summing to `length`
    /// (to 1e-9 relative: decimal input rounds, a real mismatch is far larger).
    fn segment_lengths(&self, given: &Spanned<Vec<f64>>, n: usize, length: f64, field: &str) -> Result<Vec<f64>, SceneError> {
        let l = given.get_ref();
        if l.len() != n {
            return Err(self.err(given, field, format!("has {} entries, segments = {n}", l.len())));
        }
        if let Some((i, x)) = l.iter().enumerate().find(|(_, x)| !(x.is_finite() && **x > 0.0)) {
            return Err(self.err(given, format!("{field}[{i}]"), format!("{x} must be a positive length in m")));
        }
        let sum: f64 = l.iter().sum();
        if (sum - length).abs() > 1e-9 * length {
            return Err(self.err(given, field, format!("sum to {sum} m, length = {length} m")));
        }
        Ok(l.clone())
    }

    fn strand_group(
        &self,
        s: &StrandSection,
        at: &str,
        gravity: Vector3<f64>,
        nu: f64,
    ) -> Result<Vec<(StrandModel, Vec<f64>)>, SceneError> {
        let field = |name: &str| format!("{at}.{name}");
        let hair = HairType::parse(s.hair.get_ref())
            .ok_or_else(|| self.err(&s.hair, field("hair"), format!("unknown hair type {:?}; use H1, H2, GA1 or GC3", s.hair.get_ref())))?;
        let length = self.number(&s.length, &field("length"), true)?;
        let n = *s.segments.get_ref();
        if n == 0 || n > 200 {
            return Err(self.err(&s.segments, field("segments"), format!("{n} must be between 1 and 200")));
        }
        let count = *s.count.get_ref();
        if count == 0 || count > 10_000 {
            return Err(self.err(&s.count, field("count"), format!("{count} must be between 1 and 10000")));
        }
        let quadrature = *s.quadrature.get_ref();
        if !(1..=crate::model::strand::MAX_QUADRATURE).contains(&quadrature) {
            return Err(self.err(&s.quadrature, field("quadrature"), format!("{quadrature} must be between 1 and 8")));
        }
        let mut model = StrandModel::uniform(hair, length, n);
        if let Some(given) = &s.lengths {
            model.lengths = self.segment_lengths(given, n, length, &field("lengths"))?;
        }
        model.quadrature = quadrature;
        model.gravity = gravity;
        model.nu = nu;
        if let Some(v) = &s.rho_a {
            model.rho_a = self.number(v, &field("rho_a"), true)?;
        }
        if let Some(v) = &s.ei {
            model.ei = self.number(v, &field("ei"), true)?;
        }
        if let Some(v) = &s.gj {
            model.gj = self.number(v, &field("gj"), true)?;
        }
        if let Some(v) = &s.internal_friction {
            model.gamma = self.number(v, &field("internal_friction"), false)?;
        }
        if s.rotational_inertia {
            model.rho_i = hair.properties().rho_i;
        }
        let twist = s.rest_twist.as_ref().map(|v| self.number(v, &field("rest_twist"), false)).transpose()?;
        let bend = s.rest_bend.as_ref().map(|v| self.number(v, &field("rest_bend"), false)).transpose()?;
        model.rest = rest_curvature(s.rest, n, twist, bend);
        let direction = s.direction.as_ref().map(|v| self.vector(v, &field("direction"), true)).transpose()?;
        let major = s.major_axis.as_ref().map(|v| self.vector(v, &field("major_axis"), true)).transpose()?;
        if let Some(d) = direction {
            model.root_frame = root_frame(d, major).ok_or_else(|| {
                let span = s.major_axis.as_ref().unwrap_or(s.direction.as_ref().expect("direction is Some"));
                self.err(span, field("major_axis"), "is parallel to direction")
            })?;
        } else if major.is_some() {
            let span = s.major_axis.as_ref().expect("major is Some");
            return Err(self.err(span, field("major_axis"), "needs `direction` too"));
        }
        let root = s.root.as_ref().map(|v| self.vector(v, &field("root"), false)).transpose()?.unwrap_or_default();
        let spacing = s.spacing.as_ref().map(|v| self.vector(v, &field("spacing"), false)).transpose()?.unwrap_or_default();
        model.validate().map_err(|e| self.model_error(s, at, e))?;
        let initial = match s.initial {
            InitialShape::Rest => model.rest.clone(),
            InitialShape::Straight => vec![0.0; 2 * n],
        };
        Ok((0..count)
            .map(|k| {
                let mut m = model.clone();
                m.root = root + spacing * k as f64;
                (m, initial.clone())
            })
            .collect())
    }

    /// Anything the field checks above let through, reported at the group's first line.
    fn model_error(&self, s: &StrandSection, at: &str, e: ModelError) -> SceneError {
        self.err(&s.hair, at, e.to_string())
    }
}

/// Rest curvature per preset: `wavy` alternates the bend sign per segment (default
/// 40 rad/m), `curly` is a helix (default twist 40, bend 200 rad/m: radius 4.8 mm).
pub fn rest_curvature(shape: RestShape, n: usize, twist: Option<f64>, bend: Option<f64>) -> Vec<f64> {
    match shape {
        RestShape::Straight => vec![0.0; 2 * n],
        RestShape::Wavy => {
            let b = bend.unwrap_or(40.0);
            (0..n).flat_map(|q| [0.0, if q % 2 == 0 { b } else { -b }]).collect()
        }
        RestShape::Curly => {
            let (t, b) = (twist.unwrap_or(40.0), bend.unwrap_or(200.0));
            (0..n).flat_map(|_| [t, b]).collect()
        }
    }
}

/// The rotation with `n0 = direction` and `n1` = `major` made orthogonal; `None` if they
/// are parallel. Without `major`, `n1` is horizontal (`z x n0`, or `x` for a vertical
/// strand), so that `n2` lies in the vertical plane through the tangent and gravity bends
/// the strand: the model bends only about `n1`, and a strand whose `n1` lies in the plane
/// of gravity and tangent sits in an equilibrium that only twisting could leave.
pub fn root_frame(direction: Vector3<f64>, major: Option<Vector3<f64>>) -> Option<Matrix3<f64>> {
    let n0 = direction.normalize();
    let guess = major.unwrap_or_else(|| {
        let horizontal = Vector3::z().cross(&n0);
        if horizontal.norm() > 1e-6 {
            horizontal
        } else {
            Vector3::x()
        }
    });
    let n1 = guess - n0 * n0.dot(&guess);
    if n1.norm() < 1e-9 * guess.norm() {
        return None;
    }
    let n1 = n1.normalize();
    Some(Matrix3::from_columns(&[n0, n1, n0.cross(&n1)]))
}
