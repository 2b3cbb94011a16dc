//! Scalp contact (`hairhandle::loads::ScalpContact`) against independent references: the
//! distance to an ellipsoid by a closest-point solve, beam theory for a strand propped on a
//! sphere, finite differences for the Jacobian block, and an IDA run of a strand thrown at the
//! head checked on a dense polyline (not on the contact's own samples).

mod common;

use hairhandle::dynamics::StrandDynamics;
use hairhandle::head::{Ellipsoid, Scalp, ScalpMesh};
use hairhandle::integrate::{Integrator, Settings, Tolerances};
use hairhandle::loads::{ContactParams, ScalpContact};
use hairhandle::model::kinematics::{centreline, motion_bounds, point_jacobian, polyline};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use hairhandle::statics::equilibrium_under_load;
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

fn generated(model: &StrandModel) -> Box<dyn StrandDynamics> {
    solver_for_needs(model, SolverKind::Generated, false).expect("a compiled kernel set")
}

fn at_rest(q: &[f64]) -> Vec<f64> {
    q.iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, q.len()))
        .collect()
}

/// Euclidean distance from `p` (outside) to the ellipsoid: the closest point `x` satisfies
/// `p - x = t D^-2 (x - c)`, i.e. `x_i = c_i + a_i^2 (p_i - c_i) / (a_i^2 + t)`; Newton on
/// `sum (a_i (p_i - c_i) / (a_i^2 + t))^2 = 1` for `t > 0` (Eberly's closest-point equation).
fn true_distance(e: &Ellipsoid, p: &Vector3<f64>) -> f64 {
    let d = p - e.centre;
    let a2 = e.radii.component_mul(&e.radii);
    let mut t = 0.0;
    for _ in 0..100 {
        let (mut f, mut df) = (-1.0, 0.0);
        for i in 0..3 {
            let w = e.radii[i] * d[i] / (a2[i] + t);
            f += w * w;
            df -= 2.0 * w * w / (a2[i] + t);
        }
        t -= f / df;
    }
    let x = Vector3::from_fn(|i, _| a2[i] * d[i] / (a2[i] + t));
    (d - x).norm()
}

#[test]
fn distance_estimate_and_its_derivatives_match_references() {
    let head = Ellipsoid::head();
    let mut worst_rel: f64 = 0.0;
    for (theta, phi) in [(0.3, 0.2), (1.2, 2.0), (1.7, -0.7), (0.9, 3.0)] {
        let on = head.point(theta, phi);
        let n = head.normal(&on);
        for d in [1e-6, 1e-4, 1e-3] {
            let p = on + n * d;
            let probe = head.probe(&p).unwrap();
            let rel = (probe.distance - true_distance(&head, &p)).abs() / d;
            worst_rel = worst_rel.max(rel);
            // The estimate is first order: its error grows like d times the curvature
            // (20 /m at most here). Measured at most 3.8e-4 (d = 1 mm); asserted 50 / m x d
            // (5e-2 at 1 mm).
            assert!(rel < 50.0 * d, "theta {theta} d {d}: {rel:.2e}");
            // Gradient and normal derivative against central differences (step 1e-7 m).
            let h = 1e-7;
            for i in 0..3 {
                let e = Vector3::ith(i, h);
                let (pp, pm) = (head.probe(&(p + e)).unwrap(), head.probe(&(p - e)).unwrap());
                let dg = (pp.distance - pm.distance) / (2.0 * h);
                let dn = (pp.normal - pm.normal) / (2.0 * h);
                // Measured 1e-9 and 1e-8 (the quotients' rounding); asserted 1e-6.
                assert!(
                    (dg - probe.gradient[i]).abs() < 1e-6,
                    "{dg} {}",
                    probe.gradient[i]
                );
                let col = probe.normal_derivative.column(i);
                assert!((dn - col).norm() < 1e-6 * col.norm().max(1.0), "{dn} {col}");
            }
        }
    }
    println!("distance estimate: worst relative error {worst_rel:.2e}");
    // On a sphere the estimate is the exact distance.
    let sphere = Ellipsoid {
        centre: Vector3::new(0.01, -0.02, 0.03),
        radii: Vector3::repeat(0.05),
    };
    for p in [Vector3::new(0.1, 0.0, 0.0), Vector3::new(0.02, 0.0, 0.02)] {
        let exact = (p - sphere.centre).norm() - 0.05;
        assert!((sphere.probe(&p).unwrap().distance - exact).abs() < 1e-16);
    }
}

