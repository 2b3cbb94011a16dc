//! The hand-written O(N) solver: recursive Newton-Euler over the segments in plain `f64`, with
//! hand-derived tangents for the iteration matrix (Bertails 2009, "Linear Time Super-Helices";
//! the recursive Newton-Euler algorithm of serial robots, Featherstone 2008, ch. 5).
//!
//! Every quantity is kept in the frame of its segment's start, so the placement of the strand
//! never enters the equations, only the directions of gravity and of the contact force.
//! - Forward pass: the start state of segment Q (angular velocity, velocity, angular
//!   acceleration, acceleration minus gravity, contact force) gives the motion of its Gauss
//!   points (`model.quadrature` Gauss-Legendre nodes) and of its end, which
//!   `E^T` turns into the next segment's start state. The loads at the nodes are
//!   `f = -w (rhoA (r'' - g) + nu r')` and `m = -w rhoI omega'`; the segment's own loads are
//!   summed into their generalized forces, force and moment.
//! - Backward pass: the force and moment beyond the segment's end, turned into its start frame,
//!   plus its own loads, projected on its two coordinates with `dP/dk_j` and `g_j`
//!   (a coordinate of segment Q moves everything beyond Q rigidly).
//!
//! The residual is `K (q - rest) + D v - Q(q, v, v')` in rows `2N..4N` (`docs/discretisation.md`).
//! The iteration matrix takes, per segment P, four tangent directions (`d/dk_j` and
//! `d/dv_j + cj d/dv'_j`) through both passes: segment P's own kinematics change (derivatives
//! of the segment map to third order, `helix::tangent_k`, `helix::tangent_v`), the segments
//! beyond P see a changed start state, the segments before P a changed load from beyond. That
//! is O(N) per direction, O(N^2) for the matrix; the mass matrix is the same with the
//! accelerations alone. Exact up to rounding: tested against the dual-number oracle
//! [`super::Handwritten`], the generated solver and central differences
//! (`tests/recursive_baseline.rs`). No allocation after construction, except what the trait's
//! signatures return (`centreline`) or resize (`point_jacobian`).

mod helix;

use super::{ContactUnsupported, PointForce, StrandDynamics};
use crate::model::quadrature::gauss_legendre;
use crate::model::StrandModel;
use helix::{coefs, local, rotation, shape, tangent_k, tangent_v, Local, LocalTangent, V3};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Motion at a segment's start (or end), in the segment's start frame.
#[derive(Clone, Copy, Debug, Default)]
struct State {
    /// Angular velocity of the frame (rad/s).
    om: V3,
    /// Velocity (m/s).
    vel: V3,
    /// Angular acceleration (rad/s^2).
    alpha: V3,
    /// Acceleration minus gravity (m/s^2).
    acc: V3,
    /// The contact force (N), carried until its segment.
    fc: V3,
}

impl State {
    /// This state seen from a frame turned by `e` (columns: the new frame's axes).
    #[inline]
    fn turned(&self, e: &Matrix3<f64>) -> State {
        let et = e.transpose();
        State {
            om: et * self.om,
            vel: et * self.vel,
            alpha: et * self.alpha,
            acc: et * self.acc,
            fc: et * self.fc,
        }
    }
}

/// Constants of one Gauss node.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Local arclength (m).
    u: f64,
    /// `rhoA w` (kg).
    mass: f64,
    /// `nu w` (N s/m).
    drag: f64,
    /// `rhoI w` (kg m^2).
    inertia: f64,
}

/// A node's kinematics and its load, from the last forward pass.
#[derive(Clone, Copy, Debug, Default)]
struct Point {
    at: Local,
    /// Force on the strand (N).
    f: V3,
    /// Moment on the strand (N m).
    m: V3,
}

/// A segment's own loads summed: generalized forces (N m), force (N) and moment about the
/// segment's start (N m), in its start frame.
#[derive(Clone, Copy, Debug, Default)]
struct Own {
    q: [f64; 2],
    f: V3,
    m: V3,
}

impl Own {
    /// Adds a force `f` and moment `m` at a point with kinematics `at`.
    #[inline]
    fn add(&mut self, at: &Local, f: &V3, m: &V3) {
        for j in 0..2 {
            self.q[j] += f.dot(&at.dp[j]) + m.dot(&at.g(j));
        }
        self.f += f;
        self.m += at.p.cross(f) + m;
    }
}

