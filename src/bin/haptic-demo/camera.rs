//! The window's orbit camera (world frame, m, z up): yaw and pitch about a target, a distance
//! the wheel zooms, the pinhole projection of a viewport, and the pointer's ray onto the
//! plane the tool moves in.

use nalgebra::{Point3, Vector3};

/// Closest and farthest the camera may be from its target (m): inside a hand's reach of the
/// hair, out to a whole head with room around it.
pub const DISTANCE_RANGE: (f64, f64) = (0.05, 1.5);

/// Pitch limit (rad): just short of straight up or down, where the up vector degenerates.
const PITCH_LIMIT: f64 = 1.5;

/// Radians of orbit per pixel of drag.
const ORBIT_PER_PIXEL: f64 = 0.008;

/// An orbit camera with a vertical field of view `fovy` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at (m).
    pub target: Point3<f64>,
    /// Rotation about +z (rad); 0 looks along +y (the wisp's front view).
    pub yaw: f64,
    /// Elevation (rad); positive looks down on the target.
    pub pitch: f64,
    /// Distance to the target (m).
    pub distance: f64,
    /// Vertical field of view (rad).
    pub fovy: f64,
}

/// A camera's basis: `forward` from the eye to the target, `right` and `up` on screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    /// Eye (m).
    pub eye: Point3<f64>,
    /// Unit viewing direction.
    pub forward: Vector3<f64>,
    /// Unit screen right.
    pub right: Vector3<f64>,
    /// Unit screen up.
    pub up: Vector3<f64>,
}

