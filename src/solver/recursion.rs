//! The O(N) Super-Helix recursion over generated per-segment kernels, for any segment count.
//!
//! One implementation of [`StrandDynamics`] for every [`KernelSet`]: a forward pass carries
//! each segment's start state (velocity, angular velocity, acceleration with gravity folded
//! in, angular acceleration, and the contact force) to its end and collects the segment's own
//! loads; a backward pass accumulates the force and moment beyond each segment and projects
//! them on its `C` coordinates (`docs/discretisation.md`; `C = 2` for the 2-DOF model, 3 for
//! the 3-DOF one, a constant of the kernel set). The Jacobian propagates `2C` tangents per
//! segment (O(N^2)), the mass matrix `C` unit accelerations per segment.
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
/// Most coordinates per segment (the 3-DOF model).
const C_MAX: usize = 3;
/// Most tangent directions seeded per segment (`2C`).
const DIRS_MAX: usize = 2 * C_MAX;
/// Largest own load of a segment: generalized forces (`C`), force and moment.
const OWN_MAX: usize = C_MAX + 6;
/// Largest forward state (with the contact force).
const S_MAX: usize = 15;
/// Largest forward output: own loads and the end state.
const NO_MAX: usize = OWN_MAX + S_MAX;
/// Largest backward input: curvatures, `l`, end `f` family, force and moment beyond the end
/// (end frame), the segment's own loads.
const NB_MAX: usize = C_MAX + 1 + NF + 6 + OWN_MAX;
/// Largest contact input: curvatures, `u_c`, `f` family at `u_c`, contact force in the
/// start frame.
const NC_MAX: usize = C_MAX + 1 + NF + 3;
/// Largest placement input (curvatures, `u`, `f` family) and output (`P`, `E` by rows, then
/// `dP/dk_j` and `g_j` for each coordinate).
const NX_MAX: usize = C_MAX + 1 + NF;
const NPL_MAX: usize = 12 + 6 * C_MAX;

