//! The hand-written O(N) solver: recursive Newton-Euler over the segments in plain `f64`, with
//! hand-derived tangents for the iteration matrix (Bertails 2009, "Linear Time Super-Helices";
//! the recursive Newton-Euler algorithm of serial robots, Featherstone 2008, ch. 5).
//!
//! Written once over the coordinates per segment `C` ([`helix::Helix`]): the 2-DOF model
//! (twist and the major-axis bend, `w = (k0, k1, 0)`) and the 3-DOF one (twist and both
//! bends, `w = (k0, k1, k2)`), each with its own closed-form segment kinematics.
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
//!   plus its own loads, projected on its `C` coordinates with `dP/dk_j` and `g_j`
//!   (a coordinate of segment Q moves everything beyond Q rigidly).
//!
//! The residual is `K (q - rest) + D v - Q(q, v, v')` in rows `CN..2CN` (`docs/discretisation.md`).
//!
//! The iteration matrix: per seed segment P, `2C` tangent directions (`d/dk_j` and
//! `d/dv_j + cj d/dv'_j`) of P's own kinematics (the segment map's derivatives to third order,
//! `helix::SeedTable`) give P's diagonal block, P's change of the next segment's start state
//! `s_P` and of the load at its own start `l_P`. Everything else is linear in those: the
//! passes linearised per segment (`linear`) and composed once from the tip give block
//! `(Q, P) = rows[Q] carry[Q-1] .. carry[P+1] s_P` for Q > P and
//! `proj[Q] pass[Q+1] .. pass[P-1] l_P` for Q < P, one small matrix product per block: O(N)
//! for the seeds and the maps, O(N^2) small products for the matrix. The mass matrix is the
//! same with accelerations alone.
//!
//! Exact up to rounding: tested against the dual-number oracle [`super::Handwritten`], the
//! generated solver and central differences (`tests/recursive_baseline.rs`). No allocation
//! after construction, except what the trait's signatures return (`centreline`) or resize
//! (`point_jacobian`).

mod helix;
mod linear;

use super::{ContactUnsupported, ModelUnsupported, PointForce, StrandDynamics};
use crate::model::quadrature::gauss_legendre;
use crate::model::{Bending, StrandModel};
use helix::{
    coefs, tangent_k, tangent_v, Helix, Local, LocalTangent, Planar, SeedTable, Spatial, V3,
};
use linear::{Carry, LoadMap, Pass, Proj, RowMap, TAN};
use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};
use std::marker::PhantomData;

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
    /// The state as a vector in the layout of [`linear::TAN`].
    fn as_tan(&self) -> SVector<f64, TAN> {
        let mut t = SVector::<f64, TAN>::zeros();
        for (i, v) in [self.om, self.vel, self.alpha, self.acc, self.fc]
            .iter()
            .enumerate()
        {
            t.fixed_rows_mut::<3>(3 * i).copy_from(v);
        }
        t
    }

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
struct Point<const C: usize> {
    at: Local<C>,
    /// Force on the strand (N).
    f: V3,
    /// Moment on the strand (N m).
    m: V3,
}

/// A segment's own loads summed: generalized forces (N m), force (N) and moment about the
/// segment's start (N m), in its start frame.
#[derive(Clone, Copy, Debug)]
struct Own<const C: usize> {
    q: [f64; C],
    f: V3,
    m: V3,
}

impl<const C: usize> Default for Own<C> {
    fn default() -> Self {
        Own {
            q: [0.0; C],
            f: V3::zeros(),
            m: V3::zeros(),
        }
    }
}

impl<const C: usize> Own<C> {
    /// Adds a force `f` and moment `m` at a point with kinematics `at`.
    #[inline]
    fn add(&mut self, at: &Local<C>, f: &V3, m: &V3) {
        self.add_force(at, f);
        self.add_moment(at, m);
    }

    /// Adds a force `f` at a point with kinematics `at`.
    #[inline]
    fn add_force(&mut self, at: &Local<C>, f: &V3) {
        for j in 0..C {
            self.q[j] += f.dot(&at.dp[j]);
        }
        self.f += f;
        self.m += at.p.cross(f);
    }

    /// Adds a pure moment `m` at a point with kinematics `at`.
    #[inline]
    fn add_moment(&mut self, at: &Local<C>, m: &V3) {
        for j in 0..C {
            self.q[j] += m.dot(&at.g[j]);
        }
        self.m += m;
    }