/// Samples cover the strand from where the root's tube clears the scalp to the tip, closely
/// enough that the dip between them stays a tenth of the radius (module documentation).
#[test]
fn samples_reach_the_tip_and_bound_the_dip_between_them() {
    let hair = HairType::GA1;
    let params = ContactParams::for_hair(hair);
    let head = Ellipsoid::head();
    let spec = hairhandle::head::GuideSpec {
        count: 12,
        length: (0.05, 0.15),
        segments: 10,
        hair,
        style: hairhandle::head::Style::Curly {
            radius: 0.01,
            pitch: 0.02,
        },
        tilt: 1.0,
    };
    for model in hairhandle::head::grow(&head, &Default::default(), &spec).unwrap() {
        let c = ScalpContact::new(params, head, &model).unwrap();
        let s = c.samples();
        assert_eq!(*s.last().unwrap(), model.length());
        assert!(c.dip_bound() <= 0.1 * params.strand_radius * (1.0 + 1e-12));
        // Where the first sample sits, the root's tangent line holds the tube clear.
        let (p, _) = centreline(&model, &model.rest, s[0]);
        let gap = head.probe(&p).unwrap().distance - params.strand_radius;
        assert!(gap > 0.0, "first sample at {} m: gap {gap:.3e} m", s[0]);
        // Spacing: the sagitta bound on the rest shape (curvature of the helix and the head).
        let h = s[1] - s[0];
        let kappa = head.max_curvature()
            + 0.01 / (0.01f64.powi(2) + (0.02 / (2.0 * std::f64::consts::PI)).powi(2));
        assert!(h * h * kappa / 8.0 <= 0.1 * params.strand_radius * (1.0 + 1e-9));
    }
}

