//! The stick / comb / detach state machine (sec. 3.3) and the brush geometry.
//!
//! Scene: strand A hangs straight from the root (0, 0, 0) to the tip (0, -0.1, 0) in 10 vertices
//! 1 cm apart. The default comb has 9 teeth 4 mm apart along x, pointing -z from the tool point
//! over 15 mm; with the tool at (0, y, 7.5 mm) the middle tooth (index 4) crosses strand A at
//! (0, y, 0). Arclengths are sums of ten 1 cm steps, exact to ~1e-17; positions are compared
//! with 1e-12 m, far below any geometric feature (0.75 mm tooth radius).

use approx::assert_relative_eq;
use hairhandle::haptics::{
    closest_points_segments, Brush, ContactConfig, ContactEvent, ContactState, ContactTracker,
    Strand,
};
use hairhandle::haptics::{DetachReason, HapticCoefficients};
use nalgebra::{Isometry3, Point3, Vector3};

const TOL: f64 = 1e-12;
const Z: f64 = 0.0075;

fn strand_a() -> Vec<Point3<f64>> {
    (0..=10)
        .map(|i| Point3::new(0.0, -0.01 * i as f64, 0.0))
        .collect()
}

fn at(x: f64, y: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, Z)
}

fn tracker() -> ContactTracker {
    ContactTracker::new(Brush::default(), ContactConfig::default())
}

#[test]
fn attaches_on_first_collision() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    assert_eq!(tr.update(0.0, &at(0.05, -0.02), &strands, false), None);
    assert_eq!(*tr.state(), ContactState::Free);

    let ev = tr.update(0.001, &at(0.0, -0.02), &strands, false);
    let Some(ContactEvent::Attached(c)) = ev else {
        panic!("expected attach, got {ev:?}")
    };
    assert_eq!(c.strand, 0);
    assert_eq!(c.tooth, 4, "the middle tooth is over the strand");
    assert_relative_eq!(c.s, 0.02, epsilon = TOL);
    assert_relative_eq!(c.length, 0.1, epsilon = TOL);
    assert_relative_eq!(c.point, Point3::new(0.0, -0.02, 0.0), epsilon = TOL);
    assert_relative_eq!(c.tangent, Vector3::new(0.0, -1.0, 0.0), epsilon = TOL);
    assert_relative_eq!(c.tool_point, Point3::new(0.0, -0.02, 0.0), epsilon = TOL);
    assert_eq!(c.strand_velocity, None, "strand gave no velocities");
    assert_eq!(tr.contact(), Some(&c));
}

#[test]
fn slides_along_and_sticks_to_its_strand() {
    let a = strand_a();
    // Strand B crosses A's path at y = -0.04 along x; a free brush there would touch it.
    let b: Vec<_> = (0..=4)
        .map(|i| Point3::new(-0.02 + 0.01 * i as f64, -0.04, 0.0))
        .collect();
    let strands = [Strand::from_points(&a), Strand::from_points(&b)];
    let mut tr = tracker();
    assert!(matches!(
        tr.update(0.0, &at(0.0, -0.01), &strands, false),
        Some(ContactEvent::Attached(_))
    ));

    let mut last_s = tr.contact().unwrap().s;
    for k in 1..=50 {
        let y = -0.01 - 0.001 * k as f64;
        // Drift sideways by up to 3 mm (out of collision range): the tool still sticks.
        let x = 0.003 * (k as f64 * 0.3).sin();
        let ev = tr.update(0.001 * k as f64, &at(x, y), &strands, false);
        assert_eq!(ev, None, "step {k}");
        let c = tr.contact().expect("still attached");
        assert_eq!(c.strand, 0, "never jumps to strand B");
        assert_relative_eq!(c.s, -y, epsilon = TOL);
        assert!(c.s > last_s, "monotone while combing towards the tip");
        last_s = c.s;
    }
}

