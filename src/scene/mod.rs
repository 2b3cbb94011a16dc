//! Scenes: TOML files that describe strands, environment, time span and tolerances.
//!
//! Parsing is strict: an unknown field, a wrong type or an out-of-range value is an error
//! that names the field, the file and the line. See `scenes/*.toml` for examples and the
//! README for the format.

use crate::model::{Bending, HairType, ModelError, StrandModel};
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::io::Read;
use std::path::Path;
use toml::Spanned;

mod head;
pub use head::{HeadScene, HeadSection, MAX_DENSITY, SCALP_RADIUS_RANGE};

// Limits. A scene outside them is refused before any work starts: each either cannot be
// meant for hair or would make a run that does not end in any useful time.

/// Largest scene file read (bytes): a scene is a few dozen lines; this also stops `load`
/// from reading an endless stream (`/dev/zero`).
pub const MAX_SCENE_BYTES: u64 = 1 << 20;
/// Longest `simulation.duration` (s): an hour of motion. A damped strand settles within
/// seconds, and a run of hours would be far beyond any use of the output.
pub const MAX_DURATION: f64 = 3600.0;
/// Shortest `simulation.output_interval` (s): a thousandth of the 1 ms haptic period;
/// finer frames show nothing that a user could see or feel.
pub const MIN_OUTPUT_INTERVAL: f64 = 1e-6;
/// Most frames a run writes (`duration / output_interval`): a million frames of one
/// 10-segment strand are already about 3 GB of CSV.
pub const MAX_FRAMES: f64 = 1e6;
/// Smallest `rtol` and `atol`: 100 times the f64 unit roundoff; smaller asks IDA for more
/// than double precision can deliver (atol is in rad/m, on curvatures of order 1 to 1e4).
pub const MIN_TOLERANCE: f64 = 1e-14;
/// `rtol` and `atol` must be below this: a relative error of 100 % is no accuracy at all,
/// and 1 rad/m is the curvature of a gently bent strand itself.
pub const MAX_TOLERANCE: f64 = 1.0;
/// Largest |gravity| (m/s^2), about 100 g: hair on a head sees 1 g, a violent shake tens
/// of g. Far beyond, IDA's steps shrink without end (1e12 m/s^2 ran for ever).
pub const MAX_GRAVITY: f64 = 1000.0;
/// Largest `air_drag` (N s/m^2): slender-body theory gives about 3e-5 for a hair in air
/// and 2e-3 in water; 1 is a liquid a thousand times more viscous than water.
pub const MAX_AIR_DRAG: f64 = 1.0;
/// Longest strand (m), just above the longest human hair on record (5.6 m).
pub const MAX_LENGTH: f64 = 6.0;
/// Shortest segment (m), about a fibre's diameter: a shorter piece is not the slender rod
/// the Super-Helix model assumes, and its tiny mass makes the equations needlessly stiff.
pub const MIN_SEGMENT_LENGTH: f64 = 1e-4;
/// Most segments per strand.
pub const MAX_SEGMENTS: usize = 200;
/// Most strands in a scene (all groups together).
pub const MAX_STRANDS: usize = 10_000;
/// Largest memory for the strands' Jacobians (bytes): each strand holds two dense
/// `(2 dofs)^2` matrices of f64 (IDA's and the problem's), 10 MB at 200 segments of the
/// 2-DOF model (`dofs = 2 segments`), 23 MB with 3-DOF.
pub const MAX_JACOBIAN_BYTES: usize = 1 << 30;
/// Largest rest bend or twist (rad/m): a radius of 0.1 mm, about the fibre's own diameter.
/// The tightest natural curls have radii near 1 mm (1000 rad/m).
pub const MAX_CURVATURE: f64 = 1e4;
/// Range of a `diameter` override (um): human hair is 17 to 180 um thick; the range leaves a
/// factor 10 either side and keeps segments (at least [`MIN_SEGMENT_LENGTH`]) slender.
pub const DIAMETER_RANGE_UM: (f64, f64) = (1.7, 1800.0);
/// Largest `ellipticity` (major over minor axis). Human hair has 1.0 to about 2.1 (Table 1:
/// 1.33 to 1.45); 10 is a ribbon, no longer a fibre.
pub const MAX_ELLIPTICITY: f64 = 10.0;
/// The scene names of the models ([`Bending::name`]), the default first.
pub const MODELS: [&str; 2] = ["super-helix-2", "super-helix-3"];
/// Range of a `rho_a` override (kg/m). Keratin fibres of 17 to 180 um (the thinnest and the
/// thickest human hair) weigh 3e-7 to 3e-5 kg/m; the range leaves a factor 30 either side.
pub const RHO_A_RANGE: (f64, f64) = (1e-8, 1e-3);
/// Range of `ei` and `gj` overrides (N m^2). The same fibres have `EI` of 1.4e-11 to
/// 1.8e-7 (E = 3.5 GPa); the range leaves a factor 50 to 1000 either side.
pub const STIFFNESS_RANGE: (f64, f64) = (1e-14, 1e-5);
/// Largest `internal_friction` (N m^2 s). Hair has about 1e-11 (relaxation time
/// `gamma / EI` near 1 ms); 1e-6 makes a strand creep back over minutes, no longer hair.
pub const MAX_INTERNAL_FRICTION: f64 = 1e-6;
/// Largest distance of a root from the origin (m), for the first and the last strand of a
/// group: a scene is a head of hair, not a landscape.
pub const MAX_EXTENT: f64 = 100.0;

