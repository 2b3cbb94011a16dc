//! Render strands: many more strands than guides, for drawing only, interpolated from the
//! guides' centrelines (m, world frame).
//!
//! Scheme: modified Shepard interpolation (Franke and Nielson 1980) over the `k` nearest guide
//! roots. For a render root at distances `d_1 <= ... <= d_k` from its `k` nearest guide roots
//! and `R = d_(k+1)` to the next one, guide `i` weighs `((R - d_i) / (R d_i))^2`, normalised to
//! sum 1. A guide root's own render strand takes weight 1 on that guide; the weight of the
//! `k`-th neighbour falls to zero as the next guide becomes as near, so weights change
//! continuously as a render root moves across the scalp (plain inverse distance over a
//! fixed `k` would jump there). Distances are straight lines between roots: roots are near
//! each other on the scalp, where chords and geodesics agree.
//!
//! A render strand's centreline at fraction `u` of its length is its root plus the weighted
//! guide offsets `c_i(u) - c_i(0)`, each guide sampled at the same fraction `u` of its own
//! polyline length (guides differ in length). Weights are computed once; a frame costs
//! `render strands x k x samples` point updates (measured in `benches/render_strands.rs`).

use super::guides::{mesh_roots, root_directions, HeadError, Region};
use super::scalp::{Ellipsoid, Scalp};
use nalgebra::{Point3, Vector3};

/// Most render strands of one head (10 times the most guides: drawing more than that at frame
/// rate is beyond the demo's line batches).
pub const MAX_RENDER_STRANDS: usize = 100_000;

/// Most guides a render strand is interpolated from.
pub const MAX_NEIGHBOURS: usize = 16;

/// Most samples along one render strand.
pub const MAX_SAMPLES: usize = 1000;

/// Why render strands cannot be built or interpolated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    /// A count is out of its range.
    #[error("render strands: {field} = {value} is invalid: {why}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The rule it breaks.
        why: &'static str,
    },
    /// A root is not a finite point.
    #[error("render strands: {which} root {index} is not finite")]
    NotFinite {
        /// `guide` or `render`.
        which: &'static str,
        /// Its index.
        index: usize,
    },
    /// A frame has another number of guides than the weights were built for.
    #[error("render strands: the frame has {got} guide centrelines, the weights were built for {expected}")]
    GuideCount {
        /// Guides the weights expect.
        expected: usize,
        /// Guides given.
        got: usize,
    },
    /// A guide centreline has fewer than two points.
    #[error("render strands: guide {index} has {points} point(s), at least 2 are needed")]
    ShortGuide {
        /// The guide.
        index: usize,
        /// Its point count.
        points: usize,
    },
}

/// Render roots on the scalp: `count` points of the same evenly spread lattice the guides grow
/// from ([`grow`](super::grow)), over `region`.
pub fn render_roots(
    scalp: &Ellipsoid,
    region: &Region,
    count: usize,
) -> Result<Vec<Vector3<f64>>, HeadError> {
    check_count(count)?;
    Ok(root_directions(region, count)?
        .into_iter()
        .map(|(theta, phi)| scalp.point(theta, phi))
        .collect())
}

/// Render roots on `scalp`: on the ellipsoid [`render_roots`]; on a mesh, `count` points spread
/// over the triangles of `region` read in the mesh's `frame` ([`mesh_roots`], as the guides
/// grow there), each on its triangle.
pub fn render_roots_on(
    scalp: &Scalp,
    frame: &Ellipsoid,
    region: &Region,
    count: usize,
) -> Result<Vec<Vector3<f64>>, HeadError> {
    match scalp {
        Scalp::Ellipsoid(e) => render_roots(e, region, count),
        Scalp::Mesh(mesh) => {
            check_count(count)?;
            Ok(mesh_roots(mesh, frame, region, count)?
                .into_iter()
                .map(|(p, _)| p)
                .collect())
        }
    }
}

/// Refuses a render strand count outside `1..=MAX_RENDER_STRANDS`.
fn check_count(count: usize) -> Result<(), HeadError> {
    if (1..=MAX_RENDER_STRANDS).contains(&count) {
        Ok(())
    } else {
        Err(HeadError::Invalid {
            field: "render strands",
            value: count as f64,
            why: "must be 1 to 100000",
        })
    }
}

