//! Guide strands grown from a region of the scalp: where their roots sit, which way they
//! leave the scalp, how long they are and which rest shape (style) they have.

use super::mesh::ScalpMesh;
use super::scalp::{Ellipsoid, Scalp};
use crate::model::{HairType, ModelError, StrandModel};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// Most guide strands grown on one head (the scene limit on strands).
pub const MAX_GUIDES: usize = crate::scene::MAX_STRANDS;

/// Where hair grows: a cap around the crown down to `crown_angle` from +z, except in front
/// (the face, towards +x), where the hairline sits higher, at `hairline_angle`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Polar angle (rad from +z) of the lowest roots at the sides and back.
    pub crown_angle: f64,
    /// Polar angle (rad) of the hairline over the face.
    pub hairline_angle: f64,
    /// Half-width (rad of azimuth about +x) of the face.
    pub face_half_width: f64,
}

impl Default for Region {
    /// Down to 100 degrees at the sides and back (just below the ears' level), a hairline at
    /// 50 degrees over a face 120 degrees wide.
    fn default() -> Self {
        Region {
            crown_angle: 100f64.to_radians(),
            hairline_angle: 50f64.to_radians(),
            face_half_width: 60f64.to_radians(),
        }
    }
}

impl Region {
    /// Whether the direction `(theta, phi)` lies in the region.
    pub fn contains(&self, theta: f64, phi: f64) -> bool {
        let phi = (phi + PI).rem_euclid(2.0 * PI) - PI; // in [-pi, pi)
        let limit = if phi.abs() < self.face_half_width {
            self.hairline_angle
        } else {
            self.crown_angle
        };
        theta <= limit
    }

    /// Whether point `p` lies in the region on a scalp framed by `frame`: the direction of
    /// `(p - centre) / radii` (the ellipsoid's own angles of [`Ellipsoid::point`]) lies in it.
    /// On a mesh, `frame` is [`ScalpMesh::frame`]: the region is the one of the ellipsoid
    /// inscribed in the mesh's bounding box, carried radially from its centre onto the mesh.
    pub fn contains_point(&self, frame: &Ellipsoid, p: &Vector3<f64>) -> bool {
        let u = (p - frame.centre).component_div(&frame.radii);
        let len = u.norm();
        len > 0.0 && self.contains((u.z / len).clamp(-1.0, 1.0).acos(), u.y.atan2(u.x))
    }

    /// The triangles of `mesh` in the region (those whose centroid is,
    /// [`contains_point`](Self::contains_point) in `frame`), in index order: the region on a
    /// mesh, its border jagged at the triangles' size.
    pub fn triangles_on(&self, mesh: &ScalpMesh, frame: &Ellipsoid) -> Vec<usize> {
        (0..mesh.triangles().len())
            .filter(|&t| {
                let c = mesh.triangles()[t]
                    .iter()
                    .map(|&i| mesh.vertices()[i])
                    .sum::<Vector3<f64>>()
                    / 3.0;
                self.contains_point(frame, &c)
            })
            .collect()
    }

    /// The region's area (m^2) on `mesh`: the areas of [`triangles_on`](Self::triangles_on).
    pub fn area_on(&self, mesh: &ScalpMesh, frame: &Ellipsoid) -> f64 {
        self.triangles_on(mesh, frame)
            .iter()
            .map(|&t| mesh.area(t))
            .sum()
    }

    /// The region's area (m^2) on `scalp`: the midpoint rule over the face's azimuths and the
    /// rest separately, each from `theta = 0` to its own limit (200 x 400 points per piece),
    /// so no cell straddles the region's border and the rule keeps its second order (relative
    /// error 1e-5 against the sphere's caps in the tests).
    pub fn area(&self, scalp: &Ellipsoid) -> f64 {
        let w = self.face_half_width.clamp(0.0, PI);
        let pieces = [
            (-w, w, self.hairline_angle),
            (w, 2.0 * PI - w, self.crown_angle),
        ];
        let (nt, np) = (200, 400);
        let mut sum = 0.0;
        for (p0, p1, limit) in pieces {
            let limit = limit.clamp(0.0, PI);
            let (dt, dp) = (limit / nt as f64, (p1 - p0) / np as f64);
            for j in 0..np {
                let phi = p0 + (j as f64 + 0.5) * dp;
                for i in 0..nt {
                    sum += scalp.area_element((i as f64 + 0.5) * dt, phi) * dt * dp;
                }
            }
        }
        sum
    }
}

