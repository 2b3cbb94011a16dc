//! Set-up shared by the solver agreement tests (`generated_agreement`, `generated_three_dof`,
//! `recursive_baseline`, `generated_reduced`, `three_dof`): random models with chosen terms,
//! random states, and the comparison of two solvers on every quantity of [`StrandDynamics`].
//!
//! Each test binary uses a part of it.
#![allow(dead_code)]

use hairhandle::dynamics::{Handwritten, PointForce, StrandDynamics};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::spec::{Lengths, SolverSpec, Terms};
use hairhandle::solver::{generated_with, set_key, KernelSet};
use nalgebra::{DMatrix, Vector3};

/// Relative agreement demanded of every quantity of a 3-DOF kernel set against the oracle:
/// both compute the same discrete equations with exact derivatives by different algorithms,
/// so they differ by rounding; measured worst 3.3e-12 (a Jacobian of the plain set; residuals,
/// mass matrices and forces at most 2.2e-14, see `generated_three_dof`'s log), the bound is 30
/// times that. A wrong term of any size relative to the others shows as 1e-3 or more.
pub const TOL_3DOF: f64 = 1e-10;

/// Small deterministic generator (xorshift), so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-scale, scale).
    pub fn sym(&mut self, scale: f64) -> f64 {
        scale * (2.0 * self.next() - 1.0)
    }
}

/// Which terms a model has, and how it is parametrised.
#[derive(Clone, Copy, Debug)]
pub struct Config {
    pub hair: HairType,
    /// O(1) parameters (every term of comparable size) instead of the real hair's.
    pub unit: bool,
    pub gravity: bool,
    pub drag: bool,
    /// Curly rest shape (rest curvature up to 5/l).
    pub rest: bool,
    pub damping: bool,
    pub rot_inertia: bool,
    /// Whether the cases of this configuration set a contact force.
    pub contact: bool,
    /// Random segment lengths instead of equal ones.
    pub given_lengths: bool,
    pub quadrature: usize,
    /// The 3-DOF model (`EI2 = e^2 EI`, `e` the hair's ellipticity) instead of the 2-DOF one.
    pub three: bool,
}

impl Config {
    /// Every term on a curly GA1 strand of the 2-DOF model with 4 Gauss points and a contact.
    pub const ALL: Config = Config {
        hair: HairType::GA1,
        unit: false,
        gravity: true,
        drag: true,
        rest: true,
        damping: true,
        rot_inertia: true,
        contact: true,
        given_lengths: false,
        quadrature: 4,
        three: false,
    };
}

/// A 0.1 m strand of `n` segments with the terms of `c`, its root tilted about an oblique
/// axis and away from the origin (draws the lengths, then the rest curvatures, from `rng`).
pub fn model_for(n: usize, c: &Config, rng: &mut Rng) -> StrandModel {
    let mut m = StrandModel::uniform(c.hair, 0.1, n);
    if c.unit {
        m.rho_a = 1.0;
        m.ei = 0.7;
        m.gj = 0.4;
        m.lengths = vec![1.0 / n as f64; n];
    }
    if c.three {
        let bending = Bending::elliptic(m.ei, c.hair.row().ellipticity);
        m = m.with_bending(bending);
    }
    if c.given_lengths {
        let total: f64 = m.length();
        let w: Vec<f64> = (0..n).map(|_| 0.5 + rng.next()).collect();
        let s: f64 = w.iter().sum();
        m.lengths = w.iter().map(|x| total * x / s).collect();
    }
    m.quadrature = c.quadrature;
    m.gamma = if c.damping { m.ei * 0.01 } else { 0.0 };
    m.nu = match (c.drag, c.unit) {
        (false, _) => 0.0,
        (true, true) => 0.3,
        (true, false) => 1e-5,
    };
    m.rho_i = match (c.rot_inertia, c.unit) {
        (false, _) => 0.0,
        (true, true) => 0.05,
        (true, false) => 1e-13,
    };
    m.gravity = if c.gravity {
        Vector3::new(0.3, -1.2, -9.81)
    } else {
        Vector3::zeros()
    };
    let l = m.lengths[0];
    m.rest = if c.rest {
        (0..m.dofs()).map(|_| rng.sym(5.0 / l)).collect()
    } else {
        vec![0.0; m.dofs()]
    };
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.7);
    m.root_frame = r.matrix() * m.root_frame;
    m.root = Vector3::new(0.01, -0.02, 0.3);
    m.validate().unwrap();
    m
}