/// A horizontal cantilever under gravity with its tip propped on a small sphere whose top
/// touches the undeflected tube. Beam theory: the tip carries `R = 3 w L / 8 - 3 EI p / L^3`
/// for a tip sunk by the penetration `p`, and the penalty law carries `R` at `e(p) = R`; both
/// together fix `R` and `p`.
#[test]
fn a_strand_propped_on_a_sphere_carries_the_beam_theory_reaction() {
    let hair = HairType::GA1;
    let (length, sphere_radius) = (0.01, 0.002);
    let params = ContactParams::for_hair(hair);
    let r = params.strand_radius;
    let mut errors = vec![];
    for n in [8, 16, 32] {
        let mut model = StrandModel::uniform(hair, length, n);
        // n0 = x, n1 = y, n2 = z: bends in the x-z plane under gravity -z.
        model.root_frame = Matrix3::identity();
        let sphere = Ellipsoid {
            centre: Vector3::new(length, 0.0, -r - sphere_radius),
            radii: Vector3::repeat(sphere_radius),
        };
        let mut load = ScalpContact::new(params, sphere, &model).unwrap();
        let mut dynamics = generated(&model);
        let w = model.rho_a * 9.81;
        let ei = model.ei;
        // Residual max-norm (N m) far below the reaction's moment (~3e-7 N x 1 cm).
        let tol = 1e-16;
        let q = equilibrium_under_load(&mut *dynamics, &mut load, 0.0, &vec![0.0; 2 * n], tol)
            .expect("equilibrium");
        let contacts = load.evaluate(&at_rest(&q), &mut *dynamics).to_vec();
        assert_eq!(contacts.len(), 1, "only the tip touches: {contacts:?}");
        let c = contacts[0];
        assert_eq!(c.s, model.length(), "{contacts:?}");
        // The closed form: bisection on e(p) = 3 w L / 8 - 3 EI p / L^3.
        let reaction = |p: f64| 3.0 * w * length / 8.0 - 3.0 * ei * p / length.powi(3);
        let (mut lo, mut hi) = (0.0, r);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if params.normal.force(mid, 0.0).total < reaction(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let p = 0.5 * (lo + hi);
        let (expected, free) = (reaction(p), 3.0 * w * length / 8.0);
        let e = c.normal_force / expected - 1.0;
        println!(
            "N={n}: tip reaction {:.6e} N, beam theory {expected:.6e} N (rigid prop {free:.6e}), \
             error {e:.3e}; penetration {:.4e} m, expected {p:.4e} m; normal {:?}",
            c.normal_force, -c.gap, c.normal
        );
        // The normal is vertical at the sphere's top: the tip moves along x by the beam's
        // shortening, (slope)^2 L ~ 1e-9 m, so n tilts by ~5e-7.
        assert!((c.normal - Vector3::z()).norm() < 1e-5);
        assert!(c.friction.norm() == 0.0, "at rest: no friction");
        errors.push(e.abs());
        // The penetration is the law's at the load it carries: e(-gap) = normal force.
        let p_law = params.normal.force(-c.gap, 0.0).total;
        assert!((p_law - c.normal_force).abs() < 1e-12 * c.normal_force);
        // And it is the beam theory penetration, to the reaction's error over the prop's
        // stiffness (beam 3 EI / L^3 = 1.6e-2 N/m, penalty 223 N/m: p moves 1e-4 as much).
        assert!(
            (-c.gap - p).abs() < 1e-3 * p + e.abs() * p,
            "{} {p}",
            -c.gap
        );
    }
    println!("errors {errors:?}");
    // Measured 1.31e-3, 2.88e-4, 5.83e-5 at N = 8, 16, 32 (the discretisation, orders 2.2 and
    // 2.3); asserted 6e-4 at N = 32 and orders above 1.8.
    assert!(errors[2] < 6e-4, "{errors:?}");
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    assert!(orders.iter().all(|&p| p > 1.8), "{orders:?}");
}

/// An oblique, bent strand sunk into the default head near its tip, moving: several samples
/// touch, some in the penalty's onset, all sliding.
fn sunk_strand(n: usize) -> (StrandModel, Vec<f64>, ContactParams, Ellipsoid) {
    let hair = HairType::H1;
    let params = ContactParams::for_hair(hair);
    let head = Ellipsoid::head();
    // The 3-DOF model, so that the strand's points also move sideways (sliding on the scalp).
    let mut model = StrandModel::uniform(hair, 0.06, n);
    let e = hair.row().ellipticity;
    model = model
        .clone()
        .with_bending(hairhandle::model::Bending::elliptic(model.ei, e));
    let n0 = Vector3::new(1.0, 0.3, -0.15).normalize();
    let n1 = n0.cross(&Vector3::z()).normalize();
    model.root_frame = Matrix3::from_columns(&[n0, n1, n0.cross(&n1)]);
    let dofs = model.dofs();
    let q: Vec<f64> = (0..dofs)
        .map(|i| {
            if i % 3 == 0 {
                0.8
            } else {
                -2.0 + 0.3 * i as f64
            }
        })
        .collect();
    // Put the root where the deepest point of the centreline sinks 30 um into the tube.
    model.root = Vector3::new(-0.03, -0.01, 0.12);
    let lowest = polyline(&model, &q, 40)
        .iter()
        .map(|p| head.probe(p).unwrap().distance)
        .fold(f64::INFINITY, f64::min);
    model.root.z -= lowest - (params.strand_radius - 3e-5);
    let y = q
        .iter()
        .copied()
        .chain((0..dofs).map(|i| 20.0 * (1.0 + i as f64).sin()))
        .collect();
    (model, y, params, head)
}

#[test]
fn jacobian_block_matches_finite_differences() {
    let (model, y, params, head) = sunk_strand(8);
    for kind in [SolverKind::Generated, SolverKind::Handwritten] {
        let mut dynamics = solver_for_needs(&model, kind, false).unwrap();
        let mut load = ScalpContact::new(params, head, &model).unwrap();
        load.evaluate(&y, &mut *dynamics);
        let contacts = load.contacts().to_vec();
        assert!(contacts.len() >= 3, "{contacts:?}");
        println!(
            "slips {:?} m/s",
            contacts.iter().map(|c| c.slip.norm()).collect::<Vec<_>>()
        );
        assert!(contacts
            .iter()
            .all(|c| c.normal_force > 0.0 && c.slip.norm() > 1e-4));
        let (by_q, by_v) = common::load_jacobian_vs_differences(&mut load, &mut *dynamics, 0.0, &y);
        println!(
            "{kind}: {} contacts, relative error of the block in q {by_q:.2e}, in v {by_v:.2e}",
            contacts.len()
        );
        // Measured: v 3.6e-11 (generated), 4.1e-11 (hand-written): the quotients' own error;
        // q 5.2e-4: the terms left out (J's change with q, with the force and the damping
        // times |v|). Asserted 1e-6 and 5e-3.
        assert!(by_v < 1e-6, "{by_v}");
        assert!(by_q < 5e-3, "{by_q}");
    }
}

/// A 12 cm strand rooted at the back of the head, flung at it (its tip at 0.5 m/s towards the
/// scalp) and left to settle under gravity for 0.6 s: at the end no point of its tube is inside
/// the head by more than the stated bound, checked on 40 points per segment.
#[test]
fn a_strand_thrown_at_the_head_ends_outside_it() {
    let hair = HairType::GA1;
    let params = ContactParams::for_hair(hair);
    let head = Ellipsoid::head();
    let n = 8;
    let mut model = StrandModel::uniform(hair, 0.12, n);
    // Root on the scalp at the back of the head, leaving tilted 85 degrees from the normal
    // (nearly along the scalp), down the head.
    let spec = hairhandle::head::GuideSpec {
        count: 1,
        length: (0.12, 0.12),
        segments: n,
        hair,
        style: hairhandle::head::Style::Straight,
        tilt: 85f64.to_radians(),
    };
    // The one guide of a cap down to 40 degrees sits at 37 degrees from the crown at the back.
    let cap = hairhandle::head::Region {
        crown_angle: 0.7,
        hairline_angle: 0.7,
        face_half_width: 0.0,
    };
    let grown = hairhandle::head::grow(&head, &cap, &spec).unwrap();
    model.root = grown[0].root;
    model.root_frame = grown[0].root_frame;
    // Internal friction near critical for the slow modes, so it settles within the run.
    model.gamma = 1e-10;
    let load = ScalpContact::new(params, head, &model).unwrap();
    let q0 = vec![0.0; model.dofs()];
    // Bend rates that swing the tip towards the scalp.
    let (tip, _) = centreline(&model, &q0, model.length());
    let inward = -head.probe(&tip).unwrap().normal;
    let jt = point_jacobian(&model, &q0, model.length());
    // Each bend rate in the direction that moves the tip inwards, scaled to 0.4 m/s there.
    let mut v0: Vec<f64> = (0..model.dofs())
        .map(|col| {
            if col % 2 == 1 {
                (jt.column(col).transpose() * inward)[0]
            } else {
                0.0
            }
        })
        .collect();
    let towards =
        |v: &[f64]| ((&jt * nalgebra::DVector::from_column_slice(v)).transpose() * inward)[0];
    let scale = 0.5 / towards(&v0);
    v0.iter_mut().for_each(|x| *x *= scale);
    let tip_speed = towards(&v0);
    println!("tip thrown at {tip_speed:.3} m/s towards the head");
    assert!((tip_speed - 0.5).abs() < 1e-9);
    let settings = Settings {
        steps_per_advance: 200_000,
        ..Settings::with_tolerances(Tolerances {
            rtol: 1e-6,
            atol: 1e-8,
            analytic_jacobian: true,
        })
    };
    let mut ida = Integrator::start(generated(&model), load, 0.0, &q0, &v0, &settings).unwrap();
    let mut deepest_sample: f64 = 0.0;
    let mut touched = false;
    let mut t = 0.0;
    for _ in 0..60 {
        t += 0.01;
        ida.advance_to(t).unwrap();
        let (_, y, dynamics, load) = ida.at_output();
        let contacts = load.evaluate(&y, dynamics);
        if std::env::var_os("SCALP_DEBUG").is_some() {
            let m = dynamics.model().clone();
            let g = polyline(&m, &y[..m.dofs()], 10)
                .iter()
                .skip(1)
                .map(|p| head.probe(p).unwrap().distance)
                .fold(f64::INFINITY, f64::min);
            let tip = centreline(&m, &y[..m.dofs()], m.length()).0;
            println!("t {t:.2}: closest centreline point {g:.3e} m off the scalp, {} contacts, tip {tip:?} at {:.3e} m", contacts.len(), head.probe(&tip).unwrap().distance);
        }
        touched |= !contacts.is_empty();
        for c in contacts {
            deepest_sample = deepest_sample.max(-c.gap);
        }
    }
    let (q, v) = ida.state();
    let (q, speed) = (q.to_vec(), v.iter().fold(0.0f64, |m, x| m.max(x.abs())));
    let samples = ScalpContact::new(params, head, &model).unwrap();
    let first = samples.samples()[0];
    let points = polyline(&model, &q, 40);
    let along = |i: usize| model.length() * i as f64 / (40 * n) as f64;
    let deepest = points
        .iter()
        .enumerate()
        .filter(|&(i, _)| along(i) >= first)
        .map(|(_, p)| params.strand_radius - head.probe(p).unwrap().distance)
        .fold(f64::NEG_INFINITY, f64::max);
    let steps = ida.counters().unwrap().steps;
    println!(
        "after 0.6 s ({steps} steps): deepest tube penetration {deepest:.3e} m = {:.3} r on the \
         dense polyline, {deepest_sample:.3e} m at the samples over the run, largest rate {speed:.2e}",
        deepest / params.strand_radius
    );
    assert!(touched, "the strand reached the head");
    // Measured 1.2e-7 m (0.003 r) on the dense polyline, 3.3e-8 m at the samples over the
    // run. Asserted: the dip bound between samples (0.1 r) plus 0.1 um for the samples' own
    // penetration (nm at rest, tens of nm at the impact).
    assert!(
        deepest < 0.1 * params.strand_radius + 1e-7,
        "{deepest:.3e} m"
    );
}

/// The default head's ellipsoid and its icosphere mesh (3 subdivisions).
fn head_surfaces() -> [Scalp; 2] {
    let head = Ellipsoid::head();
    [
        Scalp::from(head),
        Scalp::from(Arc::new(ScalpMesh::icosphere(&head, 3))),
    ]
}

/// `count` straight GA1 guides of 10 segments, 5 to 15 cm, on the default head.
fn straight_guides(count: usize) -> Vec<StrandModel> {
    let spec = hairhandle::head::GuideSpec {
        count,
        length: (0.05, 0.15),
        segments: 10,
        hair: HairType::GA1,
        style: hairhandle::head::Style::Straight,
        tilt: 1.0,
    };
    hairhandle::head::grow(&Ellipsoid::head(), &Default::default(), &spec).unwrap()
}

/// A deterministic sequence in [-1, 1) (a 64-bit LCG) from `seed`.
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The contact skips the samples of a segment that `Scalp::clear_of_curve` declares clear of
/// the scalp; that must never drop a point within the margin. Reference: the scalp's own
/// distance on 400 points of each segment of guides bent at random (on the default ellipsoid
/// and on its icosphere mesh), so that some segments dive into the head and some hang away.
#[test]
fn the_segment_cull_never_skips_a_point_near_the_scalp() {
    let surfaces = head_surfaces();
    let models = straight_guides(40);
    // Bends of +-60 1/m on every coordinate.
    let mut next = uniform(7);
    for scalp in &surfaces {
        let (mut clear, mut total) = (0, 0);
        for model in &models {
            let q: Vec<f64> = model.rest.iter().map(|k| k + 60.0 * next()).collect();
            let mut start = 0.0;
            for (k, &l) in model.lengths.iter().enumerate() {
                let (a, _) = centreline(model, &q, start);
                let (b, _) = centreline(model, &q, start + l);
                for margin in [1e-5, 1e-4, 1e-3] {
                    total += 1;
                    let (ca, cb) = (scalp.clearance(&a), scalp.clearance(&b));
                    if !Scalp::clear_of_curve(ca, cb, l, margin) {
                        continue;
                    }
                    clear += 1;
                    let nearest = (0..=400)
                        .map(|i| centreline(model, &q, start + l * i as f64 / 400.0).0)
                        .filter_map(|p| scalp.distance(&p))
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        nearest >= margin,
                        "segment {k} declared clear by {margin} m comes within {nearest:.3e} m"
                    );
                }
                start += l;
            }
        }
        // Not vacuous: the cull fires, and not everywhere. Measured 1,000 and 994 of 1,200.
        assert!(
            clear > total / 4 && clear < total,
            "{clear} of {total} clear"
        );
        println!("segment cull: {clear} of {total} (segment, margin) pairs clear");
    }
}