/// The rest shape of the guides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Straight at rest.
    Straight,
    /// A planar wave of the bend: `k1(s) = amplitude sin(2 pi s / wavelength)` (rad/m, m),
    /// sampled at each segment's middle.
    Wavy {
        /// Peak bend (rad/m).
        amplitude: f64,
        /// Wavelength along the strand (m).
        wavelength: f64,
    },
    /// A helix of `radius` and `pitch` (m): constant twist `tau` and bend `kappa` with
    /// `kappa = r / (r^2 + c^2)`, `tau = c / (r^2 + c^2)`, `c = pitch / 2 pi` (a rod with a
    /// constant Darboux vector is a helix of that curvature and torsion).
    Curly {
        /// Helix radius (m).
        radius: f64,
        /// Rise per turn (m).
        pitch: f64,
    },
}

impl Style {
    /// Rest twist and bend (rad/m) for a segment whose middle is at arclength `s` (m).
    pub fn curvature(&self, s: f64) -> (f64, f64) {
        match *self {
            Style::Straight => (0.0, 0.0),
            Style::Wavy {
                amplitude,
                wavelength,
            } => (0.0, amplitude * (2.0 * PI * s / wavelength).sin()),
            Style::Curly { radius, pitch } => {
                let c = pitch / (2.0 * PI);
                let d = radius * radius + c * c;
                (c / d, radius / d)
            }
        }
    }
}

/// How guides grow from the region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuideSpec {
    /// Number of guide strands.
    pub count: usize,
    /// Shortest and longest guide (m); lengths spread evenly in between.
    pub length: (f64, f64),
    /// Segments per guide.
    pub segments: usize,
    /// Fibre type.
    pub hair: HairType,
    /// Rest shape.
    pub style: Style,
    /// Angle (rad) between the scalp's normal and the direction a guide leaves the scalp,
    /// tilted down the head (hair grows at a slant, and a strand straight up from the crown
    /// would stand in unstable equilibrium).
    pub tilt: f64,
}

/// What is wrong with a head's guide specification.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HeadError {
    /// A value is out of its range.
    #[error("{field} = {value} is invalid: {why}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
    /// The region holds no root.
    #[error(
        "the hair region is empty on this scalp (crown_angle and hairline_angle leave no area)"
    )]
    EmptyRegion,
    /// A guide's model is invalid.
    #[error("guide {index}: {source}")]
    Model {
        /// The guide.
        index: usize,
        /// Why.
        source: ModelError,
    },
}

fn check(field: &'static str, value: f64, ok: bool, why: &'static str) -> Result<(), HeadError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(HeadError::Invalid { field, value, why })
    }
}

/// The golden-ratio sequence `frac(i phi)`: evenly spread in [0, 1) for every prefix
/// (a low-discrepancy sequence, so a subset of the guides is spread like the whole set).
fn golden(i: usize) -> f64 {
    (i as f64 * 0.618_033_988_749_894_9).fract()
}