/// What the passes keep of a segment's end.
#[derive(Clone, Copy, Debug, Default)]
struct End {
    at: Local,
    /// `E(l)`.
    e: Matrix3<f64>,
    /// Motion of the end, in the segment's start frame (`fc` unused).
    x: State,
    /// Force (N) and moment about the end (N m) of everything beyond, in the end frame.
    fb: V3,
    mb: V3,
}

/// The contact: segment, local arclength (m), force in the world frame (N).
#[derive(Clone, Copy, Debug)]
struct Contact {
    seg: usize,
    u: f64,
    force: V3,
}

/// One tangent direction of the passes: curvature `m` of the seed segment, or its rate and
/// acceleration `(dv, dvp) e_m`.
#[derive(Clone, Copy, Debug)]
enum Dir {
    K(usize),
    V { m: usize, dv: f64, dvp: f64 },
}

/// A segment's `(k, v, v')` (rad/m, rad/(m s), rad/(m s^2)).
type Coords = ([f64; 2], [f64; 2], [f64; 2]);

/// Segment `seg`'s entries of `q`, `v` and `vp`.
#[inline]
fn pair(q: &[f64], seg: usize, v: &[f64], vp: &[f64]) -> Coords {
    let at = |x: &[f64]| [x[2 * seg], x[2 * seg + 1]];
    (at(q), at(v), at(vp))
}

/// Largest number of directions per seed (the iteration matrix's four).
const DIRS: usize = 4;

/// The recursive hand-written solver.
#[derive(Clone, Debug)]
pub struct Recursive {
    model: StrandModel,
    /// Gauss nodes, `N x G`.
    nodes: Vec<Node>,
    g: usize,
    stiff: Vec<f64>,
    damp: Vec<f64>,
    /// World to root frame.
    root_t: Matrix3<f64>,
    /// `-R0^T g` (m/s^2): gravity folded into the accelerations.
    acc0: V3,
    rot: bool,
    contact: Option<Contact>,
    // Scratch, sized once.
    starts: Vec<State>,
    /// Curvatures, rates and accelerations of every segment in the last forward pass.
    coords: Vec<Coords>,
    points: Vec<Point>,
    ends: Vec<End>,
    own: Vec<Own>,
    /// The contact point's kinematics (position and `dP/dk` only).
    cpoint: Local,
    own_t: Vec<[Own; DIRS]>,
    moves: Vec<[V3; 4]>,
    tips: Vec<V3>,
    y: Vec<f64>,
    yp: Vec<f64>,
    res: Vec<f64>,
}

impl Recursive {
    /// A solver for `model` (validated by the caller, see [`StrandModel::validate`]).
    pub fn new(model: StrandModel) -> Self {
        let (xi, om) = gauss_legendre(model.quadrature);
        let nodes = model
            .lengths
            .iter()
            .flat_map(|&l| {
                let model = &model;
                xi.iter().zip(&om).map(move |(x, w)| {
                    let (u, w) = (0.5 * l * (1.0 + x), 0.5 * l * w);
                    Node {
                        u,
                        mass: model.rho_a * w,
                        drag: model.nu * w,
                        inertia: model.rho_i * w,
                    }
                })
            })
            .collect();
        let n = model.segments();
        let d = model.dofs();
        let root_t = model.root_frame.transpose();
        Recursive {
            g: model.quadrature,
            nodes,
            stiff: model.stiffness(),
            damp: (0..d).map(|i| model.gamma * model.lengths[i / 2]).collect(),
            acc0: -(root_t * model.gravity),
            root_t,
            rot: model.rho_i > 0.0,
            contact: None,
            starts: vec![State::default(); n],
            coords: vec![([0.0; 2], [0.0; 2], [0.0; 2]); n],
            points: vec![Point::default(); n * model.quadrature],
            ends: vec![End::default(); n],
            own: vec![Own::default(); n],
            cpoint: Local::default(),
            own_t: vec![[Own::default(); DIRS]; n],
            moves: vec![[V3::zeros(); 4]; n],
            tips: vec![V3::zeros(); n],
            y: vec![0.0; 2 * d],
            yp: vec![0.0; 2 * d],
            res: vec![0.0; 2 * d],
            model,
        }
    }

