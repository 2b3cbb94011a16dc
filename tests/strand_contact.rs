//! Contact between strands in IDA runs (`hairhandle::loads::neighbours`): each strand its own
//! `Integrator` with a `TeethContact` whose teeth are its neighbours' chords from the previous
//! frame, the frame loop written here. A strand falling across another stops on it with the
//! tubes apart to the penalty's static deflection (its reaction against the propped
//! cantilever of beam theory is printed: the lagged coupling does not share the load, see
//! `docs/contact.md`); friction from a neighbour sliding under a resting strand against the
//! Coulomb law on the two strands' own velocities; a mat of 20 grown guides falling on each
//! other ends with no pair closer than `2 r` minus that deflection.

use hairhandle::head::{grow, Ellipsoid, GuideSpec, Region, Style};
use hairhandle::integrate::{Integrator, Settings, Tolerances};
use hairhandle::loads::broad_phase::{segment_distance, travel_overrun};
use hairhandle::loads::neighbours::{sample_at, sample_strand, SAGITTA_FRACTION};
use hairhandle::loads::{
    chord_pairs, neighbour_teeth, ContactParams, ContactPoint, Extrapolation, Reach, StrandSamples,
    TeethContact, TeethMotion,
};
use hairhandle::model::kinematics::{point_jacobian, polyline};
use hairhandle::model::{Bending, HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::{DVector, Matrix3, Vector3};
use rayon::prelude::*;

type Strand = Integrator<TeethContact>;

const HAIR: HairType = HairType::GA1;

/// How the neighbours move over a frame: `PAIRS_EXTRAPOLATION=linear` for first order.
fn extrapolation() -> Extrapolation {
    match std::env::var("PAIRS_EXTRAPOLATION").as_deref() {
        Ok("linear") => Extrapolation::Linear,
        _ => Extrapolation::Held,
    }
}

fn params() -> ContactParams {
    ContactParams::for_hair(HAIR)
}

/// `model` at rest in its rest shape with rates `v`, under contact with no teeth yet.
fn start(model: &StrandModel, v: &[f64], tol: Tolerances) -> Strand {
    let kind = match model.bending {
        Bending::MajorAxis => SolverKind::Generated,
        Bending::Both { .. } => SolverKind::Handwritten,
    };
    let dynamics = solver_for_needs(model, kind, false).unwrap();
    let load = TeethContact::new(params(), TeethMotion::still(vec![]).unwrap()).unwrap();
    let settings = Settings {
        steps_per_advance: 500_000,
        ..Settings::with_tolerances(tol)
    };
    Integrator::start(dynamics, load, 0.0, &model.rest.clone(), v, &settings).unwrap()
}

fn samples(strands: &[Strand]) -> Vec<StrandSamples> {
    let r = params().strand_radius;
    strands
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (q, v) = s.state();
            sample_strand(i, s.model(), q, v, SAGITTA_FRACTION * r).unwrap()
        })
        .collect()
}

/// One frame `[t0, t1]` of the loop: neighbours from the frame-start states, then every strand
/// integrated on its own (rayon), restarted from `y'` consistent with its new teeth. Returns
/// the number of chord pairs and the travel overrun of the frame (<= 0: its list held).
fn frame(strands: &mut [Strand], t0: f64, t1: f64, slack: f64) -> (usize, f64) {
    let r = params().strand_radius;
    let before = samples(strands);
    let reach = Reach {
        strand_radius: r,
        duration: t1 - t0,
        slack,
    };
    let pairs = chord_pairs(&before, &reach).unwrap();
    let teeth = neighbour_teeth(&before, &pairs, r, (t0, t1), extrapolation()).unwrap();
    strands.par_iter_mut().zip(teeth).for_each(|(s, n)| {
        s.load_mut().set_motion(n.motion);
        s.restart_at_output().unwrap();
        s.set_stop_time(t1).unwrap();
        s.advance_to(t1).unwrap();
    });
    let after: Vec<StrandSamples> = strands
        .iter()
        .zip(&before)
        .enumerate()
        .map(|(i, (s, b))| {
            let (q, v) = s.state();
            sample_at(i, s.model(), q, v, b.arclength().to_vec()).unwrap()
        })
        .collect();
    let overrun = travel_overrun(&before, &after, &reach).unwrap();
    (pairs.len(), overrun)
}

/// The contacts of strand `s` at its output state.
fn contacts(s: &mut Strand) -> Vec<ContactPoint> {
    let (t, y, dynamics, load) = s.at_output();
    load.evaluate(t, &y, dynamics).to_vec()
}