/// `|w|^2` of a segment's curvatures (for two, exactly `k0 k0 + k1 k1`).
#[inline]
fn norm2(k: &[f64]) -> f64 {
    k.iter().fold(0.0, |a, x| a + x * x)
}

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
    /// Own loads per segment (the first `C + 6` entries).
    own: Vec<[f64; OWN_MAX]>,
    /// Force and moment beyond each segment's end, in its end frame.
    fm: Vec<[f64; 6]>,
    /// Tangents of the own loads, `2C` directions.
    own_t: Vec<[[f64; OWN_MAX]; DIRS_MAX]>,
    /// One forward input (mass matrix columns).
    p1: Vec<f64>,
    /// Per-segment scratch of the kinematics (`J(s)`): `dP/dk_j`, then `g_j` (world).
    moves: Vec<[Vector3<f64>; DIRS_MAX]>,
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
    /// Coordinates per segment.
    const C: usize = K::MODEL.coords();
    /// A segment's own loads: `C` generalized forces, force, moment.
    const OWN: usize = Self::C + 6;
    /// Backward, contact and placement inputs, placement output.
    const NB: usize = Self::C + 1 + NF + 6 + Self::OWN;
    const NC: usize = Self::C + 1 + NF + 3;
    const NX: usize = Self::C + 1 + NF;
    const NPL: usize = 12 + 6 * Self::C;

    /// The solver of `model` over `K` for `spec` (from [`super::generated_with`], which
    /// checked that the set has the model's quadrature and covers the model's terms).
    fn new(spec: SolverSpec, model: StrandModel) -> Self {
        let set = &K::SET;
        debug_assert_eq!(model.quadrature, set.key.quadrature);
        let lay = Self::LAY;
        let n = model.segments();
        debug_assert_eq!(model.coords_per_segment(), Self::C);
        let d = Self::C * n;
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
        let damp = terms.damping.then(|| {
            (0..d)
                .map(|i| model.gamma * model.lengths[i / Self::C])
                .collect()
        });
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
            own: vec![[0.0; OWN_MAX]; n],
            fm: vec![[0.0; 6]; n],
            own_t: vec![[[0.0; OWN_MAX]; DIRS_MAX]; n],
            p1: vec![0.0; lay.np],
            moves: vec![[Vector3::zeros(); DIRS_MAX]; n],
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
        let (c, own) = (Self::C, Self::OWN);
        for seg in 0..self.n {
            let p = &mut w.p[seg * lay.np..(seg + 1) * lay.np];
            let coords = c * seg..c * (seg + 1);
            let k = &q[coords.clone()];
            p[..c].copy_from_slice(k);
            p[c..2 * c].copy_from_slice(&v[coords.clone()]);
            p[2 * c..3 * c].copy_from_slice(&vp[coords]);
            p[lay.p_s..lay.p_s + lay.s].copy_from_slice(&st[..lay.s]);
            let l = self.model.lengths[seg];
            p[lay.p_l] = l;
            let x = norm2(k);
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
            w.own[seg][..own].copy_from_slice(&o[..own]);
            if let Some((cs, u, _, ck)) = hit {
                if cs == seg {
                    let mut co = [0.0; OWN_MAX];
                    (ck.eval)(
                        &contact_input(&p[..c], u, &st[12..15])[..Self::NC],
                        &mut co[..own],
                    );
                    for (a, b) in w.own[seg][..own].iter_mut().zip(co) {
                        *a += b;
                    }
                }
            }
            st[..lay.s].copy_from_slice(&o[own..lay.no]);
        }
    }

    /// Backward pass: generalized forces into `res[D..]`, and the force and moment beyond
    /// every segment into the scratch.
    fn backward(&mut self, q: &[f64], v: &[f64], res: &mut [f64]) {
        let (c, own) = (Self::C, Self::OWN);
        let mut fm = [0.0; 6];
        for seg in (0..self.n).rev() {
            self.w.fm[seg] = fm;
            let mut o = [0.0; OWN_MAX];
            (K::SET.bwd)(
                &self.bwd_input(self.p(seg), &fm, &self.w.own[seg])[..Self::NB],
                &mut o[..own],
            );
            for (j, oj) in o[..c].iter().enumerate() {
                let i = c * seg + j;
                res[self.d + i] = self.internal(i, q, v) + oj;
            }
            fm.copy_from_slice(&o[c..own]);
        }
    }

    /// The forward input of segment `seg` from the last forward pass.
    #[inline]
    fn p(&self, seg: usize) -> &[f64] {
        &self.w.p[seg * Self::LAY.np..(seg + 1) * Self::LAY.np]
    }

    /// The placement kernel at local arclength `u` of a segment with curvatures `k`.
    #[inline]
    fn placement(&self, k: &[f64], u: f64) -> [f64; NPL_MAX] {
        let c = Self::C;
        let mut x = [0.0; NX_MAX];
        x[..c].copy_from_slice(k);
        x[c] = u;
        x[c + 1..Self::NX].copy_from_slice(&ffamily::<NF>(norm2(k) * (u * u)));
        let mut o = [0.0; NPL_MAX];
        (K::SET.place)(&x[..Self::NX], &mut o[..Self::NPL]);
        o
    }

    /// The curvatures of segment `seg` in `q`.
    #[inline]
    fn curvatures(q: &[f64], seg: usize) -> &[f64] {
        &q[Self::C * seg..Self::C * (seg + 1)]
    }

    /// The backward kernel's input for a segment (the first [`Self::NB`] entries).
    #[inline]
    fn bwd_input(&self, p: &[f64], fm: &[f64; 6], own: &[f64; OWN_MAX]) -> [f64; NB_MAX] {
        let (c, lay) = (Self::C, Self::LAY);
        let mut b = [0.0; NB_MAX];
        b[..c].copy_from_slice(&p[..c]);
        b[c] = p[lay.p_l];
        b[c + 1..c + 1 + NF].copy_from_slice(&p[lay.p_fl..lay.p_fl + NF]);
        b[c + 1 + NF..c + 7 + NF].copy_from_slice(fm);
        b[c + 7 + NF..Self::NB].copy_from_slice(&own[..Self::OWN]);
        b
    }

    /// Tangents of the forward pass seeded at segment `seed` (`2C` directions: `d/dk_j`,
    /// then `d/dv_j + cj d/dv_j'`), into `own_t[seed..]`.
    fn forward_tangents(
        &mut self,
        seed: usize,
        cj: f64,
        hit: Option<(usize, f64, [f64; 3], ContactKernels)>,
    ) {
        let lay = Self::LAY;
        let (s, no, c, own) = (lay.s, lay.no, Self::C, Self::OWN);
        let dirs = 2 * c;
        let mut od = [0.0; DIRS_MAX * NO_MAX];
        let p = &self.w.p[seed * lay.np..(seed + 1) * lay.np];
        (K::SET.fwd_dk)(p, cj, &mut od[..dirs * no]);
        let mut st_t = [0.0; DIRS_MAX * S_MAX];
        for d in 0..dirs {
            self.w.own_t[seed][d][..own].copy_from_slice(&od[d * no..d * no + own]);
            st_t[d * s..(d + 1) * s].copy_from_slice(&od[d * no + own..(d + 1) * no]);
        }
        if let Some((cs, u, _, ck)) = hit {
            if cs == seed {
                let mut cd = [0.0; C_MAX * OWN_MAX];
                (ck.dk)(
                    &contact_input(&p[..c], u, &p[lay.p_s + 12..lay.p_s + 15])[..Self::NC],
                    &mut cd[..c * own],
                );
                for d in 0..c {
                    for i in 0..own {
                        self.w.own_t[seed][d][i] += cd[d * own + i];
                    }
                }
            }
        }
        for seg in seed + 1..self.n {
            let p = &self.w.p[seg * lay.np..(seg + 1) * lay.np];
            let mut oj = [0.0; DIRS_MAX * NO_MAX];
            (K::SET.fwd_jvp)(p, &st_t[..dirs * s], &mut oj[..dirs * no]);
            for d in 0..dirs {
                self.w.own_t[seg][d][..own].copy_from_slice(&oj[d * no..d * no + own]);
            }
            if let Some((cs, u, _, ck)) = hit {
                if cs == seg {
                    for d in 0..dirs {
                        let mut co = [0.0; OWN_MAX];
                        (ck.eval)(
                            &contact_input(&p[..c], u, &st_t[d * s + 12..d * s + 15])[..Self::NC],
                            &mut co[..own],
                        );
                        for (a, b) in self.w.own_t[seg][d][..own].iter_mut().zip(co) {
                            *a += b;
                        }
                    }
                }
            }
            for d in 0..dirs {
                st_t[d * s..(d + 1) * s].copy_from_slice(&oj[d * no + own..(d + 1) * no]);
            }
        }
    }
}

