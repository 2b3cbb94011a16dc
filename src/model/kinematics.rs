//! Super-Helix kinematics: centreline, material frame and their derivatives in `q`.
//!
//! Closed form of `docs/discretisation.md`, written once over any [`Real`] so that the
//! same code gives values (`f64`), exact Jacobians (`Dual`) and time derivatives (`Jet2`).
//! Both models: the Darboux vector of segment `Q` is `w = (k0, k1, 0)` (2-DOF) or
//! `(k0, k1, k2)` (3-DOF), [`Darboux`]. No special case at `|W| = 0`: see [`series`](super::series).

use super::scalar::{Dual, Real, M3, V3};
use super::series::abc;
use super::strand::StrandModel;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Rotation `E(u)` and offset `P(u)` of a segment with Darboux vector `w` after local
/// arclength `u`, both in the frame of the segment start.
#[derive(Clone, Copy, Debug)]
pub struct SegmentMap<S> {
    /// `E(u) = I + a [w]x + b [w]x^2`, columns = material frame at `u`.
    pub e: M3<S>,
    /// `P(u) = u e0 + b w x e0 + c w x (w x e0)`, centreline offset.
    pub p: V3<S>,
    /// The coefficients `(a, b, c)` at `u`.
    pub abc: (S, S, S),
}

/// The segment map at local arclength `u` (m) of the 2-DOF model, `w = (k0, k1, 0)` (rad/m).
/// (Kept apart from [`segment_map_w`]: the 2-DOF values, on which the committed reports
/// depend, stay bit for bit what they were.)
pub fn segment_map<S: Real>(k0: S, k1: S, u: f64) -> SegmentMap<S> {
    let x = k0 * k0 + k1 * k1;
    let (fa, fb, fc) = abc(x.scale(u * u));
    let (a, b, c) = (fa.scale(u), fb.scale(u * u), fc.scale(u * u * u));
    let one = S::cst(1.0);
    let e = M3([
        [one - b * k1 * k1, b * k0 * k1, a * k1],
        [b * k0 * k1, one - b * k0 * k0, -(a * k0)],
        [-(a * k1), a * k0, one - b * x],
    ]);
    let p = V3([S::cst(u) - c * k1 * k1, c * k0 * k1, -(b * k1)]);
    SegmentMap {
        e,
        p,
        abc: (a, b, c),
    }
}

/// The segment map at local arclength `u` (m) for the Darboux vector `w = (k0, k1, k2)`
/// (rad/m, material frame): the exact rotation `exp(u [w]x)` in Rodrigues' form with the
/// singularity-free coefficients of [`abc`], `x = |w|^2`. With `k2 = 0` every `k2` term is
/// an exact zero and the 2-DOF map [`segment_map`] is left (to rounding).
pub fn segment_map_w<S: Real>(w: [S; 3], u: f64) -> SegmentMap<S> {
    let [k0, k1, k2] = w;
    let (s01, s12, s02) = (k0 * k0 + k1 * k1, k1 * k1 + k2 * k2, k0 * k0 + k2 * k2);
    let x = s01 + k2 * k2;
    let (fa, fb, fc) = abc(x.scale(u * u));
    let (a, b, c) = (fa.scale(u), fb.scale(u * u), fc.scale(u * u * u));
    let one = S::cst(1.0);
    // E = I + a [w]x + b (w w^T - x I).
    let e = M3([
        [one - b * s12, b * k0 * k1 - a * k2, a * k1 + b * k0 * k2],
        [b * k0 * k1 + a * k2, one - b * s02, b * k1 * k2 - a * k0],
        [b * k0 * k2 - a * k1, a * k0 + b * k1 * k2, one - b * s01],
    ]);
    let p = V3([
        S::cst(u) - c * s12,
        c * k0 * k1 + b * k2,
        c * k0 * k2 - b * k1,
    ]);
    SegmentMap {
        e,
        p,
        abc: (a, b, c),
    }
}

/// Angular generator `g_j(u) = (u I + b [w]x + c [w]x^2) e_j` of coordinate `j` (0 twist,
/// 1 bend) of the 2-DOF model in the segment's start frame: `dE/dk_j E^T = [g_j]x`.
pub fn generator<S: Real>(k0: S, k1: S, u: f64, b: S, c: S, j: usize) -> V3<S> {
    let u = S::cst(u);
    if j == 0 {
        V3([u - c * k1 * k1, c * k0 * k1, -(b * k1)])
    } else {
        V3([c * k0 * k1, u - c * k0 * k0, b * k0])
    }
}

/// The Darboux vector of one segment: `(k0, k1)` of the 2-DOF model or `(k0, k1, k2)` of
/// the 3-DOF one; each evaluates with its own closed form.
#[derive(Clone, Copy, Debug)]
pub enum Darboux<S> {
    /// `w = (k0, k1, 0)`.
    Two([S; 2]),
    /// `w = (k0, k1, k2)`.
    Three([S; 3]),
}

