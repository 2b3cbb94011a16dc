//! The scalp as an ellipsoid (m, world frame): inside test, a signed level, outward normals,
//! points by polar and azimuthal angle, and a distance estimate with its derivatives for contact;
//! and [`Scalp`], the ellipsoid or a triangle mesh ([`ScalpMesh`]) behind one probe.

use super::mesh::ScalpMesh;
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// An axis-aligned ellipsoid `sum ((x - c)_i / a_i)^2 = 1`: the default head.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre (m).
    pub centre: Vector3<f64>,
    /// Semi-axes along x, y, z (m), all > 0.
    pub radii: Vector3<f64>,
}

impl Ellipsoid {
    /// Roughly an adult head, centred at the origin and facing +x: half-extents 9.5 cm front
    /// to back (x), 7.5 cm side to side (y) and 11.5 cm from the centre up to the crown (z)
    /// (a head about 19 cm long and 15 cm broad).
    pub fn head() -> Self {
        Ellipsoid {
            centre: Vector3::zeros(),
            radii: Vector3::new(0.095, 0.075, 0.115),
        }
    }

    /// The point in local coordinates, scaled to the unit sphere.
    fn unit(&self, p: &Vector3<f64>) -> Vector3<f64> {
        (p - self.centre).component_div(&self.radii)
    }

    /// The level `|unit(p)| - 1`: negative inside, zero on the surface, positive outside.
    /// Near the surface, the Euclidean distance is the level times a length between the
    /// smallest and the largest radius.
    pub fn level(&self, p: &Vector3<f64>) -> f64 {
        self.unit(p).norm() - 1.0
    }

    /// Whether `p` lies strictly inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        self.level(p) < 0.0
    }

    /// The surface point at polar angle `theta` from +z (rad) and azimuth `phi` from +x
    /// towards +y (rad).
    pub fn point(&self, theta: f64, phi: f64) -> Vector3<f64> {
        let dir = Vector3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        self.centre + dir.component_mul(&self.radii)
    }

    /// The outward unit normal at a surface point `p` (the gradient of the implicit function).
    pub fn normal(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let r2 = self.radii.component_mul(&self.radii);
        (p - self.centre).component_div(&r2).normalize()
    }

    /// The area element `|dp/dtheta x dp/dphi|` (m^2 per rad^2) at `(theta, phi)`.
    pub fn area_element(&self, theta: f64, phi: f64) -> f64 {
        let (st, ct, sp, cp) = (theta.sin(), theta.cos(), phi.sin(), phi.cos());
        let dt = Vector3::new(ct * cp, ct * sp, -st).component_mul(&self.radii);
        let dp = Vector3::new(-st * sp, st * cp, 0.0).component_mul(&self.radii);
        dt.cross(&dp).norm()
    }
}

/// A point in the ellipsoid's unit-sphere coordinates: `|u|`, `u / |u|`, `1 / a_i`, the
/// level's gradient `grad F` and its norm.
struct Scaled {
    len: f64,
    hat: Vector3<f64>,
    inv: Vector3<f64>,
    grad: Vector3<f64>,
    g_norm: f64,
}

/// The distance estimate of [`Ellipsoid::probe`] at one point, with the derivatives a contact
/// Jacobian needs (all in the world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceProbe {
    /// Signed distance estimate `g = F / |grad F|` (m), `F = |u| - 1` the level: exact on a
    /// sphere, a first-order estimate of the Euclidean distance on an ellipsoid (relative error
    /// of the order of `g` times the surface's curvature); negative inside.
    pub distance: f64,
    /// Outward unit normal `n = grad F / |grad F|` of the level set through the point.
    pub normal: Vector3<f64>,
    /// `grad g` (unit on a sphere; `n` plus a term proportional to `g` otherwise).
    pub gradient: Vector3<f64>,
    /// `dn/dx` (1/m): how the normal turns as the point moves.
    pub normal_derivative: Matrix3<f64>,
}

impl Ellipsoid {
    /// The largest normal curvature of the surface (1/m), `a_max / a_min^2`: a ball of radius
    /// `1 / curvature` rolls inside it everywhere, so a chord of length `h` between two points
    /// at one distance from the surface dips at most `h^2 curvature / 8` deeper.
    pub fn max_curvature(&self) -> f64 {
        let (lo, hi) = (self.radii.min(), self.radii.max());
        hi / (lo * lo)
    }

    /// The distance estimate of [`probe`](Self::probe) alone (bit for bit its `distance`),
    /// without the derivatives; `None` where `probe` gives none.
    pub fn distance(&self, p: &Vector3<f64>) -> Option<f64> {
        self.scaled(p).map(|l| (l.len - 1.0) / l.g_norm)
    }

    /// The point scaled to the unit sphere and the level's gradient there; `None` within 1e-9
    /// of the centre.
    fn scaled(&self, p: &Vector3<f64>) -> Option<Scaled> {
        let u = self.unit(p);
        let len = u.norm();
        if len.is_nan() || len <= 1e-9 {
            return None;
        }
        let inv = self.radii.map(|a| 1.0 / a);
        let hat = u / len;
        let grad = hat.component_mul(&inv);
        Some(Scaled {
            len,
            hat,
            inv,
            grad,
            g_norm: grad.norm(),
        })
    }

