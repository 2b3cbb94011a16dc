//! A triangle-mesh scalp (`hairhandle::head::ScalpMesh`) against independent references: the
//! signed distance of an icosphere against the sphere's exact distance and the chordal bound,
//! the hierarchy's closest point against a scan of every triangle, the gradient and the normal's
//! derivative against finite differences, the contact's Jacobian block against finite
//! differences, guides grown on the mesh, and an IDA run of a strand thrown at a mesh head
//! checked on a dense polyline against the mesh's own distance.

mod common;

use hairhandle::dynamics::StrandDynamics;
use hairhandle::head::{
    grow_on_mesh, icosphere_chord_depth, mesh_roots, Ellipsoid, Feature, GuideSpec, Region, Scalp,
    ScalpMesh, Style,
};
use hairhandle::integrate::{Integrator, Settings, Tolerances};
use hairhandle::loads::{ContactParams, ScalpContact};
use hairhandle::model::kinematics::{centreline, point_jacobian, polyline};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

fn generated(model: &StrandModel) -> Box<dyn StrandDynamics> {
    solver_for_needs(model, SolverKind::Generated, false).expect("a compiled kernel set")
}

/// A deterministic sequence of points in [-1, 1]^3 (a 64-bit LCG).
fn points(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..n)
        .map(|_| Vector3::new(next(), next(), next()))
        .collect()
}

fn sphere(radius: f64) -> Ellipsoid {
    Ellipsoid {
        centre: Vector3::new(0.01, -0.02, 0.03),
        radii: Vector3::repeat(radius),
    }
}

/// The icosphere lies between the sphere and the sphere shrunk by its chordal depth, so its
/// signed distance exceeds the sphere's by 0 to that depth, everywhere; the hierarchy finds the
/// same closest point as a scan of every triangle.
#[test]
fn icosphere_distance_lies_within_the_chordal_bound_of_the_sphere() {
    let r = 0.1;
    let ball = sphere(r);
    for k in [2, 3, 4] {
        let mesh = ScalpMesh::icosphere(&ball, k);
        let depth = icosphere_chord_depth(k) * r;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut worst_scan: f64 = 0.0;
        for u in points(4000, k as u64) {
            // From the centre out to 1.7 r: inside, through the shell, outside.
            let p = ball.centre + u * r;
            let exact = (p - ball.centre).norm() - r;
            let probe = mesh.probe(&p).unwrap();
            let excess = probe.distance - exact;
            lo = lo.min(excess);
            hi = hi.max(excess);
            let scan = (0..mesh.triangles().len())
                .map(|t| mesh.closest_on(t, &p).distance2)
                .fold(f64::INFINITY, f64::min);
            worst_scan = worst_scan.max((scan - mesh.closest(&p).distance2).abs());
        }
        println!(
            "{} triangles: d_mesh - d_sphere in [{lo:.3e}, {hi:.3e}] m, chordal depth {depth:.3e} m; hierarchy against scan {worst_scan:.1e} m^2",
            mesh.triangles().len()
        );
        // Nested sets: exact bounds, up to rounding of |p| (1e-17 m at 0.1 m).
        assert!(lo > -1e-15, "{lo}");
        assert!(hi < depth + 1e-15, "{hi} > {depth}");
        // The bound is reached to within a few percent: the faces' centres lie that deep.
        assert!(hi > 0.5 * depth, "{hi} < {depth} / 2");
        // The same triangle or one at the same distance: equal to rounding.
        assert!(worst_scan == 0.0, "{worst_scan}");
        // The discrete curvature estimates the sphere's 1/r (measured within 4 %).
        let kappa = mesh.max_curvature() * r;
        println!("  largest discrete curvature {kappa:.4} / r");
        assert!((0.9..1.3).contains(&kappa), "{kappa}");
    }
}