    /// Adds the change of a load's projection and moment arm when its point moves by `dat`
    /// (the load itself fixed).
    #[inline]
    fn add_moved(&mut self, dat: &Local<C>, f: &V3, m: &V3) {
        for j in 0..C {
            self.q[j] += f.dot(&dat.dp[j]) + m.dot(&dat.g[j]);
        }
        self.m += dat.p.cross(f);
    }
}

/// What the passes keep of a segment's end.
#[derive(Clone, Copy, Debug, Default)]
struct End<const C: usize> {
    at: Local<C>,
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
type Coords<const C: usize> = ([f64; C], [f64; C], [f64; C]);

/// Segment `seg`'s `C` entries of `x`.
#[inline(always)]
fn of_segment<const C: usize>(x: &[f64], seg: usize) -> [f64; C] {
    std::array::from_fn(|j| x[C * seg + j])
}

/// `|w|^2` for the curvatures `k`.
#[inline(always)]
fn norm2<const C: usize>(k: &[f64; C]) -> f64 {
    k.iter().fold(0.0, |s, k| s + k * k)
}

/// The per-segment linear maps of the Jacobian (see [`Passes::tangent_matrix`]).
#[derive(Clone, Debug)]
struct Maps<const C: usize> {
    /// `ds` of a segment to `ds` of the next.
    carry: Vec<Carry>,
    /// `ds` of a segment to its generalized forces, everything beyond included.
    rows: Vec<RowMap<C>>,
    /// `ds` of a segment to the force and moment at its start, everything beyond included.
    loads: Vec<LoadMap>,
    /// Force and moment beyond a segment's end to the same at its start.
    pass: Vec<Pass>,
    /// Force and moment beyond a segment's end to its generalized forces.
    proj: Vec<Proj<C>>,
    /// Per seed segment, for the directions along its curvatures and along its rates: the
    /// change of the next segment's start state.
    seed_state: Vec<[SMatrix<f64, TAN, C>; 2]>,
    /// The same for the change of the load at the seed's start.
    seed_load: Vec<[SMatrix<f64, 6, C>; 2]>,
}

impl<const C: usize> Maps<C> {
    fn new(n: usize) -> Self {
        Maps {
            carry: vec![Carry::default(); n],
            rows: vec![RowMap::zeros(); n],
            loads: vec![LoadMap::zeros(); n],
            pass: vec![Pass::zeros(); n],
            proj: vec![Proj::zeros(); n],
            seed_state: vec![[SMatrix::zeros(); 2]; n],
            seed_load: vec![[SMatrix::zeros(); 2]; n],
        }
    }
}

/// The recursive hand-written solver: any quadrature, every term of the model, a contact
/// anywhere, the 2-DOF and the 3-DOF Super-Helix (see the module documentation).
#[derive(Clone, Debug)]
pub struct Recursive(Models);

/// The recursion for each model.
#[derive(Clone, Debug)]
enum Models {
    Two(Passes<2, Planar>),
    Three(Passes<3, Spatial>),
}

impl Recursive {
    /// A solver for `model` (validated by the caller, see [`StrandModel::validate`]). Both
    /// models have a recursion, so this does not fail today; the `Result` is the solvers'
    /// common constructor signature (see [`crate::solver`]).
    pub fn new(model: StrandModel) -> Result<Self, ModelUnsupported> {
        Ok(Recursive(match model.bending {
            Bending::MajorAxis => Models::Two(Passes::new(model)),
            Bending::Both { .. } => Models::Three(Passes::new(model)),
        }))
    }
}

/// The recursion over `C` coordinates per segment with the kinematics of `H`.
#[derive(Clone, Debug)]
struct Passes<const C: usize, H: Helix<C>> {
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
    coords: Vec<Coords<C>>,
    points: Vec<Point<C>>,
    ends: Vec<End<C>>,
    own: Vec<Own<C>>,
    /// The contact point's kinematics (position and `dP/dk` only).
    cpoint: Local<C>,
    maps: Maps<C>,
    /// `J(s)`: per segment before the point, `dP/dk_j` and `g_j` (world frame).
    moves: Vec<([V3; C], [V3; C])>,
    /// `J(s)`: the end of every segment before the point (world frame, m).
    tips: Vec<V3>,
    /// Residual-sized scratch (forces, Jacobian, mass matrix).
    y: Vec<f64>,
    yp: Vec<f64>,
    res: Vec<f64>,
    kinematics: PhantomData<H>,
}

impl<const C: usize, H: Helix<C>> Passes<C, H> {
    /// The recursion for `model`, which has `C` coordinates per segment.
    fn new(model: StrandModel) -> Self {
        debug_assert_eq!(model.coords_per_segment(), C);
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
        Passes {
            g: model.quadrature,
            nodes,
            stiff: model.stiffness(),
            damp: (0..d).map(|i| model.gamma * model.lengths[i / C]).collect(),
            acc0: -(root_t * model.gravity),
            root_t,
            rot: model.rho_i > 0.0,
            contact: None,
            starts: vec![State::default(); n],
            coords: vec![([0.0; C], [0.0; C], [0.0; C]); n],
            points: vec![Point::default(); n * model.quadrature],
            ends: vec![End::default(); n],
            own: vec![Own::default(); n],
            cpoint: Local::default(),
            maps: Maps::new(n),
            moves: vec![([V3::zeros(); C], [V3::zeros(); C]); n],
            tips: vec![V3::zeros(); n],
            y: vec![0.0; 2 * d],
            yp: vec![0.0; 2 * d],
            res: vec![0.0; 2 * d],
            model,
            kinematics: PhantomData,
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
            let (k, vs, vps) = (of_segment(q, seg), of_segment(v, seg), of_segment(vp, seg));
            self.coords[seg] = (k, vs, vps);
            let x = norm2(&k);
            let mut own = Own::default();
            for i in seg * self.g..(seg + 1) * self.g {
                let nd = self.nodes[i];
                let at = H::local(&coefs::<3>(x, nd.u), &k, &vs, &vps, self.rot);
                let (vel, acc) = linear_motion(&st, &at);
                let f = -(acc * nd.mass + vel * nd.drag);
                let m = if self.rot {
                    let m = -angular_motion(&st, &at) * nd.inertia;
                    own.add_moment(&at, &m);
                    m
                } else {
                    V3::zeros()
                };
                own.add_force(&at, &f);
                if keep {
                    self.points[i] = Point { at, f, m };
                }
            }
            if let Some(c) = contact.filter(|c| c.seg == seg) {
                self.cpoint = H::shape(&coefs::<2>(x, c.u), &k);
                own.add_force(&self.cpoint, &st.fc);
            }
            self.own[seg] = own;
            let l = self.model.lengths[seg];
            let co = coefs::<3>(x, l);
            let at = H::local(&co, &k, &vs, &vps, true);
            let (vel, acc, alpha) = motion(&st, &at);
            let e = H::rotation(co.a[0], co.b[0], &k);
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

    /// Backward pass: the equations of motion into `res[CN..]`, the loads beyond every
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
            for j in 0..C {
                let i = C * seg + j;
                let gen = own.q[j] + fe.dot(&end.at.dp[j]) + me.dot(&end.at.g[j]);
                res[d + i] =
                    self.stiff[i] * (q[i] - self.model.rest[i]) + self.damp[i] * v[i] - gen;
            }
            fb = fe + own.f;
            mb = me + end.at.p.cross(&fe) + own.m;
        }
    }

