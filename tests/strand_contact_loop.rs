//! Contact between strands in the simulation loop (`SimConfig::strand_contact`, issue 13): a
//! tooth pushes one strand of a row sideways into its neighbour. Without contact between
//! strands the tooth gathers both at its surface (their centrelines meet); with it the first
//! strand pushes the second ahead of it, and their tubes stay apart.
//!
//! Reference, independent of the loop's broad phase and narrow phase: the closest distance
//! between the two centrelines, from dense polylines of the kinematics (20 points per segment)
//! and the closed-form distance between line segments (`broad_phase::segment_distance`, the
//! one `tests/strand_contact.rs` measures with).

use hairhandle::haptics::{Brush, Capsule};
use hairhandle::interaction::{
    triple_buffer, ContactCommand, ControlState, DynamicsFactory, ForceLaw, SimConfig, SimLoop,
    ToolState, WispConfig,
};
use hairhandle::loads::broad_phase::segment_distance;
use hairhandle::loads::ContactParams;
use hairhandle::model::kinematics::polyline;
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for, SolverKind};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const TOOTH: f64 = 0.00075;
const FRAME: f64 = 2e-3;
const HAIR: HairType = HairType::GA1;

/// One tooth along y, 15 mm long, at the tool point.
fn brush() -> Brush {
    Brush {
        handle: Capsule {
            a: Point3::new(0.0, 0.0, 1.0),
            b: Point3::new(0.0, 0.0, 1.1),
            radius: 0.001,
        },
        teeth: vec![Capsule {
            a: Point3::new(0.0, -0.0075, 0.0),
            b: Point3::new(0.0, 0.0075, 0.0),
            radius: TOOTH,
        }],
    }
}

/// Two straight 10 cm strands of 10 segments hanging from roots 1 mm apart along x, without
/// gravity and with internal friction near critical (as `tests/contact_loop.rs`), under the
/// contact law, with or without contact between them.
fn sim(strand_contact: bool) -> SimLoop {
    let config = SimConfig {
        wisp: WispConfig {
            strands: 2,
            spacing: 1e-3,
            rest_bend: 0.0,
            ..WispConfig::default()
        },
        hair: HAIR,
        law: ForceLaw::Contact,
        brush: brush(),
        brush_orientation: UnitQuaternion::identity(),
        settle: false,
        strand_contact,
        ..SimConfig::default()
    };
    let factory: DynamicsFactory = Box::new(|m: &StrandModel| {
        let mut m = m.clone();
        m.gravity = Vector3::zeros();
        m.gamma = 1e-9;
        solver_for(&m, SolverKind::Generated)
    });
    let (_tx, rx) = triple_buffer(ContactCommand::initial(HAIR));
    SimLoop::with_factory(config, factory, rx, Vec::new(), 0.0).expect("simulation")
}

fn command(seq: u64, t: f64, x: Vector3<f64>, v: Vector3<f64>) -> ContactCommand {
    ContactCommand {
        seq,
        time: t,
        tool: ToolState {
            position: Point3::from(x),
            velocity: v,
        },
        contact: None,
        controls: ControlState::new(HAIR),
    }
}

/// Closest distance between the two strands' centrelines (m), on 20 points per segment.
fn closest(sim: &SimLoop) -> f64 {
    let line = |i: usize| {
        let model = sim.strand_model(i).unwrap();
        polyline(model, sim.strand_state(i).unwrap().0, 20)
    };
    let (a, b) = (line(0), line(1));
    a.windows(2)
        .flat_map(|p| {
            b.windows(2)
                .map(move |q| segment_distance(&p[0], &p[1], &q[0], &q[1]))
        })
        .fold(f64::INFINITY, f64::min)
}

