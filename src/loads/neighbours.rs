//! Contact between strands: each strand meets the chords of its neighbours as the moving solid
//! capsules ("teeth") of a [`TeethContact`](super::TeethContact), over one frame.
//!
//! Per frame `[t0, t1]` (SI units throughout):
//! 1. every strand is sampled at its frame-start state ([`sample_strand`]: points and their
//!    velocities `J(s) v`, chords short enough that each strays from its arc by at most a
//!    `sagitta`, [`SAGITTA_FRACTION`] of the radius by default);
//! 2. the broad phase ([`super::chord_pairs`]) lists the chord pairs of different strands that
//!    can come within reach during the frame;
//! 3. [`neighbour_teeth`] hands each strand the chords of other strands paired with any of its
//!    own, as capsules of the strand radius starting at their frame-start points and either
//!    held there ([`Extrapolation::Held`], the one to use) or moving at their frame-start
//!    velocities ([`Extrapolation::Linear`]); the strand's own state stays implicit in its IDA
//!    problem, and `TeethContact` applies the penalty and the friction against them (the
//!    narrow phase is its capsule-centreline search). The chords of one neighbour are one
//!    body ([`TeethMotion::grouped`]): where the strand crosses the vertex two of them share,
//!    only the deeper contact acts, not both.
//!
//! What this guarantees:
//! - no missed contact within the frame's assumption: while no strand point moves farther than
//!   its chord's travel bound in the frame (`slack` included; checked afterwards with
//!   [`super::broad_phase::travel_overrun`]), a chord left out of a strand's teeth cannot touch
//!   its tube (`broad_phase`);
//! - bounded penetration against a neighbour's chord: the implicit penalty (`penalty.rs`)
//!   holds a static load `F` at penetration `F / k + delta / 2` (`k` about 215 N/m, `delta`
//!   about 46 nm: 0.05 um per 10 uN), and an approach at relative speed `w` is stopped by the
//!   contact's damping `c` within about `m w / c` (`m` the mass moved, a few 1e-7 kg: 0.3 um
//!   at 1 m/s), both far below the radius; measured in `tests/strand_contact.rs` (a mat of 20
//!   guides: closest centrelines 2 r - 1.8 um);
//! - no tunnelling while the chords' relative travel per frame stays below the reach: a pair
//!   that approaches is in the list from the frame in which it comes within reach, and the
//!   penalty acts from the first touch on. A penetration beyond the radius (a centreline
//!   inside the neighbour's capsule core) is past what the penalty resolves: the normal can
//!   flip and push the strands through; nothing here enforces it;
//! - the neighbour's tube to the chords' sagitta (0.1 r by default).
//!
//! What it does not:
//! - action = reaction within a frame: each strand meets the other's chord as it was at the
//!   frame start and yields to it by its penetration per frame only, so a strand resting on
//!   another is held up by the other's frozen chord, which in turn carries little of the load
//!   (measured: the rail under a resting strand carries 1e-3 of the reaction after 0.3 s). A
//!   shared implicit solve (or Gauss-Seidel sweeps) of the strands in contact would;
//! - relative friction under [`Extrapolation::Held`]: friction and normal damping act on the
//!   strand's own velocity, as if the neighbour stood still;
//! - stability under [`Extrapolation::Linear`]: each strand slaved to the other's extrapolated
//!   chord is a lag recurrence with a root of modulus above 1; measured, resting contacts
//!   chatter and a falling mat overruns its travel bounds (`docs/contact.md`);
//! - self-contact of a strand (a curl meeting itself is not listed);
//! - line contacts: parallel strands lying along each other meet at the chords' distance
//!   minima, not under a distributed pressure.

use super::broad_phase::{ChordId, ChordPair, StrandSamples};
use super::{ContactError, TeethMotion};
use crate::haptics::Capsule;
use crate::model::kinematics::{placements, Darboux};
use crate::model::scalar::Dual;
use crate::model::StrandModel;
use nalgebra::{Point3, Vector3};

/// The default sagitta of the sampled chords, as a fraction of the strand radius: a neighbour
/// is represented by its chords to 0.1 r (4.5 um).
pub const SAGITTA_FRACTION: f64 = 0.1;
/// Most chords per helical segment (a cap for extremely curly segments).
pub const MAX_CHORDS_PER_SEGMENT: usize = 64;

/// Samples strand `strand` (`model` at curvatures `q`, rates `v`) for the broad phase: each
/// segment is cut into `ceil(l sqrt(|w| / (8 sagitta)))` equal chords (at least 1, at most
/// [`MAX_CHORDS_PER_SEGMENT`]; `|w|` the norm of its Darboux vector, which bounds the
/// centreline's curvature, so each chord strays from its arc by at most `|w| l_c^2 / 8 <=
/// sagitta`), with each sample's point and velocity `J(s) v` from one directional-derivative
/// pass of the kinematics. `sagitta` (m) must be finite and `> 0`.
pub fn sample_strand(
    strand: usize,
    model: &StrandModel,
    q: &[f64],
    v: &[f64],
    sagitta: f64,
) -> Result<StrandSamples, ContactError> {
    if !(sagitta.is_finite() && sagitta > 0.0) {
        return Err(ContactError::Parameter {
            name: "sagitta",
            value: sagitta,
            why: "must be finite and > 0",
        });
    }
    check_state(strand, model, q, v)?;
    let per = model.coords_per_segment();
    let arc_starts = model.segment_starts();
    let mut arclength = Vec::new();
    for (seg, &l) in model.lengths.iter().enumerate() {
        let w = q[per * seg..per * (seg + 1)]
            .iter()
            .map(|k| k * k)
            .sum::<f64>()
            .sqrt();
        let chords = (l * (w / (8.0 * sagitta)).sqrt()).ceil();
        let chords = if chords.is_finite() {
            (chords as usize).clamp(1, MAX_CHORDS_PER_SEGMENT)
        } else {
            MAX_CHORDS_PER_SEGMENT
        };
        arclength.extend((0..chords).map(|i| arc_starts[seg] + l * i as f64 / chords as f64));
    }
    arclength.push(model.length());
    sample_at(strand, model, q, v, arclength)
}