    /// The linear maps of every segment about the last forward and backward passes
    /// ([`linear`]), composed from the tip: `rows[Q]` and `loads[Q]` take a change of Q's start
    /// state to Q's generalized forces and to the force and moment at Q's start, with
    /// everything beyond Q included.
    fn linearise(&mut self) {
        let mut beyond = LoadMap::zeros();
        for seg in (0..self.model.segments()).rev() {
            let om0 = self.starts[seg].om;
            let end = &self.ends[seg];
            let nodes = (seg * self.g..(seg + 1) * self.g).map(|i| {
                let nd = &self.nodes[i];
                (&self.points[i], nd.mass, nd.drag, nd.inertia)
            });
            let contact = self.contact.filter(|c| c.seg == seg).map(|_| &self.cpoint);
            let own = linear::own_map(&om0, nodes, contact);
            let carry = Carry::new(&om0, end);
            let (pass, proj) = (linear::pass_map(end), linear::proj_map(end));
            let through = carry.pull(&beyond);
            let maps = &mut self.maps;
            maps.rows[seg] = own.q + proj * through;
            beyond = own.load + pass * through;
            maps.loads[seg] = beyond;
            maps.carry[seg] = carry;
            maps.pass[seg] = pass;
            maps.proj[seg] = proj;
        }
    }

