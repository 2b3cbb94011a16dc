//! The scenes of the work-precision report, defined here (not read from `scenes/`) so that
//! the report does not change when an example scene does.
//!
//! All strands start at rest; gravity is `-9.81 z` m/s^2, air drag `nu = 1e-5 N s/m^2` and
//! internal friction `gamma = 1e-11 N m^2 s` (the defaults of [`StrandModel::uniform`]) unless
//! stated. "Tilted" roots point 17 degrees from the downward vertical, with the major axis `n1`
//! horizontal and perpendicular to the tilt, so that the strand's one bending mode swings it
//! in the vertical plane `y = 0`. (`scenes/hanging.toml` takes the default major axis, which
//! lies in the tilt plane: that strand can only bend sideways, out of the plane of gravity,
//! so it does not swing.)

use super::runner::ContactScript;
use crate::model::{HairType, StrandModel};
use crate::scene::{rest_curvature, RestShape};
use nalgebra::{Matrix3, Vector3};

/// A scene: one strand, its initial state and time span, and its scripted contact.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short name (`--scene`).
    pub name: &'static str,
    /// One line for the report.
    pub description: String,
    /// The strand.
    pub model: StrandModel,
    /// Its Table 1 fibre (for the 3-DOF model of the same strand).
    pub hair: HairType,
    /// Initial curvatures (rad/m); rates start at 0.
    pub q0: Vec<f64>,
    /// End time (s).
    pub duration: f64,
    /// Output intervals (errors are measured at the `samples + 1` sample times).
    pub samples: usize,
    /// Scripted contact force.
    pub contact: Option<ContactScript>,
}

/// The scene names, in report order.
pub const SCENES: [&str; 4] = ["hanging", "curly", "combing", "long"];

/// Root frame pointing `degrees` from the downward vertical towards `+x`, with `n1 = y`.
pub fn tilted_frame(degrees: f64) -> Matrix3<f64> {
    let a = degrees.to_radians();
    let n0 = Vector3::new(a.sin(), 0.0, -a.cos());
    let n1 = Vector3::y();
    Matrix3::from_columns(&[n0, n1, n0.cross(&n1)])
}

/// The tilted hanging strand: H1, 0.1 m, `n` segments.
pub fn tilted_strand(n: usize) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::H1, 0.1, n);
    m.root_frame = tilted_frame(17.0);
    m
}

/// The scene called `name`; `quick` shortens the time span (for CI).
pub fn scene(name: &str, quick: bool) -> Option<Scene> {
    let span = |full: f64, short: f64| if quick { short } else { full };
    let samples = if quick { 10 } else { 100 };
    match name {
        "hanging" => {
            let model = tilted_strand(10);
            Some(Scene {
                name: "hanging",
                hair: HairType::H1,
                description: "H1, L = 0.1 m, N = 10, root tilted 17 deg, released straight: swings under gravity".into(),
                q0: vec![0.0; model.dofs()],
                model,
                duration: span(1.0, 0.1),
                samples,
                contact: None,
            })
        }
        "curly" => {
            let mut model = StrandModel::uniform(HairType::GC3, 0.1, 10);
            model.rest = rest_curvature(RestShape::Curly, 10, Some(40.0), Some(200.0));
            model.gamma = 2e-11;
            Some(Scene {
                name: "curly",
                hair: HairType::GC3,
                description: "GC3, L = 0.1 m, N = 10, rest twist 40 and bend 200 rad/m (helix radius 4.8 mm), \
                              released in its rest shape from a vertical root: bounces under gravity"
                    .into(),
                q0: model.rest.clone(),
                model,
                duration: span(1.0, 0.1),
                samples,
                contact: None,
            })
        }
        "combing" => {
            let model = tilted_strand(10);
            let duration = span(1.0, 0.1);
            Some(Scene {
                name: "combing",
                hair: HairType::H1,
                description: format!(
                    "the hanging strand combed: a contact moves from s = 0.01 to 0.1 m over {duration} s with a force \
                     of up to 10 uN along +x (1.6 times the strand's weight), sin^2 in time"
                ),
                q0: vec![0.0; model.dofs()],
                model,
                duration,
                samples,
                contact: Some(ContactScript::Stroke { s0: 0.01, s1: 0.1, duration, force: Vector3::new(1e-5, 0.0, 0.0) }),
            })
        }
        "long" => {
            let mut model = StrandModel::uniform(HairType::GA1, 0.2, 30);
            model.root_frame = tilted_frame(17.0);
            Some(Scene {
                name: "long",
                hair: HairType::GA1,
                description: "GA1, L = 0.2 m, N = 30, root tilted 17 deg, released straight".into(),
                q0: vec![0.0; model.dofs()],
                model,
                duration: span(0.2, 0.02),
                samples,
                contact: None,
            })
        }
        _ => None,
    }
}