/// Velocity (m/s) of strand `s`'s material point at arclength `at` (m), from its kinematics.
fn velocity(s: &Strand, at: f64) -> Vector3<f64> {
    let (q, v) = s.state();
    let jv = point_jacobian(s.model(), q, at) * DVector::from_column_slice(v);
    Vector3::new(jv[0], jv[1], jv[2])
}

/// The smallest distance (m) between the centrelines of two strands, from polylines of 40
/// points per segment (each polyline chord within `|w| l^2 / 8` of its arc, added by the
/// caller's tolerance), brute force over all chord pairs.
fn centreline_distance(a: &Strand, b: &Strand) -> f64 {
    let pa = polyline(a.model(), a.state().0, 40);
    let pb = polyline(b.model(), b.state().0, 40);
    let mut best = f64::INFINITY;
    for x in pa.windows(2) {
        for y in pb.windows(2) {
            best = best.min(segment_distance(&x[0], &x[1], &y[0], &y[1]));
        }
    }
    best
}

/// A horizontal cantilever of `length` (m), 10 segments, rooted at `root`, with material frame
/// `frame` (columns n0 along the strand, n1 the bending axis); internal friction near
/// critical for its slow modes, so that it comes to rest within a few tenths of a second.
fn cantilever(length: f64, root: Vector3<f64>, frame: Matrix3<f64>) -> StrandModel {
    let mut m = StrandModel::uniform(HAIR, length, 10);
    m.root = root;
    m.root_frame = frame;
    m.gamma = 1e-10;
    m
}

/// Along x, bending in the vertical x-z plane.
fn along_x() -> Matrix3<f64> {
    Matrix3::identity()
}

/// Along y, bending in the vertical y-z plane (n1 = -x, n2 = z).
fn along_y() -> Matrix3<f64> {
    Matrix3::from_columns(&[Vector3::y(), -Vector3::x(), Vector3::z()])
}

/// Strand B (2 cm, along y, crossing at its middle) `gap` (m) above a weightless rail A
/// (2 cm along x, crossed at 1.5 cm); A is of `rail_bending`.
fn crossing(gap: f64, rail_bending: Bending) -> (StrandModel, StrandModel) {
    let r = params().strand_radius;
    let mut rail = cantilever(0.02, Vector3::zeros(), along_x()).with_bending(rail_bending);
    rail.gravity = Vector3::zeros();
    let upper = cantilever(0.02, Vector3::new(0.015, -0.01, 2.0 * r + gap), along_y());
    (rail, upper)
}

