//! The O(N) Super-Helix recursion over generated per-segment kernels, for any segment count.
//!
//! One implementation of [`StrandDynamics`] for every [`KernelSet`]: a forward pass carries
//! each segment's start state (velocity, angular velocity, acceleration with gravity folded
//! in, angular acceleration, and the contact force) to its end and collects the segment's own
//! loads; a backward pass accumulates the force and moment beyond each segment and projects
//! them on its two coordinates (`docs/discretisation.md`). The Jacobian propagates 4 tangents
//! per segment (O(N^2)), the mass matrix 2 unit accelerations per segment.
//!
//! Gravity, rest curvature, damping, lengths and N are run-time data here; the kernels carry
//! what changes the derived equations (quadrature, drag, rotational inertia, contact). Scratch
//! is allocated once per solver, never per evaluation.

use super::ffamily::ffamily;
use super::spec::SolverSpec;
use super::{ContactKernels, KernelSet, Kernels};
use crate::dynamics::{ContactUnsupported, PointForce, StrandDynamics};
use crate::model::quadrature::gauss_legendre;
use crate::model::StrandModel;
use nalgebra::{DMatrix, Matrix3, Vector3};
use std::marker::PhantomData;

/// `f_0 .. f_9` at a point.
const NF: usize = 10;
/// Largest forward state (with the contact force).
const S_MAX: usize = 15;
/// Largest forward output: own loads (8) and the end state.
const NO_MAX: usize = 8 + S_MAX;
/// Backward input: `k0 k1 l`, end `f` family, force and moment beyond the end (end frame),
/// the segment's own loads.
const NB: usize = 3 + NF + 6 + 8;
/// Contact input: `k0 k1 u_c`, `f` family at `u_c`, contact force in the start frame.
const NC: usize = 3 + NF + 3;
/// Placement input `k0 k1 u` and `f` family; output `P`, `E` (rows), `dP/dk0`, `dP/dk1`, `g_0`, `g_1`.
const NX: usize = 3 + NF;
const NPL: usize = 24;

/// The widths and offsets of a kernel set's forward input, as the generator emitted them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    /// Forward state width.
    s: usize,
    /// Constants per Gauss node.
    nw: usize,
    /// Gauss nodes per segment.
    g: usize,
    p_s: usize,
    p_l: usize,
    p_nd: usize,
    p_fam: usize,
    p_fl: usize,
    /// Forward input length.
    np: usize,
    /// Forward output length.
    no: usize,
}

impl Layout {
    const fn of(set: &KernelSet) -> Self {
        let f = set.fwd_layout;
        Layout {
            s: set.state,
            nw: set.node,
            g: set.key.quadrature,
            p_s: f.state,
            p_l: f.length,
            p_nd: f.nodes,
            p_fam: f.node_f,
            p_fl: f.end_f,
            np: f.inputs,
            no: f.outputs,
        }
    }
}

/// The generated solver for one strand: the recursion over the kernel set `K`, monomorphised
/// so that every layout width is a compile-time constant (the copies between kernels compile
/// to fixed-size moves, and the kernels' length checks fold away).
pub(crate) struct Recursion<K: Kernels> {
    kernels: PhantomData<fn() -> K>,
    spec: SolverSpec,
    model: StrandModel,
    contact: Option<PointForce>,
    /// Segments `N` and coordinates `D = 2N`.
    n: usize,
    d: usize,
    /// Node constants, `N x G x NW` (local arclength, rhoA w, nu w, rhoI w as the set needs).
    nodes: Vec<f64>,
    stiff: Vec<f64>,
    damp: Option<Vec<f64>>,
    rest: Option<Vec<f64>>,
    root_acc: [f64; 3],
    /// Rows of the root frame's transpose (world to root frame).
    root_t: [[f64; 3]; 3],
    w: Work,
}

