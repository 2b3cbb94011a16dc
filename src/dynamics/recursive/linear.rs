//! The passes of the recursive solver linearised about one state, as small matrices per
//! segment: how a change `ds` of a segment's start state (layout [`Tan`]) changes its own loads
//! and the next segment's start state, and how a change of the load from beyond a segment's
//! end reaches its start and its generalized forces.
//!
//! All maps are exact derivatives of the passes (`motion`, `Own::add`, `State::turned` and the
//! backward step of `super`); the Jacobian built from them is tested against the dual-number
//! oracle and central differences (`tests/recursive_baseline.rs`).

use super::{End, Point, V3};
use nalgebra::{Matrix3, SMatrix};

/// A start-state tangent: angular velocity `0..3`, velocity `3..6`, angular acceleration
/// `6..9`, acceleration `9..12`, contact force `12..15`.
pub const TAN: usize = 15;
const OM: usize = 0;
const VEL: usize = 3;
const ALPHA: usize = 6;
const ACC: usize = 9;
const FC: usize = 12;

/// `ds` to a segment's own loads.
#[derive(Clone, Copy, Debug)]
pub struct OwnMap<const C: usize> {
    /// To its `C` generalized forces.
    pub q: RowMap<C>,
    /// To its force (rows 0..3) and moment about its start (3..6).
    pub load: LoadMap,
}
/// `ds` to a segment's `C` generalized forces.
pub type RowMap<const C: usize> = SMatrix<f64, C, TAN>;
/// `ds` to a force and moment.
pub type LoadMap = SMatrix<f64, 6, TAN>;
/// Force and moment from beyond a segment's end (end frame) to the same at its start.
pub type Pass = SMatrix<f64, 6, 6>;
/// Force and moment from beyond a segment's end (end frame) to its generalized forces.
pub type Proj<const C: usize> = SMatrix<f64, C, 6>;

/// `[v]x`, the matrix of `v x .`.
#[inline]
fn skew(v: &V3) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `d(acc)/d(om)` at a point `p` moving at `pd` on a segment whose start turns at `om0`:
/// `acc` holds `om x (om x p) + 2 om x pd`, whose derivative along `dom` is
/// `-([om0 x p + 2 pd]x + [om0]x [p]x) dom`.
#[inline]
fn acc_by_om(om0: &V3, p: &V3, pd: &V3) -> Matrix3<f64> {
    -(skew(&(om0.cross(p) + pd * 2.0)) + skew(om0) * skew(p))
}

/// The own-load map of a segment whose start turns at `om0` (rad/s), from its nodes
/// (`(point, rhoA w, nu w, rhoI w)`) and, at the contact's segment, the contact point's
/// kinematics. Per node, `df = -(mass dacc + drag dvel)` and `dm = -inertia dalpha` have the
/// blocks (columns om, vel, alpha, acc)
/// `df: [mass ([c1]x + [om0]x [p]x) + drag [p]x, -drag I, mass [p]x, -mass I]`,
/// `dm: [inertia [orel]x, 0, -inertia I, 0]` (`c1 = om0 x p + 2 pd`), which project as in
/// `Own::add`: `q_j += dP_j.df + g_j.dm`, `F += df`, `M += p x df + dm`.
pub fn own_map<'a, const C: usize>(
    om0: &V3,
    nodes: impl Iterator<Item = (&'a Point<C>, f64, f64, f64)>,
    contact: Option<&super::Local<C>>,
) -> OwnMap<C> {
    let mut a = OwnMap {
        q: RowMap::zeros(),
        load: LoadMap::zeros(),
    };
    let id = Matrix3::identity();
    for (pt, mass, drag, inertia) in nodes {
        let at = &pt.at;
        let px = skew(&at.p);
        let f_om = -acc_by_om(om0, &at.p, &at.pd) * mass + px * drag;
        let blocks_f = [f_om, -id * drag, px * mass, -id * mass];
        for (blk, f) in [OM, VEL, ALPHA, ACC].into_iter().zip(&blocks_f) {
            let mut fb = a.load.fixed_view_mut::<3, 3>(0, blk);
            fb += f;
            let mut mb = a.load.fixed_view_mut::<3, 3>(3, blk);
            mb += px * f;
            for j in 0..C {
                let mut q = a.q.fixed_view_mut::<1, 3>(j, blk);
                q += at.dp[j].transpose() * f;
            }
        }
        if inertia != 0.0 {
            let blocks_m = [skew(&at.orel) * inertia, -id * inertia];
            for (blk, m) in [OM, ALPHA].into_iter().zip(&blocks_m) {
                let mut mb = a.load.fixed_view_mut::<3, 3>(3, blk);
                mb += m;
                for j in 0..C {
                    let mut q = a.q.fixed_view_mut::<1, 3>(j, blk);
                    q += at.g[j].transpose() * m;
                }
            }
        }
    }
    if let Some(at) = contact {
        a.load.fixed_view_mut::<3, 3>(0, FC).copy_from(&id);
        a.load.fixed_view_mut::<3, 3>(3, FC).copy_from(&skew(&at.p));
        for j in 0..C {
            a.q.fixed_view_mut::<1, 3>(j, FC)
                .copy_from(&at.dp[j].transpose());
        }
    }
    a
}