/// Where the tooth's axis lies at `t` (s): `below` (m) under the roots, starting 0.2 mm
/// (surface to tube) on the -x side of the first strand and moving +x at `speed` (m/s) for `travel` (m),
/// then held. Returns the closest centreline distance at the end, the smallest over the run,
/// and the most chord pairs in a frame.
fn push(strand_contact: bool, below: f64, speed: f64, travel: f64) -> (f64, f64, usize) {
    let mut sim = sim(strand_contact);
    let r = ContactParams::for_hair(HAIR).strand_radius;
    let root = sim.strand_model(0).unwrap().root;
    let start = Vector3::new(root.x - TOOTH - r - 2e-4, root.y, root.z - below);
    let path = |t: f64| start + Vector3::x() * (speed * t).min(travel);
    let moving = travel / speed;
    let frames = ((moving + 0.1) / FRAME).ceil() as u64;
    let (mut smallest, mut pairs) = (f64::INFINITY, 0);
    for k in 1..=frames {
        let t = k as f64 * FRAME;
        let x = path(t);
        let v = (x - path(t - FRAME)) / FRAME;
        let report = sim.step_with(&command(k, t, x, v), &mut || t);
        assert!(!report.failed, "frame {k} failed: {:?}", sim.frame().fault);
        smallest = smallest.min(closest(&sim));
        pairs = pairs.max(sim.frame().strand_pairs);
    }
    let c = sim.frame().counters;
    assert_eq!(c.pair_overruns, 0, "a frame outran its pair list");
    println!(
        "  {} strand frames repeated without neighbours",
        c.pair_fallbacks
    );
    (closest(&sim), smallest, pairs)
}

#[test]
fn a_tooth_pushing_one_strand_into_another_moves_both_without_passing_through() {
    let r = ContactParams::for_hair(HAIR).strand_radius;
    // The tooth travels 2.5 mm at 2 mm/s: 0.2 mm to the first strand, then pushes it 2.3 mm,
    // past the second strand's root line 1 mm away. The speed is bounded by the method: a
    // neighbour is held over a frame, so the second strand moves away from the first's held
    // chord no faster than `p / tau` (`p` the penetration, `tau` = 3 ms the penalty's
    // relaxation time, `penalty.rs`): 2 mm/s needs p = 6 um = 0.13 r.
    let (speed, travel) = (2e-3, 2.5e-3);
    let (free_end, _, free_pairs) = push(false, 0.065, speed, travel);
    println!("r = {r:.3e} m; without contact between strands: closest {free_end:.3e} m at the end");
    // Across the middle of the second strand's straight 1 cm chords (65 mm), and on the vertex
    // two of them share (70 mm), where the pinch is shared between them.
    for below in [0.065, 0.07] {
        let (end, smallest, pairs) = push(true, below, speed, travel);
        println!(
            "tooth {below} m down, with contact between strands: closest {end:.3e} m at the \
             end, {smallest:.3e} m over the run (2r = {:.3e} m), {pairs} chord pairs at most",
            2.0 * r
        );
        check(r, speed, (free_end, free_pairs), (end, smallest, pairs));
    }
}

/// The outcome of a push: without contact between strands `(closest at the end, pairs)`, with
/// it `(closest at the end, smallest over the run, pairs)`.
fn check(
    r: f64,
    speed: f64,
    (free_end, free_pairs): (f64, usize),
    (end, smallest, pairs): (f64, f64, usize),
) {
    // Without it, the tooth gathers both strands at its surface: their centrelines meet
    // (measured 4e-18 m); so this stroke tests something.
    assert_eq!(
        free_pairs, 0,
        "pairs are only looked for with strand contact"
    );
    assert!(
        free_end < 0.5 * r,
        "the strands did not meet without contact: {free_end:.3e} m"
    );
    assert!(pairs > 0);
    // With it, while pushed: the lag of the held neighbour, `speed tau` = 6 um (measured
    // 7.9 um; bound twice the lag).
    let lag = speed * hairhandle::loads::penalty::RELAXATION_TIME;
    assert!(
        smallest > 2.0 * r - 2.0 * lag,
        "the tubes overlapped by {:.3e} m while pushed (lag {lag:.1e} m)",
        2.0 * r - smallest
    );
    // At rest, 0.1 s after the tooth stopped: the penalty's static deflection under the push
    // (measured 0.33 um; bound 0.05 r = 2.2 um).
    assert!(
        end > 2.0 * r - 0.05 * r,
        "the tubes overlapped by {:.3e} m at rest",
        2.0 * r - end
    );
}
