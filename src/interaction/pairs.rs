//! Contact between strands in the simulation loop ([`super::SimConfig::strand_contact`]): per
//! frame, the other strands' chords each awake strand meets, and afterwards whether the frame
//! kept within the travel the broad phase allowed for.
//!
//! The method is [`crate::loads::neighbours`]'s (its guarantees and limits hold): every strand
//! sampled at the frame start ([`sample_strand`], chords within [`SAGITTA_FRACTION`] of the
//! radius of their arcs), the grid broad phase ([`chord_pairs`]) with the frame's travel
//! bound, the neighbours' chords held over the frame ([`Extrapolation::Held`]). What the loop
//! adds, for the level of detail: only pairs with an awake strand matter (two sleeping strands
//! do not move), so the broad phase runs over the awake strands and the sleeping ones whose
//! box comes within reach of an awake one's, and a sleeping strand's samples are kept while
//! its shape does not change.

use crate::loads::broad_phase::{travel_overrun, Reach, StrandSamples};
use crate::loads::neighbours::{sample_at, sample_strand, SAGITTA_FRACTION};
use crate::loads::{chord_pairs, neighbour_teeth, ContactError, Extrapolation, TeethMotion};
use crate::model::StrandModel;
use nalgebra::Vector3;
use rayon::prelude::*;

/// What a strand may move in a frame beyond its samples' frame-start velocities times the
/// frame (m): a strand accelerated by a tooth or a neighbour within the frame. 0.5 mm: at the
/// loop's 2 ms frames, a change of speed of 0.25 m/s within the frame.
pub const PAIR_SLACK: f64 = 5e-4;

/// One strand at the frame start, as the broad phase needs it.
pub(super) struct StrandAt<'a> {
    /// Its model.
    pub model: &'a StrandModel,
    /// Curvatures (rad/m) and rates (rad/(m s)).
    pub q: &'a [f64],
    /// Rates.
    pub v: &'a [f64],
    /// Integrated this frame.
    pub awake: bool,
    /// Version of its published shape ([`super::StrandShape::version`]): equal versions, equal
    /// shapes.
    pub version: u64,
}

/// The neighbours of one frame.
pub(super) struct PairFrame {
    /// Per strand: the chords it meets, as teeth held over the frame (`None`: no neighbour, or
    /// asleep).
    pub teeth: Vec<Option<TeethMotion>>,
    /// Chord pairs in the frame.
    pub pairs: usize,
    /// Strands that could not be sampled (a non-finite state), with the reason.
    pub errors: Vec<(usize, String)>,
}

/// The loop's state for contact between strands: cached samples and the last frame's checks.
#[derive(Default)]
pub(super) struct StrandPairs {
    /// Each strand's samples and the shape version they were taken at.
    cache: Vec<Option<(u64, StrandSamples)>>,
    /// The last frame's reach and the strands with neighbours in it.
    last: Option<(Reach, Vec<usize>)>,
}

impl StrandPairs {
    /// Forgets every sample (new strands).
    pub fn clear(&mut self) {
        self.cache.clear();
        self.last = None;
    }

