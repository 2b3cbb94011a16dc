//! Broad phase of contact between strands: the chords of *other* strands that can come within
//! reach of a strand during one frame, found with a uniform grid in O(n) expected time.
//!
//! Each strand is given by samples of its centreline at the frame start ([`StrandSamples`]:
//! arclength, point and velocity of each sample, SI units); consecutive samples make its
//! chords. Chord `a` of one strand and chord `b` of another are a pair when, at the frame start,
//!
//! ```text
//! dist(chord a, chord b) <= 2 r + e_a + e_b,     e = d + T
//! d = sqrt(l^2 - c^2) / 2        (l the arclength between the samples, c the chord's length)
//! T = max(|v_start|, |v_end|) dt + slack
//! ```
//!
//! (`r` the strand radius, `dt` the frame's duration; [`Reach`]). `d` bounds how far the arc
//! strays from its chord: every point `P` of an arc of length `l` from `A` to `B` has
//! `|PA| + |PB| <= l`, so it lies in the ellipsoid of revolution about `AB` whose semi-minor
//! axis is `d` (for a circular arc of curvature `k` this is `0.144 k l^2`, against the true
//! sagitta `0.125 k l^2`). `T` bounds how far a point of the chord travels in the frame: the
//! chord's ends extrapolated at their frame-start velocities move by at most
//! `max(|v|) dt`, and `slack` (m, the caller's) covers what the strand may do beyond that
//! (acceleration within the frame: `g dt^2 / 2` is 0.5 mm in 10 ms; a tool's push).
//!
//! What the pair list guarantees: the distance between two sets changes by at most the sum of
//! the largest displacements of their points, so if over the frame no point of either arc
//! moves farther than its chord's `T` from where it was at the start, two arcs whose chords
//! are not a pair stay more than `2 r` apart (their tubes do not touch), and so do an arc and
//! the other chord moved by extrapolation (the teeth of [`super::neighbours`]). A strand that
//! moves farther than its bound within the frame can meet a chord the list left out; the
//! caller sees it afterwards with [`travel_overrun`] and can repeat the frame with a larger
//! `slack`.
//!
//! Method: every chord's axis-aligned box, inflated by `r + e` on every side, goes into the
//! cells of a uniform grid (cell side: the boxes' mean largest extent, so a typical box covers
//! at most 2 x 2 x 2 cells). Two chords can only be a pair if their boxes overlap, which they
//! then do in at least one shared cell; the pair is examined in the first shared cell only
//! (the smallest corner of the overlap of their cell ranges), then decided by the exact
//! segment distance ([`Reach::within`]), the same predicate as the O(n^2) list. A box that
//! would cover more than [`MAX_CELLS_PER_BOX`] cells (a fast or long chord) is tested against
//! every chord instead, so no input makes the grid unbounded.

use super::ContactError;
use nalgebra::Vector3;
use std::collections::HashMap;

/// Most grid cells one chord's box may cover; a larger box is tested against every chord.
pub const MAX_CELLS_PER_BOX: usize = 512;
/// The boxes are inflated by this fraction of their half-reach and of the coordinates'
/// magnitude beyond the exact bound, so that rounding in the box test never drops a pair the
/// exact predicate keeps (the predicate's rounding is ~1e-16 relative).
const BOX_MARGIN: f64 = 1e-9;

/// One strand's centreline sampled at the frame start.
#[derive(Clone, Debug, PartialEq)]
pub struct StrandSamples {
    arclength: Vec<f64>,
    points: Vec<Vector3<f64>>,
    velocities: Vec<Vector3<f64>>,
}