    /// Forward pass: start states, own loads and end motions of every segment, and the node
    /// kinematics and loads if `keep` (the tangents need them, the residual does not).
    fn forward(&mut self, q: &[f64], v: &[f64], vp: &[f64], contact: Option<Contact>, keep: bool) {
        let mut st = State {
            acc: self.acc0,
            fc: contact.map_or(V3::zeros(), |c| self.root_t * c.force),
            ..State::default()
        };
        for seg in 0..self.model.segments() {
            self.starts[seg] = st;
            let (k, vs, vps) = pair(q, seg, v, vp);
            self.coords[seg] = (k, vs, vps);
            let x = k[0] * k[0] + k[1] * k[1];
            let mut own = Own::default();
            for i in seg * self.g..(seg + 1) * self.g {
                let nd = self.nodes[i];
                let at = local(&coefs::<3>(x, nd.u), k, vs, vps, self.rot);
                let (vel, acc, alpha) = motion(&st, &at);
                let f = -(acc * nd.mass + vel * nd.drag);
                let m = -alpha * nd.inertia;
                own.add(&at, &f, &m);
                if keep {
                    self.points[i] = Point { at, f, m };
                }
            }
            if let Some(c) = contact.filter(|c| c.seg == seg) {
                self.cpoint = shape(&coefs::<2>(x, c.u), k);
                own.add(&self.cpoint, &st.fc, &V3::zeros());
            }
            self.own[seg] = own;
            let l = self.model.lengths[seg];
            let co = coefs::<3>(x, l);
            let at = local(&co, k, vs, vps, true);
            let (vel, acc, alpha) = motion(&st, &at);
            let e = rotation(co.a[0], co.b[0], k);
            let xe = State {
                om: st.om + at.orel,
                vel,
                alpha,
                acc,
                fc: st.fc,
            };
            self.ends[seg] = End {
                at,
                e,
                x: xe,
                ..End::default()
            };
            st = xe.turned(&e);
        }
    }

    /// Backward pass: the equations of motion into `res[2N..]`, the loads beyond every
    /// segment's end into the scratch.
    fn backward(&mut self, q: &[f64], v: &[f64], res: &mut [f64]) {
        let d = self.model.dofs();
        let (mut fb, mut mb) = (V3::zeros(), V3::zeros());
        for seg in (0..self.model.segments()).rev() {
            let end = &mut self.ends[seg];
            end.fb = fb;
            end.mb = mb;
            let (fe, me) = (end.e * fb, end.e * mb);
            let own = &self.own[seg];
            for j in 0..2 {
                let i = 2 * seg + j;
                let gen = own.q[j] + fe.dot(&end.at.dp[j]) + me.dot(&end.at.g(j));
                res[d + i] =
                    self.stiff[i] * (q[i] - self.model.rest[i]) + self.damp[i] * v[i] - gen;
            }
            fb = fe + own.f;
            mb = me + end.at.p.cross(&fe) + own.m;
        }
    }

    /// The columns of `-dQ/d(dirs)` seeded at segment `seed`, into `out[row0 + i, cols[dir]]`
    /// for every coordinate `i` (the state of the last forward and backward passes).
    fn tangent_block<const D: usize>(
        &mut self,
        seed: usize,
        dirs: [Dir; D],
        cols: [usize; D],
        row0: usize,
        out: &mut DMatrix<f64>,
    ) {
        let n = self.model.segments();
        let mut dst = [State::default(); D];
        let end_t = self.seed_segment(seed, &dirs, &mut dst);
        for seg in seed + 1..n {
            self.carry_segment(seg, &mut dst);
        }
        let mut dfb = [V3::zeros(); D];
        let mut dmb = [V3::zeros(); D];
        for seg in (0..n).rev() {
            let end = &self.ends[seg];
            let (fe, me) = (end.e * end.fb, end.e * end.mb);
            for k in 0..D {
                let mut dfe = end.e * dfb[k];
                let mut dme = end.e * dmb[k];
                let mut dq = [0.0; 2];
                if seg >= seed {
                    let o = &self.own_t[seg][k];
                    dq = o.q;
                    if seg == seed {
                        let t = &end_t[k];
                        dfe += t.gamma.cross(&fe);
                        dme += t.gamma.cross(&me);
                        for (j, dqj) in dq.iter_mut().enumerate() {
                            *dqj += fe.dot(&t.d.dp[j]) + me.dot(&t.d.g(j));
                        }
                        dmb[k] = t.d.p.cross(&fe);
                    } else {
                        dmb[k] = V3::zeros();
                    }
                    dfb[k] = o.f;
                    dmb[k] += o.m;
                } else {
                    dfb[k] = V3::zeros();
                    dmb[k] = V3::zeros();
                }
                for (j, dqj) in dq.iter_mut().enumerate() {
                    *dqj += dfe.dot(&end.at.dp[j]) + dme.dot(&end.at.g(j));
                    out[(row0 + 2 * seg + j, cols[k])] = -*dqj;
                }
                dfb[k] += dfe;
                dmb[k] += dme + end.at.p.cross(&dfe);
            }
        }
    }

