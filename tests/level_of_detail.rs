//! Level of detail in the simulation loop (issue 13): strands far from the brush sleep at
//! rest and wake before it reaches them; what that costs against simulating everything.
//!
//! Reference: the same loop with every strand simulated in every frame (`LodConfig::everything`),
//! an independent run of the same equations. The strands start at their static equilibrium, so
//! a strand that is never woken must match the full run's to the full run's own drift at rest.

use hairhandle::haptics::{Brush, Capsule};
use hairhandle::interaction::DynamicsFactory;
use hairhandle::interaction::{
    triple_buffer, ContactCommand, ControlState, ForceLaw, LodConfig, SimConfig, SimLoop,
    ToolState, WispConfig,
};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for, SolverKind};
use nalgebra::{Point3, UnitQuaternion, Vector3};

const FRAME: f64 = 2e-3;
const STRANDS: usize = 12;

/// One tooth along y (15 mm long, radius 0.75 mm) at the tool point.
fn tooth() -> Brush {
    Brush {
        handle: Capsule {
            a: Point3::new(0.0, 0.0, 1.0),
            b: Point3::new(0.0, 0.0, 1.1),
            radius: 0.001,
        },
        teeth: vec![Capsule {
            a: Point3::new(0.0, -0.0075, 0.0),
            b: Point3::new(0.0, 0.0075, 0.0),
            radius: 0.00075,
        }],
    }
}

/// Twelve straight 10 cm strands hanging at rest from roots 1 cm apart along x (the first at
/// x = -5.5 cm), under the contact law.
fn sim(everything: bool, damped: bool) -> SimLoop {
    sim_of(STRANDS, everything, damped)
}

fn sim_of(strands: usize, everything: bool, damped: bool) -> SimLoop {
    let config = SimConfig {
        wisp: WispConfig {
            strands,
            spacing: 0.01,
            rest_bend: 0.0,
            ..WispConfig::default()
        },
        law: ForceLaw::Contact,
        brush: tooth(),
        brush_orientation: UnitQuaternion::identity(),
        lod: LodConfig {
            everything,
            ..LodConfig::default()
        },
        ..SimConfig::default()
    };
    let (_tx, rx) = triple_buffer(ContactCommand::initial(config.hair));
    // Damped: internal friction near critical (1e-9 N m^2 s), so a combed strand settles
    // within a few hundred ms and can fall asleep again while the full run goes on.
    let factory: DynamicsFactory = Box::new(move |m: &StrandModel| {
        let mut m = m.clone();
        if damped {
            m.gamma = 1e-9;
        }
        solver_for(&m, SolverKind::Generated)
    });
    SimLoop::with_factory(config, factory, rx, Vec::new(), 0.0).expect("simulation")
}

/// The tooth at mid-length, from x = -9 cm at 0.1 m/s to -4.6 cm (pushing the first strand,
/// which hangs at -5.5 cm, by about 1 cm, against the second one at -4.5 cm), then held there.
/// At the start it lies 3.5 cm from the first strand: beyond the wake margin, so nothing is
/// awake and every strand it touches has woken on the way.
fn path(t: f64) -> Vector3<f64> {
    let back = 0.5 * (t - 0.5).clamp(0.0, 0.3);
    Vector3::new(-0.09 + 0.1 * t.min(0.44) - back, 0.0, -0.05)
}

fn command(seq: u64) -> ContactCommand {
    let t = seq as f64 * FRAME;
    ContactCommand {
        seq,
        time: t,
        tool: ToolState {
            position: Point3::from(path(t)),
            velocity: (path(t) - path(t - FRAME)) / FRAME,
        },
        contact: None,
        controls: ControlState::new(HairType::GA1),
    }
}

struct Run {
    /// Felt force (N) per frame, zero when apart.
    forces: Vec<Vector3<f64>>,
    /// Whether each strand was ever awake.
    ever_awake: Vec<bool>,
    /// Most strands awake in one frame.
    peak_awake: usize,
    /// Strands awake at the end.
    final_awake: usize,
    /// Every strand's samples at the end (m).
    shapes: Vec<Vec<Point3<f64>>>,
}

fn run(everything: bool, damped: bool, frames: u64) -> Run {
    let mut sim = sim(everything, damped);
    let mut forces = Vec::new();
    let mut ever_awake = vec![false; STRANDS];
    let mut peak_awake = 0;
    for k in 1..=frames {
        let t = k as f64 * FRAME;
        sim.step_with(&command(k), &mut || t);
        forces.push(sim.frame().reaction.map_or(Vector3::zeros(), |r| r.force));
        for (i, e) in ever_awake.iter_mut().enumerate() {
            *e |= sim.is_awake(i);
        }
        peak_awake = peak_awake.max(sim.frame().awake);
        assert_eq!(sim.frame().failures, 0, "a strand failed at frame {k}");
    }
    let shapes = sim
        .frame()
        .strands
        .iter()
        .map(|s| s.points.clone())
        .collect();
    Run {
        forces,
        ever_awake,
        peak_awake,
        final_awake: sim.frame().awake,
        shapes,
    }
}