impl StrandSamples {
    /// Samples at increasing arclengths `arclength` (m) with their points (m) and velocities
    /// (m/s); at least two, all finite, as many of each. `strand` names the strand in errors.
    pub fn new(
        strand: usize,
        arclength: Vec<f64>,
        points: Vec<Vector3<f64>>,
        velocities: Vec<Vector3<f64>>,
    ) -> Result<Self, ContactError> {
        let n = arclength.len();
        if n < 2 || points.len() != n || velocities.len() != n {
            return Err(ContactError::Samples {
                strand,
                why: format!(
                    "{n} arclengths, {} points and {} velocities; need as many of each, at least 2",
                    points.len(),
                    velocities.len()
                ),
            });
        }
        let coords = |v: &[Vector3<f64>]| v.iter().flat_map(|p| p.iter().copied()).collect();
        let all: Vec<f64> = [arclength.clone(), coords(&points), coords(&velocities)].concat();
        if let Some(x) = all.iter().find(|x| !x.is_finite()) {
            return Err(ContactError::Samples {
                strand,
                why: format!("a sample has a non-finite value ({x})"),
            });
        }
        if let Some(j) = (1..n).find(|&j| arclength[j] <= arclength[j - 1]) {
            return Err(ContactError::Samples {
                strand,
                why: format!(
                    "arclength {} m of sample {j} is not after {} m of sample {}",
                    arclength[j],
                    arclength[j - 1],
                    j - 1
                ),
            });
        }
        Ok(StrandSamples {
            arclength,
            points,
            velocities,
        })
    }

    /// Number of chords (samples minus one).
    pub fn chords(&self) -> usize {
        self.points.len() - 1
    }

    /// Arclengths of the samples (m).
    pub fn arclength(&self) -> &[f64] {
        &self.arclength
    }

    /// Points of the samples (m).
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    /// Velocities of the samples (m/s).
    pub fn velocities(&self) -> &[Vector3<f64>] {
        &self.velocities
    }

    /// Chord `j`: its two end points (m).
    pub fn chord(&self, j: usize) -> (Vector3<f64>, Vector3<f64>) {
        (self.points[j], self.points[j + 1])
    }

    /// How far the arc between samples `j` and `j + 1` can stray from its chord (m),
    /// `sqrt(l^2 - c^2) / 2` (module documentation).
    pub fn deviation(&self, j: usize) -> f64 {
        let l = self.arclength[j + 1] - self.arclength[j];
        let c = (self.points[j + 1] - self.points[j]).norm();
        0.5 * (l * l - c * c).max(0.0).sqrt()
    }

    /// The fastest of chord `j`'s two ends (m/s).
    pub fn speed(&self, j: usize) -> f64 {
        self.velocities[j].norm().max(self.velocities[j + 1].norm())
    }
}

/// A chord: strand index and chord index along it (from the root).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ChordId {
    /// The strand.
    pub strand: usize,
    /// The chord, between samples `chord` and `chord + 1`.
    pub chord: usize,
}

/// Two chords of different strands that can come within reach in the frame; `a.strand <
/// b.strand`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ChordPair {
    /// The chord of the lower-numbered strand.
    pub a: ChordId,
    /// The chord of the other strand.
    pub b: ChordId,
}

/// What "within reach during a frame" means (module documentation; SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reach {
    /// Strand radius `r` (m): tubes touch at centreline distance `2 r`.
    pub strand_radius: f64,
    /// The frame's duration `dt` (s).
    pub duration: f64,
    /// Travel allowed to every chord beyond its frame-start speed times `dt` (m).
    pub slack: f64,
}