/// `Scalp::distance` is the probe's distance bit for bit (the contact's candidates are chosen
/// by the one and evaluated by the other).
#[test]
fn the_distance_alone_is_the_probes() {
    let head = Ellipsoid::head();
    let surfaces = [
        Scalp::from(head),
        Scalp::from(Arc::new(ScalpMesh::icosphere(&head, 2))),
    ];
    for scalp in &surfaces {
        for i in 0..500 {
            let t = i as f64;
            let p = Vector3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 1.3).sin()) * 0.15;
            let probe = scalp.probe(&p).map(|p| p.distance.to_bits());
            assert_eq!(scalp.distance(&p).map(f64::to_bits), probe, "at {p:?}");
        }
    }
}

/// The contact with its segment cull finds exactly the touching samples a brute-force scan
/// finds: every sample's point by the hand-written kinematics (`centreline`), probed, touching
/// where the tube overlaps the scalp. On guides bent at random (+-150 1/m on every coordinate,
/// segments arching by millimetres) so that parts dive into the head,
/// on the ellipsoid and on its icosphere mesh. Samples within 1e-12 m of touching are left out
/// of the comparison (the contact decides with the solver's own kinematics, equal to rounding).
#[test]
fn the_culled_contact_finds_what_a_scan_of_every_sample_finds() {
    let surfaces = head_surfaces();
    let params = ContactParams::for_hair(HairType::GA1);
    let models = straight_guides(20);
    let mut next = uniform(11);
    for scalp in &surfaces {
        let (mut touching, mut clear) = (0, 0);
        for model in &models {
            let mut contact = ScalpContact::new(params, scalp.clone(), model).unwrap();
            let mut dynamics = generated(model);
            let q: Vec<f64> = model.rest.iter().map(|k| k + 150.0 * next()).collect();
            let found: Vec<f64> = contact
                .evaluate(&at_rest(&q), &mut *dynamics)
                .iter()
                .map(|c| c.s)
                .collect();
            for &s in contact.samples() {
                let (p, _) = centreline(model, &q, s);
                let gap = scalp.distance(&p).unwrap() - params.strand_radius;
                if gap.abs() < 1e-12 {
                    continue;
                }
                let hit = found.contains(&s);
                assert_eq!(
                    hit,
                    gap < 0.0,
                    "sample at {s} m: gap {gap:.3e} m, found {hit}"
                );
                if hit {
                    touching += 1;
                } else {
                    clear += 1;
                }
            }
        }
        // Not vacuous: both kinds occur (measured 231 and 258 touching, 1,293 and 1,254 clear), and
        // a bound that kept only a fifth of the length term drops touching samples here.
        assert!(
            touching > 0 && clear > 0,
            "{touching} touching, {clear} clear"
        );
        println!("contact against the scan: {touching} touching, {clear} clear samples agree");
    }
}