    /// `-dQ/d(dirs)` for every seed segment P into rows `row0 + CQ + j`, about the last
    /// forward and backward passes: `dirs[h][m]` goes to column `offs[h] + CP + m` (`h`: the
    /// curvatures, then the rates). Block (Q, P) is `rows[Q] carry[Q-1] .. carry[P+1]`
    /// applied to P's change of the next start state for Q > P, and
    /// `proj[Q] pass[Q+1] .. pass[P-1]` applied to P's change of the load at its start for
    /// Q < P: O(1) small products per block.
    fn tangent_matrix<const HALVES: usize>(
        &mut self,
        dirs: [[Dir; C]; HALVES],
        offs: [usize; HALVES],
        row0: usize,
        out: &mut DMatrix<f64>,
    ) {
        let n = self.model.segments();
        self.linearise();
        for seed in 0..n {
            self.seed_block(seed, &dirs, offs, row0, out);
        }
        let mut write = |q: usize, p: usize, off: usize, blk: &SMatrix<f64, C, C>| {
            for m in 0..C {
                for j in 0..C {
                    out[(row0 + C * q + j, off + C * p + m)] = -blk[(j, m)];
                }
            }
        };
        let maps = &self.maps;
        for q in 0..n {
            let mut z = maps.rows[q];
            for p in (0..q).rev() {
                for (h, off) in offs.iter().enumerate() {
                    write(q, p, *off, &(z * maps.seed_state[p][h]));
                }
                if p > 0 {
                    z = maps.carry[p].pull(&z);
                }
            }
            let mut u = maps.proj[q];
            for p in q + 1..n {
                for (h, off) in offs.iter().enumerate() {
                    write(q, p, *off, &(u * maps.seed_load[p][h]));
                }
                if p + 1 < n {
                    u *= maps.pass[p];
                }
            }
        }
    }

    /// The diagonal block of seed `seed` into `out`, its change of the next segment's start
    /// state and of the load at its own start into the maps.
    fn seed_block<const HALVES: usize>(
        &mut self,
        seed: usize,
        dirs: &[[Dir; C]; HALVES],
        offs: [usize; HALVES],
        row0: usize,
        out: &mut DMatrix<f64>,
    ) {
        let (own, end_t, next) = self.seed_segment(seed, dirs);
        let end = &self.ends[seed];
        let (fe, me) = (end.e * end.fb, end.e * end.mb);
        for h in 0..HALVES {
            let mut s = SMatrix::<f64, TAN, C>::zeros();
            for (k, ds) in next[h].iter().enumerate() {
                s.set_column(k, &ds.as_tan());
            }
            let beyond = match self.maps.loads.get(seed + 1) {
                Some(w) => w * s,
                None => SMatrix::zeros(),
            };
            let mut load = SMatrix::<f64, 6, C>::zeros();
            for k in 0..C {
                let (t, o) = (&end_t[h][k], &own[h][k]);
                let dfe = end.e * beyond.fixed_view::<3, 1>(0, k) + t.gamma.cross(&fe);
                let dme = end.e * beyond.fixed_view::<3, 1>(3, k) + t.gamma.cross(&me);
                for j in 0..C {
                    let dq = o.q[j]
                        + fe.dot(&t.d.dp[j])
                        + me.dot(&t.d.g[j])
                        + dfe.dot(&end.at.dp[j])
                        + dme.dot(&end.at.g[j]);
                    out[(row0 + C * seed + j, offs[h] + C * seed + k)] = -dq;
                }
                load.fixed_view_mut::<3, 1>(0, k).copy_from(&(dfe + o.f));
                load.fixed_view_mut::<3, 1>(3, k)
                    .copy_from(&(dme + t.d.p.cross(&fe) + end.at.p.cross(&dfe) + o.m));
            }
            self.maps.seed_state[seed][h] = s;
            self.maps.seed_load[seed][h] = load;
        }
    }