impl Reach {
    /// Checks that every field is finite and `>= 0`; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ContactError> {
        for (name, value) in [
            ("strand_radius", self.strand_radius),
            ("duration", self.duration),
            ("slack", self.slack),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ContactError::Parameter {
                    name,
                    value,
                    why: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }

    /// Chord `j`'s share `e = d + T` of the reach (m): its arc's deviation plus its travel.
    pub fn extent(&self, samples: &StrandSamples, j: usize) -> f64 {
        samples.deviation(j) + self.travel(samples, j)
    }

    /// The travel bound `T` of chord `j` over the frame (m).
    pub fn travel(&self, samples: &StrandSamples, j: usize) -> f64 {
        samples.speed(j) * self.duration + self.slack
    }

    /// Whether chords `a` and `b` (of different strands) are a pair: their distance at the
    /// frame start is at most `2 r + e_a + e_b`.
    pub fn within(&self, strands: &[StrandSamples], a: ChordId, b: ChordId) -> bool {
        let (sa, sb) = (&strands[a.strand], &strands[b.strand]);
        let (a0, a1) = sa.chord(a.chord);
        let (b0, b1) = sb.chord(b.chord);
        let reach = 2.0 * self.strand_radius + self.extent(sa, a.chord) + self.extent(sb, b.chord);
        segment_distance(&a0, &a1, &b0, &b1) <= reach
    }
}

/// The distance (m) between the segments `[p0, p1]` and `[q0, q1]` (either may be a point).
pub fn segment_distance(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> f64 {
    let (p, q) = closest_points(p0, p1, q0, q1);
    (p - q).norm()
}

/// A closest pair of points (m) of the segments `[p0, p1]` and `[q0, q1]`, by the clamped
/// closed form (Ericson, *Real-Time Collision Detection*, 5.1.9).
pub fn closest_points(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    let (s, t) = if a == 0.0 && e == 0.0 {
        (0.0, 0.0)
    } else if a == 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e == 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments (denom 0): any s; take 0 and clamp t, then s again.
            let s = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    (p0 + d1 * s, q0 + d2 * t)
}

/// A chord's inflated box for the grid.
struct ChordBox {
    id: ChordId,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// The grid cells of `lo` and `hi`.
    cells: [[i64; 3]; 2],
}

impl ChordBox {
    fn overlaps(&self, o: &ChordBox) -> bool {
        (0..3).all(|i| self.lo[i] <= o.hi[i] && o.lo[i] <= self.hi[i])
    }
}

/// Every pair of chords of different strands within reach over the frame (module
/// documentation), sorted. O(n) expected in the number of chords for boxes of similar size.
pub fn chord_pairs(
    strands: &[StrandSamples],
    reach: &Reach,
) -> Result<Vec<ChordPair>, ContactError> {
    reach.validate()?;
    let mut boxes = chord_boxes(strands, reach);
    if boxes.is_empty() {
        return Ok(Vec::new());
    }
    let grid = Grid::over(&boxes);
    for b in &mut boxes {
        b.cells = [grid.cell(&b.lo), grid.cell(&b.hi)];
    }
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut oversized = Vec::new();
    let mut is_oversized = vec![false; boxes.len()];
    for (k, b) in boxes.iter().enumerate() {
        let [lo, hi] = b.cells;
        let count = (0..3)
            .map(|i| (hi[i] - lo[i] + 1) as u128)
            .product::<u128>();
        if count > MAX_CELLS_PER_BOX as u128 {
            oversized.push(k);
            is_oversized[k] = true;
            continue;
        }
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    cells.entry([x, y, z]).or_default().push(k as u32);
                }
            }
        }
    }
    let mut pairs = Vec::new();
    let mut keep = |i: usize, j: usize| {
        let (bi, bj) = (&boxes[i], &boxes[j]);
        if bi.id.strand != bj.id.strand && bi.overlaps(bj) && reach.within(strands, bi.id, bj.id) {
            let (a, b) = if bi.id < bj.id {
                (bi.id, bj.id)
            } else {
                (bj.id, bi.id)
            };
            pairs.push(ChordPair { a, b });
        }
    };
    for (cell, members) in &cells {
        for (m, &i) in members.iter().enumerate() {
            for &j in &members[m + 1..] {
                let (bi, bj) = (&boxes[i as usize], &boxes[j as usize]);
                // Examined in the first cell both boxes cover, once.
                let first = (0..3).map(|d| bi.cells[0][d].max(bj.cells[0][d]));
                if first.eq(cell.iter().copied()) {
                    keep(i as usize, j as usize);
                }
            }
        }
    }
    for &i in &oversized {
        for (j, &big) in is_oversized.iter().enumerate() {
            // A pair of two oversized boxes once, from its lower index.
            if !(big && j <= i) {
                keep(i, j);
            }
        }
    }
    pairs.sort_unstable();
    Ok(pairs)
}

/// Every chord's box, inflated by its half-reach `r + e` and the rounding margin.
fn chord_boxes(strands: &[StrandSamples], reach: &Reach) -> Vec<ChordBox> {
    let mut boxes = Vec::new();
    for (i, s) in strands.iter().enumerate() {
        for j in 0..s.chords() {
            let (a, b) = s.chord(j);
            let half = reach.strand_radius + reach.extent(s, j);
            let size = a.abs().max() + b.abs().max() + half;
            let grow = Vector3::repeat(half + BOX_MARGIN * size);
            boxes.push(ChordBox {
                id: ChordId {
                    strand: i,
                    chord: j,
                },
                lo: a.inf(&b) - grow,
                hi: a.sup(&b) + grow,
                cells: [[0; 3]; 2],
            });
        }
    }
    boxes
}