impl<S: Real> Darboux<S> {
    /// The Darboux vector of segment `seg` of `model` in the coordinates `q`.
    pub fn of(model: &StrandModel, q: &[S], seg: usize) -> Self {
        match model.coords_per_segment() {
            2 => Darboux::Two([q[2 * seg], q[2 * seg + 1]]),
            _ => Darboux::Three([q[3 * seg], q[3 * seg + 1], q[3 * seg + 2]]),
        }
    }

    /// The segment map at local arclength `u` (m).
    pub fn map(&self, u: f64) -> SegmentMap<S> {
        match *self {
            Darboux::Two([k0, k1]) => segment_map(k0, k1, u),
            Darboux::Three(w) => segment_map_w(w, u),
        }
    }

    /// The angular generator of coordinate `j` at `u`, given the map's `b`, `c` there.
    pub fn generator(&self, u: f64, b: S, c: S, j: usize) -> V3<S> {
        match *self {
            Darboux::Two([k0, k1]) => generator(k0, k1, u, b, c, j),
            Darboux::Three(w) => generator_w(w, u, b, c, j),
        }
    }

    /// The same vector as duals with derivative 1 along coordinate `j`.
    pub fn seeded(&self, j: usize) -> Darboux<Dual<S>> {
        let d = |i: usize, x: S| Dual::new(x, S::cst((i == j) as u8 as f64));
        match *self {
            Darboux::Two([k0, k1]) => Darboux::Two([d(0, k0), d(1, k1)]),
            Darboux::Three([k0, k1, k2]) => Darboux::Three([d(0, k0), d(1, k1), d(2, k2)]),
        }
    }
}

/// Angular generator `g_j(u) = u e_j + b w x e_j + c (w w_j - |w|^2 e_j)` of coordinate
/// `j` (0 twist, 1 bend about `n1`, 2 bend about `n2`) for the Darboux vector `w`.
pub fn generator_w<S: Real>(w: [S; 3], u: f64, b: S, c: S, j: usize) -> V3<S> {
    let [k0, k1, k2] = w;
    let u = S::cst(u);
    match j {
        0 => V3([
            u - c * (k1 * k1 + k2 * k2),
            c * k0 * k1 + b * k2,
            c * k0 * k2 - b * k1,
        ]),
        1 => V3([
            c * k0 * k1 - b * k2,
            u - c * (k0 * k0 + k2 * k2),
            b * k0 + c * k1 * k2,
        ]),
        _ => V3([
            b * k1 + c * k0 * k2,
            c * k1 * k2 - b * k0,
            u - c * (k0 * k0 + k1 * k1),
        ]),
    }
}

/// Frame and position at the start of a segment, in world coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Placement<S> {
    /// Material frame, columns `n0, n1, n2`.
    pub frame: M3<S>,
    /// Centreline point (m).
    pub point: V3<S>,
}

impl<S: Real> Placement<S> {
    /// The root placement of `model`.
    pub fn root(model: &StrandModel) -> Self {
        let f = &model.root_frame;
        Placement {
            frame: M3::from_f64([
                [f[(0, 0)], f[(0, 1)], f[(0, 2)]],
                [f[(1, 0)], f[(1, 1)], f[(1, 2)]],
                [f[(2, 0)], f[(2, 1)], f[(2, 2)]],
            ]),
            point: V3::from_f64([model.root[0], model.root[1], model.root[2]]),
        }
    }

    /// This placement moved along a segment by `map`.
    pub fn then(&self, map: &SegmentMap<S>) -> Self {
        Placement {
            frame: self.frame.mul_m(&map.e),
            point: self.point + self.frame.mul_v(map.p),
        }
    }
}

/// Placements at every segment start plus the tip (`N + 1` entries).
pub fn placements<S: Real>(model: &StrandModel, q: &[S]) -> Vec<Placement<S>> {
    placements_upto(model, q, model.segments())
}

/// Placements at the starts of the first `count` segments and the end of the last of them.
fn placements_upto<S: Real>(model: &StrandModel, q: &[S], count: usize) -> Vec<Placement<S>> {
    let mut out = Vec::with_capacity(count + 1);
    out.push(Placement::root(model));
    for (seg, &l) in model.lengths.iter().enumerate().take(count) {
        let map = Darboux::of(model, q, seg).map(l);
        let next = out[seg].then(&map);
        out.push(next);
    }
    out
}

