//! A strand among neighbours' chords that do not touch it: their frame-by-frame jumps exert no
//! force, so the integration goes on without a restart (`CoupledStrand::set_neighbours`), and
//! it gives what the strand gives without neighbours.
//!
//! Reference: the same strand advanced over the same frames without neighbours (a second run
//! of the same integrator, free to step past each frame's end and interpolate).

use hairhandle::haptics::Capsule;
use hairhandle::interaction::CoupledStrand;
use hairhandle::loads::{ContactParams, TeethMotion};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for, SolverKind};
use nalgebra::Point3;

const FRAME: f64 = 2e-3;
const FRAMES: usize = 60;
const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-8;

/// A 10 cm H1 strand of 10 segments hanging from the origin, started bent by 10 rad/m in every
/// segment, so it swings through the frames.
fn swinging() -> (CoupledStrand, usize) {
    let model = StrandModel::uniform(HairType::H1, 0.1, 10);
    let dofs = model.dofs();
    let q: Vec<f64> = (0..dofs)
        .map(|i| if i % 2 == 1 { 10.0 } else { 0.0 })
        .collect();
    let dynamics = solver_for(&model, SolverKind::Generated).unwrap();
    let strand = CoupledStrand::new(dynamics, 0.0, &q, &vec![0.0; dofs], RTOL, ATOL).unwrap();
    (strand, dofs)
}

/// Chords of a neighbour that shift by 0.1 mm every frame (so every frame's chords differ from
/// the last), 5 cm beside the strand: far beyond its swing of about 2 cm.
fn far_chords(frame: usize, params: &ContactParams) -> TeethMotion {
    let x = 0.05 + 1e-4 * frame as f64;
    let chords = (0..4)
        .map(|k| Capsule {
            a: Point3::new(x, 0.0, -0.025 * k as f64),
            b: Point3::new(x, 0.0, -0.025 * (k + 1) as f64),
            radius: params.strand_radius,
        })
        .collect();
    TeethMotion::still(chords).unwrap()
}

#[test]
fn untouching_neighbours_neither_restart_nor_change_the_motion() {
    let params = ContactParams::for_hair(HairType::H1);
    let (mut among, dofs) = swinging();
    let (mut alone, _) = swinging();
    for k in 0..FRAMES {
        let t1 = FRAME * (k + 1) as f64;
        let neighbours = Some((params, far_chords(k, &params)));
        let dropped = among
            .advance_among(t1, neighbours, |s| s.advance(t1, None))
            .unwrap();
        assert!(
            !dropped,
            "frame {k}: the far neighbours made the frame fail"
        );
        alone.advance(t1, None).unwrap();
        assert!(
            among.neighbour_contacts().is_empty(),
            "frame {k}: a chord touched"
        );
    }
    let steps_among = among.counters().unwrap().steps;
    let steps_alone = alone.counters().unwrap().steps;
    // Same motion: both runs hold IDA's local error to rtol 1e-6 (rates to atol / RATE_TIME);
    // one stops at every frame's end, the other steps past it and interpolates, so they differ
    // by their accumulated local errors. Measured: 6.4e-7 of the largest curvature, 1.3e-6 of
    // the largest rate (6.8e-6 and 1.7e-5 with a restart every frame); bounded at 2e-5.
    let (qa, va) = among.state();
    let (qb, vb) = alone.state();
    let scale_q = qb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let scale_v = vb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for i in 0..dofs {
        assert!(
            (qa[i] - qb[i]).abs() <= 2e-5 * scale_q,
            "q[{i}]: {} vs {}",
            qa[i],
            qb[i]
        );
        assert!(
            (va[i] - vb[i]).abs() <= 2e-5 * scale_v,
            "v[{i}]: {} vs {}",
            va[i],
            vb[i]
        );
    }
    // No restart: a restart begins again at order 1 from a small step. Measured over the 60
    // frames: 1052 steps among the neighbours, 1050 alone; with a restart every frame 2149
    // (18 a frame more). Bounded at 5 a frame more than alone.
    assert!(
        steps_among <= steps_alone + 5 * FRAMES as i64,
        "{steps_among} steps among far neighbours against {steps_alone} without them"
    );
}
