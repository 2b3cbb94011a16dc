//! Cost per frame of contact between strands (`loads::broad_phase`, `loads::neighbours`) for a
//! head of 50, 100, 300 and 1000 grown guides of 10 segments: the broad phase (sampling every
//! strand, the grid's chord pairs) and the narrow phase (each strand's neighbour teeth and one
//! evaluation of its `TeethContact` at its state, the capsule-centreline search IDA repeats at
//! every residual).
//!
//! `cargo bench --bench strand_pairs`; the medians go to `docs/contact.md` by hand.
//! The head: wavy GA1 guides (10-20 cm, tilt 40 degrees) at their rest shape, turning with the
//! head about the vertical at 2 rad/s (up to 0.2 m/s at the tips), 10 ms frames, 0.5 mm of
//! slack (`g dt^2 / 2`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hairhandle::dynamics::StrandDynamics;
use hairhandle::head::{grow, Ellipsoid, GuideSpec, Region, Style};
use hairhandle::loads::neighbours::{sample_strand, SAGITTA_FRACTION};
use hairhandle::loads::{
    chord_pairs, neighbour_teeth, ChordPair, ContactParams, Extrapolation, Reach, StrandSamples,
    TeethContact,
};
use hairhandle::model::{HairType, StrandModel};
use hairhandle::solver::{solver_for_needs, SolverKind};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

const HAIR: HairType = HairType::GA1;
const FRAME: f64 = 0.01;

/// A head of `count` guides: models, states `y = (q, v)` and their equations.
struct Head {
    models: Vec<StrandModel>,
    states: Vec<Vec<f64>>,
    dynamics: Vec<Box<dyn StrandDynamics>>,
}

fn head(count: usize) -> Head {
    let spec = GuideSpec {
        count,
        length: (0.1, 0.2),
        segments: 10,
        hair: HAIR,
        style: Style::Wavy {
            amplitude: 30.0,
            wavelength: 0.05,
        },
        tilt: 40f64.to_radians(),
    };
    let models = grow(&Ellipsoid::head(), &Region::default(), &spec).unwrap();
    // Turning with the head: the rates of a rigid rotation are zero in curvature coordinates,
    // so the samples' velocities are set below from the rotation itself; the state's rates
    // are a slow uniform bend, so that the contact's damping and friction are evaluated.
    let states = models
        .iter()
        .map(|m| {
            let v = vec![0.5; m.dofs()];
            m.rest.iter().chain(&v).copied().collect()
        })
        .collect();
    let dynamics = models
        .iter()
        .map(|m| solver_for_needs(m, SolverKind::Generated, false).unwrap())
        .collect();
    Head {
        models,
        states,
        dynamics,
    }
}

fn reach() -> Reach {
    Reach {
        strand_radius: ContactParams::for_hair(HAIR).strand_radius,
        duration: FRAME,
        slack: 5e-4,
    }
}

/// Every strand sampled at its state, moving with the head's rotation.
fn sample_all(h: &Head) -> Vec<StrandSamples> {
    let r = reach().strand_radius;
    let spin = Vector3::z() * 2.0;
    h.models
        .iter()
        .zip(&h.states)
        .enumerate()
        .map(|(i, (m, y))| {
            let (q, v) = y.split_at(m.dofs());
            let s = sample_strand(i, m, q, v, SAGITTA_FRACTION * r).unwrap();
            let moving = s
                .points()
                .iter()
                .zip(s.velocities())
                .map(|(p, v)| v + spin.cross(p))
                .collect();
            StrandSamples::new(i, s.arclength().to_vec(), s.points().to_vec(), moving).unwrap()
        })
        .collect()
}

/// The narrow phase of one frame: every strand's teeth and contacts at its state; returns the
/// number of contacts.
fn narrow(h: &mut Head, samples: &[StrandSamples], pairs: &[ChordPair]) -> usize {
    let params = ContactParams::for_hair(HAIR);
    let teeth = neighbour_teeth(
        samples,
        pairs,
        params.strand_radius,
        (0.0, FRAME),
        Extrapolation::Held,
    )
    .unwrap();
    let mut contacts = 0;
    for ((n, y), dynamics) in teeth.into_iter().zip(&h.states).zip(&mut h.dynamics) {
        if n.motion.is_empty() {
            continue;
        }
        let mut load = TeethContact::new(params, n.motion).unwrap();
        contacts += load.evaluate(0.0, y, dynamics.as_mut()).len();
    }
    contacts
}

fn strand_pairs(c: &mut Criterion) {
    let mut group = c.benchmark_group("strand_pairs");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for count in [50, 100, 300, 1000] {
        let mut h = head(count);
        let samples = sample_all(&h);
        let pairs = chord_pairs(&samples, &reach()).unwrap();
        let chords: usize = samples.iter().map(StrandSamples::chords).sum();
        let contacts = narrow(&mut h, &samples, &pairs);
        let with = {
            let teeth = neighbour_teeth(
                &samples,
                &pairs,
                reach().strand_radius,
                (0.0, FRAME),
                Extrapolation::Held,
            );
            teeth
                .unwrap()
                .iter()
                .filter(|n| !n.motion.is_empty())
                .count()
        };
        println!(
            "{count} guides: {chords} chords, {} pairs, {with} strands with neighbours, \
             {contacts} contacts",
            pairs.len()
        );
        group.bench_with_input(BenchmarkId::new("broad", count), &count, |b, _| {
            b.iter(|| {
                let s = sample_all(&h);
                black_box(chord_pairs(&s, &reach()).unwrap().len())
            })
        });
        group.bench_with_input(BenchmarkId::new("narrow", count), &count, |b, _| {
            b.iter(|| black_box(narrow(&mut h, &samples, &pairs)))
        });
    }
    group.finish();
}

criterion_group!(benches, strand_pairs);
criterion_main!(benches);