/// The carry map of a segment: the end's motion (as `motion`) turned into the end frame,
/// `ds_next = blockdiag(E^T) (I + lower) ds`, kept as its blocks (a product with it costs a
/// third of a dense 15 x 15 one).
#[derive(Clone, Copy, Debug, Default)]
pub struct Carry {
    /// `E^T` (end frame from start frame).
    et: Matrix3<f64>,
    /// `d vel / d om = -[P]x`.
    vel_om: Matrix3<f64>,
    /// `d alpha / d om = -[orel]x`.
    alpha_om: Matrix3<f64>,
    /// `d acc / d om` (see [`acc_by_om`]).
    acc_om: Matrix3<f64>,
}

impl Carry {
    /// The carry map of a segment whose start turns at `om0` (rad/s).
    pub fn new<const C: usize>(om0: &V3, end: &End<C>) -> Self {
        let at = &end.at;
        Carry {
            et: end.e.transpose(),
            vel_om: -skew(&at.p),
            alpha_om: -skew(&at.orel),
            acc_om: acc_by_om(om0, &at.p, &at.pd),
        }
    }

    /// `z B` for a map `z` of the next segment's start state: the same map of this segment's.
    #[inline]
    pub fn pull<const R: usize>(&self, z: &SMatrix<f64, R, TAN>) -> SMatrix<f64, R, TAN> {
        // (z blockdiag(E^T)) (I + lower); `d acc / d alpha = d vel / d om = -[P]x`.
        let mut out = SMatrix::<f64, R, TAN>::zeros();
        for blk in (0..TAN).step_by(3) {
            out.fixed_columns_mut::<3>(blk)
                .copy_from(&(z.fixed_columns::<3>(blk) * self.et));
        }
        let (vel, alpha, acc) = (
            out.fixed_columns::<3>(VEL).into_owned(),
            out.fixed_columns::<3>(ALPHA).into_owned(),
            out.fixed_columns::<3>(ACC).into_owned(),
        );
        let mut om = out.fixed_columns_mut::<3>(OM);
        om += vel * self.vel_om + alpha * self.alpha_om + acc * self.acc_om;
        let mut al = out.fixed_columns_mut::<3>(ALPHA);
        al += acc * self.vel_om;
        out
    }
}

/// Force and moment from beyond the end to the segment's start:
/// `(E fb, E mb + P(l) x E fb)`.
pub fn pass_map<const C: usize>(end: &End<C>) -> Pass {
    let mut t = Pass::zeros();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(&end.e);
    t.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(skew(&end.at.p) * end.e));
    t.fixed_view_mut::<3, 3>(3, 3).copy_from(&end.e);
    t
}

/// Force and moment from beyond the end to the segment's generalized forces:
/// `(E fb).dP_j(l) + (E mb).g_j(l)`.
pub fn proj_map<const C: usize>(end: &End<C>) -> Proj<C> {
    let mut p = Proj::<C>::zeros();
    for j in 0..C {
        p.fixed_view_mut::<1, 3>(j, 0)
            .copy_from(&(end.at.dp[j].transpose() * end.e));
        p.fixed_view_mut::<1, 3>(j, 3)
            .copy_from(&(end.at.g[j].transpose() * end.e));
    }
    p
}