/// The gradient is the central difference of the distance, the normal derivative that of the
/// normal, on points near the surface where the closest feature does not change across the
/// stencil; each feature kind (face, edge, vertex) is met.
#[test]
fn gradient_and_normal_derivative_match_finite_differences() {
    let head = Ellipsoid::head();
    let mesh = ScalpMesh::icosphere(&head, 3);
    let h = 1e-7;
    let mut kinds = [0usize; 3];
    let (mut worst_g, mut worst_n): (f64, f64) = (0.0, 0.0);
    // Points off the surface along the ellipsoid's normal: at random places (mostly over faces,
    // inside and outside), over vertices and over edges' midpoints (outside: on a convex mesh
    // only there do edges and vertices own a region).
    let random = points(3000, 7);
    let depth = |u: &Vector3<f64>| 0.05e-3 + 1.95e-3 * (u.z * 0.5 + 0.5);
    let mut probes: Vec<Vector3<f64>> = random
        .iter()
        .enumerate()
        .map(|(i, u)| {
            let on = head.point(
                (u.x * 0.5 + 0.5) * std::f64::consts::PI,
                u.y * std::f64::consts::PI,
            );
            let side = if i % 2 == 0 { 1.0 } else { -1.0 };
            on + head.normal(&on) * depth(u) * side
        })
        .collect();
    for (k, t) in mesh.triangles().iter().take(300).enumerate() {
        let (a, b) = (mesh.vertices()[t[0]], mesh.vertices()[t[1]]);
        let mid = (a + b) / 2.0;
        probes.push(a + head.normal(&a) * depth(&random[k]));
        probes.push(mid + head.normal(&mid) * depth(&random[k + 300]));
    }
    for p in probes {
        let feature = mesh.closest(&p).feature;
        let same = (0..3).all(|j| {
            let e = Vector3::ith(j, h);
            let at = |q: Vector3<f64>| {
                let c = mesh.closest(&q);
                (c.feature, c.triangle)
            };
            let here = mesh.closest(&p);
            at(p + e) == (here.feature, here.triangle) && at(p - e) == (here.feature, here.triangle)
        });
        if !same {
            continue;
        }
        kinds[match feature {
            Feature::Face => 0,
            Feature::Edge(_) => 1,
            Feature::Vertex(_) => 2,
        }] += 1;
        let probe = mesh.probe(&p).unwrap();
        let mut fd_g = Vector3::zeros();
        let mut fd_n = Matrix3::zeros();
        for j in 0..3 {
            let e = Vector3::ith(j, h);
            let (a, b) = (mesh.probe(&(p + e)).unwrap(), mesh.probe(&(p - e)).unwrap());
            fd_g[j] = (a.distance - b.distance) / (2.0 * h);
            fd_n.set_column(j, &((a.normal - b.normal) / (2.0 * h)));
        }
        worst_g = worst_g.max((fd_g - probe.gradient).norm());
        // Relative to |dn/dx| = 1/|d| on edges and vertices (0 on faces: absolute there).
        let scale = probe.normal_derivative.norm().max(1.0);
        worst_n = worst_n.max((fd_n - probe.normal_derivative).norm() / scale);
        assert!((probe.normal.norm() - 1.0).abs() < 1e-12);
    }
    println!("faces, edges, vertices checked: {kinds:?}; worst gradient error {worst_g:.2e}, normal derivative {worst_n:.2e} relative");
    assert!(kinds.iter().all(|&k| k >= 20), "{kinds:?}");
    // Central differences: truncation up to (h/d)^2 = 4e-6 over edges and vertices (d >= 0.05
    // mm), rounding eps |x| / h ~ 1e-10 / 1e-7. Measured 7.3e-7 and 1.7e-6 (2.1e-8 and 1.9e-7
    // on the random points alone, mostly over faces); asserted 2e-5 and 5e-5.
    assert!(worst_g < 2e-5, "{worst_g}");
    assert!(worst_n < 5e-5, "{worst_n}");
}

/// Inside points are negative and outside points positive on a non-convex mesh too: an
/// icosphere of the default head with a dent pushed into it, against the parity of crossings
/// of a ray (an independent inside test).
#[test]
fn the_sign_matches_ray_parity_on_a_dented_mesh() {
    let base = ScalpMesh::icosphere(&Ellipsoid::head(), 3);
    // Push the vertices near the top 3 cm inwards: a concave dent.
    let top = Vector3::new(0.0, 0.0, 0.115);
    let vertices: Vec<Vector3<f64>> = base
        .vertices()
        .iter()
        .map(|v| {
            let d = (v - top).norm();
            if d < 0.05 {
                v - Vector3::z() * 0.03 * (1.0 - d / 0.05).powi(2)
            } else {
                *v
            }
        })
        .collect();
    let mesh = ScalpMesh::new("dented", vertices, base.triangles().to_vec()).unwrap();
    // Moller-Trumbore crossings of the ray from p along a fixed, generic direction.
    let dir = Vector3::new(0.123, 0.456, 0.789).normalize();
    let inside = |p: &Vector3<f64>| {
        let crossings = mesh
            .triangles()
            .iter()
            .filter(|&&[a, b, c]| {
                let (a, b, c) = (mesh.vertices()[a], mesh.vertices()[b], mesh.vertices()[c]);
                let (e1, e2) = (b - a, c - a);
                let pv = dir.cross(&e2);
                let det = e1.dot(&pv);
                let s = p - a;
                let u = s.dot(&pv) / det;
                let qv = s.cross(&e1);
                let v = dir.dot(&qv) / det;
                let t = e2.dot(&qv) / det;
                u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0
            })
            .count();
        crossings % 2 == 1
    };
    let mut checked = 0;
    for u in points(3000, 11) {
        let p = Vector3::new(u.x * 0.12, u.y * 0.1, u.z * 0.14);
        let d = mesh.probe(&p).unwrap().distance;
        // Points within 1e-9 m of the surface: a ray's parity there is rounding.
        if d.abs() < 1e-9 {
            continue;
        }
        checked += 1;
        assert_eq!(d < 0.0, inside(&p), "at {p:?}: distance {d:e}");
    }
    assert!(checked > 2900);
    let dent = mesh.probe(&Vector3::new(0.0, 0.0, 0.09)).unwrap();
    // 5 mm above the dent's bottom (0.085 m), inside the original ellipsoid: outside the mesh.
    assert!(dent.distance > 0.0, "{dent:?}");
}