/// Scratch kept between calls.
struct Work {
    /// Forward inputs per segment (the last primal pass), `N x NP`.
    p: Vec<f64>,
    /// Own loads per segment.
    own: Vec<[f64; 8]>,
    /// Force and moment beyond each segment's end, in its end frame.
    fm: Vec<[f64; 6]>,
    /// Tangents of the own loads, 4 directions.
    own_t: Vec<[[f64; 8]; 4]>,
    /// One forward input (mass matrix columns).
    p1: Vec<f64>,
    /// Per-segment scratch of the kinematics (`J(s)`, centreline).
    moves: Vec<[Vector3<f64>; 4]>,
    ends: Vec<Vector3<f64>>,
    /// Residual-sized scratch (Jacobian, forces).
    res: Vec<f64>,
    y: Vec<f64>,
    yp: Vec<f64>,
}

/// A boxed [`Recursion`] over `K` (the constructor the registry of kernel sets holds).
pub(crate) fn make<K: Kernels>(spec: SolverSpec, model: StrandModel) -> Box<dyn StrandDynamics> {
    Box::new(Recursion::<K>::new(spec, model))
}

impl<K: Kernels> Recursion<K> {
    /// The layout of `K`'s kernel inputs and outputs.
    const LAY: Layout = Layout::of(&K::SET);

    /// The solver of `model` over `K` for `spec` (from [`super::generated_with`], which
    /// checked that the set has the model's quadrature and covers the model's terms).
    fn new(spec: SolverSpec, model: StrandModel) -> Self {
        let set = &K::SET;
        debug_assert_eq!(model.quadrature, set.key.quadrature);
        let lay = Self::LAY;
        let n = model.segments();
        let d = 2 * n;
        let terms = spec.terms;
        let (xi, om) = gauss_legendre(lay.g);
        let mut nodes = Vec::with_capacity(n * lay.g * lay.nw);
        for &l in &model.lengths {
            for k in 0..lay.g {
                let (u, w) = (0.5 * l * (1.0 + xi[k]), 0.5 * l * om[k]);
                nodes.push(u);
                nodes.push(model.rho_a * w);
                if set.key.drag {
                    nodes.push(model.nu * w);
                }
                if set.key.rot_inertia {
                    nodes.push(model.rho_i * w);
                }
            }
        }
        let damp = terms
            .damping
            .then(|| (0..d).map(|i| model.gamma * model.lengths[i / 2]).collect());
        let rest = terms.rest.then(|| model.rest.clone());
        let f = &model.root_frame;
        let root_t = [
            [f[(0, 0)], f[(1, 0)], f[(2, 0)]],
            [f[(0, 1)], f[(1, 1)], f[(2, 1)]],
            [f[(0, 2)], f[(1, 2)], f[(2, 2)]],
        ];
        let mut root_acc = [0.0; 3];
        if terms.gravity {
            let g = &model.gravity;
            for (a, r) in root_acc.iter_mut().zip(&root_t) {
                *a = -(r[0] * g[0] + r[1] * g[1] + r[2] * g[2]);
            }
        }
        let w = Work {
            p: vec![0.0; n * lay.np],
            own: vec![[0.0; 8]; n],
            fm: vec![[0.0; 6]; n],
            own_t: vec![[[0.0; 8]; 4]; n],
            p1: vec![0.0; lay.np],
            moves: vec![[Vector3::zeros(); 4]; n],
            ends: vec![Vector3::zeros(); n],
            res: vec![0.0; 2 * d],
            y: vec![0.0; 2 * d],
            yp: vec![0.0; 2 * d],
        };
        Recursion {
            kernels: PhantomData,
            spec,
            stiff: model.stiffness(),
            model,
            contact: None,
            n,
            d,
            nodes,
            damp,
            rest,
            root_acc,
            root_t,
            w,
        }
    }

    /// The elastic and damping force of coordinate `i`.
    #[inline]
    fn internal(&self, i: usize, q: &[f64], v: &[f64]) -> f64 {
        let e = match &self.rest {
            Some(r) => (q[i] - r[i]) * self.stiff[i],
            None => q[i] * self.stiff[i],
        };
        match &self.damp {
            Some(d) => e + v[i] * d[i],
            None => e,
        }
    }