/// A scene as written in the file (field names are the TOML keys).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Time span, output rate and tolerances.
    pub simulation: SimulationSection,
    /// Gravity and air.
    #[serde(default)]
    pub environment: EnvironmentSection,
    /// A head: scalp and guide strands (optional).
    #[serde(default)]
    pub head: Option<HeadSection>,
    /// Strand groups (none is fine when there is a head).
    #[serde(rename = "strand", default)]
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
        EnvironmentSection {
            gravity: default_gravity(),
            air_drag: default_drag(),
        }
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
    /// `"super-helix-2"` (default: twist and bend about the major axis, the paper's model)
    /// or `"super-helix-3"` (twist and both bends, bending about the minor axis `e^2`
    /// times stiffer).
    #[serde(default)]
    pub model: Option<Spanned<String>>,
    /// Override: major-axis diameter of the cross-section (um); stiffness, mass and inertia
    /// follow it ([`HairType::section`]).
    #[serde(default)]
    pub diameter: Option<Spanned<f64>>,
    /// Override: ellipticity of the cross-section, major over minor axis (`>= 1`).
    #[serde(default)]
    pub ellipticity: Option<Spanned<f64>>,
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
    /// Rest curvatures given one by one (rad/m), root to tip, 2 per segment `(k0, k1)` for
    /// `super-helix-2` and 3 `(k0, k1, k2)` for `super-helix-3`; instead of `rest`.
    #[serde(default)]
    pub rest_curvatures: Option<Spanned<Vec<f64>>>,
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
    /// Every strand, with its initial state `q(0)` (velocities start at zero): the head's
    /// guides first, then the `[[strand]]` groups.
    pub strands: Vec<(StrandModel, Vec<f64>)>,
    /// The head, if the scene has one: every strand of the scene touches its scalp.
    pub head: Option<HeadScene>,
    /// The hair type of each strand (its contact radius and friction).
    pub hair: Vec<HairType>,
}

impl Scene {
    /// Output intervals in the run (frames after the one at `t = 0`); at most
    /// [`MAX_FRAMES`]. The last frame is at `min(frames * output_interval, duration)`.
    pub fn frames(&self) -> usize {
        (self.duration / self.output_interval).round() as usize
    }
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
    /// The file is larger than [`MAX_SCENE_BYTES`].
    #[error("scene {path} is larger than {limit} bytes; a scene is a short text file")]
    TooLarge {
        /// The file.
        path: String,
        /// [`MAX_SCENE_BYTES`].
        limit: u64,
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
    /// Reads and validates a scene file of at most [`MAX_SCENE_BYTES`].
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let name = path.display().to_string();
        let io = |source| SceneError::Io {
            path: name.clone(),
            source,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_SCENE_BYTES + 1).read_to_string(&mut text))
            .map_err(io)?;
        if text.len() as u64 > MAX_SCENE_BYTES {
            return Err(SceneError::TooLarge {
                path: name,
                limit: MAX_SCENE_BYTES,
            });
        }
        Scene::parse(&text, &name)
    }

    /// Parses and validates scene text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        Checker { text, origin }.scene(&file)
    }
}