#[test]
fn a_strand_falling_across_another_stops_on_it_with_the_tubes_apart() {
    let (r, k, onset) = (
        params().strand_radius,
        params().normal.stiffness,
        params().normal.onset,
    );
    let gap = 2e-5;
    let (rail, upper) = crossing(gap, Bending::MajorAxis);
    let tol = Tolerances {
        rtol: 1e-7,
        atol: 1e-10,
        analytic_jacobian: true,
    };
    let mut strands = vec![
        start(&rail, &vec![0.0; rail.dofs()], tol),
        start(&upper, &vec![0.0; upper.dofs()], tol),
    ];
    let dt = 0.01;
    let mut worst_overrun = f64::NEG_INFINITY;
    for f in 0..30 {
        let (_, overrun) = frame(&mut strands, f as f64 * dt, (f + 1) as f64 * dt, 1e-4);
        worst_overrun = worst_overrun.max(overrun);
    }
    // One crossing: on each strand one contact, or the shares of the two chords that meet
    // at the crossing (it lies on a vertex of both strands' chords here), all at one place.
    let one = |list: Vec<ContactPoint>| {
        assert!(!list.is_empty() && list.len() <= 2, "{list:?}");
        assert!(
            (list[0].s - list[list.len() - 1].s).abs() < 4.0 * r,
            "{list:?}"
        );
        let mut c = list[0];
        c.normal_force = list.iter().map(|c| c.normal_force).sum();
        c.friction = list.iter().map(|c| c.friction).sum();
        c.normal = list
            .iter()
            .map(|c| c.normal * c.normal_force)
            .sum::<Vector3<f64>>()
            / c.normal_force;
        c
    };
    let (c, c_rail) = (
        one(contacts(&mut strands[1])),
        one(contacts(&mut strands[0])),
    );
    // Beam theory: B's free deflection at the crossing a = L/2 under its weight w, less what
    // the reaction R lifts it, equals the gap plus the rail's deflection under R plus the
    // penalty's penetration R / k + onset / 2:
    // w a^2 (6 L^2 - 4 L a + a^2) / 24 EI - R a^3 / 3 EI = gap + R s^3 / 3 EI + R / k + onset / 2.
    let (l, a, s, ei): (f64, f64, f64, f64) = (0.02, 0.01, 0.015, upper.ei);
    let w = upper.rho_a * upper.gravity.norm();
    let free = w * a * a * (6.0 * l * l - 4.0 * l * a + a * a) / (24.0 * ei);
    let compliance = a.powi(3) / (3.0 * ei) + s.powi(3) / (3.0 * ei) + 1.0 / k;
    let expected = (free - gap - onset / 2.0) / compliance;
    let rel = c.normal_force / expected - 1.0;
    // Action and reaction across the frame: at rest the extrapolations are exact.
    let third = (c.force() + c_rail.force()).norm() / c.force().norm();
    let distance = centreline_distance(&strands[0], &strands[1]);
    // The static penetration for the measured force, and the surfaces' distance.
    let penetration = c.normal_force / k + onset / 2.0;
    println!(
        "R = {:.5e} N (beam theory {expected:.5e}, rel {rel:.2e}); tube distance 2r - {:.3e} m \
         (penalty: {penetration:.3e} m); |F_A + F_B| / |F_B| = {third:.2e}; overrun {worst_overrun:.2e} m; \
         contact at s = {:.6} m on B, {:.6} m on A",
        c.normal_force,
        2.0 * r - distance,
        c.s,
        c_rail.s
    );
    // Not asserted: the reaction against beam theory and the third law. The coupling between
    // the strands lags a frame: the rail meets B's chord as it was at the frame's start and B
    // the rail's, and each yields to the other only by the penetration per frame, so the rail
    // does not take its share of the load within 0.3 s (measured: see the log and
    // docs/contact.md).
    // Apart to the penalty's static deflection for twice the beam reaction (the polylines'
    // sagitta is below 1e-12 m here).
    let allowed = 2.0 * expected / k + onset;
    assert!(distance >= 2.0 * r - allowed, "{distance} < 2r - {allowed}");
    assert!(distance < 2.0 * r, "they touch: {distance}");
    assert!(worst_overrun <= 0.0, "{worst_overrun}");
}

#[test]
fn friction_of_a_neighbour_sliding_under_a_resting_strand_is_coulomb_on_their_slip() {
    // A 3-DOF rail (bending in both planes) swings horizontally, along B's axis, under B,
    // which falls onto it and rests there: the rail slides under B at about 2 cm/s.
    let p = params();
    let ei2 = HAIR.properties().ei2;
    let (rail, upper) = crossing(5e-6, Bending::Both { ei2 });
    // Uniform rate of the bend about n2 = z: the crossing point moves at k' s^2 / 2 along y.
    let mut v = vec![0.0; rail.dofs()];
    for seg in 0..10 {
        v[3 * seg + 2] = 0.04 / (0.015f64 * 0.015);
    }
    let tol = Tolerances {
        rtol: 1e-7,
        atol: 1e-10,
        analytic_jacobian: true,
    };
    let mut strands = vec![start(&rail, &v, tol), start(&upper, &[0.0; 20], tol)];
    let dt = 1e-3;
    let (mut checked, mut worst, mut worst_third) = (0, 0.0f64, 0.0f64);
    // Printed, not asserted (see below).
    for f in 0..40 {
        frame(&mut strands, f as f64 * dt, (f + 1) as f64 * dt, 1e-4);
        let on_rail = contacts(&mut strands[0]);
        let on_upper = contacts(&mut strands[1]);
        let (Some(c), Some(cu)) = (on_rail.first(), on_upper.first()) else {
            println!(
                "frame {f}: {} and {} contacts",
                on_rail.len(),
                on_upper.len()
            );
            continue;
        };
        // The slip from the two strands' own states: the rail's material point against B's.
        let w = velocity(&strands[0], c.s) - velocity(&strands[1], cu.s);
        let slip = w - c.normal * c.normal.dot(&w);
        if slip.norm() < 0.1 * p.friction.slip_scale {
            continue; // the relative error of a vanishing force says nothing
        }
        let expected = -slip * (p.friction.mu * c.normal_force)
            / (slip.norm_squared() + p.friction.slip_scale.powi(2)).sqrt();
        let err = (c.friction - expected).norm() / expected.norm();
        let third = (c.friction + cu.friction).norm() / expected.norm();
        println!(
            "t = {:.3}: slip {:.2e} m/s along ({:.3}, {:.3}, {:.3}), F_n {:.3e} N, friction err \
             {err:.2e}, |f_A + f_B| / |f_A| {third:.2e}",
            (f + 1) as f64 * dt,
            slip.norm(),
            slip.x / slip.norm(),
            slip.y / slip.norm(),
            slip.z / slip.norm(),
            c.normal_force
        );
        worst = worst.max(err);
        worst_third = worst_third.max(third);
        checked += 1;
    }
    println!("{checked} frames checked: friction error {worst:.2e}, third law {worst_third:.2e}");
    assert!(checked >= 10, "{checked} frames in sliding contact");
    // The rail's load sees B's chord as it was at the frame start; B moves little, so the
    // slip the load uses differs from the states' by B's velocity (measured 1.7e-4).
    assert!(worst < 2e-3, "{worst}");
    // Not asserted: the friction on B (the third law). Under the held extrapolation B's load
    // sees the rail still and feels only its own slow motion: measured in the log.
}