    /// A lower bound on the distance estimate that is Lipschitz with constant 1: `a_min F(p)`
    /// with `F` the level. `F` is Lipschitz with constant `1 / a_min` and `|grad F| <= 1 /
    /// a_min`, so where it is `>= 0` the estimate `F / |grad F|` is at least `a_min F`
    /// ([`Scalp::clear_of_curve`]).
    pub fn clearance(&self, p: &Vector3<f64>) -> f64 {
        self.radii.min() * self.level(p)
    }

    /// The distance estimate at `p` and its derivatives; `None` within 1e-9 of the centre (in
    /// units of the radii), where the level's gradient vanishes.
    pub fn probe(&self, p: &Vector3<f64>) -> Option<SurfaceProbe> {
        let Scaled {
            len,
            hat,
            inv,
            grad,
            g_norm,
        } = self.scaled(p)?;
        let normal = grad / g_norm;
        // Hessian of F: D^-1 (I - hat hat^T) D^-1 / |u|.
        let d = Matrix3::from_diagonal(&inv);
        let hess = d * (Matrix3::identity() - hat * hat.transpose()) * d / len;
        let distance = (len - 1.0) / g_norm;
        // grad g = grad F / G - F grad G / G^2 with grad G = Hess F n.
        let gradient = normal - hess * normal * (distance / g_norm);
        let normal_derivative = (Matrix3::identity() - normal * normal.transpose()) * hess / g_norm;
        Some(SurfaceProbe {
            distance,
            normal,
            gradient,
            normal_derivative,
        })
    }
}

/// The scalp surface: the ellipsoid, or a closed triangle mesh read from a file
/// ([`ScalpMesh`], shared: a head's strands all touch one mesh).
#[derive(Debug, Clone, PartialEq)]
pub enum Scalp {
    /// An axis-aligned ellipsoid (the default head).
    Ellipsoid(Ellipsoid),
    /// A triangle mesh.
    Mesh(Arc<ScalpMesh>),
}

impl From<Ellipsoid> for Scalp {
    fn from(e: Ellipsoid) -> Self {
        Scalp::Ellipsoid(e)
    }
}

impl From<Arc<ScalpMesh>> for Scalp {
    fn from(m: Arc<ScalpMesh>) -> Self {
        Scalp::Mesh(m)
    }
}

impl PartialEq<Ellipsoid> for Scalp {
    fn eq(&self, other: &Ellipsoid) -> bool {
        matches!(self, Scalp::Ellipsoid(e) if e == other)
    }
}

impl Scalp {
    /// The signed distance at `p` with its derivatives ([`Ellipsoid::probe`]: a first-order
    /// estimate, `None` at the centre; [`ScalpMesh::probe`]: the exact Euclidean distance to the
    /// triangles, `None` only for a non-finite point).
    pub fn probe(&self, p: &Vector3<f64>) -> Option<SurfaceProbe> {
        match self {
            Scalp::Ellipsoid(e) => e.probe(p),
            Scalp::Mesh(m) => m.probe(p),
        }
    }

    /// The signed distance alone, bit for bit the `distance` of [`probe`](Self::probe).
    pub fn distance(&self, p: &Vector3<f64>) -> Option<f64> {
        match self {
            Scalp::Ellipsoid(e) => e.distance(p),
            Scalp::Mesh(m) => m.probe(p).map(|probe| probe.distance),
        }
    }

    /// A Lipschitz-1 function of the point that bounds [`distance`](Self::distance) from below
    /// wherever it is positive: [`Ellipsoid::clearance`], or on a mesh the signed Euclidean
    /// distance itself (NaN where the probe gives none: no bound).
    pub fn clearance(&self, p: &Vector3<f64>) -> f64 {
        match self {
            Scalp::Ellipsoid(e) => e.clearance(p),
            Scalp::Mesh(m) => m.probe(p).map_or(f64::NAN, |probe| probe.distance),
        }
    }

    /// Whether no point of any curve of arclength `length` (m) whose ends have clearances `ca`
    /// and `cb` ([`clearance`](Self::clearance)) comes closer than `margin` (m, > 0) to the
    /// surface by [`distance`](Self::distance): along the curve the clearance stays above
    /// `(ca + cb - length) / 2`. A cheap test that lets a contact skip the samples of a segment
    /// far from the scalp. The relative slack of 1e-12 keeps rounding at equality on the safe
    /// side. On a mesh it relies on the distance's sign, which the mesh checks guarantee
    /// except near the vertices they do not refuse ([`ScalpMesh`]: fans touching at a vertex).
    pub fn clear_of_curve(ca: f64, cb: f64, length: f64, margin: f64) -> bool {
        debug_assert!(margin > 0.0, "the bound needs a positive margin");
        ca + cb - length >= 2.0 * margin * (1.0 + 1e-12)
    }

    /// The largest normal curvature (1/m) the contact's sample spacing allows for
    /// ([`Ellipsoid::max_curvature`], [`ScalpMesh::max_curvature`]).
    pub fn max_curvature(&self) -> f64 {
        match self {
            Scalp::Ellipsoid(e) => e.max_curvature(),
            Scalp::Mesh(m) => m.max_curvature(),
        }
    }

    /// The ellipsoid, when the scalp is one.
    pub fn ellipsoid(&self) -> Option<&Ellipsoid> {
        match self {
            Scalp::Ellipsoid(e) => Some(e),
            Scalp::Mesh(_) => None,
        }
    }

    /// The mesh, when the scalp is one.
    pub fn mesh(&self) -> Option<&Arc<ScalpMesh>> {
        match self {
            Scalp::Ellipsoid(_) => None,
            Scalp::Mesh(m) => Some(m),
        }
    }
}