/// A uniform grid: cell `floor((x - origin) / side)` per axis.
struct Grid {
    origin: Vector3<f64>,
    side: f64,
}

impl Grid {
    /// The grid for `boxes`: origin at their lower corner, side their mean largest extent.
    fn over(boxes: &[ChordBox]) -> Self {
        let origin = boxes
            .iter()
            .fold(Vector3::repeat(f64::INFINITY), |m, b| m.inf(&b.lo));
        let mean = boxes.iter().map(|b| (b.hi - b.lo).max()).sum::<f64>() / boxes.len() as f64;
        // Boxes are inflated by at least the margin, so the mean is > 0 for finite input.
        Grid {
            origin,
            side: mean.max(f64::MIN_POSITIVE),
        }
    }

    /// The cell holding `p`; coordinates saturate far outside the grid (a huge box is then
    /// oversized, never looped over).
    fn cell(&self, p: &Vector3<f64>) -> [i64; 3] {
        let f = |i: usize| ((p[i] - self.origin[i]) / self.side).floor() as i64;
        [f(0), f(1), f(2)]
    }
}

/// The largest amount (m) by which a sample moved over the frame beyond its chords' travel
/// bound `T`, from `before` (the frame's start samples) to `after` (its end, the same
/// arclengths); `<= 0` when every sample kept within its bound, so that the frame's pair list
/// held (module documentation). Strands or samples that do not correspond are an error.
pub fn travel_overrun(
    before: &[StrandSamples],
    after: &[StrandSamples],
    reach: &Reach,
) -> Result<f64, ContactError> {
    if before.len() != after.len() {
        return Err(ContactError::Samples {
            strand: before.len().min(after.len()),
            why: format!(
                "{} strands before the frame, {} after",
                before.len(),
                after.len()
            ),
        });
    }
    let mut worst = f64::NEG_INFINITY;
    for (i, (b, a)) in before.iter().zip(after).enumerate() {
        if b.arclength != a.arclength {
            return Err(ContactError::Samples {
                strand: i,
                why: "sampled at other arclengths after the frame than before".into(),
            });
        }
        for j in 0..b.points.len() {
            // A sample is an end of chords j - 1 and j: the larger of their bounds applies.
            let bound = [j.checked_sub(1), (j < b.chords()).then_some(j)]
                .into_iter()
                .flatten()
                .map(|c| reach.travel(b, c))
                .fold(0.0, f64::max);
            worst = worst.max((a.points[j] - b.points[j]).norm() - bound);
        }
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against a grid of both parameters on random segments, and the
    /// degenerate cases (a point, parallel segments). The grid point nearest the true closest
    /// pair is within half a step of it on each segment, so the sampled minimum exceeds the
    /// distance by at most `(|d1| + |d2|) / (2 n)`, and never falls below it.
    #[test]
    fn segment_distance_matches_sampling() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..200 {
            let mut v = || Vector3::new(rnd(), rnd(), rnd());
            let (p0, mut p1, q0, mut q1) = (v(), v(), v(), v());
            match case % 4 {
                1 => p1 = p0,
                2 => q1 = q0 + (p1 - p0) * 0.7,
                _ => {}
            }
            if case % 10 == 3 {
                q1 = q0;
            }
            let exact = segment_distance(&p0, &p1, &q0, &q1);
            let n = 400;
            let mut sampled = f64::INFINITY;
            for i in 0..=n {
                let p = p0 + (p1 - p0) * (i as f64 / n as f64);
                for j in 0..=n {
                    let q = q0 + (q1 - q0) * (j as f64 / n as f64);
                    sampled = sampled.min((p - q).norm());
                }
            }
            let bound = ((p1 - p0).norm() + (q1 - q0).norm()) / (2.0 * n as f64);
            assert!(exact <= sampled + 1e-15, "case {case}: {exact} > {sampled}");
            assert!(
                sampled - exact <= bound,
                "case {case}: {exact} vs {sampled}"
            );
        }
    }
}