/// Combing against the hair: the contact slides back towards the root by at most
/// `max_backtrack` (2 mm) per update and the tool is freed when it arrives at the root (past
/// it the tool is over the scalp, where the strand cannot move). A contact made at the root
/// itself holds.
#[test]
fn detaches_when_it_slides_back_to_the_root() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.01), &strands, false);
    assert_relative_eq!(tr.contact().unwrap().s, 0.01, epsilon = TOL);
    // Towards the root and 1 mm past it, 1 mm per update.
    let mut released = None;
    for k in 1..=11 {
        let y = -0.01 + 0.001 * k as f64;
        match tr.update(0.001 * k as f64, &at(0.0, y), &strands, false) {
            None => assert_relative_eq!(tr.contact().unwrap().s, -y, epsilon = TOL),
            Some(ContactEvent::Detached { last, reason }) => {
                released = Some((k, last, reason));
                break;
            }
            other => panic!("update {k}: {other:?}"),
        }
    }
    let (k, last, reason) = released.expect("freed at the root");
    assert_eq!(reason, DetachReason::Root);
    assert_eq!(k, 10, "freed on arriving at s = 0 (y = 0)");
    assert_relative_eq!(last.s, 0.0, epsilon = TOL);

    // Attached at the root itself: it holds there, and combs on towards the tip.
    let mut tr = tracker();
    assert!(matches!(
        tr.update(0.0, &at(0.0, 0.0), &strands, false),
        Some(ContactEvent::Attached(c)) if c.s.abs() < TOL
    ));
    assert_eq!(tr.update(0.001, &at(0.0, 0.0), &strands, false), None);
    assert_eq!(tr.update(0.002, &at(0.0, -0.005), &strands, false), None);
    assert_relative_eq!(tr.contact().unwrap().s, 0.005, epsilon = TOL);
}

#[test]
fn detaches_at_the_tip_then_rearms_after_leaving() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.09), &strands, false);
    assert!(tr.contact().is_some());
    assert_eq!(tr.update(0.001, &at(0.0, -0.095), &strands, false), None);
    // Past the tip: the projection lands on s = L.
    let ev = tr.update(0.002, &at(0.0, -0.101), &strands, false);
    let Some(ContactEvent::Detached { last, reason }) = ev else {
        panic!("expected detach, got {ev:?}")
    };
    assert_eq!(reason, DetachReason::Tip);
    assert_relative_eq!(last.s, 0.1, epsilon = TOL);

    // Still touching the tip and past the cooldown: no re-attach until it leaves contact.
    assert_eq!(tr.update(0.5, &at(0.0, -0.1), &strands, false), None);
    assert!(matches!(
        tr.state(),
        ContactState::Released {
            reason: DetachReason::Tip,
            ..
        }
    ));
    assert_eq!(
        tr.update(0.6, &at(0.05, -0.1), &strands, false),
        Some(ContactEvent::Rearmed)
    );
    assert!(matches!(
        tr.update(0.7, &at(0.0, -0.05), &strands, false),
        Some(ContactEvent::Attached(_))
    ));
}

#[test]
fn detaches_on_request_and_waits_for_clearance() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.03), &strands, false);
    let ev = tr.update(0.001, &at(0.0, -0.031), &strands, true);
    assert!(
        matches!(
            ev,
            Some(ContactEvent::Detached {
                reason: DetachReason::Requested,
                ..
            })
        ),
        "{ev:?}"
    );
    // Button released but tool still in the hair: stays released.
    assert_eq!(tr.update(1.0, &at(0.0, -0.032), &strands, false), None);
    assert!(tr.contact().is_none());

    // The method form of the request.
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.03), &strands, false);
    tr.request_detach();
    assert!(matches!(
        tr.update(0.001, &at(0.0, -0.031), &strands, false),
        Some(ContactEvent::Detached {
            reason: DetachReason::Requested,
            ..
        })
    ));
}

#[test]
fn holding_detach_prevents_attaching() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    assert_eq!(tr.update(0.0, &at(0.0, -0.03), &strands, true), None);
    assert_eq!(*tr.state(), ContactState::Free);
}

#[test]
fn cooldown_without_clearance() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let config = ContactConfig {
        require_clearance: false,
        cooldown: 0.1,
        ..ContactConfig::default()
    };
    let mut tr = ContactTracker::new(Brush::default(), config);
    tr.update(0.0, &at(0.0, -0.03), &strands, false);
    tr.update(1.0, &at(0.0, -0.03), &strands, true);
    assert_eq!(
        tr.update(1.05, &at(0.0, -0.03), &strands, false),
        None,
        "cooling down"
    );
    assert_eq!(
        tr.update(1.1, &at(0.0, -0.03), &strands, false),
        Some(ContactEvent::Rearmed)
    );
    assert!(matches!(
        tr.update(1.101, &at(0.0, -0.03), &strands, false),
        Some(ContactEvent::Attached(_))
    ));
}

#[test]
fn backtracking_is_bounded() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.05), &strands, false);
    // Jump 1 cm back towards the root: the contact follows at most max_backtrack (2 mm).
    tr.update(0.001, &at(0.0, -0.04), &strands, false);
    assert_relative_eq!(tr.contact().unwrap().s, 0.048, epsilon = TOL);
}