    /// The seed segment's own tangents along `dirs` (its start state is unchanged): its own
    /// loads, the tangents of its end's kinematics, and the next segment's start state.
    #[allow(clippy::type_complexity)]
    fn seed_segment<const HALVES: usize>(
        &self,
        seed: usize,
        dirs: &[[Dir; C]; HALVES],
    ) -> (
        [[Own<C>; C]; HALVES],
        [[LocalTangent<C>; C]; HALVES],
        [[State; C]; HALVES],
    ) {
        let (k, vs, vps) = self.coords[seed];
        let x = norm2(&k);
        let st = self.starts[seed];
        let along = |table: &SeedTable<C>, at: &Local<C>, dir: Dir| match dir {
            Dir::K(m) => tangent_k(table, at, &vs, &vps, m),
            Dir::V { m, dv, dvp } => tangent_v(table, at, &vs, m, dv, dvp),
        };
        let mut own = [[Own::default(); C]; HALVES];
        for i in seed * self.g..(seed + 1) * self.g {
            let (nd, pt) = (&self.nodes[i], &self.points[i]);
            let table = SeedTable::new::<H>(&coefs::<4>(x, nd.u), &pt.at, &k, &vs);
            for (oh, dh) in own.iter_mut().zip(dirs) {
                for (o, &dir) in oh.iter_mut().zip(dh) {
                    let t = along(&table, &pt.at, dir);
                    let (dvel, dacc, dalpha) = motion_along(&st, &t.d);
                    let df = -(dacc * nd.mass + dvel * nd.drag);
                    let dm = -dalpha * nd.inertia;
                    o.add(&pt.at, &df, &dm);
                    o.add_moved(&t.d, &pt.f, &pt.m);
                }
            }
        }
        if let Some(c) = self.contact.filter(|c| c.seg == seed) {
            let zero = [0.0; C];
            let table = SeedTable::new::<H>(&coefs::<4>(x, c.u), &self.cpoint, &k, &zero);
            for (oh, dh) in own.iter_mut().zip(dirs) {
                for (o, &dir) in oh.iter_mut().zip(dh) {
                    if let Dir::K(m) = dir {
                        let t = tangent_k(&table, &self.cpoint, &zero, &zero, m);
                        o.add_moved(&t.d, &st.fc, &V3::zeros());
                    }
                }
            }
        }
        let end = &self.ends[seed];
        let l = self.model.lengths[seed];
        let table = SeedTable::new::<H>(&coefs::<4>(x, l), &end.at, &k, &vs);
        let end_t: [[LocalTangent<C>; C]; HALVES] =
            std::array::from_fn(|h| std::array::from_fn(|i| along(&table, &end.at, dirs[h][i])));
        let next = std::array::from_fn(|h| {
            std::array::from_fn(|i| {
                let t = &end_t[h][i];
                let (vel, acc, alpha) = motion_along(&st, &t.d);
                let dx = State {
                    om: t.d.orel,
                    vel,
                    alpha,
                    acc,
                    fc: V3::zeros(),
                };
                turned_tangent(&end.x, &dx, &t.gamma, &end.e)
            })
        });
        (own, end_t, next)
    }
}

/// Velocity, acceleration minus gravity and angular acceleration of a point with local
/// kinematics `at` on a segment whose start moves as `st` (all in the start frame).
#[inline]
fn motion<const C: usize>(st: &State, at: &Local<C>) -> (V3, V3, V3) {
    let (vel, acc) = linear_motion(st, at);
    (vel, acc, angular_motion(st, at))
}

/// The velocity and acceleration minus gravity of [`motion`].
#[inline]
fn linear_motion<const C: usize>(st: &State, at: &Local<C>) -> (V3, V3) {
    let wr = st.om.cross(&at.p);
    let vel = st.vel + wr + at.pd;
    let acc = st.acc + st.alpha.cross(&at.p) + st.om.cross(&(wr + at.pd * 2.0)) + at.pdd;
    (vel, acc)
}

/// The angular acceleration of [`motion`].
#[inline]
fn angular_motion<const C: usize>(st: &State, at: &Local<C>) -> V3 {
    st.alpha + st.om.cross(&at.orel) + at.orel_d
}

/// The tangent of [`motion`] when the point's local kinematics change by `dat` and the start
/// state does not.
#[inline]
fn motion_along<const C: usize>(st: &State, dat: &Local<C>) -> (V3, V3, V3) {
    let dwr = st.om.cross(&dat.p);
    let vel = dwr + dat.pd;
    let acc = st.alpha.cross(&dat.p) + st.om.cross(&(dwr + dat.pd * 2.0)) + dat.pdd;
    let alpha = st.om.cross(&dat.orel) + dat.orel_d;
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

impl<const C: usize, H: Helix<C>> StrandDynamics for Passes<C, H> {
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
        let dirs = [
            std::array::from_fn(Dir::K),
            std::array::from_fn(|m| Dir::V {
                m,
                dv: 1.0,
                dvp: cj,
            }),
        ];
        self.tangent_matrix(dirs, [0, d], d, jac);
        for i in 0..d {
            jac[(d + i, i)] += self.stiff[i];
            jac[(d + i, d + i)] += self.damp[i];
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
        let dirs = [std::array::from_fn(|m| Dir::V {
            m,
            dv: 0.0,
            dvp: 1.0,
        })];
        self.tangent_matrix(dirs, [0], 0, m);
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
            let k = of_segment::<C>(q, seg);
            let co = coefs::<2>(norm2(&k), self.model.lengths[seg]);
            let at = H::shape(&co, &k);
            self.moves[seg] = (at.dp.map(|x| frame * x), at.g.map(|x| frame * x));
            start += frame * at.p;
            self.tips[seg] = start;
            frame *= H::rotation(co.a[0], co.b[0], &k);
        }
        let k = of_segment::<C>(q, cs);
        let at = H::shape(&coefs::<2>(norm2(&k), u), &k);
        let r = start + frame * at.p;
        let d = self.model.dofs();
        if jac.shape() != (3, d) {
            *jac = DMatrix::zeros(3, d);
        }
        jac.fill(0.0);
        for seg in 0..cs {
            // Turning segment `seg` by g_j swings everything beyond its end about that end.
            let (dp, g) = &self.moves[seg];
            for j in 0..C {
                let col = dp[j] + g[j].cross(&(r - self.tips[seg]));
                jac.fixed_view_mut::<3, 1>(0, C * seg + j).copy_from(&col);
            }
        }
        for j in 0..C {
            jac.fixed_view_mut::<3, 1>(0, C * cs + j)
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
            let k = of_segment::<C>(q, seg);
            let x = norm2(&k);
            pts.push(start);
            for i in 1..per {
                let co = coefs::<1>(x, l * i as f64 / per as f64);
                pts.push(start + frame * H::offset(&co, &k));
            }
            let co = coefs::<1>(x, l);
            start += frame * H::offset(&co, &k);
            frame *= H::rotation(co.a[0], co.b[0], &k);
        }
        pts.push(start);
        pts
    }

    fn name(&self) -> String {
        "recursive".into()
    }
}

/// `$body` with `$s` bound to the recursion of either model.
macro_rules! each_model {
    ($models:expr, $s:ident => $body:expr) => {
        match $models {
            Models::Two($s) => $body,
            Models::Three($s) => $body,
        }
    };
}

impl StrandDynamics for Recursive {
    fn model(&self) -> &StrandModel {
        each_model!(&self.0, s => s.model())
    }

    fn set_contact(&mut self, contact: Option<PointForce>) -> Result<(), ContactUnsupported> {
        each_model!(&mut self.0, s => s.set_contact(contact))
    }

    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]) {
        each_model!(&mut self.0, s => s.residual(y, yp, res))
    }

    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DMatrix<f64>) {
        each_model!(&mut self.0, s => s.jacobian(cj, y, yp, jac))
    }

    fn mass_matrix(&mut self, q: &[f64], m: &mut DMatrix<f64>) {
        each_model!(&mut self.0, s => s.mass_matrix(q, m))
    }

    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]) {
        each_model!(&mut self.0, s => s.forces(q, v, f))
    }

    fn point_jacobian(&mut self, q: &[f64], s: f64, jac: &mut DMatrix<f64>) -> Vector3<f64> {
        each_model!(&mut self.0, m => m.point_jacobian(q, s, jac))
    }

    fn centreline(&mut self, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
        each_model!(&mut self.0, s => s.centreline(q, per_segment))
    }

    fn name(&self) -> String {
        "recursive".into()
    }
}