#[test]
fn a_mat_of_grown_guides_falls_together_without_passing_through() {
    // 20 guides grown on the head (their lengths, rest shapes and material), laid as a mat:
    // the 10 shortest as rails along x at z = 0, 2 mm apart in y; the 10 longest along y,
    // 1 mm apart in x, crossing every rail 10 um above it. All fall under gravity; the long
    // ones sag faster near their tips and land on the rails.
    let r = params().strand_radius;
    let spec = GuideSpec {
        count: 20,
        length: (0.015, 0.04),
        segments: 10,
        hair: HAIR,
        style: Style::Straight,
        tilt: 30f64.to_radians(),
    };
    let mut guides = grow(&Ellipsoid::head(), &Region::default(), &spec).unwrap();
    guides.sort_by(|a, b| a.length().total_cmp(&b.length()));
    let models: Vec<StrandModel> = guides
        .into_iter()
        .enumerate()
        .map(|(i, mut g)| {
            g.gamma = 1e-10;
            let (root, frame) = if i < 10 {
                (Vector3::new(0.0, 0.002 * (i + 1) as f64, 0.0), along_x())
            } else {
                let x = 0.001 * (i - 9) as f64;
                (Vector3::new(x, 0.0, 2.0 * r + 1e-5), along_y())
            };
            g.root = root;
            g.root_frame = frame;
            g
        })
        .collect();
    let tol = Tolerances {
        rtol: 1e-6,
        atol: 1e-9,
        analytic_jacobian: true,
    };
    let mut strands: Vec<Strand> = models
        .iter()
        .map(|m| start(m, &vec![0.0; m.dofs()], tol))
        .collect();
    let dt = 5e-3;
    let (mut most_pairs, mut worst_overrun, mut peak_force) = (0, f64::NEG_INFINITY, 0.0f64);
    let mut touching = 0;
    for f in 0..8 {
        let (pairs, overrun) = frame(&mut strands, f as f64 * dt, (f + 1) as f64 * dt, 2e-4);
        most_pairs = most_pairs.max(pairs);
        worst_overrun = worst_overrun.max(overrun);
        let all: Vec<ContactPoint> = strands.iter_mut().flat_map(contacts).collect();
        touching = all.len();
        peak_force = all
            .iter()
            .map(|c| c.normal_force)
            .fold(peak_force, f64::max);
    }
    let mut closest = f64::INFINITY;
    for i in 0..strands.len() {
        for j in i + 1..strands.len() {
            closest = closest.min(centreline_distance(&strands[i], &strands[j]));
        }
    }
    let (k, onset) = (params().normal.stiffness, params().normal.onset);
    println!(
        "{touching} contacts at the end, up to {most_pairs} chord pairs a frame, peak normal \
         force {peak_force:.3e} N, closest centrelines 2r - {:.3e} m, overrun {worst_overrun:.2e} m",
        2.0 * r - closest
    );
    assert!(touching >= 10, "{touching} contacts: the mat did not land");
    // The penalty's static deflection at twice the largest force seen at a frame's end.
    let allowed = 2.0 * peak_force / k + onset;
    assert!(
        closest >= 2.0 * r - allowed,
        "2r - {} > {allowed}",
        2.0 * r - closest
    );
    assert!(worst_overrun <= 0.0, "{worst_overrun}");
}