/// Samples strand `strand` (`model` at curvatures `q`, rates `v`) at the given increasing
/// `arclength`s (m), e.g. at a frame's end where it was sampled at its start
/// ([`super::broad_phase::travel_overrun`]): points and velocities `J(s) v` from one
/// directional-derivative pass of the kinematics.
pub fn sample_at(
    strand: usize,
    model: &StrandModel,
    q: &[f64],
    v: &[f64],
    arclength: Vec<f64>,
) -> Result<StrandSamples, ContactError> {
    check_state(strand, model, q, v)?;
    let qd: Vec<Dual<f64>> = q.iter().zip(v).map(|(&x, &dx)| Dual::new(x, dx)).collect();
    let starts = placements(model, &qd);
    let (mut points, mut velocities) = (vec![], vec![]);
    for &s in &arclength {
        let (seg, u) = model.locate(s);
        let p = starts[seg]
            .then(&Darboux::of(model, &qd, seg).map(u))
            .point
            .0;
        points.push(Vector3::from(p.map(|x| x.re)));
        velocities.push(Vector3::from(p.map(|x| x.eps)));
    }
    StrandSamples::new(strand, arclength, points, velocities)
}

/// A state `(q, v)` of `model`'s size, or an error naming `strand`.
fn check_state(
    strand: usize,
    model: &StrandModel,
    q: &[f64],
    v: &[f64],
) -> Result<(), ContactError> {
    if q.len() == model.dofs() && v.len() == model.dofs() {
        return Ok(());
    }
    Err(ContactError::Samples {
        strand,
        why: format!(
            "state has {} + {} entries, the strand has {} coordinates",
            q.len(),
            v.len(),
            model.dofs()
        ),
    })
}

/// One strand's neighbours over a frame: tooth `k` of `motion` is chord `chords[k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Neighbours {
    /// The other strands' chords this strand meets, sorted.
    pub chords: Vec<ChordId>,
    /// Their capsules of the strand radius over the frame, extrapolated from its start.
    pub motion: TeethMotion,
}

/// How a neighbour's chords move over the frame, from their frame-start samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extrapolation {
    /// Held at their frame-start points (zero-order hold; the teeth have no velocity, so
    /// friction and damping act on the strand's own velocity).
    Held,
    /// Moving at the samples' frame-start velocities (first order).
    Linear,
}

/// The teeth every strand meets over `[t0, t1]` (s): for each pair of `pairs`, strand
/// `a.strand` gets chord `b` and strand `b.strand` chord `a`, as capsules of `strand_radius`
/// (m) whose ends start at their frame-start points and move as `extrapolation` says. One
/// entry per strand of `strands` (empty where it has no neighbour).
pub fn neighbour_teeth(
    strands: &[StrandSamples],
    pairs: &[ChordPair],
    strand_radius: f64,
    (t0, t1): (f64, f64),
    extrapolation: Extrapolation,
) -> Result<Vec<Neighbours>, ContactError> {
    let mut chords: Vec<Vec<ChordId>> = vec![Vec::new(); strands.len()];
    for p in pairs {
        for (me, other) in [(p.a, p.b), (p.b, p.a)] {
            if me.strand >= strands.len() || other.chord >= chords_of(strands, other) {
                return Err(ContactError::Samples {
                    strand: me.strand.max(other.strand),
                    why: format!("pair {p:?} names a chord that the samples do not have"),
                });
            }
            chords[me.strand].push(other);
        }
    }
    let dt = match extrapolation {
        Extrapolation::Held => 0.0,
        Extrapolation::Linear => t1 - t0,
    };
    chords
        .into_iter()
        .map(|mut list| {
            list.sort_unstable();
            list.dedup();
            let capsule = |id: &ChordId, at: f64| {
                let s = &strands[id.strand];
                let (a, b) = s.chord(id.chord);
                let (va, vb) = (s.velocities()[id.chord], s.velocities()[id.chord + 1]);
                Capsule {
                    a: Point3::from(a + va * at),
                    b: Point3::from(b + vb * at),
                    radius: strand_radius,
                }
            };
            let start = list.iter().map(|id| capsule(id, 0.0)).collect();
            let end = list.iter().map(|id| capsule(id, dt)).collect();
            let groups = list.iter().map(|id| id.strand).collect();
            Ok(Neighbours {
                motion: TeethMotion::new(t0, start, t1, end)?.grouped(groups)?,
                chords: list,
            })
        })
        .collect()
}

/// Chords of the strand of `id`, zero if there is no such strand.
fn chords_of(strands: &[StrandSamples], id: ChordId) -> usize {
    strands.get(id.strand).map_or(0, StrandSamples::chords)
}
