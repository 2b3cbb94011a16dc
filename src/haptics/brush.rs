//! The brush tool: a handle and a row of teeth, each a capsule, plus segment distance queries.

use nalgebra::{Isometry3, Point3};

/// A capsule: every point within `radius` (m) of the segment `a`–`b` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// First end of the axis (m).
    pub a: Point3<f64>,
    /// Second end of the axis (m).
    pub b: Point3<f64>,
    /// Radius (m).
    pub radius: f64,
}

impl Capsule {
    /// This capsule moved by `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Capsule {
        Capsule {
            a: pose * self.a,
            b: pose * self.b,
            radius: self.radius,
        }
    }

    /// Point on the axis at parameter `u` in [0, 1] (0 = `a`).
    pub fn axis_point(&self, u: f64) -> Point3<f64> {
        self.a + (self.b - self.a) * u
    }
}

/// Closest points between segments `p1`–`q1` and `p2`–`q2`.
///
/// Returns `(u, w)`: parameters in [0, 1] of the closest points `p1 + u (q1 - p1)` and
/// `p2 + w (q2 - p2)`. Degenerate (zero-length) segments are handled as points.
pub fn closest_points_segments(
    p1: &Point3<f64>,
    q1: &Point3<f64>,
    p2: &Point3<f64>,
    q2: &Point3<f64>,
) -> (f64, f64) {
    // Minimise |(p1 + u d1) - (p2 + w d2)|^2 over the unit square: first the unconstrained
    // line-line solution for u, then w from u, then re-clamp u when w was clamped.
    const TINY: f64 = 1e-300;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    if a <= TINY && e <= TINY {
        return (0.0, 0.0);
    }
    if a <= TINY {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(&r);
    if e <= TINY {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    // Parallel segments (denom ~ 0): any u works; pick 0 and let the clamping below fix w.
    let mut u = if denom > 1e-12 * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut w = (b * u + f) / e;
    if w < 0.0 {
        w = 0.0;
        u = (-c / a).clamp(0.0, 1.0);
    } else if w > 1.0 {
        w = 1.0;
        u = ((b - c) / a).clamp(0.0, 1.0);
    }
    (u, w)
}

/// A comb-like brush in its own tool frame (m).
///
/// Tool frame: the origin is the tool point (the device end-effector position); the teeth sit
/// in a row along +x/-x centred on the origin and point along -z; the handle runs along +x
/// from the end of the row. Only the teeth collide with hair; the handle is for drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct Brush {
    /// Handle (including the spine that carries the teeth), tool frame (m).
    pub handle: Capsule,
    /// Teeth, tool frame (m), ordered along +x.
    pub teeth: Vec<Capsule>,
}

impl Brush {
    /// A comb with `n_teeth` teeth `spacing` (m) apart, each `tooth_length` (m) long with
    /// radius `tooth_radius` (m), and a handle `handle_length` (m) long.
    pub fn comb(
        n_teeth: usize,
        spacing: f64,
        tooth_length: f64,
        tooth_radius: f64,
        handle_length: f64,
    ) -> Brush {
        let half_width = spacing * n_teeth.saturating_sub(1) as f64 / 2.0;
        let teeth = (0..n_teeth)
            .map(|i| {
                let x = -half_width + spacing * i as f64;
                Capsule {
                    a: Point3::new(x, 0.0, 0.0),
                    b: Point3::new(x, 0.0, -tooth_length),
                    radius: tooth_radius,
                }
            })
            .collect();
        let handle = Capsule {
            a: Point3::new(-half_width, 0.0, 0.0),
            b: Point3::new(half_width + handle_length, 0.0, 0.0),
            radius: 1.5 * tooth_radius,
        };
        Brush { handle, teeth }
    }

    /// Teeth moved to `pose` (tool frame to world).
    pub fn teeth_at<'a>(&'a self, pose: &'a Isometry3<f64>) -> impl Iterator<Item = Capsule> + 'a {
        self.teeth.iter().map(move |c| c.transformed(pose))
    }
}

impl Default for Brush {
    /// A hand comb scaled to a wisp: 9 teeth 4 mm apart, 15 mm long, 0.75 mm radius, with an
    /// 80 mm handle.
    fn default() -> Self {
        Brush::comb(9, 0.004, 0.015, 0.00075, 0.08)
    }
}
