//! The symbolic strand model: one segment's kinematics and loads, derived with Symbolica.
//!
//! Both models: 2 coordinates per segment, `w = (k0, k1, 0)` (the formulas below), or 3,
//! `w = (k0, k1, k2)` (`E = I + a [w]x + b (w w^T - |w|^2 I)`, `g_j = u e_j + b w x e_j +
//! c (w w_j - |w|^2 e_j)`, `P = g_0`: the oracle's `segment_map_w` and `generator_w`).
//! Everything is written in the segment's start frame, with the entire functions
//! `f_m(z)` (`f_1 = A`, `f_2 = B`, `f_3 = C`, `z = u^2 |w|^2`) as opaque symbols
//! differentiated by the exact rule `f_m' = (m f_{m+2} - f_{m+1}) / 2`, so that no
//! `sin(sqrt z)/sqrt z` ever appears (see `docs/discretisation.md`):
//!
//! ```text
//! a = u f1, b = u^2 f2, c = u^3 f3
//! E(u) = I + a [w]x + b [w]x^2,   P(u) = (u - c k1^2, c k0 k1, -b k1),   w = (k0, k1, 0)
//! g_0 = (u - c k1^2, c k0 k1, -b k1),  g_1 = (c k0 k1, u - c k0^2, b k0)   (dE/dk_j E^T = [g_j]x)
//! ```
//!
//! The start frame moves with velocity `V`, angular velocity `W`, acceleration `A` (the root
//! accelerates with `-g`, which folds gravity into the inertia) and angular acceleration
//! `B`, all in start-frame coordinates. A Gauss node at `u` then has
//!
//! ```text
//! r' = V + W x P + dP/dt
//! r'' - g = A + B x P + W x (W x P) + 2 W x dP/dt + d2P/dt2
//! omega' = B + W x (G k') + d(G k')/dt
//! ```
//!
//! and carries the load `f = rhoA w (r'' - g) + nu w r'` and moment `m = rhoI w omega'`. A
//! segment's own generalized force is `sum f . dP/dk_j + m . g_j` (the paper's
//! `int m r'' . dr/dq ds`, with drag and gravity); its loads are summed about its start, and
//! the state is carried to its end (`E^T` of the transported quantities). The backward kernel
//! moves the loads beyond a segment to its start and projects them on its coordinates.
//! Derivatives for the Jacobian are directional derivatives of these expressions (the chain
//! rule through `z` written out with the rule above). The O(N) recursion over segments is
//! hand-written in the root crate (`src/solver/recursion.rs`).

pub use crate::spec::FwdLayout;
use crate::sym::{directional, int, rat, var, Ex, Var, M3, V3};
use symbolica::atom::Symbol;

/// Members `f_0 .. f_9` per point.
pub const NF: usize = 10;

/// One input array of a kernel.
pub struct Group {
    /// Rust parameter name.
    pub name: &'static str,
    /// Its entries, in order.
    pub vars: Vec<Var>,
}

/// A kernel: inputs, outputs and documentation.
pub struct KernelDef {
    /// Function name.
    pub name: &'static str,
    /// One-line description for the generated doc comment.
    pub doc: String,
    /// Input arrays.
    pub groups: Vec<Group>,
    /// Output expressions, in order.
    pub outputs: Vec<Ex>,
}

/// Which model and terms the kernels contain.
#[derive(Clone, Copy, Debug)]
pub struct Features {
    /// Coordinates per segment: 2 (`w = (k0, k1, 0)`) or 3 (`w = (k0, k1, k2)`).
    pub coords: usize,
    /// Gauss points per segment.
    pub quadrature: usize,
    /// Air drag.
    pub drag: bool,
    /// Rotational inertia.
    pub rot_inertia: bool,
    /// Contact force (carried in the state, applied at a point).
    pub contact: bool,
}

impl Features {
    /// Width of the forward state.
    pub fn state_width(&self) -> usize {
        if self.contact {
            15
        } else {
            12
        }
    }
    /// Constants per node.
    pub fn node_width(&self) -> usize {
        2 + self.drag as usize + self.rot_inertia as usize
    }
    /// A segment's own loads: generalized forces (one per coordinate), force and moment.
    pub fn own_width(&self) -> usize {
        self.coords + 6
    }
}

/// A point of a segment: local arclength and its `f` family.
struct Point {
    u: Ex,
    f: Vec<Var>,
}