/// `motion_bounds` bounds how far every centreline point moves between two shapes. Reference:
/// the hand-written kinematics at 50 points per segment, for guides bent at random (+-60 1/m)
/// and moved by +-0.01 to +-10 1/m on every coordinate. The bound's slack is printed.
#[test]
fn motion_bounds_hold_on_the_centreline() {
    let models = straight_guides(20);
    let mut next = uniform(5);
    let mut tightest = 0.0f64;
    for model in &models {
        for size in [0.01, 0.1, 1.0, 10.0] {
            let a: Vec<f64> = model.rest.iter().map(|k| k + 60.0 * next()).collect();
            let b: Vec<f64> = a.iter().map(|k| k + size * next()).collect();
            let factors = motion_bounds(model, &a, &b);
            let mut start = 0.0;
            for (k, &l) in model.lengths.iter().enumerate() {
                for i in 0..=50 {
                    let s = start + l * i as f64 / 50.0;
                    let moved = (centreline(model, &b, s).0 - centreline(model, &a, s).0).norm();
                    let bound = s * factors[k];
                    // 1e-15 m: rounding of two centrelines 15 cm long.
                    assert!(
                        moved <= bound + 1e-15,
                        "s = {s}: moved {moved:.3e} m > {bound:.3e} m"
                    );
                    if s > 0.0 {
                        tightest = tightest.max(moved / bound);
                    }
                }
                start += l;
            }
        }
    }
    // Not vacuous: some point moves by a sizeable part of its bound (measured 0.44), so a bound
    // less than half as large fails here.
    assert!(tightest > 0.1, "largest motion / bound {tightest:.3}");
    println!("motion bounds: largest motion / bound {tightest:.3}");
}