    /// The chords each awake strand of `strands` meets over `[t0, t1]` (s), for tubes of
    /// `radius` (m).
    pub fn frame(
        &mut self,
        strands: &[StrandAt<'_>],
        radius: f64,
        (t0, t1): (f64, f64),
    ) -> PairFrame {
        let n = strands.len();
        let mut out = PairFrame {
            teeth: vec![None; n],
            pairs: 0,
            errors: Vec::new(),
        };
        self.last = None;
        self.cache.resize_with(n, || None);
        if !strands.iter().any(|s| s.awake) || n < 2 {
            return out;
        }
        let sagitta = SAGITTA_FRACTION * radius;
        let stale: Vec<usize> = (0..n)
            .filter(|&i| {
                strands[i].awake
                    || !matches!(&self.cache[i], Some((v, _)) if *v == strands[i].version)
            })
            .collect();
        let fresh: Vec<(usize, Result<StrandSamples, ContactError>)> = stale
            .par_iter()
            .map(|&i| {
                let s = &strands[i];
                (i, sample_strand(i, s.model, s.q, s.v, sagitta))
            })
            .collect();
        for (i, r) in fresh {
            match r {
                Ok(samples) => self.cache[i] = Some((strands[i].version, samples)),
                Err(e) => {
                    self.cache[i] = None;
                    out.errors.push((i, e.to_string()));
                }
            }
        }
        let reach = Reach {
            strand_radius: radius,
            duration: t1 - t0,
            slack: PAIR_SLACK,
        };
        // Boxes of each strand's tube over the frame: its samples' box grown by its chords'
        // largest extent (arc deviation plus travel) and the radius on both sides.
        let boxes: Vec<Option<(Vector3<f64>, Vector3<f64>)>> = self
            .cache
            .iter()
            .map(|c| c.as_ref().map(|(_, s)| tube_box(s, &reach)))
            .collect();
        let awake: Vec<usize> = (0..n)
            .filter(|&i| strands[i].awake && boxes[i].is_some())
            .collect();
        let chosen: Vec<usize> = (0..n)
            .filter(|&i| {
                let Some(b) = &boxes[i] else { return false };
                strands[i].awake
                    || awake
                        .iter()
                        .any(|&a| boxes[a].as_ref().is_some_and(|o| overlap(b, o)))
            })
            .collect();
        let subset: Vec<StrandSamples> = chosen
            .iter()
            .filter_map(|&i| self.cache[i].as_ref().map(|(_, s)| s.clone()))
            .collect();
        let found = chord_pairs(&subset, &reach).and_then(|pairs| {
            let pairs: Vec<_> = pairs
                .into_iter()
                .filter(|p| strands[chosen[p.a.strand]].awake || strands[chosen[p.b.strand]].awake)
                .collect();
            let teeth = neighbour_teeth(&subset, &pairs, radius, (t0, t1), Extrapolation::Held)?;
            Ok((pairs.len(), teeth))
        });
        let (pairs, teeth) = match found {
            Ok(f) => f,
            Err(e) => {
                // Only a reach or samples the checks above let through; no contact this frame.
                out.errors
                    .push((chosen[0], format!("contact between strands: {e}")));
                return out;
            }
        };
        out.pairs = pairs;
        let mut with = Vec::new();
        for (k, neighbours) in teeth.into_iter().enumerate() {
            let i = chosen[k];
            if strands[i].awake && !neighbours.motion.is_empty() {
                out.teeth[i] = Some(neighbours.motion);
                with.push(i);
            }
        }
        self.last = Some((reach, with));
        out
    }

    /// The largest distance (m) by which a strand with neighbours in the last frame moved
    /// beyond its travel bound by the end state `end(i) = (model, q, v)`; `<= 0` (or `None`
    /// without such a strand) when the frame's pair list held.
    pub fn overrun<'a>(
        &self,
        end: impl Fn(usize) -> (&'a StrandModel, &'a [f64], &'a [f64]),
    ) -> Result<Option<f64>, ContactError> {
        let Some((reach, with)) = &self.last else {
            return Ok(None);
        };
        if with.is_empty() {
            return Ok(None);
        }
        let mut before = Vec::with_capacity(with.len());
        let mut after = Vec::with_capacity(with.len());
        for &i in with {
            let Some((_, b)) = &self.cache[i] else {
                continue;
            };
            let (model, q, v) = end(i);
            after.push(sample_at(i, model, q, v, b.arclength().to_vec())?);
            before.push(b.clone());
        }
        travel_overrun(&before, &after, reach).map(Some)
    }
}

/// The box (lower, upper corner; m) that holds `samples`' tube over the frame of `reach`.
fn tube_box(samples: &StrandSamples, reach: &Reach) -> (Vector3<f64>, Vector3<f64>) {
    let grow = (0..samples.chords())
        .map(|j| reach.extent(samples, j))
        .fold(0.0, f64::max)
        + reach.strand_radius;
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in samples.points() {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo.add_scalar(-grow), hi.add_scalar(grow))
}

fn overlap(a: &(Vector3<f64>, Vector3<f64>), b: &(Vector3<f64>, Vector3<f64>)) -> bool {
    (0..3).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
}