impl OrbitCamera {
    /// Looking at `target` from `distance`, slightly from the right and above.
    pub fn new(target: Point3<f64>, distance: f64) -> Self {
        OrbitCamera {
            target,
            yaw: 25f64.to_radians(),
            pitch: 15f64.to_radians(),
            distance: distance.clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1),
            fovy: 40f64.to_radians(),
        }
    }

    /// The eye and the screen axes.
    pub fn basis(&self) -> Basis {
        let (cp, sp) = (self.pitch.cos(), self.pitch.sin());
        let (cy, sy) = (self.yaw.cos(), self.yaw.sin());
        let forward = Vector3::new(-sy * cp, cy * cp, -sp);
        let right = Vector3::new(cy, sy, 0.0);
        let up = right.cross(&forward);
        Basis {
            eye: self.target - forward * self.distance,
            forward,
            right,
            up,
        }
    }

    /// Orbits by a pointer drag of `(dx, dy)` pixels (right and down).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.yaw -= dx * ORBIT_PER_PIXEL;
        self.pitch = (self.pitch + dy * ORBIT_PER_PIXEL).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Zooms by `steps` of the wheel (positive: closer), 10 % per step, within
    /// [`DISTANCE_RANGE`].
    pub fn zoom(&mut self, steps: f64) {
        let d = self.distance * 0.9f64.powf(steps.clamp(-20.0, 20.0));
        self.distance = d.clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }

    /// World size (m) of one pixel at the target, for a viewport `height` pixels high.
    pub fn pixel_at_target(&self, height: f64) -> f64 {
        2.0 * self.distance * (0.5 * self.fovy).tan() / height
    }

    /// Pixel `(x, y)` (from the top-left) of `p` in a `width x height` viewport; `None` behind
    /// the eye.
    pub fn project(&self, p: &Point3<f64>, width: f64, height: f64) -> Option<(f64, f64)> {
        let b = self.basis();
        let d = p - b.eye;
        let z = d.dot(&b.forward);
        if z <= 0.0 {
            return None;
        }
        let t = (0.5 * self.fovy).tan();
        let ndc_x = d.dot(&b.right) / (z * t * width / height);
        let ndc_y = d.dot(&b.up) / (z * t);
        Some((0.5 * (ndc_x + 1.0) * width, 0.5 * (1.0 - ndc_y) * height))
    }

    /// Where the ray through pixel `(x, y)` of a `width x height` viewport meets the plane
    /// facing the camera at `depth` (m) beyond the target along the view (negative: towards
    /// the eye). The tool moves in this plane.
    pub fn pointer_on_plane(
        &self,
        x: f64,
        y: f64,
        width: f64,
        height: f64,
        depth: f64,
    ) -> Point3<f64> {
        let b = self.basis();
        let t = (0.5 * self.fovy).tan();
        let ndc_x = 2.0 * x / width - 1.0;
        let ndc_y = 1.0 - 2.0 * y / height;
        let ray = b.forward + b.right * (ndc_x * t * width / height) + b.up * (ndc_y * t);
        // The plane is at distance (distance + depth) from the eye along `forward`, and
        // `ray . forward = 1`.
        b.eye + ray * (self.distance + depth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_basis_is_orthonormal_and_the_front_view_looks_along_y() {
        let mut c = OrbitCamera::new(Point3::origin(), 0.3);
        (c.yaw, c.pitch) = (0.0, 0.0);
        let b = c.basis();
        assert!((b.forward - Vector3::y()).norm() < 1e-15);
        assert!((b.right - Vector3::x()).norm() < 1e-15);
        assert!((b.up - Vector3::z()).norm() < 1e-15);
        for (yaw, pitch) in [(0.3, 0.2), (-2.0, 1.4), (3.0, -1.0)] {
            (c.yaw, c.pitch) = (yaw, pitch);
            let b = c.basis();
            for v in [b.forward, b.right, b.up] {
                assert!((v.norm() - 1.0).abs() < 1e-14);
            }
            assert!(b.forward.dot(&b.right).abs() < 1e-14);
            assert!(b.forward.dot(&b.up).abs() < 1e-14);
            // Orbiting keeps the distance to the target.
            assert!(((b.eye - c.target).norm() - c.distance).abs() < 1e-14);
            // Screen up never points down: the horizon stays level.
            assert!(b.up.z > 0.0);
        }
    }

    #[test]
    fn the_pointer_lands_on_its_pixel_and_on_its_plane() {
        let mut c = OrbitCamera::new(Point3::new(0.0, 0.0, -0.05), 0.3);
        c.orbit(40.0, -25.0);
        let (w, h) = (700.0, 760.0);
        for (x, y, depth) in [
            (350.0, 380.0, 0.0),
            (12.0, 700.0, -0.04),
            (650.0, 30.0, 0.02),
        ] {
            let p = c.pointer_on_plane(x, y, w, h, depth);
            let (px, py) = c.project(&p, w, h).unwrap();
            // Rounding of a few products of 0.1 m: measured 1e-13 px.
            assert!((px - x).abs() < 1e-9 && (py - y).abs() < 1e-9, "{px} {py}");
            let b = c.basis();
            assert!(((p - c.target).dot(&b.forward) - depth).abs() < 1e-14);
        }
        // The centre pixel at depth 0 is the target.
        let p = c.pointer_on_plane(350.0, 380.0, w, h, 0.0);
        assert!((p - c.target).norm() < 1e-14);
    }

    #[test]
    fn zoom_and_pitch_stay_in_range() {
        let mut c = OrbitCamera::new(Point3::origin(), 0.3);
        c.zoom(1.0);
        assert!((c.distance - 0.27).abs() < 1e-15);
        c.zoom(1e9);
        assert!(c.distance >= DISTANCE_RANGE.0);
        c.zoom(-1e9);
        assert!(c.distance <= DISTANCE_RANGE.1);
        c.orbit(0.0, 1e6);
        assert_eq!(c.pitch, PITCH_LIMIT);
        // One pixel at the target, 40 degrees over 760 px at 0.3 m.
        c.distance = 0.3;
        let px = c.pixel_at_target(760.0);
        assert!((px - 0.6 * 20f64.to_radians().tan() / 760.0).abs() < 1e-18);
    }
}