/// A contact reused along a moving strand (its samples' clearances kept at a reference shape
/// and skipped while they provably clear the scalp) finds at every shape exactly the contacts a
/// fresh contact finds. Guides bent at random so that parts dive into the head (as above), then
/// moved in 3,000 small steps (+-20 1/m in all) so that the reference is reused over several
/// steps and recomputed (measured: 31,135 of 36,012 searches reuse it), on the ellipsoid and
/// on its icosphere mesh. It fails when the cull ignores the motion since the reference
/// (checked by hand); a bound too small by less than 2x goes unnoticed here, since these paths
/// move points by far less than their bound, and is caught by
/// `motion_bounds_hold_on_the_centreline` (motion up to 0.44 of the bound).
#[test]
fn a_contact_reused_along_a_moving_strand_finds_what_a_fresh_one_finds() {
    let surfaces = head_surfaces();
    let params = ContactParams::for_hair(HairType::GA1);
    let models = straight_guides(6);
    let mut next = uniform(13);
    let steps = 3000;
    for scalp in &surfaces {
        let mut touching = 0;
        for model in &models {
            let mut reused = ScalpContact::new(params, scalp.clone(), model).unwrap();
            let mut dynamics = generated(model);
            let start: Vec<f64> = model.rest.iter().map(|k| k + 150.0 * next()).collect();
            let towards: Vec<f64> = start.iter().map(|k| k + 20.0 * next()).collect();
            for step in 0..=steps {
                let t = step as f64 / steps as f64;
                let q: Vec<f64> = start
                    .iter()
                    .zip(&towards)
                    .map(|(a, b)| a + (b - a) * t)
                    .collect();
                let y = at_rest(&q);
                let found: Vec<u64> = reused
                    .evaluate(&y, &mut *dynamics)
                    .iter()
                    .map(|c| c.s.to_bits())
                    .collect();
                let mut fresh = ScalpContact::new(params, scalp.clone(), model).unwrap();
                let expected: Vec<u64> = fresh
                    .evaluate(&y, &mut *dynamics)
                    .iter()
                    .map(|c| c.s.to_bits())
                    .collect();
                assert_eq!(found, expected, "step {step}");
                touching += found.len();
            }
        }
        assert!(touching > 0, "no sample touches along the paths");
        println!("reused contact: {touching} touching samples along the paths agree");
    }
}