#[test]
fn separation_and_invalid_input_release() {
    let a = strand_a();
    let strands = [Strand::from_points(&a)];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.05), &strands, false);
    let ev = tr.update(0.001, &at(0.2, -0.05), &strands, false);
    assert!(
        matches!(
            ev,
            Some(ContactEvent::Detached {
                reason: DetachReason::Separated,
                ..
            })
        ),
        "{ev:?}"
    );

    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.05), &strands, false);
    let ev = tr.update(0.001, &at(f64::NAN, -0.05), &strands, false);
    assert!(
        matches!(
            ev,
            Some(ContactEvent::Detached {
                reason: DetachReason::InvalidInput,
                ..
            })
        ),
        "{ev:?}"
    );

    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.05), &strands, false);
    let ev = tr.update(0.001, &at(0.0, -0.05), &[], false);
    assert!(
        matches!(
            ev,
            Some(ContactEvent::Detached {
                reason: DetachReason::InvalidInput,
                ..
            })
        ),
        "{ev:?}"
    );
}

#[test]
fn contact_reports_interpolated_tangent_and_strand_velocity() {
    let a = strand_a();
    // Tangents tilt from -y towards +x between vertices 2 and 3.
    let mut tangents = vec![Vector3::new(0.0, -1.0, 0.0); a.len()];
    tangents[3] = Vector3::new(1.0, -1.0, 0.0);
    let velocities: Vec<_> = (0..a.len())
        .map(|i| Vector3::new(0.01 * i as f64, 0.0, 0.0))
        .collect();
    let strands = [Strand {
        points: &a,
        tangents: Some(&tangents),
        velocities: Some(&velocities),
    }];
    let mut tr = tracker();
    tr.update(0.0, &at(0.0, -0.025), &strands, false);
    let c = tr.contact().unwrap();
    // Halfway: (0,-1,0)/2 + (1,-1,0)/2 = (0.5,-1,0), normalised.
    assert_relative_eq!(
        c.tangent,
        Vector3::new(0.5, -1.0, 0.0).normalize(),
        epsilon = TOL
    );
    assert_relative_eq!(
        c.strand_velocity.unwrap(),
        Vector3::new(0.025, 0.0, 0.0),
        epsilon = TOL
    );
    assert_relative_eq!(
        c.relative_velocity(&Vector3::new(0.1, 0.0, 0.0)),
        Vector3::new(0.075, 0.0, 0.0),
        epsilon = TOL
    );
    // The contact feeds the force law directly.
    let f = hairhandle::haptics::haptic_force(
        &HapticCoefficients {
            beta: 1.0,
            friction: 0.0,
        },
        &c.relative_velocity(&Vector3::new(0.1, 0.0, 0.0)),
        &c.tangent,
    );
    assert!(f.on_strand().iter().all(|x| x.is_finite()));
}

#[test]
fn segment_closest_points() {
    let p = |x, y, z| Point3::new(x, y, z);
    // Crossing segments: closest at both midpoints.
    let (u, w) = closest_points_segments(
        &p(-1.0, 0.0, 0.0),
        &p(1.0, 0.0, 0.0),
        &p(0.0, -1.0, 1.0),
        &p(0.0, 1.0, 1.0),
    );
    assert_relative_eq!(u, 0.5, epsilon = TOL);
    assert_relative_eq!(w, 0.5, epsilon = TOL);
    // Parallel, overlapping: any pair at distance 1 is fine.
    let (u, w) = closest_points_segments(
        &p(0.0, 0.0, 0.0),
        &p(1.0, 0.0, 0.0),
        &p(0.5, 1.0, 0.0),
        &p(2.0, 1.0, 0.0),
    );
    let d = (p(u, 0.0, 0.0) - p(0.5 + 1.5 * w, 1.0, 0.0)).norm();
    assert_relative_eq!(d, 1.0, epsilon = TOL);
    // Point vs segment, beyond the end: clamps.
    let (u, w) = closest_points_segments(
        &p(3.0, 0.0, 0.0),
        &p(3.0, 0.0, 0.0),
        &p(0.0, 0.0, 0.0),
        &p(1.0, 0.0, 0.0),
    );
    assert_eq!((u, w), (0.0, 1.0));
}

#[test]
fn comb_layout() {
    let b = Brush::default();
    assert_eq!(b.teeth.len(), 9);
    assert_relative_eq!(b.teeth[0].a, Point3::new(-0.016, 0.0, 0.0), epsilon = TOL);
    assert_relative_eq!(b.teeth[8].b, Point3::new(0.016, 0.0, -0.015), epsilon = TOL);
    let moved: Vec<_> = b.teeth_at(&Isometry3::translation(1.0, 2.0, 3.0)).collect();
    assert_relative_eq!(moved[4].a, Point3::new(1.0, 2.0, 3.0), epsilon = TOL);
}