    /// The contact as (segment, local arclength, force) and the kernels that apply it.
    #[inline]
    fn contact_at(&self) -> Option<(usize, f64, [f64; 3], ContactKernels)> {
        let (c, k) = (self.contact?, K::SET.contact?);
        let (seg, u) = self.model.locate(c.s);
        Some((seg, u, [c.force[0], c.force[1], c.force[2]], k))
    }

    /// Forward pass: fills the kernel inputs and the own loads of every segment.
    fn forward(&mut self, q: &[f64], v: &[f64], vp: &[f64]) {
        let hit = self.contact_at();
        let lay = Self::LAY;
        let mut st = [0.0; S_MAX];
        st[6..9].copy_from_slice(&self.root_acc);
        if let Some((_, _, f, _)) = hit {
            for (i, r) in self.root_t.iter().enumerate() {
                st[12 + i] = r[0] * f[0] + r[1] * f[1] + r[2] * f[2];
            }
        }
        let w = &mut self.w;
        let node_len = lay.g * lay.nw;
        for seg in 0..self.n {
            let p = &mut w.p[seg * lay.np..(seg + 1) * lay.np];
            let (k0, k1) = (q[2 * seg], q[2 * seg + 1]);
            p[0] = k0;
            p[1] = k1;
            p[2] = v[2 * seg];
            p[3] = v[2 * seg + 1];
            p[4] = vp[2 * seg];
            p[5] = vp[2 * seg + 1];
            p[lay.p_s..lay.p_s + lay.s].copy_from_slice(&st[..lay.s]);
            let l = self.model.lengths[seg];
            p[lay.p_l] = l;
            let x = k0 * k0 + k1 * k1;
            let nodes = &self.nodes[seg * node_len..(seg + 1) * node_len];
            p[lay.p_nd..lay.p_nd + node_len].copy_from_slice(nodes);
            for k in 0..lay.g {
                let u = nodes[k * lay.nw];
                p[lay.p_fam + k * NF..lay.p_fam + (k + 1) * NF]
                    .copy_from_slice(&ffamily::<NF>(x * (u * u)));
            }
            p[lay.p_fl..lay.p_fl + NF].copy_from_slice(&ffamily::<NF>(x * (l * l)));
            let mut o = [0.0; NO_MAX];
            (K::SET.fwd)(p, &mut o[..lay.no]);
            w.own[seg].copy_from_slice(&o[..8]);
            if let Some((cs, u, _, ck)) = hit {
                if cs == seg {
                    let mut co = [0.0; 8];
                    (ck.eval)(&contact_input(k0, k1, u, &st[12..15]), &mut co);
                    for (a, b) in w.own[seg].iter_mut().zip(co) {
                        *a += b;
                    }
                }
            }
            st[..lay.s].copy_from_slice(&o[8..lay.no]);
        }
    }

    /// Backward pass: generalized forces into `res[D..]`, and the force and moment beyond
    /// every segment into the scratch.
    fn backward(&mut self, q: &[f64], v: &[f64], res: &mut [f64]) {
        let mut fm = [0.0; 6];
        for seg in (0..self.n).rev() {
            self.w.fm[seg] = fm;
            let mut o = [0.0; 8];
            (K::SET.bwd)(
                &bwd_input(self.p(seg), &Self::LAY, &fm, &self.w.own[seg]),
                &mut o,
            );
            for (j, oj) in o[..2].iter().enumerate() {
                let i = 2 * seg + j;
                res[self.d + i] = self.internal(i, q, v) + oj;
            }
            fm.copy_from_slice(&o[2..8]);
        }
    }

    /// The forward input of segment `seg` from the last forward pass.
    #[inline]
    fn p(&self, seg: usize) -> &[f64] {
        &self.w.p[seg * Self::LAY.np..(seg + 1) * Self::LAY.np]
    }