/// Root directions `(theta, phi)` of `count` guides: a Fibonacci lattice on the unit sphere
/// (equal solid angle per point; on the ellipsoid the density varies with the ratio of its
/// area element to the sphere's), keeping the points in `region`. The lattice is the smallest
/// that puts at least `count` points inside (bisection on its size); the few extra points are
/// dropped at evenly spaced places, so the roots cover the whole region.
pub(super) fn root_directions(region: &Region, count: usize) -> Result<Vec<(f64, f64)>, HeadError> {
    let inside = |m: usize| -> Vec<(f64, f64)> {
        (0..m)
            .map(|i| {
                let z = 1.0 - (2.0 * i as f64 + 1.0) / m as f64;
                (z.acos(), (2.0 * PI * golden(i)) - PI)
            })
            .filter(|&(t, p)| region.contains(t, p))
            .collect()
    };
    // A region of a 1e-4 of the sphere still gets MAX_GUIDES points from 1e8 lattice points;
    // below that it counts as empty.
    let (mut lo, mut hi) = (count, count.max(1));
    while inside(hi).len() < count {
        if hi > 100_000_000 / 4 {
            return Err(HeadError::EmptyRegion);
        }
        lo = hi;
        hi *= 4;
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if inside(mid).len() >= count {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let pts = inside(hi);
    let n = pts.len();
    // Keep point i when floor((i + 1) count / n) steps up: exactly `count`, evenly spaced.
    Ok(pts
        .into_iter()
        .enumerate()
        .filter(|(i, _)| (i + 1) * count / n > i * count / n)
        .map(|(_, p)| p)
        .collect())
}

/// Checks `spec`'s count, lengths, segments and tilt.
fn check_spec(spec: &GuideSpec) -> Result<(), HeadError> {
    check(
        "count",
        spec.count as f64,
        (1..=MAX_GUIDES).contains(&spec.count),
        "must be 1 to the scene limit on strands",
    )?;
    let (lo, hi) = spec.length;
    check("length min", lo, lo > 0.0, "must be > 0 m")?;
    check("length max", hi, hi >= lo, "must be >= the shortest length")?;
    check(
        "segments",
        spec.segments as f64,
        (1..=crate::scene::MAX_SEGMENTS).contains(&spec.segments),
        "must be 1 to the scene limit on segments",
    )?;
    check(
        "tilt",
        spec.tilt,
        (0.0..PI / 2.0).contains(&spec.tilt),
        "must be in [0, 90) degrees",
    )
}

/// Grows `spec.count` guide strands over `region` of `scalp`. Each root lies on the surface;
/// its strand leaves along the normal tilted by `spec.tilt` down the head (towards -z; at the
/// crown, towards the back, -x), with its major bending axis horizontal.
pub fn grow(
    scalp: &Ellipsoid,
    region: &Region,
    spec: &GuideSpec,
) -> Result<Vec<StrandModel>, HeadError> {
    check_spec(spec)?;
    for (field, r) in [
        ("radii.x", scalp.radii.x),
        ("radii.y", scalp.radii.y),
        ("radii.z", scalp.radii.z),
    ] {
        check(field, r, r > 0.0, "must be > 0 m")?;
    }
    let dirs = root_directions(region, spec.count)?;
    dirs.iter()
        .enumerate()
        .map(|(i, &(theta, phi))| {
            let root = scalp.point(theta, phi);
            guide(spec, i, root, &scalp.normal(&root))
        })
        .collect()
}

/// Roots of `count` guides on the triangles of `region` on `mesh` ([`Region::triangles_on`]
/// in `frame`), area-weighted and deterministic: guide `i` takes the point at cumulated area
/// `(i + 1/2) A / count` (`A` the region's area), so each triangle holds its share of the
/// roots to within one; inside its triangle, the fraction `w` of the triangle's area passed
/// and the golden-ratio sequence `g` place it at barycentric `(1 - sqrt w, sqrt w (1 - g),
/// sqrt w g)`, uniform in area. Returns each root with its triangle.
pub fn mesh_roots(
    mesh: &ScalpMesh,
    frame: &Ellipsoid,
    region: &Region,
    count: usize,
) -> Result<Vec<(Vector3<f64>, usize)>, HeadError> {
    let tris = region.triangles_on(mesh, frame);
    let cumulated: Vec<f64> = tris
        .iter()
        .scan(0.0, |sum, &t| {
            *sum += mesh.area(t);
            Some(*sum)
        })
        .collect();
    let total = cumulated.last().copied().unwrap_or(0.0);
    if total <= 0.0 {
        return Err(HeadError::EmptyRegion);
    }
    Ok((0..count)
        .map(|i| {
            let at = (i as f64 + 0.5) / count as f64 * total;
            let k = cumulated.partition_point(|&c| c <= at).min(tris.len() - 1);
            let t = tris[k];
            let before = if k == 0 { 0.0 } else { cumulated[k - 1] };
            let w = ((at - before) / mesh.area(t)).clamp(0.0, 1.0).sqrt();
            let g = golden(i + 1);
            let [a, b, c] = mesh.triangles()[t].map(|j| mesh.vertices()[j]);
            (a * (1.0 - w) + b * (w * (1.0 - g)) + c * (w * g), t)
        })
        .collect())
}

/// Grows `spec.count` guide strands over `region` of `mesh` ([`mesh_roots`], the region read
/// in `frame`, [`ScalpMesh::frame`] for a scene's mesh): each root on a triangle, leaving along
/// that triangle's normal tilted as in [`grow`].
pub fn grow_on_mesh(
    mesh: &ScalpMesh,
    frame: &Ellipsoid,
    region: &Region,
    spec: &GuideSpec,
) -> Result<Vec<StrandModel>, HeadError> {
    check_spec(spec)?;
    mesh_roots(mesh, frame, region, spec.count)?
        .into_iter()
        .enumerate()
        .map(|(i, (root, t))| guide(spec, i, root, &mesh.normal(t)))
        .collect()
}

/// Guide `i` of `spec`, rooted at `root` on a surface of outward `normal`.
fn guide(
    spec: &GuideSpec,
    i: usize,
    root: Vector3<f64>,
    normal: &Vector3<f64>,
) -> Result<StrandModel, HeadError> {
    let (lo, hi) = spec.length;
    let length = lo + (hi - lo) * golden(i + 1);
    let mut m = StrandModel::uniform(spec.hair, length, spec.segments);
    m.root = root;
    m.root_frame = root_frame(normal, spec.tilt);
    let per = m.dofs() / m.segments();
    let starts = m.segment_starts();
    for (q, seg) in m.rest.chunks_mut(per).enumerate() {
        let (k0, k1) = spec.style.curvature(0.5 * (starts[q] + starts[q + 1]));
        seg[0] = k0;
        seg[1] = k1;
    }
    m.validate()
        .map_err(|source| HeadError::Model { index: i, source })?;
    Ok(m)
}

/// The root frame for outward `normal`: `n0` tilted by `tilt` from the normal down the head,
/// `n1` horizontal (perpendicular to `n0` and to the vertical), `n2 = n0 x n1`.
fn root_frame(normal: &Vector3<f64>, tilt: f64) -> Matrix3<f64> {
    let down = -Vector3::z();
    let along = down - normal * normal.dot(&down);
    // At the crown the normal is vertical: tilt towards the back of the head.
    let along = if along.norm() > 1e-6 {
        along.normalize()
    } else {
        -Vector3::x()
    };
    let n0 = (normal * tilt.cos() + along * tilt.sin()).normalize();
    let side = n0.cross(&down);
    let n1 = if side.norm() > 1e-6 {
        side.normalize()
    } else {
        Vector3::y()
    };
    let n2 = n0.cross(&n1);
    Matrix3::from_columns(&[n0, n1, n2])
}

/// A head of hair: the scalp, where guides grow on it, how, and their model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Head {
    /// The scalp ellipsoid; on a mesh scalp ([`Head::guides_on`]), the mesh's frame
    /// ([`ScalpMesh::frame`]), in which the region is read.
    pub scalp: Ellipsoid,
    /// Where the guides grow.
    pub region: Region,
    /// How they grow.
    pub spec: GuideSpec,
    /// Their Super-Helix (the bending of [`grow`]'s 2-DOF guides is converted to it, with the
    /// hair type's ellipticity).
    pub model: crate::model::ModelKind,
}

impl Head {
    /// The guides of [`grow`] with the head's model, under standard gravity.
    pub fn guides(&self) -> Result<Vec<StrandModel>, HeadError> {
        self.guides_on(&Scalp::Ellipsoid(self.scalp))
    }

    /// The guides grown on `scalp` ([`grow`] on an ellipsoid, [`grow_on_mesh`] on a mesh, the
    /// region read in [`Head::scalp`]) with the head's model, under standard gravity.
    pub fn guides_on(&self, scalp: &Scalp) -> Result<Vec<StrandModel>, HeadError> {
        let ellipticity = self.spec.hair.row().ellipticity;
        let grown = match scalp {
            Scalp::Ellipsoid(e) => grow(e, &self.region, &self.spec)?,
            Scalp::Mesh(m) => grow_on_mesh(m, &self.scalp, &self.region, &self.spec)?,
        };
        Ok(grown
            .into_iter()
            .map(|m| {
                let bending = self.model.bending(m.ei, ellipticity);
                m.with_bending(bending)
            })
            .collect())
    }
}