/// The contact kernel's input for curvatures `k` (its first `k.len() + 1 + NF + 3` entries).
#[inline]
fn contact_input(k: &[f64], u: f64, force: &[f64]) -> [f64; NC_MAX] {
    let n = k.len();
    let mut c = [0.0; NC_MAX];
    c[..n].copy_from_slice(k);
    c[n] = u;
    c[n + 1..n + 1 + NF].copy_from_slice(&ffamily::<NF>(norm2(k) * (u * u)));
    c[n + 1 + NF..n + 4 + NF].copy_from_slice(force);
    c
}

/// A vector of the placement kernel's output, from offset `at`.
#[inline]
fn vec_at(o: &[f64; NPL_MAX], at: usize) -> Vector3<f64> {
    Vector3::new(o[at], o[at + 1], o[at + 2])
}

/// `E` from the placement kernel's output.
#[inline]
fn frame_of(o: &[f64; NPL_MAX]) -> Matrix3<f64> {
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
        let (c, own) = (Self::C, Self::OWN);
        let (dirs, nb) = (2 * c, Self::NB);
        for seed in 0..n {
            // Columns of the seeded directions: d/dq_j, then d/dv_j (+ cj d/dv_j').
            let col = |dir: usize| {
                if dir < c {
                    c * seed + dir
                } else {
                    d + c * seed + dir - c
                }
            };
            self.forward_tangents(seed, cj, hit);
            let mut fm_t = [[0.0; 6]; DIRS_MAX];
            for seg in (0..n).rev() {
                let p = self.p(seg);
                let mut bdk = [0.0; C_MAX * OWN_MAX];
                if seg == seed {
                    (K::SET.bwd_dk)(
                        &self.bwd_input(p, &self.w.fm[seg], &[0.0; OWN_MAX])[..nb],
                        &mut bdk[..c * own],
                    );
                }
                for dir in 0..dirs {
                    let own_t = if seg >= seed {
                        self.w.own_t[seg][dir]
                    } else {
                        [0.0; OWN_MAX]
                    };
                    let mut o = [0.0; OWN_MAX];
                    (K::SET.bwd)(&self.bwd_input(p, &fm_t[dir], &own_t)[..nb], &mut o[..own]);
                    if seg == seed && dir < c {
                        for i in 0..own {
                            o[i] += bdk[dir * own + i];
                        }
                    }
                    for j in 0..c {
                        jac[(d + c * seg + j, col(dir))] = o[j];
                    }
                    fm_t[dir].copy_from_slice(&o[c..own]);
                }
            }
            for j in 0..c {
                let i = c * seed + j;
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
        let (c, own) = (Self::C, Self::OWN);
        for seed in 0..n {
            for j in 0..c {
                let col = c * seed + j;
                let mut st = [0.0; S_MAX];
                for seg in seed..n {
                    let w = &mut self.w;
                    w.p1.copy_from_slice(&w.p[seg * lay.np..(seg + 1) * lay.np]);
                    let p = &mut w.p1;
                    // A unit acceleration of coordinate j of the seed segment.
                    for (i, a) in p[2 * c..3 * c].iter_mut().enumerate() {
                        *a = if seg == seed && j == i { 1.0 } else { 0.0 };
                    }
                    p[lay.p_s..lay.p_s + lay.s].copy_from_slice(&st[..lay.s]);
                    let mut o = [0.0; OWN_MAX + 6];
                    (K::SET.fwd_acc)(p, &mut o[..own + 6]);
                    w.own_t[seg][0][..own].copy_from_slice(&o[..own]);
                    st[6..12].copy_from_slice(&o[own..own + 6]);
                }
                let mut fm = [0.0; 6];
                for seg in (0..n).rev() {
                    let own_t = if seg >= seed {
                        self.w.own_t[seg][0]
                    } else {
                        [0.0; OWN_MAX]
                    };
                    let mut o = [0.0; OWN_MAX];
                    (K::SET.bwd)(
                        &self.bwd_input(self.p(seg), &fm, &own_t)[..Self::NB],
                        &mut o[..own],
                    );
                    for i in 0..c {
                        m[(c * seg + i, col)] = o[i];
                    }
                    fm.copy_from_slice(&o[c..own]);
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
        let c = Self::C;
        for seg in 0..cs {
            let o = self.placement(Self::curvatures(q, seg), self.model.lengths[seg]);
            for (j, m) in self.w.moves[seg][..2 * c].iter_mut().enumerate() {
                *m = frame * vec_at(&o, 12 + 3 * j);
            }
            start += frame * vec_at(&o, 0);
            self.w.ends[seg] = start;
            frame *= frame_of(&o);
        }
        let o = self.placement(Self::curvatures(q, cs), u);
        let r = start + frame * vec_at(&o, 0);
        if jac.shape() != (3, self.d) {
            *jac = DMatrix::zeros(3, self.d);
        }
        jac.fill(0.0);
        for seg in 0..cs {
            // Turning segment `seg` by g_j swings everything beyond its end about that end.
            let moves = &self.w.moves[seg];
            for j in 0..c {
                let col = moves[j] + moves[c + j].cross(&(r - self.w.ends[seg]));
                jac.fixed_view_mut::<3, 1>(0, c * seg + j).copy_from(&col);
            }
        }
        for j in 0..c {
            jac.fixed_view_mut::<3, 1>(0, c * cs + j)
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
            let (k, l) = (Self::curvatures(q, seg), self.model.lengths[seg]);
            pts.push(start);
            for i in 1..per {
                pts.push(start + frame * vec_at(&self.placement(k, l * i as f64 / per as f64), 0));
            }
            let o = self.placement(k, l);
            start += frame * vec_at(&o, 0);
            frame *= frame_of(&o);
        }
        pts.push(start);
        pts
    }

    fn name(&self) -> String {
        let set = super::spec::SetKey {
            model: K::MODEL,
            kernels: K::SET.key,
        };
        format!("generated {} ({set})", self.spec.name())
    }
}