    /// The placement kernel at local arclength `u` of a segment with curvatures `(k0, k1)`.
    #[inline]
    fn placement(&self, k0: f64, k1: f64, u: f64) -> [f64; NPL] {
        let mut x = [0.0; NX];
        x[0] = k0;
        x[1] = k1;
        x[2] = u;
        x[3..].copy_from_slice(&ffamily::<NF>((k0 * k0 + k1 * k1) * (u * u)));
        let mut o = [0.0; NPL];
        (K::SET.place)(&x, &mut o);
        o
    }

    /// Tangents of the forward pass seeded at segment `seed` (4 directions: d/dk0, d/dk1,
    /// d/dv0 + cj d/dv0', d/dv1 + cj d/dv1'), into `own_t[seed..]`.
    fn forward_tangents(
        &mut self,
        seed: usize,
        cj: f64,
        hit: Option<(usize, f64, [f64; 3], ContactKernels)>,
    ) {
        let lay = Self::LAY;
        let (s, no) = (lay.s, lay.no);
        let mut od = [0.0; 4 * NO_MAX];
        let p = &self.w.p[seed * lay.np..(seed + 1) * lay.np];
        (K::SET.fwd_dk)(p, cj, &mut od[..4 * no]);
        let mut st_t = [0.0; 4 * S_MAX];
        for d in 0..4 {
            self.w.own_t[seed][d].copy_from_slice(&od[d * no..d * no + 8]);
            st_t[d * s..(d + 1) * s].copy_from_slice(&od[d * no + 8..(d + 1) * no]);
        }
        if let Some((cs, u, _, ck)) = hit {
            if cs == seed {
                let mut cd = [0.0; 16];
                (ck.dk)(
                    &contact_input(p[0], p[1], u, &p[lay.p_s + 12..lay.p_s + 15]),
                    &mut cd,
                );
                for d in 0..2 {
                    for i in 0..8 {
                        self.w.own_t[seed][d][i] += cd[d * 8 + i];
                    }
                }
            }
        }
        for seg in seed + 1..self.n {
            let p = &self.w.p[seg * lay.np..(seg + 1) * lay.np];
            let mut oj = [0.0; 4 * NO_MAX];
            (K::SET.fwd_jvp)(p, &st_t[..4 * s], &mut oj[..4 * no]);
            for d in 0..4 {
                self.w.own_t[seg][d].copy_from_slice(&oj[d * no..d * no + 8]);
            }
            if let Some((cs, u, _, ck)) = hit {
                if cs == seg {
                    for d in 0..4 {
                        let mut co = [0.0; 8];
                        (ck.eval)(
                            &contact_input(p[0], p[1], u, &st_t[d * s + 12..d * s + 15]),
                            &mut co,
                        );
                        for (a, b) in self.w.own_t[seg][d].iter_mut().zip(co) {
                            *a += b;
                        }
                    }
                }
            }
            for d in 0..4 {
                st_t[d * s..(d + 1) * s].copy_from_slice(&oj[d * no + 8..(d + 1) * no]);
            }
        }
    }
}

/// The backward kernel's input for a segment.
#[inline]
fn bwd_input(p: &[f64], lay: &Layout, fm: &[f64; 6], own: &[f64; 8]) -> [f64; NB] {
    let mut b = [0.0; NB];
    b[0] = p[0];
    b[1] = p[1];
    b[2] = p[lay.p_l];
    b[3..3 + NF].copy_from_slice(&p[lay.p_fl..lay.p_fl + NF]);
    b[3 + NF..9 + NF].copy_from_slice(fm);
    b[9 + NF..].copy_from_slice(own);
    b
}

/// The contact kernel's input.
#[inline]
fn contact_input(k0: f64, k1: f64, u: f64, force: &[f64]) -> [f64; NC] {
    let mut c = [0.0; NC];
    c[0] = k0;
    c[1] = k1;
    c[2] = u;
    c[3..3 + NF].copy_from_slice(&ffamily::<NF>((k0 * k0 + k1 * k1) * (u * u)));
    c[3 + NF..].copy_from_slice(force);
    c
}

/// A vector of the placement kernel's output, from offset `at`.
#[inline]
fn vec_at(o: &[f64; NPL], at: usize) -> Vector3<f64> {
    Vector3::new(o[at], o[at + 1], o[at + 2])
}