impl Point {
    fn new(u: Ex, prefix: &str) -> Self {
        Point {
            u,
            f: (0..NF).map(|m| var(&format!("{prefix}{m}"))).collect(),
        }
    }
    fn abc(&self) -> (Ex, Ex, Ex) {
        let u = &self.u;
        (
            u * &self.f[1].ex,
            u * u * &self.f[2].ex,
            u * u * u * &self.f[3].ex,
        )
    }
}

/// The coordinates of a segment and their time derivatives (2 or 3 of each).
struct Coords {
    k: Vec<Var>,
    dk: Vec<Var>,
    ddk: Vec<Var>,
}

impl Coords {
    fn new(n: usize) -> Self {
        let named = |prefix: &str| (0..n).map(|j| var(&format!("{prefix}{j}"))).collect();
        Coords {
            k: named("hh_k"),
            dk: named("hh_dk"),
            ddk: named("hh_ddk"),
        }
    }
    fn n(&self) -> usize {
        self.k.len()
    }
    fn all(&self) -> Vec<Var> {
        let mut v = Vec::new();
        v.extend(self.k.iter().cloned());
        v.extend(self.dk.iter().cloned());
        v.extend(self.ddk.iter().cloned());
        v
    }
}

/// `E(u)` (columns: the frame at `u` in the start frame).
fn frame(c: &Coords, pt: &Point) -> M3 {
    if c.n() == 3 {
        return frame3(c, pt);
    }
    let (k0, k1) = (&c.k[0].ex, &c.k[1].ex);
    let (a, b, _) = pt.abc();
    let one = int(1);
    M3([
        [&one - &b * k1 * k1, &b * k0 * k1, &a * k1],
        [&b * k0 * k1, &one - &b * k0 * k0, -(&a * k0)],
        [-(&a * k1), &a * k0, &one - &b * (k0 * k0 + k1 * k1)],
    ])
}

/// `P(u)`, the centreline offset in the start frame.
fn offset(c: &Coords, pt: &Point) -> V3 {
    if c.n() == 3 {
        return generators3(c, pt).swap_remove(0);
    }
    let (k0, k1) = (&c.k[0].ex, &c.k[1].ex);
    let (_, b, cc) = pt.abc();
    V3([&pt.u - &cc * k1 * k1, &cc * k0 * k1, -(&b * k1)])
}

/// The angular generators `g_j` at `u`, one per coordinate.
fn generators(c: &Coords, pt: &Point) -> Vec<V3> {
    if c.n() == 3 {
        return generators3(c, pt);
    }
    let (k0, k1) = (&c.k[0].ex, &c.k[1].ex);
    let (_, b, cc) = pt.abc();
    vec![
        V3([&pt.u - &cc * k1 * k1, &cc * k0 * k1, -(&b * k1)]),
        V3([&cc * k0 * k1, &pt.u - &cc * k0 * k0, &b * k0]),
    ]
}

/// `E(u) = I + a [w]x + b (w w^T - |w|^2 I)` of the 3-DOF model, `w = (k0, k1, k2)` (the
/// oracle's `segment_map_w`).
fn frame3(c: &Coords, pt: &Point) -> M3 {
    let (k0, k1, k2) = (&c.k[0].ex, &c.k[1].ex, &c.k[2].ex);
    let (a, b, _) = pt.abc();
    let one = int(1);
    let (s12, s02, s01) = (k1 * k1 + k2 * k2, k0 * k0 + k2 * k2, k0 * k0 + k1 * k1);
    M3([
        [
            &one - &b * s12,
            &b * k0 * k1 - &a * k2,
            &a * k1 + &b * k0 * k2,
        ],
        [
            &b * k0 * k1 + &a * k2,
            &one - &b * s02,
            &b * k1 * k2 - &a * k0,
        ],
        [
            &b * k0 * k2 - &a * k1,
            &a * k0 + &b * k1 * k2,
            &one - &b * s01,
        ],
    ])
}