/// Placement (frame and point) at arclength `s` (clamped to `[0, L]`).
pub fn placement_at<S: Real>(model: &StrandModel, q: &[S], s: f64) -> Placement<S> {
    let (seg, u) = model.locate(s);
    let start = placements_upto(model, q, seg)[seg];
    start.then(&Darboux::of(model, q, seg).map(u))
}

/// How far any centreline point can move between curvatures `a` and `b` (rad/m, `q` layout):
/// per segment `k`, a factor `m_k` such that the point at arclength `s` in segment `k` moves by
/// at most `s m_k` (m), `m_k = sqrt(2) sum_{j <= k} |b_j - a_j| l_j` (segment `j`'s coordinates,
/// which are its Darboux vector, and its length).
///
/// Why: the material frames `R_a`, `R_b` leave the same root frame and turn at the Darboux
/// vectors `a_j`, `b_j` (`R' = R [w]`), so `P = R_b^T R_a` obeys
/// `P' = (P - I)[a] - [b](P - I) + [a - b]`; the homogeneous part keeps the Frobenius norm, so
/// `|t_a(s) - t_b(s)| <= |P - I|_F <= sqrt(2) int_0^s |a - b|`, and the point is the integral of
/// the tangent. Tested against the kinematics in `tests/scalp_contact.rs`.
pub fn motion_bounds(model: &StrandModel, a: &[f64], b: &[f64]) -> Vec<f64> {
    let per = model.coords_per_segment();
    let mut turning = 0.0;
    model
        .lengths
        .iter()
        .enumerate()
        .map(|(k, &l)| {
            let range = per * k..per * (k + 1);
            let change = a[range.clone()]
                .iter()
                .zip(&b[range])
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt();
            turning += change * l;
            std::f64::consts::SQRT_2 * turning
        })
        .collect()
}

/// Centreline point `r(s)` (m) and frame (columns `n0, n1, n2`) for plain `f64` states.
pub fn centreline(model: &StrandModel, q: &[f64], s: f64) -> (Vector3<f64>, Matrix3<f64>) {
    let p = placement_at(model, q, s);
    let f = p.frame.values();
    (
        Vector3::from(p.point.values()),
        Matrix3::from_fn(|i, j| f[i][j]),
    )
}

/// Centreline points at `per_segment` equally spaced points per segment plus the tip.
pub fn polyline(model: &StrandModel, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
    let starts = placements(model, q);
    let mut pts = Vec::with_capacity(model.segments() * per_segment + 1);
    for (seg, &l) in model.lengths.iter().enumerate() {
        for i in 0..per_segment {
            let u = l * i as f64 / per_segment as f64;
            let p = starts[seg].then(&Darboux::of(model, q, seg).map(u));
            pts.push(Vector3::from(p.point.values()));
        }
    }
    pts.push(Vector3::from(starts[model.segments()].point.values()));
    pts
}

/// `J(s) = dr/dq` (3 x dofs) at arclength `s`, exact (one dual pass per column).
pub fn point_jacobian(model: &StrandModel, q: &[f64], s: f64) -> DMatrix<f64> {
    let n = q.len();
    let mut jac = DMatrix::zeros(3, n);
    let (seg, _) = model.locate(s);
    // Coordinates beyond the segment holding s do not move r(s).
    for col in 0..(model.coords_per_segment() * (seg + 1)).min(n) {
        let qd: Vec<Dual<f64>> = seeded(q, col);
        let r = placement_at(model, &qd, s).point;
        for i in 0..3 {
            jac[(i, col)] = r.0[i].eps;
        }
    }
    jac
}

/// `d J / d q_b` at `s` for every `b`: entry `[b]` is the 3 x dofs matrix `d^2 r / dq dq_b`.
pub fn point_jacobian_derivative(model: &StrandModel, q: &[f64], s: f64) -> Vec<DMatrix<f64>> {
    let n = q.len();
    (0..n)
        .map(|b| {
            let mut m = DMatrix::zeros(3, n);
            for col in 0..n {
                let qd: Vec<Dual<Dual<f64>>> = q
                    .iter()
                    .enumerate()
                    .map(|(i, &x)| {
                        let outer = if i == b { 1.0 } else { 0.0 };
                        let inner = if i == col { 1.0 } else { 0.0 };
                        Dual::new(Dual::new(x, inner), Dual::new(outer, 0.0))
                    })
                    .collect();
                let r = placement_at(model, &qd, s).point;
                for i in 0..3 {
                    m[(i, col)] = r.0[i].eps.eps;
                }
            }
            m
        })
        .collect()
}

/// `q` as duals with derivative 1 in coordinate `col` and 0 elsewhere.
pub fn seeded(q: &[f64], col: usize) -> Vec<Dual<f64>> {
    q.iter()
        .enumerate()
        .map(|(i, &x)| Dual::new(x, if i == col { 1.0 } else { 0.0 }))
        .collect()
}