    /// The seed segment's own tangents along `dirs` (its start state is unchanged): own loads
    /// into `own_t[seed]`, the next segment's start state into `dst`; returns the tangents of
    /// the end's kinematics.
    fn seed_segment<const D: usize>(
        &mut self,
        seed: usize,
        dirs: &[Dir; D],
        dst: &mut [State; D],
    ) -> [LocalTangent; D] {
        let (k, vs, vps) = self.coords[seed];
        let x = k[0] * k[0] + k[1] * k[1];
        let st = self.starts[seed];
        let along = |co: &helix::Coefs<4>, at: &Local, dir: Dir| match dir {
            Dir::K(m) => tangent_k(co, k, vs, vps, m),
            Dir::V { m, dv, dvp } => tangent_v(co, k, vs, at, m, dv, dvp),
        };
        let mut own = [Own::default(); D];
        for i in seed * self.g..(seed + 1) * self.g {
            let (nd, pt) = (self.nodes[i], self.points[i]);
            let co = coefs::<4>(x, nd.u);
            for (o, &dir) in own.iter_mut().zip(dirs) {
                let t = along(&co, &pt.at, dir);
                let (dvel, dacc, dalpha) = motion_tangent(&st, &State::default(), &pt.at, &t.d);
                let df = -(dacc * nd.mass + dvel * nd.drag);
                let dm = -dalpha * nd.inertia;
                o.add(&pt.at, &df, &dm);
                o.add_moved(&t.d, &pt.f, &pt.m);
            }
        }
        if let Some(c) = self.contact.filter(|c| c.seg == seed) {
            let co = coefs::<4>(x, c.u);
            for (o, &dir) in own.iter_mut().zip(dirs) {
                if let Dir::K(m) = dir {
                    let t = tangent_k(&co, k, [0.0; 2], [0.0; 2], m);
                    o.add_moved(&t.d, &st.fc, &V3::zeros());
                }
            }
        }
        self.own_t[seed][..D].copy_from_slice(&own);
        let end = self.ends[seed];
        let co = coefs::<4>(x, self.model.lengths[seed]);
        std::array::from_fn(|i| {
            let t = along(&co, &end.at, dirs[i]);
            let (vel, acc, alpha) = motion_tangent(&st, &State::default(), &end.at, &t.d);
            let dx = State {
                om: t.d.orel,
                vel,
                alpha,
                acc,
                fc: V3::zeros(),
            };
            dst[i] = turned_tangent(&end.x, &dx, &t.gamma, &end.e);
            t
        })
    }

    /// A segment beyond the seed: its start state changes by `dst`, its own kinematics do not.
    fn carry_segment<const D: usize>(&mut self, seg: usize, dst: &mut [State; D]) {
        let st = self.starts[seg];
        let mut own = [Own::default(); D];
        for i in seg * self.g..(seg + 1) * self.g {
            let (nd, pt) = (self.nodes[i], &self.points[i]);
            for (o, ds) in own.iter_mut().zip(dst.iter()) {
                let (dvel, dacc, dalpha) = motion_shift(&st, ds, &pt.at);
                let df = -(dacc * nd.mass + dvel * nd.drag);
                let dm = -dalpha * nd.inertia;
                o.add(&pt.at, &df, &dm);
            }
        }
        if self.contact.is_some_and(|c| c.seg == seg) {
            for (o, ds) in own.iter_mut().zip(dst.iter()) {
                o.add(&self.cpoint, &ds.fc, &V3::zeros());
            }
        }
        self.own_t[seg][..D].copy_from_slice(&own);
        let end = &self.ends[seg];
        for ds in dst.iter_mut() {
            let (vel, acc, alpha) = motion_shift(&st, ds, &end.at);
            let dx = State {
                om: ds.om,
                vel,
                alpha,
                acc,
                fc: ds.fc,
            };
            *ds = dx.turned(&end.e);
        }
    }
}