/// Render roots and their weights over the guides.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderHair {
    roots: Vec<Vector3<f64>>,
    guides: usize,
    /// Per render strand, `k` pairs (guide index, weight), weights summing to 1.
    weights: Vec<(u32, f64)>,
    k: usize,
}

/// Render strands' centrelines, `samples` points each, root to tip, strand after strand.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RenderStrands {
    /// Points per strand.
    pub samples: usize,
    /// All points (m), `samples` per strand.
    pub points: Vec<Point3<f64>>,
}

impl RenderStrands {
    /// Number of strands.
    pub fn len(&self) -> usize {
        self.points.len().checked_div(self.samples).unwrap_or(0)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points of strand `i`.
    pub fn strand(&self, i: usize) -> &[Point3<f64>] {
        &self.points[i * self.samples..(i + 1) * self.samples]
    }

    /// Every strand's points in turn.
    pub fn iter(&self) -> impl Iterator<Item = &[Point3<f64>]> {
        self.points.chunks(self.samples.max(1))
    }
}

fn check(
    field: &'static str,
    value: usize,
    ok: bool,
    why: &'static str,
) -> Result<(), RenderError> {
    if ok {
        Ok(())
    } else {
        Err(RenderError::Invalid { field, value, why })
    }
}

fn check_finite(which: &'static str, roots: &[Vector3<f64>]) -> Result<(), RenderError> {
    match roots.iter().position(|r| !r.iter().all(|c| c.is_finite())) {
        Some(index) => Err(RenderError::NotFinite { which, index }),
        None => Ok(()),
    }
}

/// The modified Shepard weights of the `k` nearest of `guides` at `p`, as (index, weight).
/// With `k` at least the number of guides there is no `(k+1)`-th to fade towards, and the
/// weights are plain inverse squared distances.
fn shepard(p: &Vector3<f64>, guides: &[Vector3<f64>], k: usize, out: &mut Vec<(u32, f64)>) {
    // The k + 1 nearest by squared distance, in ascending order (insertion into a short list:
    // k is small, so this beats a heap).
    let mut near: Vec<(f64, u32)> = Vec::with_capacity(k + 2);
    for (i, g) in guides.iter().enumerate() {
        let d2 = (g - p).norm_squared();
        if near.len() <= k || d2 < near[k].0 {
            let at = near.partition_point(|&(e, _)| e <= d2);
            near.insert(at, (d2, i as u32));
            near.truncate(k + 1);
        }
    }
    let start = out.len();
    let kk = k.min(guides.len());
    // A render root on a guide root (to rounding) is that guide.
    if near[0].0.sqrt() <= 1e-12 {
        out.push((near[0].1, 1.0));
        out.extend(near[1..kk].iter().map(|&(_, i)| (i, 0.0)));
        return;
    }
    let far = (near.len() > k).then(|| near[k].0.sqrt());
    let mut sum = 0.0;
    for &(d2, i) in &near[..kk] {
        let d = d2.sqrt();
        let w = match far {
            Some(r) => ((r - d).max(0.0) / (r * d)).powi(2),
            None => 1.0 / d2,
        };
        sum += w;
        out.push((i, w));
    }
    if sum > 0.0 {
        for w in &mut out[start..] {
            w.1 /= sum;
        }
    } else {
        // All k nearest exactly as far as the (k+1)-th (a tie on a symmetric lattice): the
        // faded weights vanish together; share equally.
        for w in &mut out[start..] {
            w.1 = 1.0 / kk as f64;
        }
    }
}

/// `polyline` at fractions `j / (samples - 1)` of its length (linear between its points),
/// as offsets from its first point, into `out`.
fn resample_offsets(polyline: &[Point3<f64>], samples: usize, out: &mut Vec<Vector3<f64>>) {
    out.clear();
    let total: f64 = polyline.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let root = polyline[0];
    let (mut seg, mut walked) = (0usize, 0.0);
    let last = polyline.len() - 1;
    for j in 0..samples {
        if j + 1 == samples {
            out.push(polyline[last] - root);
            break;
        }
        let target = total * j as f64 / (samples - 1) as f64;
        // Advance to the segment holding `target`.
        while seg + 1 < last && walked + (polyline[seg + 1] - polyline[seg]).norm() < target {
            walked += (polyline[seg + 1] - polyline[seg]).norm();
            seg += 1;
        }
        let len = (polyline[seg + 1] - polyline[seg]).norm();
        let t = if len > 0.0 {
            ((target - walked) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(polyline[seg] + (polyline[seg + 1] - polyline[seg]) * t - root);
    }
}

impl RenderHair {
    /// Weights of each of `render_roots` over its `neighbours` nearest of `guide_roots` (all m,
    /// world frame). Building costs `render strands x guides` distance evaluations, once.
    pub fn new(
        guide_roots: &[Vector3<f64>],
        render_roots: Vec<Vector3<f64>>,
        neighbours: usize,
    ) -> Result<Self, RenderError> {
        check(
            "guides",
            guide_roots.len(),
            (1..=u32::MAX as usize).contains(&guide_roots.len()),
            "at least one guide is needed",
        )?;
        check(
            "render strands",
            render_roots.len(),
            render_roots.len() <= MAX_RENDER_STRANDS,
            "at most 100000",
        )?;
        check(
            "neighbours",
            neighbours,
            (1..=MAX_NEIGHBOURS).contains(&neighbours),
            "must be 1 to 16",
        )?;
        check_finite("guide", guide_roots)?;
        check_finite("render", &render_roots)?;
        let k = neighbours.min(guide_roots.len());
        let mut weights = Vec::with_capacity(render_roots.len() * k);
        for r in &render_roots {
            shepard(r, guide_roots, neighbours, &mut weights);
        }
        Ok(RenderHair {
            roots: render_roots,
            guides: guide_roots.len(),
            weights,
            k,
        })
    }

    /// Number of render strands.
    pub fn len(&self) -> usize {
        self.roots.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.roots.is_empty()
    }

    /// The render roots (m).
    pub fn roots(&self) -> &[Vector3<f64>] {
        &self.roots
    }

    /// Number of guides the weights were built for.
    pub fn guides(&self) -> usize {
        self.guides
    }

    /// Render strand `i`'s (guide index, weight) pairs; the weights sum to 1.
    pub fn weights(&self, i: usize) -> &[(u32, f64)] {
        &self.weights[i * self.k..(i + 1) * self.k]
    }

    /// Every render strand's centreline with `samples` points, from the guides' centrelines
    /// (root to tip, m) of one frame, into `out` (its memory reused from frame to frame).
    pub fn interpolate<'a>(
        &self,
        guides: impl ExactSizeIterator<Item = &'a [Point3<f64>]>,
        samples: usize,
        out: &mut RenderStrands,
    ) -> Result<(), RenderError> {
        check(
            "samples",
            samples,
            (2..=MAX_SAMPLES).contains(&samples),
            "must be 2 to 1000",
        )?;
        if guides.len() != self.guides {
            return Err(RenderError::GuideCount {
                expected: self.guides,
                got: guides.len(),
            });
        }
        // Every guide's offsets at the render samples' fractions: guides x samples.
        let mut offsets = Vec::with_capacity(self.guides * samples);
        let mut one = Vec::with_capacity(samples);
        for (index, g) in guides.enumerate() {
            if g.len() < 2 {
                return Err(RenderError::ShortGuide {
                    index,
                    points: g.len(),
                });
            }
            resample_offsets(g, samples, &mut one);
            offsets.extend_from_slice(&one);
        }
        out.samples = samples;
        out.points.clear();
        out.points.reserve(self.roots.len() * samples);
        for (root, w) in self.roots.iter().zip(self.weights.chunks(self.k)) {
            let at = out.points.len();
            out.points
                .extend(std::iter::repeat_n(Point3::from(*root), samples));
            for &(g, wg) in w {
                if wg == 0.0 {
                    continue;
                }
                let o = &offsets[g as usize * samples..(g as usize + 1) * samples];
                for (p, d) in out.points[at..].iter_mut().zip(o) {
                    *p += d * wg;
                }
            }
        }
        Ok(())
    }
}