/// `E` from the placement kernel's output.
#[inline]
fn frame_of(o: &[f64; NPL]) -> Matrix3<f64> {
    Matrix3::new(o[3], o[4], o[5], o[6], o[7], o[8], o[9], o[10], o[11])
}

impl<K: Kernels> StrandDynamics for Recursion<K> {
    fn model(&self) -> &StrandModel {
        &self.model
    }

    fn set_contact(&mut self, contact: Option<PointForce>) -> Result<(), ContactUnsupported> {
        if contact.is_some() && K::SET.contact.is_none() {
            return Err(ContactUnsupported {
                solver: self.name(),
            });
        }
        self.contact = contact;
        Ok(())
    }

    fn residual(&mut self, y: &[f64], yp: &[f64], res: &mut [f64]) {
        let d = self.d;
        let (q, v) = y.split_at(d);
        let (qp, vp) = yp.split_at(d);
        for i in 0..d {
            res[i] = qp[i] - v[i];
        }
        self.forward(q, v, vp);
        self.backward(q, v, res);
    }

    fn jacobian(&mut self, cj: f64, y: &[f64], yp: &[f64], jac: &mut DMatrix<f64>) {
        let (n, d) = (self.n, self.d);
        let (q, v) = y.split_at(d);
        let vp = &yp[d..];
        self.forward(q, v, vp);
        let mut res = std::mem::take(&mut self.w.res);
        self.backward(q, v, &mut res);
        self.w.res = res;
        let hit = self.contact_at();
        jac.fill(0.0);
        for i in 0..d {
            jac[(i, i)] = cj;
            jac[(i, d + i)] = -1.0;
        }
        let lay = Self::LAY;
        for seed in 0..n {
            let cols = [2 * seed, 2 * seed + 1, d + 2 * seed, d + 2 * seed + 1];
            self.forward_tangents(seed, cj, hit);
            let mut fm_t = [[0.0; 6]; 4];
            for seg in (0..n).rev() {
                let p = self.p(seg);
                let mut bdk = [0.0; 16];
                if seg == seed {
                    (K::SET.bwd_dk)(&bwd_input(p, &lay, &self.w.fm[seg], &[0.0; 8]), &mut bdk);
                }
                for dir in 0..4 {
                    let own = if seg >= seed {
                        self.w.own_t[seg][dir]
                    } else {
                        [0.0; 8]
                    };
                    let mut o = [0.0; 8];
                    (K::SET.bwd)(&bwd_input(p, &lay, &fm_t[dir], &own), &mut o);
                    if seg == seed && dir < 2 {
                        for i in 0..8 {
                            o[i] += bdk[dir * 8 + i];
                        }
                    }
                    jac[(d + 2 * seg, cols[dir])] = o[0];
                    jac[(d + 2 * seg + 1, cols[dir])] = o[1];
                    fm_t[dir].copy_from_slice(&o[2..8]);
                }
            }
            for j in 0..2 {
                let i = 2 * seed + j;
                jac[(d + i, i)] += self.stiff[i];
                if let Some(damp) = &self.damp {
                    jac[(d + i, d + i)] += damp[i];
                }
            }
        }
    }

    fn mass_matrix(&mut self, q: &[f64], m: &mut DMatrix<f64>) {
        let (n, d) = (self.n, self.d);
        let zeros = vec![0.0; d];
        self.forward(q, &zeros, &zeros);
        let lay = Self::LAY;
        for seed in 0..n {
            for j in 0..2 {
                let col = 2 * seed + j;
                let mut st = [0.0; S_MAX];
                for seg in seed..n {
                    let w = &mut self.w;
                    w.p1.copy_from_slice(&w.p[seg * lay.np..(seg + 1) * lay.np]);
                    let p = &mut w.p1;
                    p[4] = if seg == seed && j == 0 { 1.0 } else { 0.0 };
                    p[5] = if seg == seed && j == 1 { 1.0 } else { 0.0 };
                    p[lay.p_s..lay.p_s + lay.s].copy_from_slice(&st[..lay.s]);
                    let mut o = [0.0; 14];
                    (K::SET.fwd_acc)(p, &mut o);
                    w.own_t[seg][0].copy_from_slice(&o[..8]);
                    st[6..12].copy_from_slice(&o[8..14]);
                }
                let mut fm = [0.0; 6];
                for seg in (0..n).rev() {
                    let own = if seg >= seed {
                        self.w.own_t[seg][0]
                    } else {
                        [0.0; 8]
                    };
                    let mut o = [0.0; 8];
                    (K::SET.bwd)(&bwd_input(self.p(seg), &lay, &fm, &own), &mut o);
                    m[(2 * seg, col)] = o[0];
                    m[(2 * seg + 1, col)] = o[1];
                    fm.copy_from_slice(&o[2..8]);
                }
            }
        }
    }