impl Own {
    /// Adds the change of a load's projection and moment arm when its point moves by `dat`
    /// (the load itself fixed).
    #[inline]
    fn add_moved(&mut self, dat: &Local, f: &V3, m: &V3) {
        for j in 0..2 {
            self.q[j] += f.dot(&dat.dp[j]) + m.dot(&dat.g(j));
        }
        self.m += dat.p.cross(f);
    }
}

/// Velocity, acceleration minus gravity and angular acceleration of a point with local
/// kinematics `at` on a segment whose start moves as `st` (all in the start frame).
#[inline]
fn motion(st: &State, at: &Local) -> (V3, V3, V3) {
    let wr = st.om.cross(&at.p);
    let vel = st.vel + wr + at.pd;
    let acc = st.acc + st.alpha.cross(&at.p) + st.om.cross(&(wr + at.pd * 2.0)) + at.pdd;
    let alpha = st.alpha + st.om.cross(&at.orel) + at.orel_d;
    (vel, acc, alpha)
}

/// The tangent of [`motion`] when the start state changes by `ds` and the point's local
/// kinematics by `dat`.
#[inline]
fn motion_tangent(st: &State, ds: &State, at: &Local, dat: &Local) -> (V3, V3, V3) {
    let (mut vel, mut acc, mut alpha) = motion_shift(st, ds, at);
    let dwr = st.om.cross(&dat.p);
    vel += dwr + dat.pd;
    acc += st.alpha.cross(&dat.p) + st.om.cross(&(dwr + dat.pd * 2.0)) + dat.pdd;
    alpha += st.om.cross(&dat.orel) + dat.orel_d;
    (vel, acc, alpha)
}

/// The tangent of [`motion`] when only the start state changes, by `ds`.
#[inline]
fn motion_shift(st: &State, ds: &State, at: &Local) -> (V3, V3, V3) {
    let wr = st.om.cross(&at.p);
    let dwr = ds.om.cross(&at.p);
    let vel = ds.vel + dwr;
    let acc = ds.acc + ds.alpha.cross(&at.p) + ds.om.cross(&(wr + at.pd * 2.0)) + st.om.cross(&dwr);
    let alpha = ds.alpha + ds.om.cross(&at.orel);
    (vel, acc, alpha)
}

/// The tangent of `x.turned(e)` when `x` changes by `dx` and `e` by `[gamma]x e`.
#[inline]
fn turned_tangent(x: &State, dx: &State, gamma: &V3, e: &Matrix3<f64>) -> State {
    let minus = |d: &V3, x: &V3| d - gamma.cross(x);
    State {
        om: minus(&dx.om, &x.om),
        vel: minus(&dx.vel, &x.vel),
        alpha: minus(&dx.alpha, &x.alpha),
        acc: minus(&dx.acc, &x.acc),
        fc: minus(&dx.fc, &x.fc),
    }
    .turned(e)
}

impl StrandDynamics for Recursive {
    fn model(&self) -> &StrandModel {
        &self.model
    }