/// Largest differences between two runs: felt force over every frame (N), and centreline
/// samples of every strand at the end (m); and the full run's peak force (N).
fn differences(full: &Run, lod: &Run) -> (f64, f64, f64) {
    let peak = full.forces.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let force = full
        .forces
        .iter()
        .zip(&lod.forces)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    let shape = full
        .shapes
        .iter()
        .zip(&lod.shapes)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(p, q)| (p - q).norm()))
        .fold(0.0, f64::max);
    println!(
        "peak force {peak:.3e} N, largest force difference {force:.3e} N, \
         largest centreline difference {shape:.3e} m; ever awake {:?}, peak {}, at the end {}",
        lod.ever_awake, lod.peak_awake, lod.final_awake
    );
    (peak, force, shape)
}

/// 3 s: the stroke (0.44 s), held for 60 ms, pulled back 15 cm over 0.3 s, then left alone.
const FRAMES: u64 = 1500;

#[test]
fn far_strands_sleep_and_strands_at_rest_match_simulating_everything() {
    let full = run(true, false, FRAMES);
    let lod = run(false, false, FRAMES);
    let (peak, force, shape) = differences(&full, &lod);
    assert!(full.ever_awake.iter().all(|&a| a));
    assert!(peak > 1e-3, "the stroke combs: {peak} N");
    // The tooth gets to x = -4.6 cm; the combed strands swing up to about 2.5 cm past it, and
    // wake whatever lies within the 2 cm margin of their pieces (measured: strands 0 to 5).
    // Strands 8 to 11 (x >= 2.5 cm) lie beyond and must never wake.
    assert!(
        lod.ever_awake[..2].iter().all(|&a| a),
        "the touched strands woke"
    );
    assert!(lod.ever_awake[8..].iter().all(|&a| !a), "far strands slept");
    // A strand at rest at its equilibrium stays where it is under IDA to ~1e-15 rad/m (below
    // the 1e-12 at which a shape is resampled), and a woken strand starts from the same state
    // as the full run's, so where the brush touches only strands that woke at rest the two
    // runs agree to rounding. Measured: 0 N and 0 m (bit-identical); bounds far below what a
    // hand or an eye resolves, and far above rounding.
    assert!(force <= 1e-9 * peak, "force difference {force} N");
    assert!(shape <= 1e-9, "centreline difference {shape} m");
}

#[test]
fn combed_strands_fall_asleep_again_and_cost_a_bounded_error() {
    // Damped strands settle after the stroke; with the tool gone they sleep once calm
    // (< 1 mm/s for 0.3 s), while the full run integrates their last creep.
    let full = run(true, true, FRAMES);
    let lod = run(false, true, FRAMES);
    let (peak, force, shape) = differences(&full, &lod);
    assert!(peak > 1e-3, "the stroke combs: {peak} N");
    assert_eq!(lod.final_awake, 0, "every strand sleeps again");
    // While the brush touches them the strands are awake in both runs: forces agree.
    assert!(force <= 1e-9 * peak, "force difference {force} N");
    // A strand sleeps at a speed below 1 mm/s and its creep decays with its slowest mode's
    // time; the error is what it would still have crept. Measured 1.0e-5 m (10 um, a seventh of
    // a fibre's diameter, 1e-4 L); bound 20x that.
    assert!(shape <= 2e-4, "centreline difference {shape} m");
}

/// `SimCounters::critical_steps` (the costliest strand's IDA steps per frame, summed) against the
/// total: equal with one strand; with the 12 strands of this wisp all simulated, every frame's
/// share between the largest strand's and the sum (the mean strand's times 12), and strictly
/// below the total over the stroke (several strands work while the tooth pushes).
#[test]
fn critical_steps_lie_between_one_strand_and_all() {
    let mut one = sim_of(1, true, false);
    let mut all = sim(true, false);
    let (mut last_one, mut last_all) = ((0, 0), (0, 0));
    for k in 1..=300 {
        let t = k as f64 * FRAME;
        one.step_with(&command(k), &mut || t);
        all.step_with(&command(k), &mut || t);
        let c = one.frame().counters;
        assert_eq!(c.critical_steps, c.ida_steps, "one strand, frame {k}");
        let c = all.frame().counters;
        let (steps, critical) = (c.ida_steps - last_all.0, c.critical_steps - last_all.1);
        assert!(critical <= steps, "frame {k}: {critical} > {steps}");
        assert!(
            critical * STRANDS as u64 >= steps,
            "frame {k}: {critical} x {STRANDS} < {steps}"
        );
        last_all = (c.ida_steps, c.critical_steps);
        last_one = (one.frame().counters.ida_steps, 0);
    }
    let c = all.frame().counters;
    println!(
        "critical steps {} of {} (one strand alone: {})",
        c.critical_steps, c.ida_steps, last_one.0
    );
    assert!(c.critical_steps < c.ida_steps);
}
