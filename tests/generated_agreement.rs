//! The generated recursion over every compiled-in kernel set, at several segment counts,
//! both kinds of lengths and with and without the run-time terms, against the hand-written
//! oracle on random states.
//!
//! Both compute the same discrete equations (`docs/discretisation.md`) with exact derivatives,
//! by different algorithms (generated: Symbolica-derived per-segment kernels in the start
//! frame, `f_m` family inputs; hand-written: Taylor jets and duals in the world frame). They
//! agree up to rounding: measured worst 5.6e-13 relative (a Jacobian of N = 2 with given
//! lengths), residuals about 1e-14; the tolerance 1e-11 relative to the norm of each quantity
//! is 18 times the worst. A wrong term of any size relative to the others shows as 1e-3 or more.

use hairhandle::dynamics::{Handwritten, PointForce, StrandDynamics};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::spec::{Lengths, SolverSpec, Terms};
use hairhandle::solver::{generated_with, kernel_sets, KernelSet};
use nalgebra::{DMatrix, Vector3};

/// Relative agreement demanded (see the module documentation).
const TOL: f64 = 1e-11;

/// Small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self, scale: f64) -> f64 {
        scale * (2.0 * self.next() - 1.0)
    }
}

/// A model that uses exactly the terms of `terms` (others zero), either a real hair or
/// O(1) parameters (so that every term has a comparable size).
fn model_for(n: usize, lengths: Lengths, terms: Terms, unit: bool, rng: &mut Rng) -> StrandModel {
    let mut m = StrandModel::uniform(HairType::GA1, 0.1, n);
    if unit {
        m.rho_a = 1.0;
        m.ei = 0.7;
        m.gj = 0.4;
        m.lengths = vec![1.0 / n as f64; n];
    }
    if lengths == Lengths::Given {
        let total: f64 = m.length();
        let w: Vec<f64> = (0..n).map(|_| 0.5 + rng.next()).collect();
        let s: f64 = w.iter().sum();
        m.lengths = w.iter().map(|x| total * x / s).collect();
    }
    m.gamma = if terms.damping { m.ei * 0.01 } else { 0.0 };
    m.nu = if terms.drag {
        if unit {
            0.3
        } else {
            1e-5
        }
    } else {
        0.0
    };
    m.rho_i = if terms.rot_inertia {
        if unit {
            0.05
        } else {
            1e-13
        }
    } else {
        0.0
    };
    m.gravity = if terms.gravity {
        Vector3::new(0.3, -1.2, -9.81)
    } else {
        Vector3::zeros()
    };
    m.rest = if terms.rest {
        (0..2 * n)
            .map(|_| rng.sym(if unit { 5.0 } else { 50.0 }))
            .collect()
    } else {
        vec![0.0; 2 * n]
    };
    // A tilted root frame (a rotation about an oblique axis).
    let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.7);
    m.root_frame = r.matrix() * m.root_frame;
    m.root = Vector3::new(0.01, -0.02, 0.3);
    m.validate().unwrap();
    m
}

/// A random state; `kind` selects curvatures: 0 moderate, 1 some segments exactly straight
/// and some at |W| ~ 1e-9, 2 curly (z up to ~100, every branch of the f family).
fn state(model: &StrandModel, kind: usize, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let d = model.dofs();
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
    if kind == 1 {
        for seg in 0..model.segments() {
            match seg % 3 {
                0 => {
                    y[2 * seg] = 0.0;
                    y[2 * seg + 1] = 0.0;
                }
                1 => {
                    y[2 * seg] = rng.sym(1e-9);
                    y[2 * seg + 1] = rng.sym(1e-9);
                }
                _ => {}
            }
        }
    }
    (y, yp)
}