    fn forces(&mut self, q: &[f64], v: &[f64], f: &mut [f64]) {
        let d = self.d;
        let (mut y, mut yp, mut res) = (
            std::mem::take(&mut self.w.y),
            std::mem::take(&mut self.w.yp),
            std::mem::take(&mut self.w.res),
        );
        y[..d].copy_from_slice(q);
        y[d..].copy_from_slice(v);
        yp[..d].copy_from_slice(v);
        yp[d..].fill(0.0);
        self.residual(&y, &yp, &mut res);
        for (fi, r) in f.iter_mut().zip(&res[d..]) {
            *fi = -r;
        }
        (self.w.y, self.w.yp, self.w.res) = (y, yp, res);
    }

    fn point_jacobian(&mut self, q: &[f64], s: f64, jac: &mut DMatrix<f64>) -> Vector3<f64> {
        let (cs, u) = self.model.locate(s);
        let mut frame = self.model.root_frame;
        let mut start = self.model.root;
        // Per segment before the contact's: dP/dk_j and g_j (world) and its end point.
        for seg in 0..cs {
            let o = self.placement(q[2 * seg], q[2 * seg + 1], self.model.lengths[seg]);
            for (j, m) in self.w.moves[seg].iter_mut().enumerate() {
                *m = frame * vec_at(&o, 12 + 3 * j);
            }
            start += frame * vec_at(&o, 0);
            self.w.ends[seg] = start;
            frame *= frame_of(&o);
        }
        let o = self.placement(q[2 * cs], q[2 * cs + 1], u);
        let r = start + frame * vec_at(&o, 0);
        if jac.shape() != (3, self.d) {
            *jac = DMatrix::zeros(3, self.d);
        }
        jac.fill(0.0);
        for seg in 0..cs {
            // Turning segment `seg` by g_j swings everything beyond its end about that end.
            let moves = &self.w.moves[seg];
            for j in 0..2 {
                let col = moves[j] + moves[2 + j].cross(&(r - self.w.ends[seg]));
                jac.fixed_view_mut::<3, 1>(0, 2 * seg + j).copy_from(&col);
            }
        }
        for j in 0..2 {
            jac.fixed_view_mut::<3, 1>(0, 2 * cs + j)
                .copy_from(&(frame * vec_at(&o, 12 + 3 * j)));
        }
        r
    }

    fn centreline(&mut self, q: &[f64], per_segment: usize) -> Vec<Vector3<f64>> {
        let per = per_segment.max(1);
        let mut frame = self.model.root_frame;
        let mut start = self.model.root;
        let mut pts = Vec::with_capacity(self.n * per + 1);
        for seg in 0..self.n {
            let (k0, k1, l) = (q[2 * seg], q[2 * seg + 1], self.model.lengths[seg]);
            pts.push(start);
            for i in 1..per {
                pts.push(
                    start + frame * vec_at(&self.placement(k0, k1, l * i as f64 / per as f64), 0),
                );
            }
            let o = self.placement(k0, k1, l);
            start += frame * vec_at(&o, 0);
            frame *= frame_of(&o);
        }
        pts.push(start);
        pts
    }

    fn name(&self) -> String {
        format!("generated {} ({})", self.spec.name(), K::SET.key.name())
    }
}