/// A number for a message: plain in the usual range, in exponent form when tiny or huge
/// (`1e308`, not 309 digits).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e6).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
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
        self.text[..start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn err<T>(
        &self,
        s: &Spanned<T>,
        field: impl Into<String>,
        why: impl Into<String>,
    ) -> SceneError {
        SceneError::Invalid {
            origin: self.origin.into(),
            line: self.line(s),
            field: field.into(),
            why: why.into(),
        }
    }

    /// A finite number, `> 0` when `positive`, else `>= 0`.
    fn number(&self, s: &Spanned<f64>, field: &str, positive: bool) -> Result<f64, SceneError> {
        let v = *s.get_ref();
        let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
        if ok {
            Ok(v)
        } else {
            Err(self.err(
                s,
                field,
                format!(
                    "{} must be finite and {}",
                    Num(v),
                    if positive { "> 0" } else { ">= 0" }
                ),
            ))
        }
    }

    /// [`number`](Self::number), then at most `max` (`unit` and `why` explain the limit).
    fn at_most(
        &self,
        s: &Spanned<f64>,
        field: &str,
        positive: bool,
        max: f64,
        unit: &str,
        why: &str,
    ) -> Result<f64, SceneError> {
        let v = self.number(s, field, positive)?;
        if v > max {
            return Err(self.err(
                s,
                field,
                format!(
                    "{}{unit} exceeds the limit of {}{unit}: {why}",
                    Num(v),
                    Num(max)
                ),
            ));
        }
        Ok(v)
    }

    /// A finite number in `[lo, hi]`.
    fn in_range(
        &self,
        s: &Spanned<f64>,
        field: &str,
        (lo, hi): (f64, f64),
        unit: &str,
        why: &str,
    ) -> Result<f64, SceneError> {
        let v = self.number(s, field, true)?;
        if !(lo..=hi).contains(&v) {
            return Err(self.err(
                s,
                field,
                format!(
                    "{}{unit} lies outside [{lo:e}, {hi:e}]{unit}: {why}",
                    Num(v)
                ),
            ));
        }
        Ok(v)
    }

    /// A finite vector; `nonzero` also asks for a length that can be normalised (its square
    /// a normal f64: neither zero, nor subnormal, nor overflowing).
    fn vector(
        &self,
        s: &Spanned<[f64; 3]>,
        field: &str,
        nonzero: bool,
    ) -> Result<Vector3<f64>, SceneError> {
        let v = Vector3::from(*s.get_ref());
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.err(s, field, "components must be finite"));
        }
        if nonzero && v.iter().all(|x| *x == 0.0) {
            return Err(self.err(s, field, "must not be the zero vector"));
        }
        if nonzero && !v.norm_squared().is_normal() {
            return Err(self.err(
                s,
                field,
                format!(
                    "is too short or too long to normalise in f64 (largest component {:e})",
                    v.amax()
                ),
            ));
        }
        Ok(v)
    }

    /// A finite vector no longer than `max`.
    fn bounded_vector(
        &self,
        s: &Spanned<[f64; 3]>,
        field: &str,
        max: f64,
        unit: &str,
        why: &str,
    ) -> Result<Vector3<f64>, SceneError> {
        let v = self.vector(s, field, false)?;
        if v.norm().is_nan() || v.norm() > max {
            return Err(self.err(
                s,
                field,
                format!(
                    "length {:e}{unit} exceeds the limit of {max}{unit}: {why}",
                    v.norm()
                ),
            ));
        }
        Ok(v)
    }

    fn scene(&self, f: &SceneFile) -> Result<Scene, SceneError> {
        let sim = &f.simulation;
        let duration = self.at_most(
            &sim.duration,
            "simulation.duration",
            true,
            MAX_DURATION,
            " s",
            "an hour of simulated motion",
        )?;
        let interval_field = "simulation.output_interval";
        let output_interval = self.number(&sim.output_interval, interval_field, true)?;
        if output_interval < MIN_OUTPUT_INTERVAL {
            let why = format!("{} s is shorter than the limit of {MIN_OUTPUT_INTERVAL:e} s (a thousandth of a haptic period)", Num(output_interval));
            return Err(self.err(&sim.output_interval, interval_field, why));
        }
        if output_interval > duration {
            return Err(self.err(
                &sim.output_interval,
                interval_field,
                "is longer than the duration",
            ));
        }
        let frames = duration / output_interval;
        if frames > MAX_FRAMES {
            let why = format!("{} s over duration = {} s gives {frames:.3e} frames, more than the limit of {MAX_FRAMES:e}", Num(output_interval), Num(duration));
            return Err(self.err(&sim.output_interval, interval_field, why));
        }
        let tolerance = |s: &Spanned<f64>, field: &str| {
            let v = self.number(s, field, true)?;
            if (MIN_TOLERANCE..MAX_TOLERANCE).contains(&v) {
                Ok(v)
            } else {
                Err(self.err(s, field, format!("{} must lie in [{MIN_TOLERANCE:e}, {MAX_TOLERANCE}): a tolerance of 1 or more asks for no accuracy, one below {MIN_TOLERANCE:e} for more than f64 holds", Num(v))))
            }
        };
        let rtol = tolerance(&sim.rtol, "simulation.rtol")?;
        let atol = tolerance(&sim.atol, "simulation.atol")?;
        let env = &f.environment;
        let gravity = self.bounded_vector(
            &env.gravity,
            "environment.gravity",
            MAX_GRAVITY,
            " m/s^2",
            "about 100 g, far beyond what hair on a head sees",
        )?;
        let nu = self.at_most(
            &env.air_drag,
            "environment.air_drag",
            false,
            MAX_AIR_DRAG,
            " N s/m^2",
            "hair in air has about 3e-5, in water 2e-3",
        )?;
        if f.strands.is_empty() && f.head.is_none() {
            return Err(SceneError::Invalid {
                origin: self.origin.into(),
                line: 0,
                field: "strand".into(),
                why: "a scene needs at least one [[strand]] or a [head]".into(),
            });
        }
        let (head, mut strands) = match &f.head {
            Some(h) => {
                let (head, guides) = self.head(h, gravity, nu)?;
                (Some(head), guides)
            }
            None => (None, Vec::new()),
        };
        let mut hair =
            vec![head.as_ref().map_or(HairType::GA1, |h| h.head.spec.hair); strands.len()];
        let mut jacobian_bytes = strands
            .iter()
            .map(|(m, _)| 2 * (2 * m.dofs()).pow(2) * std::mem::size_of::<f64>())
            .sum::<usize>();
        if let (Some(h), true) = (&f.head, jacobian_bytes > MAX_JACOBIAN_BYTES) {
            let why = format!(
                "the guides need {} MiB for their dense Jacobians, more than the limit of {} MiB",
                jacobian_bytes >> 20,
                MAX_JACOBIAN_BYTES >> 20
            );
            return Err(self.err(&h.segments, "head.segments", why));
        }
        for (i, s) in f.strands.iter().enumerate() {
            let at = format!("strand[{i}]");
            let group = self.strand_group(s, &at, gravity, nu)?;
            if let Some(h) = &head {
                self.roots_outside_scalp(h, &group, s, &at)?;
            }
            if strands.len() + group.len() > MAX_STRANDS {
                let why = format!(
                    "brings the scene to {} strands, more than the limit of {MAX_STRANDS}",
                    strands.len() + group.len()
                );
                return Err(self.err(&s.count, format!("{at}.count"), why));
            }
            // Bounded above by MAX_STRANDS * 2 * (6 * MAX_SEGMENTS)^2 * 8 bytes: no overflow.
            let state = 2 * group.first().map_or(0, |(m, _)| m.dofs());
            let per_strand = 2 * state.pow(2) * std::mem::size_of::<f64>();
            jacobian_bytes += group.len() * per_strand;
            if jacobian_bytes > MAX_JACOBIAN_BYTES {
                let why = format!(
                    "the strands up to this group need {} MiB for their dense Jacobians ({} KiB per strand of this group), more than the limit of {} MiB",
                    jacobian_bytes >> 20,
                    per_strand >> 10,
                    MAX_JACOBIAN_BYTES >> 20
                );
                return Err(self.err(&s.segments, format!("{at}.segments"), why));
            }
            let group_hair = HairType::parse(s.hair.get_ref()).expect("checked by strand_group");
            hair.extend(std::iter::repeat_n(group_hair, group.len()));
            strands.extend(group);
        }
        Ok(Scene {
            duration,
            output_interval,
            rtol,
            atol,
            strands,
            head,
            hair,
        })
    }

    /// Given segment lengths: one per segment, each finite and positive, summing to `length`
    /// (to 1e-9 relative: decimal input rounds, a real mismatch is far larger).
    fn segment_lengths(
        &self,
        given: &Spanned<Vec<f64>>,
        n: usize,
        length: f64,
        field: &str,
    ) -> Result<Vec<f64>, SceneError> {
        let l = given.get_ref();
        if l.len() != n {
            return Err(self.err(
                given,
                field,
                format!("has {} entries, segments = {n}", l.len()),
            ));
        }
        if let Some((i, x)) = l
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.is_finite() && **x > 0.0))
        {
            return Err(self.err(
                given,
                format!("{field}[{i}]"),
                format!("{} must be a positive length in m", Num(*x)),
            ));
        }
        if let Some((i, x)) = l.iter().enumerate().find(|(_, x)| **x < MIN_SEGMENT_LENGTH) {
            let why = format!("{} m is shorter than the shortest segment, {MIN_SEGMENT_LENGTH} m (about a fibre's diameter)", Num(*x));
            return Err(self.err(given, format!("{field}[{i}]"), why));
        }
        let sum: f64 = l.iter().sum();
        if (sum - length).abs() > 1e-9 * length {
            return Err(self.err(
                given,
                field,
                format!("sum to {} m, length = {} m", Num(sum), Num(length)),
            ));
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
        let hair = HairType::parse(s.hair.get_ref()).ok_or_else(|| {
            self.err(
                &s.hair,
                field("hair"),
                format!(
                    "unknown hair type {:?}; use H1, H2, GA1 or GC3",
                    s.hair.get_ref()
                ),
            )
        })?;
        let length = self.at_most(
            &s.length,
            &field("length"),
            true,
            MAX_LENGTH,
            " m",
            "the longest human hair on record is 5.6 m",
        )?;
        let n = *s.segments.get_ref();
        if n == 0 || n > MAX_SEGMENTS {
            return Err(self.err(
                &s.segments,
                field("segments"),
                format!("{n} must be between 1 and {MAX_SEGMENTS}"),
            ));
        }
        if s.lengths.is_none() && length / (n as f64) < MIN_SEGMENT_LENGTH {
            let why = format!(
                "{} m in {n} segments gives segments of {} m, shorter than {MIN_SEGMENT_LENGTH} m (about a fibre's diameter)",
                Num(length),
                Num(length / n as f64)
            );
            return Err(self.err(&s.length, field("length"), why));
        }
        let count = *s.count.get_ref();
        if count == 0 || count > MAX_STRANDS {
            return Err(self.err(
                &s.count,
                field("count"),
                format!("{count} must be between 1 and {MAX_STRANDS}"),
            ));
        }
        let quadrature = *s.quadrature.get_ref();
        if !(1..=crate::model::MAX_QUADRATURE).contains(&quadrature) {
            return Err(self.err(
                &s.quadrature,
                field("quadrature"),
                format!("{quadrature} must be between 1 and 8"),
            ));
        }
        let bending_3 = match &s.model {
            None => false,
            Some(m) => match m.get_ref().parse::<crate::model::ModelKind>() {
                Ok(kind) => kind == crate::model::ModelKind::SuperHelix3,
                Err(why) => return Err(self.err(m, field("model"), why)),
            },
        };
        let row = hair.row();
        let diameter = match &s.diameter {
            Some(v) => {
                let why = "human hair is 17 to 180 um thick";
                self.in_range(v, &field("diameter"), DIAMETER_RANGE_UM, " um", why)?
            }
            None => row.diameter_um,
        };
        let ellipticity = match &s.ellipticity {
            Some(v) => {
                let e = self.number(v, &field("ellipticity"), true)?;
                if !(1.0..=MAX_ELLIPTICITY).contains(&e) {
                    let why = format!("{} must lie in [1, {MAX_ELLIPTICITY}]: it is the major over the minor axis (>= 1; human hair has 1 to about 2.1)", Num(e));
                    return Err(self.err(v, field("ellipticity"), why));
                }
                e
            }
            None => row.ellipticity,
        };
        let section = hair.section(diameter, ellipticity);
        let mut model = StrandModel::uniform(hair, length, n);
        model.rho_a = section.rho_a;
        model.ei = section.ei;
        model.gj = section.gj;
        if bending_3 {
            model = model.with_bending(Bending::elliptic(section.ei, ellipticity));
        }
        let per = model.coords_per_segment();
        if let Some(given) = &s.lengths {
            model.lengths = self.segment_lengths(given, n, length, &field("lengths"))?;
        }
        model.quadrature = quadrature;
        model.gravity = gravity;
        model.nu = nu;
        let fibres = "the range of human hair, 17 to 180 um thick, with a wide margin";
        if let Some(v) = &s.rho_a {
            model.rho_a = self.in_range(v, &field("rho_a"), RHO_A_RANGE, " kg/m", fibres)?;
        }
        if let Some(v) = &s.ei {
            model.ei = self.in_range(v, &field("ei"), STIFFNESS_RANGE, " N m^2", fibres)?;
            if bending_3 {
                model.bending = Bending::elliptic(model.ei, ellipticity);
            }
        }
        if let Some(v) = &s.gj {
            model.gj = self.in_range(v, &field("gj"), STIFFNESS_RANGE, " N m^2", fibres)?;
        }
        if let Some(v) = &s.internal_friction {
            let why = "hair has about 1e-11; this much would make it creep back over minutes";
            model.gamma = self.at_most(
                v,
                &field("internal_friction"),
                false,
                MAX_INTERNAL_FRICTION,
                " N m^2 s",
                why,
            )?;
        }
        if s.rotational_inertia {
            model.rho_i = section.rho_i;
        }
        let curl = "a radius of 0.1 mm, about the fibre's own diameter";
        let curvature = |v: &Spanned<f64>, name: &str| {
            self.at_most(v, &field(name), false, MAX_CURVATURE, " rad/m", curl)
        };
        let twist = s
            .rest_twist
            .as_ref()
            .map(|v| curvature(v, "rest_twist"))
            .transpose()?;
        let bend = s
            .rest_bend
            .as_ref()
            .map(|v| curvature(v, "rest_bend"))
            .transpose()?;
        // A value the rest shape does not read would be ignored without a word.
        let unread = match s.rest {
            RestShape::Straight => [("rest_twist", &s.rest_twist), ("rest_bend", &s.rest_bend)]
                .into_iter()
                .find(|(_, v)| v.is_some()),
            RestShape::Wavy => Some(("rest_twist", &s.rest_twist)).filter(|(_, v)| v.is_some()),
            RestShape::Curly => None,
        };
        if let Some((name, Some(span))) = unread {
            let uses = match s.rest {
                RestShape::Straight => "\"straight\" has no rest curvature",
                _ => "\"wavy\" reads only rest_bend",
            };
            return Err(self.err(
                span,
                field(name),
                format!(
                    "is not used: rest = {uses} (rest = \"curly\" reads rest_twist and rest_bend)"
                ),
            ));
        }
        model.rest = match &s.rest_curvatures {
            None => rest_curvature(s.rest, n, twist, bend)
                .chunks(2)
                .flat_map(|c| [c[0], c[1], 0.0].into_iter().take(per))
                .collect(),
            Some(given) => self.given_rest(s, given, per, n, &field("rest_curvatures"))?,
        };
        let direction = s
            .direction
            .as_ref()
            .map(|v| self.vector(v, &field("direction"), true))
            .transpose()?;
        let major = s
            .major_axis
            .as_ref()
            .map(|v| self.vector(v, &field("major_axis"), true))
            .transpose()?;
        if let Some(d) = direction {
            model.root_frame = root_frame(d, major).ok_or_else(|| {
                let span = s
                    .major_axis
                    .as_ref()
                    .unwrap_or(s.direction.as_ref().expect("direction is Some"));
                self.err(span, field("major_axis"), "is parallel to direction")
            })?;
        } else if major.is_some() {
            let span = s.major_axis.as_ref().expect("major is Some");
            return Err(self.err(span, field("major_axis"), "needs `direction` too"));
        }
        let far = "a scene is a head of hair, not a landscape";
        let root = s
            .root
            .as_ref()
            .map(|v| self.bounded_vector(v, &field("root"), MAX_EXTENT, " m", far))
            .transpose()?
            .unwrap_or_default();
        let spacing = s
            .spacing
            .as_ref()
            .map(|v| self.vector(v, &field("spacing"), false))
            .transpose()?
            .unwrap_or_default();
        if let Some(v) = &s.spacing {
            let last = (root + spacing * (count - 1) as f64).norm();
            if last.is_nan() || last > MAX_EXTENT {
                let why = format!("puts the last of {count} roots {last:e} m from the origin, beyond the limit of {MAX_EXTENT} m: {far}");
                return Err(self.err(v, field("spacing"), why));
            }
        }
        model.validate().map_err(|e| self.model_error(s, at, e))?;
        let initial = match s.initial {
            InitialShape::Rest => model.rest.clone(),
            InitialShape::Straight => vec![0.0; model.dofs()],
        };
        Ok((0..count)
            .map(|k| {
                let mut m = model.clone();
                m.root = root + spacing * k as f64;
                (m, initial.clone())
            })
            .collect())
    }

    /// Rest curvatures given one by one: `per` for each of the `n` segments, each finite and
    /// within [`MAX_CURVATURE`] in magnitude, and no rest shape besides.
    fn given_rest(
        &self,
        s: &StrandSection,
        given: &Spanned<Vec<f64>>,
        per: usize,
        n: usize,
        field: &str,
    ) -> Result<Vec<f64>, SceneError> {
        if s.rest != RestShape::Straight {
            let why = "gives the rest shape one by one; remove `rest` (it would be ignored)";
            return Err(self.err(given, field, why));
        }
        let k = given.get_ref();
        if k.len() != per * n {
            let model = MODELS[per - 2];
            let why = format!("has {} entries; model {model:?} takes {per} per segment ({}), {per} x {n} segments = {}", k.len(), ["k0 k1", "k0 k1 k2"][per - 2], per * n);
            return Err(self.err(given, field, why));
        }
        if let Some((i, x)) = k
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.is_finite() && x.abs() <= MAX_CURVATURE))
        {
            let why = format!("{} rad/m must be finite and at most {MAX_CURVATURE:e} rad/m in magnitude: a radius of 0.1 mm, about the fibre's own diameter", Num(*x));
            return Err(self.err(given, format!("{field}[{i}]"), why));
        }
        Ok(k.clone())
    }

    /// Anything the field checks above let through, reported at the group's first line.
    fn model_error(&self, s: &StrandSection, at: &str, e: ModelError) -> SceneError {
        self.err(&s.hair, at, e.to_string())
    }
}

/// Rest curvature per preset: `wavy` alternates the bend sign per segment (default
/// 40 rad/m), `curly` is a helix (default twist 40, bend 200 rad/m: radius 4.8 mm).
pub fn rest_curvature(
    shape: RestShape,
    n: usize,
    twist: Option<f64>,
    bend: Option<f64>,
) -> Vec<f64> {
    match shape {
        RestShape::Straight => vec![0.0; 2 * n],
        RestShape::Wavy => {
            let b = bend.unwrap_or(40.0);
            (0..n)
                .flat_map(|q| [0.0, if q % 2 == 0 { b } else { -b }])
                .collect()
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