fn rel(a: &[f64], b: &[f64]) -> f64 {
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

fn contact_for(model: &StrandModel, rng: &mut Rng) -> PointForce {
    PointForce {
        s: model.length() * (0.1 + 0.85 * rng.next()),
        force: Vector3::new(rng.sym(1e-3), rng.sym(1e-3), rng.sym(1e-3)),
    }
}

/// Largest relative differences seen (residual, Jacobian, mass matrix, forces, centreline and
/// J(s) at a contact point), for the log.
fn compare(case: &Case, unit: bool, seed: u64) -> [f64; 5] {
    let mut worst = [0.0f64; 5];
    let spec = case.spec;
    let mut rng = Rng(seed);
    let model = model_for(spec.segments, spec.lengths, spec.terms, unit, &mut rng);
    let mut gen = generated_with(case.set, &model, spec.terms.contact).unwrap();
    let mut hw = Handwritten::new(model.clone());
    let d = model.dofs();
    for kind in 0..3 {
        for trial in 0..2 {
            let (y, yp) = state(&model, kind, &mut rng);
            let contact = (spec.terms.contact && trial == 1).then(|| contact_for(&model, &mut rng));
            gen.set_contact(contact).unwrap();
            hw.set_contact(contact).unwrap();
            let what = format!("{} unit={unit} kind={kind} trial={trial}", spec.name());
            let (mut r1, mut r2) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
            gen.residual(&y, &yp, &mut r1);
            hw.residual(&y, &yp, &mut r2);
            // The bottom half (the equations of motion) on its own: the top half q' - v is
            // trivially equal and would dominate the norm.
            let e = rel(&r1, &r2).max(rel(&r1[d..], &r2[d..]));
            worst[0] = worst[0].max(e);
            assert!(e < TOL, "{what}: residual differs by {e:e}\n{r1:?}\n{r2:?}");
            let cj = 10f64.powf(rng.sym(3.0));
            let (mut j1, mut j2) = (DMatrix::zeros(2 * d, 2 * d), DMatrix::zeros(2 * d, 2 * d));
            gen.jacobian(cj, &y, &yp, &mut j1);
            hw.jacobian(cj, &y, &yp, &mut j2);
            // Also the bottom rows alone (the top rows are cj I and -I in both).
            let bottom = |j: &DMatrix<f64>| j.rows(d, d).iter().copied().collect::<Vec<f64>>();
            let e = rel(j1.as_slice(), j2.as_slice()).max(rel(&bottom(&j1), &bottom(&j2)));
            worst[1] = worst[1].max(e);
            assert!(
                e < TOL,
                "{what}: jacobian differs by {e:e}\n{}",
                (&j1 - &j2).abs().max()
            );
            let (mut m1, mut m2) = (DMatrix::zeros(d, d), DMatrix::zeros(d, d));
            gen.mass_matrix(&y[..d], &mut m1);
            hw.mass_matrix(&y[..d], &mut m2);
            let e = rel(m1.as_slice(), m2.as_slice());
            worst[2] = worst[2].max(e);
            assert!(e < TOL, "{what}: mass matrix differs by {e:e}");
            let (mut f1, mut f2) = (vec![0.0; d], vec![0.0; d]);
            gen.forces(&y[..d], &y[d..], &mut f1);
            hw.forces(&y[..d], &y[d..], &mut f2);
            // f vanishes exactly for a straight strand without loads (N = 1, no terms): then
            // one side is 0 and the other rounding noise (3e-18). Measure against the scale of
            // the equations of motion (same units) when that is larger.
            let scale = f2
                .iter()
                .map(|x| x * x)
                .sum::<f64>()
                .sqrt()
                .max(r2[d..].iter().map(|x| x * x).sum::<f64>().sqrt());
            let e = f1
                .iter()
                .zip(&f2)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
                / scale;
            worst[3] = worst[3].max(e);
            assert!(e < TOL, "{what}: forces differ by {e:e}\n{f1:?}\n{f2:?}");
            // Placement: the centreline and J(s) at a contact point, including both ends,
            // a segment boundary and a random point (positions relative to the strand's extent
            // from the root, which the root offset would otherwise hide).
            let q = &y[..d];
            let (p1, p2) = (gen.centreline(q, 3), hw.centreline(q, 3));
            assert_eq!(p1.len(), 3 * spec.segments + 1);
            let flat = |p: &[Vector3<f64>]| {
                p.iter()
                    .flat_map(|x| (x - model.root).iter().copied().collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            };
            let mut e = rel(&flat(&p1), &flat(&p2));
            for s in [
                0.0,
                model.lengths[0],
                model.length() * rng.next(),
                model.length(),
            ] {
                let (mut ja, mut jb) = (DMatrix::zeros(3, d), DMatrix::zeros(3, d));
                let ra = gen.point_jacobian(q, s, &mut ja);
                let rb = hw.point_jacobian(q, s, &mut jb);
                e = e.max(rel(
                    (ra - model.root).as_slice(),
                    (rb - model.root).as_slice(),
                ));
                e = e.max(rel(ja.as_slice(), jb.as_slice()));
            }
            worst[4] = worst[4].max(e);
            assert!(e < TOL, "{what}: centreline or J(s) differs by {e:e}");
        }
    }
    worst
}

/// Central differences of the generated residual along `e_c` (y) + `cj e_c` (y'), against the
/// generated Jacobian's column c.
fn central_differences(case: &Case, seed: u64) {
    let spec = case.spec;
    let mut rng = Rng(seed);
    let model = model_for(spec.segments, spec.lengths, spec.terms, true, &mut rng);
    let mut gen = generated_with(case.set, &model, spec.terms.contact).unwrap();
    if spec.terms.contact {
        gen.set_contact(Some(contact_for(&model, &mut rng)))
            .unwrap();
    }
    let d = model.dofs();
    let (y, yp) = state(&model, 0, &mut rng);
    let cj = 37.0;
    let mut jac = DMatrix::zeros(2 * d, 2 * d);
    gen.jacobian(cj, &y, &yp, &mut jac);
    let (mut rp, mut rm) = (vec![0.0; 2 * d], vec![0.0; 2 * d]);
    let mut fd = DMatrix::zeros(2 * d, 2 * d);
    for c in 0..2 * d {
        // Step relative to the entry's size: truncation O(h^2) and rounding O(eps/h) are both
        // near 1e-10 of the column's scale.
        let h = 1e-5 * (1.0 + y[c].abs());
        let (mut y1, mut yp1, mut y2, mut yp2) = (y.clone(), yp.clone(), y.clone(), yp.clone());
        y1[c] += h;
        yp1[c] += cj * h;
        y2[c] -= h;
        yp2[c] -= cj * h;
        gen.residual(&y1, &yp1, &mut rp);
        gen.residual(&y2, &yp2, &mut rm);
        for r in 0..2 * d {
            fd[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    // 1e-7 relative to the norm: the difference quotients are good to about 1e-9 of it (see
    // the step choice); an error in one derivative term is of the order of the term itself.
    let bottom = |j: &DMatrix<f64>| j.rows(d, d).iter().copied().collect::<Vec<f64>>();
    let e = rel(jac.as_slice(), fd.as_slice()).max(rel(&bottom(&jac), &bottom(&fd)));
    assert!(
        e < 1e-7,
        "{}: jacobian vs central differences: {e:e}",
        spec.name()
    );
}

/// One configuration of the recursion: a kernel set and what the run-time data make of it.
struct Case {
    set: &'static KernelSet,
    spec: SolverSpec,
}

/// Every kernel set at N = 1, 2, 5, 13 (prime, no committed file ever had it) and 24; with
/// all run-time terms (gravity, rest, damping) and uniform lengths, and with none of them and
/// given lengths.
fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    for set in kernel_sets() {
        for n in [1, 2, 5, 13, 24] {
            for (lengths, runtime) in [(Lengths::Uniform, true), (Lengths::Given, false)] {
                let terms = Terms {
                    gravity: runtime,
                    rest: runtime,
                    damping: runtime,
                    ..set.key.terms()
                };
                v.push(Case {
                    set,
                    spec: SolverSpec {
                        segments: n,
                        quadrature: set.key.quadrature,
                        lengths,
                        terms,
                    },
                });
            }
        }
    }
    v
}

#[test]
fn generated_jacobian_matches_central_differences() {
    for (i, case) in cases().iter().enumerate() {
        central_differences(case, 99 + i as u64);
    }
}

#[test]
fn every_kernel_set_matches_handwritten() {
    // The three shipped sets; a test that found none would prove nothing.
    assert!(
        kernel_sets().len() >= 3,
        "kernel sets compiled in: {:?}",
        kernel_sets()
    );
    for (i, case) in cases().iter().enumerate() {
        let a = compare(case, true, 17 + i as u64);
        let b = compare(case, false, 1017 + i as u64);
        let w: Vec<String> = a
            .iter()
            .zip(b)
            .map(|(x, y)| format!("{:.1e}", x.max(y)))
            .collect();
        eprintln!(
            "{:<44} {:<36} worst relative difference: residual {}, jacobian {}, mass {}, forces {}, placement {}",
            case.spec.name(),
            case.set.key.name(),
            w[0],
            w[1],
            w[2],
            w[3],
            w[4]
        );
    }
}