/// A random state `(y, y')`; `kind` selects curvatures: 0 moderate, 1 some segments exactly
/// straight and some at |W| ~ 1e-9, 2 curly (z up to ~100, every branch of the coefficient
/// functions), 3 the whole strand exactly straight (with rates and accelerations).
pub fn state(model: &StrandModel, kind: usize, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let d = model.dofs();
    let per = model.coords_per_segment();
    let l = model.lengths[0];
    let kscale = match kind {
        2 => 10.0 / l,
        _ => 1.5 / l,
    };
    let mut y = vec![0.0; 2 * d];
    let mut yp = vec![0.0; 2 * d];
    for i in 0..d {
        y[i] = rng.sym(kscale);
        y[d + i] = rng.sym(kscale * 3.0);
        yp[i] = rng.sym(kscale * 3.0);
        yp[d + i] = rng.sym(kscale * 30.0);
    }
    for seg in 0..model.segments() {
        let straight = match kind {
            1 => seg % 3,
            3 => 0,
            _ => 2,
        };
        for k in &mut y[per * seg..per * (seg + 1)] {
            match straight {
                0 => *k = 0.0,
                1 => *k = rng.sym(1e-9),
                _ => {}
            }
        }
    }
    (y, yp)
}

/// `|a - b| / |b|` (Euclidean norms; `|a - b|` when `b` is zero).
pub fn rel(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    if den == 0.0 {
        num
    } else {
        num / den
    }
}

/// A random contact force of up to 1 mN per axis between 10 % and 95 % of the strand.
pub fn contact_for(model: &StrandModel, rng: &mut Rng) -> PointForce {
    PointForce {
        s: model.length() * (0.1 + 0.85 * rng.next()),
        force: Vector3::new(rng.sym(1e-3), rng.sym(1e-3), rng.sym(1e-3)),
    }
}

/// The largest relative differences of one solver from a reference: residual, Jacobian, mass
/// matrix, forces, placement (centreline and `J(s)`).
pub type Worst = [f64; 5];

/// The names of the entries of [`Worst`].
pub const QUANTITIES: [&str; 5] = ["residual", "jacobian", "mass matrix", "forces", "placement"];

