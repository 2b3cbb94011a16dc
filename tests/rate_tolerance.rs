//! What the interactive tolerances cost in accuracy: a strand held by the tool under the
//! paper's law, at the wisp's tolerances (`rtol = atol = 1e-4`, the rates held to
//! `atol / RATE_TIME`), against the same run at `rtol = atol = 1e-9` (a convergence
//! reference: the same equations, IDA's error 1e5 times smaller). Compared: the force the hand
//! feels at every frame's end (N) and the centreline at the end (m).

use hairhandle::interaction::{coefficients, CoupledStrand, StrandShape, ToolSegment, WispConfig};
use hairhandle::model::HairType;
use hairhandle::solver::{solver_for, SolverKind};
use nalgebra::Vector3;

const FRAME: f64 = 2e-3;
const FRAMES: usize = 60;
/// The head's wisp scale (`scenes/head.toml`): the stiffest coupling a strand meets there.
const FIBRES: f64 = 300.0;

/// Drags a wavy 10 cm GA1 strand sideways at 0.1 m/s, held 6 cm from its root (after a 20 ms
/// ramp), and returns the hand's force per frame and the final centreline.
fn drag(rtol: f64, atol: f64) -> (Vec<Vector3<f64>>, Vec<nalgebra::Point3<f64>>) {
    let hair = HairType::GA1;
    let model = WispConfig::default().model(hair, 0);
    let dofs = model.dofs();
    let mut strand = CoupledStrand::new(
        solver_for(&model, SolverKind::Generated).unwrap(),
        0.0,
        &model.rest,
        &vec![0.0; dofs],
        rtol,
        atol,
    )
    .unwrap();
    let law = coefficients(hair).scaled(1.0 / FIBRES);
    let velocity = Vector3::new(0.1, 0.0, 0.0);
    let gain = |t: f64| (t / 0.02).min(1.0);
    let mut forces = Vec::new();
    for k in 0..FRAMES {
        let (t0, t1) = (FRAME * k as f64, FRAME * (k + 1) as f64);
        let tool = ToolSegment {
            t0,
            t1,
            position: [velocity * t0, velocity * t1],
            velocity: [velocity; 2],
            s: [0.06; 2],
            gain: [gain(t0), gain(t1)],
            coefficients: law,
        };
        strand.advance(t1, Some(tool)).unwrap();
        let reaction = strand.reaction(0, FIBRES).unwrap().expect("held");
        forces.push(reaction.force);
    }
    let mut shape = StrandShape::default();
    shape.sample(&model, strand.state().0, 8);
    (forces, shape.points)
}

/// The largest of `values` (0 for none).
fn largest(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, f64::max)
}

#[test]
fn interactive_tolerances_against_a_tight_reference() {
    let (f, line) = drag(1e-4, 1e-4);
    let (f_ref, line_ref) = drag(1e-9, 1e-9);
    let peak = largest(f_ref.iter().map(|f| f.norm()));
    let force_error = largest(f.iter().zip(&f_ref).map(|(a, b)| (a - b).norm()));
    let line_error = largest(line.iter().zip(&line_ref).map(|(a, b)| (a - b).norm()));
    eprintln!("hand force: peak {peak:.3e} N, largest difference {force_error:.3e} N; centreline: largest difference {line_error:.3e} m");
    // Measured: peak 3.1e-2 N; the hand's force 2.3e-5 N (7e-4 of the peak) and the
    // centreline 1.1e-6 m from the reference (1.1e-6 N and 2.9e-8 m with the rates held to
    // atol as well: the looser rates cost 20x in force and 40x in shape, and cut the steps
    // of a held strand on a head by 40 %, README). Bounds 1e-2 of the peak and 1e-4 m, 13x and 90x
    // above: a hundredth of the force is far below what a hand tells apart, and 0.1 mm is
    // about two hair radii.
    assert!(peak > 0.01, "the drag is felt: peak {peak} N");
    assert!(force_error <= 1e-2 * peak, "{force_error} N of {peak} N");
    assert!(line_error <= 1e-4, "{line_error} m");
}