/// The generators `g_j = u e_j + b w x e_j + c (w w_j - |w|^2 e_j)` of the 3-DOF model (the
/// oracle's `generator_w`); `P(u) = g_0(u)`, as in the 2-DOF model.
fn generators3(c: &Coords, pt: &Point) -> Vec<V3> {
    let (k0, k1, k2) = (&c.k[0].ex, &c.k[1].ex, &c.k[2].ex);
    let (_, b, cc) = pt.abc();
    let u = &pt.u;
    vec![
        V3([
            u - &cc * (k1 * k1 + k2 * k2),
            &cc * k0 * k1 + &b * k2,
            &cc * k0 * k2 - &b * k1,
        ]),
        V3([
            &cc * k0 * k1 - &b * k2,
            u - &cc * (k0 * k0 + k2 * k2),
            &b * k0 + &cc * k1 * k2,
        ]),
        V3([
            &b * k1 + &cc * k0 * k2,
            &cc * k1 * k2 - &b * k0,
            u - &cc * (k0 * k0 + k1 * k1),
        ]),
    ]
}

/// `de/dz` at `pt`: `sum_m de/df_m f_m'` with `f_m' = (m f_{m+2} - f_{m+1})/2`.
fn d_dz(e: &Ex, pt: &Point) -> Ex {
    let rules: Vec<(Symbol, Ex)> = (0..NF - 2)
        .map(|m| {
            let rate = (int(m as i64) * &pt.f[m + 2].ex - &pt.f[m + 1].ex) * rat(1, 2);
            (pt.f[m].sym, rate)
        })
        .collect();
    directional(e, &rules)
}

/// The total partial derivative with respect to `k_j` (through `z` at every point).
fn d_dk(e: &Ex, c: &Coords, j: usize, points: &[&Point]) -> Ex {
    let mut out = directional(e, &[(c.k[j].sym, int(1))]);
    for pt in points {
        let dz = d_dz(e, pt);
        if !crate::sym::is_zero(&dz) {
            out += dz * int(2) * &pt.u * &pt.u * &c.k[j].ex;
        }
    }
    out
}

/// The time derivative (through `k`, `k'` and `z` at every point).
fn d_dt(e: &Ex, c: &Coords, points: &[&Point]) -> Ex {
    let mut rules: Vec<(Symbol, Ex)> = Vec::new();
    for j in 0..c.n() {
        rules.push((c.k[j].sym, c.dk[j].ex.clone()));
        rules.push((c.dk[j].sym, c.ddk[j].ex.clone()));
    }
    let mut out = directional(e, &rules);
    let mut kdk = &c.k[0].ex * &c.dk[0].ex + &c.k[1].ex * &c.dk[1].ex;
    for j in 2..c.n() {
        kdk += &c.k[j].ex * &c.dk[j].ex;
    }
    for pt in points {
        let dz = d_dz(e, pt);
        if !crate::sym::is_zero(&dz) {
            out += dz * int(2) * &pt.u * &pt.u * &kdk;
        }
    }
    out
}

fn v3_dt(v: &V3, c: &Coords, points: &[&Point]) -> V3 {
    v.map(|e| d_dt(e, c, points))
}

fn v3_dk(v: &V3, c: &Coords, j: usize, points: &[&Point]) -> V3 {
    v.map(|e| d_dk(e, c, j, points))
}

/// Motion of a point of the segment relative to its start frame.
struct Relative {
    p: V3,
    pd: V3,
    pdd: V3,
    om: V3,
    al: V3,
    gens: Vec<V3>,
}

fn relative(c: &Coords, pt: &Point, zero_vel: bool) -> Relative {
    let pts = [pt];
    let p = offset(c, pt);
    let gens = generators(c, pt);
    if zero_vel {
        // k' = 0: only the terms linear in k'' survive.
        let mut pdd = v3_dk(&p, c, 0, &pts).scale(&c.ddk[0].ex);
        let mut al = gens[0].scale(&c.ddk[0].ex);
        for (j, (g, ddk)) in gens.iter().zip(&c.ddk).enumerate().skip(1) {
            pdd = pdd.add(&v3_dk(&p, c, j, &pts).scale(&ddk.ex));
            al = al.add(&g.scale(&ddk.ex));
        }
        return Relative {
            p,
            pd: V3::zero(),
            pdd,
            om: V3::zero(),
            al,
            gens,
        };
    }
    let pd = v3_dt(&p, c, &pts);
    let pdd = v3_dt(&pd, c, &pts);
    let mut om = gens[0].scale(&c.dk[0].ex);
    for (g, dk) in gens.iter().zip(&c.dk).skip(1) {
        om = om.add(&g.scale(&dk.ex));
    }
    let al = v3_dt(&om, c, &pts);
    Relative {
        p,
        pd,
        pdd,
        om,
        al,
        gens,
    }
}