/// Guides grow on the mesh's region: roots on the triangles, as many per triangle as its share
/// of the area gives (to within one), normals of their triangles, the region's area close to
/// the ellipsoid's that the mesh approximates.
#[test]
fn guides_grow_area_weighted_on_the_mesh_region() {
    let e = Ellipsoid::head();
    let mesh = ScalpMesh::icosphere(&e, 4);
    let frame = mesh.frame();
    let region = Region::default();
    let area = region.area_on(&mesh, &frame);
    let smooth = region.area(&e);
    println!(
        "region area on the mesh {area:.5e} m^2, on the ellipsoid {smooth:.5e} m^2 ({:.2e} relative)",
        area / smooth - 1.0
    );
    // The inscribed mesh's area is smaller by about the chordal depth over the radius (1e-3),
    // and the region's jagged border adds half a triangle row either way (~1 %).
    assert!((area / smooth - 1.0).abs() < 0.02);
    let count = 3000;
    let roots = mesh_roots(&mesh, &frame, &region, count).unwrap();
    assert_eq!(roots.len(), count);
    let tris = region.triangles_on(&mesh, &frame);
    let mut per = std::collections::HashMap::new();
    for (p, t) in &roots {
        assert!(tris.contains(t));
        assert!(mesh.probe(p).unwrap().distance.abs() < 1e-15);
        *per.entry(*t).or_insert(0usize) += 1;
    }
    for &t in &tris {
        let share = mesh.area(t) / area * count as f64;
        let got = *per.get(&t).unwrap_or(&0) as f64;
        assert!(
            (got - share).abs() <= 1.0 + 1e-9,
            "triangle {t}: {got} for {share}"
        );
    }
    let spec = GuideSpec {
        count: 50,
        length: (0.1, 0.2),
        segments: 5,
        hair: HairType::H1,
        style: Style::Straight,
        tilt: 0.0,
    };
    let guides = grow_on_mesh(&mesh, &frame, &region, &spec).unwrap();
    let again = grow_on_mesh(&mesh, &frame, &region, &spec).unwrap();
    assert_eq!(guides, again, "deterministic");
    for m in &guides {
        let c = mesh.closest(&m.root);
        // With no tilt, a guide leaves along its triangle's normal.
        let n0 = m.root_frame.column(0).into_owned();
        assert!((n0 - mesh.normal(c.triangle)).norm() < 1e-12);
    }
}

/// An oblique strand sunk near its tip into the mesh of the default head, moving: the contact's
/// Jacobian block against finite differences of its residual (the normal derivative's jump
/// between a face's region and an edge's is the approximation's edge).
#[test]
fn mesh_contact_jacobian_matches_finite_differences() {
    let hair = HairType::H1;
    let params = ContactParams::for_hair(hair);
    let mesh = Arc::new(ScalpMesh::icosphere(&Ellipsoid::head(), 4));
    let scalp = Scalp::Mesh(mesh.clone());
    let n = 8;
    let mut model = StrandModel::uniform(hair, 0.06, n);
    let n0 = Vector3::new(1.0, 0.3, -0.15).normalize();
    let n1 = n0.cross(&Vector3::z()).normalize();
    model.root_frame = Matrix3::from_columns(&[n0, n1, n0.cross(&n1)]);
    let dofs = model.dofs();
    let q: Vec<f64> = (0..dofs)
        .map(|i| {
            if i % 2 == 0 {
                0.8
            } else {
                -2.0 + 0.3 * i as f64
            }
        })
        .collect();
    model.root = Vector3::new(-0.03, -0.01, 0.12);
    let lowest = polyline(&model, &q, 40)
        .iter()
        .map(|p| mesh.probe(p).unwrap().distance)
        .fold(f64::INFINITY, f64::min);
    model.root.z -= lowest - (params.strand_radius - 3e-5);
    let y: Vec<f64> = q
        .iter()
        .copied()
        .chain((0..dofs).map(|i| 20.0 * (1.0 + i as f64).sin()))
        .collect();
    let mut dynamics = generated(&model);
    let mut load = ScalpContact::new(params, scalp, &model).unwrap();
    load.evaluate(&y, &mut *dynamics);
    let contacts = load.contacts().len();
    assert!(contacts >= 2, "{contacts} contacts");
    let (by_q, by_v) = common::load_jacobian_vs_differences(&mut load, &mut *dynamics, 0.0, &y);
    println!("{contacts} contacts: relative error of the block in q {by_q:.2e}, in v {by_v:.2e}");
    // As on the ellipsoid (tests/scalp_contact.rs, 5.2e-4 in q): the terms left out.
    assert!(by_v < 1e-6, "{by_v}");
    assert!(by_q < 5e-3, "{by_q}");
}