    fn set_contact(&mut self, contact: Option<PointForce>) -> Result<(), ContactUnsupported> {
        self.contact = contact.map(|c| {
            let (seg, u) = self.model.locate(c.s);
            Contact {
                seg,
                u,
                force: c.force,
            }
        });
        Ok(())
    }

    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]) {
        let d = self.model.dofs();
        let (q, v) = y.split_at(d);
        let (qp, vp) = yp.split_at(d);
        for i in 0..d {
            res[i] = qp[i] - v[i];
        }
        self.forward(q, v, vp, self.contact, false);
        self.backward(q, v, res);
    }

    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DMatrix<f64>) {
        let d = self.model.dofs();
        let (q, v) = y.split_at(d);
        let vp = &yp[d..];
        self.forward(q, v, vp, self.contact, true);
        let mut res = std::mem::take(&mut self.res);
        self.backward(q, v, &mut res);
        self.res = res;
        jac.fill(0.0);
        for i in 0..d {
            jac[(i, i)] = cj;
            jac[(i, d + i)] = -1.0;
        }
        for seed in 0..self.model.segments() {
            let dirs = [
                Dir::K(0),
                Dir::K(1),
                Dir::V {
                    m: 0,
                    dv: 1.0,
                    dvp: cj,
                },
                Dir::V {
                    m: 1,
                    dv: 1.0,
                    dvp: cj,
                },
            ];
            let (c0, c1) = (2 * seed, 2 * seed + 1);
            self.tangent_block(seed, dirs, [c0, c1, d + c0, d + c1], d, jac);
            for i in [c0, c1] {
                jac[(d + i, i)] += self.stiff[i];
                jac[(d + i, d + i)] += self.damp[i];
            }
        }
    }

    fn mass_matrix(&mut self, q: &[f64], m: &mut DMatrix<f64>) {
        let d = self.model.dofs();
        // At rest and without the contact: M depends on q alone.
        let mut zeros = std::mem::take(&mut self.y);
        zeros.fill(0.0);
        let z = &zeros[..d];
        self.forward(q, z, z, None, true);
        let contact = self.contact.take();
        let mut res = std::mem::take(&mut self.res);
        self.backward(q, z, &mut res);
        self.res = res;
        for seed in 0..self.model.segments() {
            let dirs = [0, 1].map(|m| Dir::V {
                m,
                dv: 0.0,
                dvp: 1.0,
            });
            self.tangent_block(seed, dirs, [2 * seed, 2 * seed + 1], 0, m);
        }
        self.contact = contact;
        self.y = zeros;
    }

    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]) {
        let d = self.model.dofs();
        let (mut y, mut yp, mut res) = (
            std::mem::take(&mut self.y),
            std::mem::take(&mut self.yp),
            std::mem::take(&mut self.res),
        );
        y[..d].copy_from_slice(q);
        y[d..].copy_from_slice(v);
        yp[..d].copy_from_slice(v);
        yp[d..].fill(0.0);
        self.residual(&y, &yp, &mut res);
        for (fi, r) in f.iter_mut().zip(&res[d..]) {
            *fi = -r;
        }
        (self.y, self.yp, self.res) = (y, yp, res);
    }

    fn point_jacobian(&mut self, q: &[f64], s: f64, jac: &mut DMatrix<f64>) -> Vector3<f64> {
        let (cs, u) = self.model.locate(s);
        let mut frame = self.model.root_frame;
        let mut start = self.model.root;
        for seg in 0..cs {
            let k = [q[2 * seg], q[2 * seg + 1]];
            let co = coefs::<2>(k[0] * k[0] + k[1] * k[1], self.model.lengths[seg]);
            let at = shape(&co, k);
            self.moves[seg] = [
                frame * at.dp[0],
                frame * at.dp[1],
                frame * at.p,
                frame * at.g1,
            ];
            start += frame * at.p;
            self.tips[seg] = start;
            frame *= rotation(co.a[0], co.b[0], k);
        }
        let k = [q[2 * cs], q[2 * cs + 1]];
        let at = shape(&coefs::<2>(k[0] * k[0] + k[1] * k[1], u), k);
        let r = start + frame * at.p;
        let d = self.model.dofs();
        if jac.shape() != (3, d) {
            *jac = DMatrix::zeros(3, d);
        }
        jac.fill(0.0);
        for seg in 0..cs {
            // Turning segment `seg` by g_j swings everything beyond its end about that end.
            let mv = &self.moves[seg];
            for j in 0..2 {
                let col = mv[j] + mv[2 + j].cross(&(r - self.tips[seg]));
                jac.fixed_view_mut::<3, 1>(0, 2 * seg + j).copy_from(&col);
            }
        }
        for j in 0..2 {
            jac.fixed_view_mut::<3, 1>(0, 2 * cs + j)
                .copy_from(&(frame * at.dp[j]));
        }
        r
    }

    fn centreline(&mut self, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
        let per = per_segment.max(1);
        let mut frame = self.model.root_frame;
        let mut start = self.model.root;
        let mut pts = Vec::with_capacity(self.model.segments() * per + 1);
        for (seg, &l) in self.model.lengths.iter().enumerate() {
            let k = [q[2 * seg], q[2 * seg + 1]];
            let x = k[0] * k[0] + k[1] * k[1];
            pts.push(start);
            for i in 1..per {
                let co = coefs::<1>(x, l * i as f64 / per as f64);
                pts.push(start + frame * helix::offset(&co, k));
            }
            let co = coefs::<1>(x, l);
            start += frame * helix::offset(&co, k);
            frame *= rotation(co.a[0], co.b[0], k);
        }
        pts.push(start);
        pts
    }

    fn name(&self) -> String {
        "recursive".into()
    }
}