/// The start-frame state.
struct State {
    v: V3,
    w: V3,
    a: V3,
    b: V3,
    c: Option<V3>,
}

/// Acceleration (with `-g` folded in) of a point moving with `rel` in a frame with `st`.
fn acceleration(st: &State, rel: &Relative) -> V3 {
    let wp = st.w.cross(&rel.p);
    st.a.add(&st.b.cross(&rel.p))
        .add(&st.w.cross(&wp))
        .add(&st.w.cross(&rel.pd).scale(&int(2)))
        .add(&rel.pdd)
}

/// Variables of the forward input `p`, in the driver's layout.
struct FwdVars {
    coords: Coords,
    state: Vec<Var>,
    l: Var,
    nodes: Vec<Vec<Var>>,
    node_pts: Vec<Point>,
    end: Point,
}

fn fwd_vars(feat: &Features) -> FwdVars {
    let names = ["v", "w", "a", "b", "c"];
    let state = (0..feat.state_width())
        .map(|i| var(&format!("hh_s{}{}", names[i / 3], i % 3)))
        .collect();
    let l = var("hh_l");
    let mut nodes = Vec::new();
    let mut node_pts = Vec::new();
    for n in 0..feat.quadrature {
        let mut nd = vec![var(&format!("hh_u{n}")), var(&format!("hh_cw{n}"))];
        if feat.drag {
            nd.push(var(&format!("hh_dw{n}")));
        }
        if feat.rot_inertia {
            nd.push(var(&format!("hh_iw{n}")));
        }
        node_pts.push(Point::new(nd[0].ex.clone(), &format!("hh_f{n}_")));
        nodes.push(nd);
    }
    let end = Point::new(l.ex.clone(), "hh_fl");
    FwdVars {
        coords: Coords::new(feat.coords),
        state,
        l,
        nodes,
        node_pts,
        end,
    }
}

/// The layout of `p` for `feat`, counted from the variables `fwd_group` lists (emitted with
/// each kernel set, so that the recursion fills `p` from this one definition).
pub fn fwd_layout(feat: &Features) -> FwdLayout {
    let fv = fwd_vars(feat);
    let state = fv.coords.all().len();
    let length = state + fv.state.len();
    let nodes = length + 1;
    let node_f = nodes + fv.nodes.iter().map(Vec::len).sum::<usize>();
    let end_f = node_f + fv.node_pts.iter().map(|p| p.f.len()).sum::<usize>();
    let inputs = end_f + fv.end.f.len();
    debug_assert_eq!(inputs, fwd_group(&fv).vars.len());
    FwdLayout {
        state,
        length,
        nodes,
        node_f,
        end_f,
        inputs,
        outputs: feat.own_width() + fv.state.len(),
    }
}

fn fwd_group(fv: &FwdVars) -> Group {
    let mut vars = fv.coords.all();
    vars.extend(fv.state.iter().cloned());
    vars.push(fv.l.clone());
    for nd in &fv.nodes {
        vars.extend(nd.iter().cloned());
    }
    for pt in &fv.node_pts {
        vars.extend(pt.f.iter().cloned());
    }
    vars.extend(fv.end.f.iter().cloned());
    Group { name: "p", vars }
}