/// `a` against the reference `b` on one state (`cj` and one point of `J(s)` drawn from
/// `rng`), each quantity relative to the reference's norm.
#[allow(clippy::too_many_arguments)]
pub fn differences(
    a: &mut dyn StrandDynamics,
    b: &mut dyn StrandDynamics,
    model: &StrandModel,
    y: &[f64],
    yp: &[f64],
    contact: Option<PointForce>,
    rng: &mut Rng,
) -> Worst {
    let d = model.dofs();
    let mut worst = [0.0f64; 5];
    a.set_contact(contact).unwrap();
    b.set_contact(contact).unwrap();
    let (mut r1, mut r2) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
    a.residual(y, yp, &mut r1);
    b.residual(y, yp, &mut r2);
    // The bottom half (the equations of motion) on its own: the top half q' - v is trivially
    // equal and would dominate the norm.
    worst[0] = rel(&r1, &r2).max(rel(&r1[d..], &r2[d..]));
    let cj = 10f64.powf(rng.sym(3.0));
    let (mut j1, mut j2) = (DMatrix::zeros(2 * d, 2 * d), DMatrix::zeros(2 * d, 2 * d));
    a.jacobian(cj, y, yp, &mut j1);
    b.jacobian(cj, y, yp, &mut j2);
    // Also the bottom rows alone (the top rows are cj I and -I in both).
    let bottom = |j: &DMatrix<f64>| j.rows(d, d).iter().copied().collect::<Vec<f64>>();
    worst[1] = rel(j1.as_slice(), j2.as_slice()).max(rel(&bottom(&j1), &bottom(&j2)));
    let (mut m1, mut m2) = (DMatrix::zeros(d, d), DMatrix::zeros(d, d));
    a.mass_matrix(&y[..d], &mut m1);
    b.mass_matrix(&y[..d], &mut m2);
    worst[2] = rel(m1.as_slice(), m2.as_slice());
    let (mut f1, mut f2) = (vec![0.0; d], vec![0.0; d]);
    a.forces(&y[..d], &y[d..], &mut f1);
    b.forces(&y[..d], &y[d..], &mut f2);
    // f vanishes exactly for a straight strand without loads: measure against the scale of
    // the equations of motion (same units) when that is larger.
    let norm = |x: &[f64]| x.iter().map(|x| x * x).sum::<f64>().sqrt();
    let diff: Vec<f64> = f1.iter().zip(&f2).map(|(x, y)| x - y).collect();
    worst[3] = norm(&diff) / norm(&f2).max(norm(&r2[d..]));
    // Placement: the centreline and J(s) at both ends, a segment boundary and a random point
    // (positions relative to the root, which the root offset would otherwise hide).
    let q = &y[..d];
    let (p1, p2) = (a.centreline(q, 3), b.centreline(q, 3));
    assert_eq!(p1.len(), 3 * model.segments() + 1);
    let flat = |p: &[Vector3<f64>]| {
        p.iter()
            .flat_map(|x| (x - model.root).iter().copied().collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    worst[4] = rel(&flat(&p1), &flat(&p2));
    for s in [
        0.0,
        model.lengths[0],
        model.length() * rng.next(),
        model.length(),
    ] {
        let (mut ja, mut jb) = (DMatrix::zeros(3, d), DMatrix::zeros(3, d));
        let ra = a.point_jacobian(q, s, &mut ja);
        let rb = b.point_jacobian(q, s, &mut jb);
        let e = rel((ra - model.root).as_slice(), (rb - model.root).as_slice());
        worst[4] = worst[4].max(e).max(rel(ja.as_slice(), jb.as_slice()));
    }
    worst
}

/// Panics naming the quantity if any entry of `worst` reaches `tol`.
pub fn assert_within(worst: &Worst, tol: f64, what: &str) {
    for (e, name) in worst.iter().zip(QUANTITIES) {
        assert!(*e < tol, "{what}: {name} differs by {e:e}");
    }
}

/// The entrywise maximum of `w` and `e` into `w`.
pub fn worst_of(w: &mut Worst, e: Worst) {
    for (a, b) in w.iter_mut().zip(e) {
        *a = a.max(b);
    }
}

/// `s`'s Jacobian at `(y, y')` against central differences of its own residual along
/// `e_c` (y) + `cj e_c` (y'), relative to the norm (also of the bottom rows alone).
pub fn jacobian_vs_differences(s: &mut dyn StrandDynamics, y: &[f64], yp: &[f64], cj: f64) -> f64 {
    let n = y.len();
    let d = n / 2;
    let mut jac = DMatrix::zeros(n, n);
    s.jacobian(cj, y, yp, &mut jac);
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    let mut fd = DMatrix::zeros(n, n);
    for col in 0..n {
        // Step relative to the entry's size: truncation O(h^2) and rounding O(eps/h) are both
        // near 1e-10 of the column's scale.
        let h = 1e-5 * (1.0 + y[col].abs());
        let (mut y1, mut yp1, mut y2, mut yp2) = (y.to_vec(), yp.to_vec(), y.to_vec(), yp.to_vec());
        y1[col] += h;
        yp1[col] += cj * h;
        y2[col] -= h;
        yp2[col] -= cj * h;
        s.residual(&y1, &yp1, &mut rp);
        s.residual(&y2, &yp2, &mut rm);
        for r in 0..n {
            fd[(r, col)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    let bottom = |j: &DMatrix<f64>| j.rows(d, d).iter().copied().collect::<Vec<f64>>();
    rel(jac.as_slice(), fd.as_slice()).max(rel(&bottom(&jac), &bottom(&fd)))
}

/// Indices of `(k0, k1)` of every segment in a 3-DOF state `(q, v)` of `n` segments.
fn planar_rows(n: usize) -> Vec<usize> {
    let d = 3 * n;
    (0..2)
        .flat_map(|half| (0..n).flat_map(move |s| [half * d + 3 * s, half * d + 3 * s + 1]))
        .collect()
}

/// Embeds a 2-DOF vector `(k0, k1 per segment)` into 3-DOF coordinates with `k2 = 0`.
fn embed(x: &[f64]) -> Vec<f64> {
    x.chunks(2).flat_map(|c| [c[0], c[1], 0.0]).collect()
}

/// What a solver gives at one state, in the 2-DOF layout: the dynamic rows of the residual
/// and of the iteration matrix, the mass matrix and the forces.
pub struct Planar {
    pub res: Vec<f64>,
    pub jac: DMatrix<f64>,
    pub mass: DMatrix<f64>,
    pub forces: Vec<f64>,
}

/// [`Planar`] of a 2-DOF solver at `(y, y')`, iteration matrix with `cj`.
pub fn planar_quantities(two: &mut dyn StrandDynamics, y: &[f64], yp: &[f64], cj: f64) -> Planar {
    let d = y.len() / 2;
    let mut res = vec![0.0; 2 * d];
    two.residual(y, yp, &mut res);
    let mut jac = DMatrix::zeros(2 * d, 2 * d);
    two.jacobian(cj, y, yp, &mut jac);
    let mut mass = DMatrix::zeros(d, d);
    two.mass_matrix(&y[..d], &mut mass);
    let mut forces = vec![0.0; d];
    two.forces(&y[..d], &y[d..], &mut forces);
    Planar {
        res: res[d..].to_vec(),
        jac: jac.rows(d, d).into_owned(),
        mass,
        forces,
    }
}

/// [`Planar`] of a 3-DOF solver at the 2-DOF state `(y, y')` embedded with
/// `k2 = k2' = k2'' = 0`, every quantity restricted to the rows and columns of `(k0, k1)`.
pub fn at_k2_zero(three: &mut dyn StrandDynamics, y: &[f64], yp: &[f64], cj: f64) -> Planar {
    let (d2, n) = (y.len() / 2, y.len() / 4);
    let d3 = 3 * n;
    let split = |x: &[f64]| [embed(&x[..d2]), embed(&x[d2..])].concat();
    let (y3, yp3) = (split(y), split(yp));
    let rows = planar_rows(n);
    let planar = &rows[..d2];
    let mut r3 = vec![0.0; 2 * d3];
    three.residual(&y3, &yp3, &mut r3);
    let mut j3 = DMatrix::zeros(2 * d3, 2 * d3);
    three.jacobian(cj, &y3, &yp3, &mut j3);
    let mut m3 = DMatrix::zeros(d3, d3);
    three.mass_matrix(&y3[..d3], &mut m3);
    let mut f3 = vec![0.0; d3];
    three.forces(&y3[..d3], &y3[d3..], &mut f3);
    Planar {
        res: rows[d2..].iter().map(|&i| r3[i]).collect(),
        jac: j3.select_rows(&rows[d2..]).select_columns(&rows),
        mass: m3.select_rows(planar).select_columns(planar),
        forces: planar.iter().map(|&i| f3[i]).collect(),
    }
}

/// `[residual, Jacobian, mass matrix, forces]` of `a` against `b` by `rel`.
pub fn planar_differences(a: &Planar, b: &Planar, rel: impl Fn(&[f64], &[f64]) -> f64) -> [f64; 4] {
    [
        rel(&a.res, &b.res),
        rel(a.jac.as_slice(), b.jac.as_slice()),
        rel(a.mass.as_slice(), b.mass.as_slice()),
        rel(&a.forces, &b.forces),
    ]
}

/// A GA1 model of `coords` coordinates per segment (2, or 3 with `EI2 = e^2 EI`) that uses
/// exactly the terms of `terms` (others zero), either the real hair or O(1) parameters (so that
/// every term has a comparable size); rest curvatures up to 5 (unit) or 50 rad/m.
pub fn model_with_terms(
    coords: usize,
    n: usize,
    lengths: Lengths,
    terms: Terms,
    unit: bool,
    rng: &mut Rng,
) -> StrandModel {
    let c = Config {
        unit,
        gravity: terms.gravity,
        drag: terms.drag,
        rest: false,
        damping: terms.damping,
        rot_inertia: terms.rot_inertia,
        contact: terms.contact,
        given_lengths: lengths == Lengths::Given,
        three: coords == 3,
        ..Config::ALL
    };
    let mut m = model_for(n, &c, rng);
    if terms.rest {
        let scale = if unit { 5.0 } else { 50.0 };
        m.rest = (0..m.dofs()).map(|_| rng.sym(scale)).collect();
    }
    m
}

/// The generated solver over `set` for `spec` against the hand-written oracle on random
/// states of a model with the set's coordinates: the largest relative differences seen, each
/// asserted below `tol`.
pub fn compare(
    set: &'static KernelSet,
    spec: SolverSpec,
    unit: bool,
    seed: u64,
    tol: f64,
) -> Worst {
    let mut worst = [0.0f64; 5];
    let mut rng = Rng(seed);
    let coords = set_key(set).model.coords();
    let model = model_with_terms(
        coords,
        spec.segments,
        spec.lengths,
        spec.terms,
        unit,
        &mut rng,
    );
    let mut gen = generated_with(set, &model, spec.terms.contact).unwrap();
    let mut hw = Handwritten::new(model.clone());
    for kind in 0..3 {
        for trial in 0..2 {
            let (y, yp) = state(&model, kind, &mut rng);
            let contact = (spec.terms.contact && trial == 1).then(|| contact_for(&model, &mut rng));
            let what = format!("{} unit={unit} kind={kind} trial={trial}", spec.name());
            let e = differences(gen.as_mut(), &mut hw, &model, &y, &yp, contact, &mut rng);
            assert_within(&e, tol, &what);
            worst_of(&mut worst, e);
        }
    }
    worst
}

/// A load's Jacobian block (`Load::add_jacobian` at `y`, time 0 for the residual) against
/// central differences of its residual contribution: the relative errors of the dynamic rows'
/// q-block and v-block. Steps relative 1e-7 in the curvatures (larger ones move contact points
/// too far for a quadratic model) and 1e-5 in the rates (the forces are smooth in v, smaller
/// steps only add rounding), each at least of 1e-2. Also checks that the load adds nothing to
/// the kinematic rows, in both.
pub fn load_jacobian_vs_differences<L: hairhandle::dynamics::Load>(
    load: &mut L,
    dynamics: &mut dyn StrandDynamics,
    t: f64,
    y: &[f64],
) -> (f64, f64) {
    let dofs = y.len() / 2;
    let mut contribution = |load: &mut L, y: &[f64]| {
        let mut res = vec![0.0; y.len()];
        load.apply(t, y, dynamics).unwrap();
        load.add_residual(t, y, dynamics, &mut res);
        res
    };
    let mut numeric = DMatrix::zeros(2 * dofs, 2 * dofs);
    for col in 0..2 * dofs {
        let factor = if col < dofs { 1e-7 } else { 1e-5 };
        let step = factor * y[col].abs().max(1e-2);
        let (mut plus, mut minus) = (y.to_vec(), y.to_vec());
        plus[col] += step;
        minus[col] -= step;
        let rp = contribution(load, &plus);
        let rm = contribution(load, &minus);
        for row in 0..2 * dofs {
            numeric[(row, col)] = (rp[row] - rm[row]) / (2.0 * step);
        }
    }
    let mut analytic = DMatrix::zeros(2 * dofs, 2 * dofs);
    load.apply(t, y, dynamics).unwrap();
    load.add_jacobian(y, dynamics, &mut analytic);
    assert!(numeric.rows(0, dofs).iter().all(|&x| x == 0.0));
    assert!(analytic.rows(0, dofs).iter().all(|&x| x == 0.0));
    let block = |m: &DMatrix<f64>, c0: usize| m.view((dofs, c0), (dofs, dofs)).into_owned();
    let relative = |c0: usize| {
        let (a, n) = (block(&analytic, c0), block(&numeric, c0));
        (&a - &n).norm() / n.norm()
    };
    (relative(0), relative(dofs))
}