/// A 12 cm strand rooted on the mesh of the default head at the back, flung at it and left to
/// settle for 0.6 s: no point of its tube ends inside the mesh by more than the bound of the
/// ellipsoid's test (tests/scalp_contact.rs), on 40 points per segment.
#[test]
fn a_strand_thrown_at_a_mesh_head_ends_outside_it() {
    let hair = HairType::GA1;
    let params = ContactParams::for_hair(hair);
    let mesh = Arc::new(ScalpMesh::icosphere(&Ellipsoid::head(), 4));
    let n = 8;
    let spec = GuideSpec {
        count: 1,
        length: (0.12, 0.12),
        segments: n,
        hair,
        style: Style::Straight,
        tilt: 85f64.to_radians(),
    };
    let cap = Region {
        crown_angle: 0.7,
        hairline_angle: 0.7,
        face_half_width: 0.0,
    };
    let grown = grow_on_mesh(&mesh, &mesh.frame(), &cap, &spec).unwrap();
    let mut model = StrandModel::uniform(hair, 0.12, n);
    model.root = grown[0].root;
    model.root_frame = grown[0].root_frame;
    model.gamma = 1e-10;
    let load = ScalpContact::new(params, Scalp::Mesh(mesh.clone()), &model).unwrap();
    let q0 = vec![0.0; model.dofs()];
    let (tip, _) = centreline(&model, &q0, model.length());
    let inward = -mesh.probe(&tip).unwrap().normal;
    let jt = point_jacobian(&model, &q0, model.length());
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
    let settings = Settings {
        steps_per_advance: 200_000,
        ..Settings::with_tolerances(Tolerances {
            rtol: 1e-6,
            atol: 1e-8,
            analytic_jacobian: true,
        })
    };
    let mut ida = Integrator::start(generated(&model), load, 0.0, &q0, &v0, &settings).unwrap();
    let mut touched = false;
    let mut deepest_sample: f64 = 0.0;
    let mut t = 0.0;
    for _ in 0..60 {
        t += 0.01;
        ida.advance_to(t).unwrap();
        let (_, y, dynamics, load) = ida.at_output();
        let contacts = load.evaluate(&y, dynamics);
        touched |= !contacts.is_empty();
        for c in contacts {
            deepest_sample = deepest_sample.max(-c.gap);
        }
    }
    let (q, v) = ida.state();
    let (q, speed) = (q.to_vec(), v.iter().fold(0.0f64, |m, x| m.max(x.abs())));
    let first = ScalpContact::new(params, Scalp::Mesh(mesh.clone()), &model)
        .unwrap()
        .samples()[0];
    let points = polyline(&model, &q, 40);
    let along = |i: usize| model.length() * i as f64 / (40 * n) as f64;
    let gaps: Vec<f64> = points
        .iter()
        .enumerate()
        .filter(|&(i, _)| along(i) >= first)
        .map(|(_, p)| mesh.probe(p).unwrap().distance - params.strand_radius)
        .collect();
    let deepest = gaps.iter().map(|g| -g).fold(f64::NEG_INFINITY, f64::max);
    let lying = gaps.iter().filter(|&&g| g < params.strand_radius).count();
    let counters = ida.counters().unwrap();
    println!(
        "after 0.6 s ({} steps, {} Jacobians): deepest tube penetration {deepest:.3e} m = {:.3} r on the dense polyline, {deepest_sample:.3e} m at the samples over the run; {lying} of {} points within r of the mesh; largest rate {speed:.2e}",
        counters.steps,
        counters.jacobian_evals,
        deepest / params.strand_radius,
        gaps.len()
    );
    assert!(touched, "the strand reached the head");
    assert!(lying > 0, "the strand lies on the head");
    // The ellipsoid's bound: the dip between samples (0.1 r) plus 0.1 um at the samples.
    assert!(
        deepest < 0.1 * params.strand_radius + 1e-7,
        "{deepest:.3e} m"
    );
}