/// Outputs of the forward kernel: own generalized force (one per coordinate), force (3), moment (3), end state
/// (`S` entries; with `zero_vel`, only the acceleration and angular acceleration).
fn fwd_outputs(fv: &FwdVars, feat: &Features, zero_vel: bool) -> Vec<Ex> {
    let c = &fv.coords;
    let s = &fv.state;
    let st = State {
        v: if zero_vel {
            V3::zero()
        } else {
            V3::of(&s[0..3])
        },
        w: if zero_vel {
            V3::zero()
        } else {
            V3::of(&s[3..6])
        },
        a: V3::of(&s[6..9]),
        b: V3::of(&s[9..12]),
        c: if feat.contact && !zero_vel {
            Some(V3::of(&s[12..15]))
        } else {
            None
        },
    };
    let mut gen = vec![int(0); c.n()];
    let mut force = V3::zero();
    let mut moment = V3::zero();
    for (nd, pt) in fv.nodes.iter().zip(&fv.node_pts) {
        let rel = relative(c, pt, zero_vel);
        let mut f = acceleration(&st, &rel).scale(&nd[1].ex);
        let mut i = 2;
        if feat.drag {
            if !zero_vel {
                let vel = st.v.add(&st.w.cross(&rel.p)).add(&rel.pd);
                f = f.add(&vel.scale(&nd[i].ex));
            }
            i += 1;
        }
        let m = if feat.rot_inertia {
            let al = st.b.add(&st.w.cross(&rel.om)).add(&rel.al);
            Some(al.scale(&nd[i].ex))
        } else {
            None
        };
        for (j, g) in gen.iter_mut().enumerate() {
            let dp = v3_dk(&rel.p, c, j, &[pt]);
            *g = &*g + f.dot(&dp);
            if let Some(m) = &m {
                *g = &*g + m.dot(&rel.gens[j]);
            }
        }
        moment = moment.add(&rel.p.cross(&f));
        if let Some(m) = &m {
            moment = moment.add(m);
        }
        force = force.add(&f);
    }
    let mut out: Vec<Ex> = gen;
    out.extend(force.0);
    out.extend(moment.0);
    let e = frame(c, &fv.end);
    let rel = relative(c, &fv.end, zero_vel);
    if !zero_vel {
        out.extend(e.tmul_v(&st.v.add(&st.w.cross(&rel.p)).add(&rel.pd)).0);
        out.extend(e.tmul_v(&st.w.add(&rel.om)).0);
    }
    out.extend(e.tmul_v(&acceleration(&st, &rel)).0);
    out.extend(e.tmul_v(&st.b.add(&st.w.cross(&rel.om)).add(&rel.al)).0);
    if let Some(cv) = &st.c {
        out.extend(e.tmul_v(cv).0);
    }
    out
}

/// The forward kernel: own loads and end state of a segment.
pub fn fwd(feat: &Features) -> KernelDef {
    let fv = fwd_vars(feat);
    let outputs = fwd_outputs(&fv, feat, false);
    KernelDef {
        name: "fwd",
        doc: "Forward kernel: own generalized force, force and moment of a segment, and its end state.".into(),
        groups: vec![fwd_group(&fv)],
        outputs,
    }
}

/// The forward kernel with zero velocities: accelerations only (for the mass matrix).
pub fn fwd_acc(feat: &Features) -> KernelDef {
    let fv = fwd_vars(feat);
    let outputs = fwd_outputs(&fv, feat, true);
    KernelDef {
        name: "fwd_acc",
        doc: "Forward kernel at rest (k' = 0, V = W = 0): own loads, end acceleration and angular acceleration.".into(),
        groups: vec![fwd_group(&fv)],
        outputs,
    }
}

/// Derivatives of the forward kernel with respect to the segment's own coordinates:
/// `d/dk_j` for each `j`, then `d/dk_j' + cj d/dk_j''` for each `j`.
pub fn fwd_dk(feat: &Features) -> KernelDef {
    let fv = fwd_vars(feat);
    let base = fwd_outputs(&fv, feat, false);
    let cj = var("hh_cj");
    let c = &fv.coords;
    let mut points: Vec<&Point> = fv.node_pts.iter().collect();
    points.push(&fv.end);
    let mut outputs = Vec::new();
    for j in 0..c.n() {
        outputs.extend(base.iter().map(|e| d_dk(e, c, j, &points)));
    }
    for j in 0..c.n() {
        let rules = [(c.dk[j].sym, int(1)), (c.ddk[j].sym, cj.ex.clone())];
        outputs.extend(base.iter().map(|e| directional(e, &rules)));
    }
    KernelDef {
        name: "fwd_dk",
        doc: format!(
            "Forward kernel differentiated along the segment's own coordinates ({} directions).",
            2 * feat.coords
        ),
        groups: vec![
            fwd_group(&fv),
            Group {
                name: "cj",
                vars: vec![cj],
            },
        ],
        outputs,
    }
}

/// The forward kernel's tangent along `2 coords` directions of its start state (the
/// directions the Jacobian seeds per segment).
pub fn fwd_jvp(feat: &Features) -> KernelDef {
    let fv = fwd_vars(feat);
    let base = fwd_outputs(&fv, feat, false);
    let sw = feat.state_width();
    let dirs = 2 * feat.coords;
    let t: Vec<Var> = (0..dirs * sw)
        .map(|i| var(&format!("hh_t{}_{}", i / sw, i % sw)))
        .collect();
    let mut outputs = Vec::new();
    let grads: Vec<Vec<Ex>> = base
        .iter()
        .map(|e| {
            fv.state
                .iter()
                .map(|s| directional(e, &[(s.sym, int(1))]))
                .collect()
        })
        .collect();
    for d in 0..dirs {
        for g in &grads {
            let mut acc = int(0);
            for (i, gi) in g.iter().enumerate() {
                if !crate::sym::is_zero(gi) {
                    acc += gi * &t[d * sw + i].ex;
                }
            }
            outputs.push(acc);
        }
    }
    KernelDef {
        name: "fwd_jvp",
        doc: format!(
            "Forward kernel's tangent along {dirs} directions of the start state (coordinates fixed)."
        ),
        groups: vec![
            fwd_group(&fv),
            Group {
                name: "dp",
                vars: t,
            },
        ],
        outputs,
    }
}

/// Variables of the backward input `b`.
struct BwdVars {
    coords: Coords,
    l: Var,
    end: Point,
    fe: Vec<Var>,
    me: Vec<Var>,
    own: Vec<Var>,
}

fn bwd_vars(feat: &Features) -> BwdVars {
    let l = var("hh_l");
    BwdVars {
        coords: Coords::new(feat.coords),
        end: Point::new(l.ex.clone(), "hh_fl"),
        l,
        fe: (0..3).map(|i| var(&format!("hh_fe{i}"))).collect(),
        me: (0..3).map(|i| var(&format!("hh_me{i}"))).collect(),
        own: (0..feat.own_width())
            .map(|i| var(&format!("hh_own{i}")))
            .collect(),
    }
}

fn bwd_group(bv: &BwdVars) -> Group {
    let mut vars = bv.coords.k.clone();
    vars.push(bv.l.clone());
    vars.extend(bv.end.f.iter().cloned());
    vars.extend(bv.fe.iter().cloned());
    vars.extend(bv.me.iter().cloned());
    vars.extend(bv.own.iter().cloned());
    Group { name: "b", vars }
}

/// Generalized force (one per coordinate), force (3) and moment (3) at the start of a segment, from the loads
/// beyond its end (end frame, moment about the end) and its own loads.
fn bwd_outputs(bv: &BwdVars, with_own: bool) -> Vec<Ex> {
    let c = &bv.coords;
    let e = frame(c, &bv.end);
    let p = offset(c, &bv.end);
    let gens = generators(c, &bv.end);
    let fs = e.mul_v(&V3::of(&bv.fe));
    let ms = e.mul_v(&V3::of(&bv.me));
    let mut out = Vec::new();
    for (j, g) in gens.iter().enumerate() {
        let dp = v3_dk(&p, c, j, &[&bv.end]);
        let mut x = fs.dot(&dp) + ms.dot(g);
        if with_own {
            x += &bv.own[j].ex;
        }
        out.push(x);
    }
    let mut f = fs.clone();
    let mut m = ms.add(&p.cross(&fs));
    if with_own {
        let n = c.n();
        f = f.add(&V3::of(&bv.own[n..n + 3]));
        m = m.add(&V3::of(&bv.own[n + 3..n + 6]));
    }
    out.extend(f.0);
    out.extend(m.0);
    out
}

/// The backward kernel (linear in the loads).
pub fn bwd(feat: &Features) -> KernelDef {
    let bv = bwd_vars(feat);
    KernelDef {
        name: "bwd",
        doc: "Backward kernel: loads beyond a segment plus its own, moved to its start and projected.".into(),
        outputs: bwd_outputs(&bv, true),
        groups: vec![bwd_group(&bv)],
    }
}

/// The backward kernel differentiated along the segment's coordinates (`d/dk_j`).
pub fn bwd_dk(feat: &Features) -> KernelDef {
    let bv = bwd_vars(feat);
    let base = bwd_outputs(&bv, false);
    let mut outputs = Vec::new();
    for j in 0..feat.coords {
        outputs.extend(base.iter().map(|e| d_dk(e, &bv.coords, j, &[&bv.end])));
    }
    KernelDef {
        name: "bwd_dk",
        doc: "Backward kernel differentiated along the segment's coordinates (own loads excluded)."
            .into(),
        outputs,
        groups: vec![bwd_group(&bv)],
    }
}

struct ContactVars {
    coords: Coords,
    u: Var,
    pt: Point,
    force: Vec<Var>,
}

fn contact_vars(feat: &Features) -> ContactVars {
    let u = var("hh_uc");
    ContactVars {
        coords: Coords::new(feat.coords),
        pt: Point::new(u.ex.clone(), "hh_fc"),
        u,
        force: (0..3).map(|i| var(&format!("hh_fc_force{i}"))).collect(),
    }
}

fn contact_group(cv: &ContactVars) -> Group {
    let mut vars = cv.coords.k.clone();
    vars.push(cv.u.clone());
    vars.extend(cv.pt.f.iter().cloned());
    vars.extend(cv.force.iter().cloned());
    Group { name: "c", vars }
}

/// Own loads of the contact: the load `-F` at `P(u_c)` (start frame).
fn contact_outputs(cv: &ContactVars) -> Vec<Ex> {
    let c = &cv.coords;
    let p = offset(c, &cv.pt);
    let f = V3::of(&cv.force).neg();
    let mut out = Vec::new();
    for j in 0..c.n() {
        out.push(f.dot(&v3_dk(&p, c, j, &[&cv.pt])));
    }
    out.extend(f.0.clone());
    out.extend(p.cross(&f).0);
    out
}

/// The contact kernel (linear in the force).
pub fn contact(feat: &Features) -> KernelDef {
    let cv = contact_vars(feat);
    KernelDef {
        name: "contact",
        doc: "Contact kernel: the generalized force, force and moment of -F applied at u_c.".into(),
        outputs: contact_outputs(&cv),
        groups: vec![contact_group(&cv)],
    }
}

/// The contact kernel differentiated along the segment's coordinates.
pub fn contact_dk(feat: &Features) -> KernelDef {
    let cv = contact_vars(feat);
    let base = contact_outputs(&cv);
    let mut outputs = Vec::new();
    for j in 0..feat.coords {
        outputs.extend(base.iter().map(|e| d_dk(e, &cv.coords, j, &[&cv.pt])));
    }
    KernelDef {
        name: "contact_dk",
        doc: "Contact kernel differentiated along the segment's coordinates.".into(),
        outputs,
        groups: vec![contact_group(&cv)],
    }
}

/// Inputs of the placement kernel: the curvatures `k_j`, `u`, the `f` family at `u`.
struct PlaceVars {
    coords: Coords,
    u: Var,
    pt: Point,
}

/// The placement kernel: where a point of the segment is, and how it moves with the
/// segment's coordinates. Outputs, all in the start frame: `P(u)` (3), `E(u)` row by row (9),
/// `dP/dk_j` (3 each) and the angular generators `g_j` (3 each,
/// `dE/dk_j E^T = [g_j]x`). The driver chains it into the centreline `r(s)` and the contact
/// Jacobian `J(s) = dr/dq`.
pub fn place(feat: &Features) -> KernelDef {
    let u = var("hh_up");
    let pv = PlaceVars {
        coords: Coords::new(feat.coords),
        pt: Point::new(u.ex.clone(), "hh_fp"),
        u,
    };
    let c = &pv.coords;
    let p = offset(c, &pv.pt);
    let mut outputs: Vec<Ex> = p.0.to_vec();
    for row in frame(c, &pv.pt).0 {
        outputs.extend(row);
    }
    for j in 0..c.n() {
        outputs.extend(v3_dk(&p, c, j, &[&pv.pt]).0);
    }
    for g in generators(c, &pv.pt) {
        outputs.extend(g.0);
    }
    let mut vars = c.k.clone();
    vars.push(pv.u.clone());
    vars.extend(pv.pt.f.iter().cloned());
    KernelDef {
        name: "place",
        doc: "Placement kernel: offset P(u), frame E(u), dP/dk_j and generators g_j of a point of a segment (start frame).".into(),
        outputs,
        groups: vec![Group { name: "x", vars }],
    }
}

/// A deferred kernel derivation.
pub type Builder = Box<dyn Fn() -> KernelDef>;

/// Every kernel a solver with these features needs, as deferred derivations (so that the
/// derivation of each can be timed).
pub fn builders(feat: &Features) -> Vec<Builder> {
    let f = *feat;
    let mut k: Vec<Builder> = vec![
        Box::new(move || fwd(&f)),
        Box::new(move || fwd_acc(&f)),
        Box::new(move || fwd_dk(&f)),
        Box::new(move || fwd_jvp(&f)),
        Box::new(move || bwd(&f)),
        Box::new(move || bwd_dk(&f)),
        Box::new(move || place(&f)),
    ];
    if feat.contact {
        k.push(Box::new(move || contact(&f)));
        k.push(Box::new(move || contact_dk(&f)));
    }
    k
}
