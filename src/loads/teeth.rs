//! A tool's teeth as solid capsules moving over one haptic frame, and the points of a strand's
//! centreline where a tooth can touch it.
//!
//! Motion: the haptic loop hands over each tooth's capsule (the brush's own [`Capsule`]) at both
//! ends of a frame `[t0, t1]` (about 1 to 10 ms). In between, and past either end (IDA may
//! evaluate a little beyond `t1` unless a stop time is set), the two axis ends move linearly in
//! time, so every point of a tooth has the frame's constant velocity. Interpolating the ends of
//! a rotating tooth linearly shortens it at mid-frame by the factor `cos(phi / 2)` for a
//! rotation `phi` over the frame (2e-6 for 0.2 degrees per frame); that is ignored.
//!
//! Search: the local minima of the distance between a tooth's axis segment and the centreline
//! `r(s)` that lie within a reach (tooth radius plus strand radius). A point of a helical
//! segment has distances to the segment's two ends that add up to at most its length (a chord is
//! never longer than its arc), which rejects the segments far from the tooth in O(1) each. The
//! others are sampled so that consecutive samples turn by at most [`MAX_TURN`]: along a nearly
//! straight arc the distance to the (convex) axis segment is nearly convex, so each sampled
//! minimum and its two neighbours bracket a true one, which regula falsi on the derivative of
//! half the squared distance, `(r - p) . t` (`p` the closest axis point, `t` the unit tangent),
//! refines to `1e-14 L`. Every minimum is kept: a curly strand crossing a tooth several times
//! touches it at each crossing. A strand lying along a tooth over a stretch (a line contact) is
//! represented by the minima of its samples only; see `docs/contact.md`.

use super::ContactError;
use crate::haptics::{Brush, Capsule};
use crate::model::kinematics::{placements, Darboux, Placement};
use crate::model::StrandModel;
use nalgebra::{Isometry3, Vector3};

/// Largest turning of the tangent (rad) between two samples of a helical segment.
pub const MAX_TURN: f64 = 0.25;
/// Most samples per helical segment (a cap for extremely curly or long segments).
const MAX_SAMPLES: usize = 512;
/// Regula falsi stops when the arclength moves less than this fraction of `L`. The normal
/// turns by the arclength error over the tooth-strand distance, so this keeps the force's
/// direction to ~1e-12 rad: search noise stays far below what IDA's Newton iteration resolves.
const ARCLENGTH_TOLERANCE: f64 = 1e-14;
/// Minima closer than this fraction of `L` are one minimum found twice.
const SAME_MINIMUM: f64 = 1e-9;

/// One tooth at one instant: axis ends (m), their velocities (m/s) and radius (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToothState {
    /// First end of the axis (m).
    pub a: Vector3<f64>,
    /// Second end of the axis (m).
    pub b: Vector3<f64>,
    /// Velocity of `a` (m/s).
    pub va: Vector3<f64>,
    /// Velocity of `b` (m/s).
    pub vb: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
}

impl ToothState {
    /// The axis point closest to `r`: its parameter `u` in `[0, 1]` (0 at `a`), its position
    /// (m) and the velocity (m/s) of the tooth's material point there.
    pub fn closest(&self, r: &Vector3<f64>) -> (f64, Vector3<f64>, Vector3<f64>) {
        let axis = self.b - self.a;
        let len2 = axis.norm_squared();
        let u = if len2 > 0.0 {
            ((r - self.a).dot(&axis) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (u, self.a + axis * u, self.va + (self.vb - self.va) * u)
    }

    /// Distance (m) from `r` to the axis segment.
    pub fn distance(&self, r: &Vector3<f64>) -> f64 {
        (r - self.closest(r).1).norm()
    }
}

/// Every tooth's capsule at both ends of one frame, interpolated linearly in time.
#[derive(Clone, Debug, PartialEq)]
pub struct TeethMotion {
    t0: f64,
    /// `t1 - t0` (s); zero for teeth held still.
    duration: f64,
    start: Vec<Capsule>,
    end: Vec<Capsule>,
    /// The body each tooth belongs to, if teeth were grouped ([`TeethMotion::grouped`]).
    groups: Option<Vec<usize>>,
}

impl TeethMotion {
    /// Teeth `start` at time `t0` (s) moving to `end` at `t1 > t0` (tooth `k` of one list is
    /// tooth `k` of the other, with the same radius: teeth are rigid).
    pub fn new(
        t0: f64,
        start: Vec<Capsule>,
        t1: f64,
        end: Vec<Capsule>,
    ) -> Result<Self, ContactError> {
        if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            return Err(ContactError::Frame { t0, t1 });
        }
        if start.len() != end.len() {
            return Err(ContactError::TeethCount {
                start: start.len(),
                end: end.len(),
            });
        }
        for (k, (c0, c1)) in start.iter().zip(&end).enumerate() {
            check_capsule(c0, k, "t0")?;
            check_capsule(c1, k, "t1")?;
            if c0.radius != c1.radius {
                return Err(ContactError::RadiusChanged {
                    tooth: k,
                    start: c0.radius,
                    end: c1.radius,
                });
            }
        }
        Ok(TeethMotion {
            t0,
            duration: t1 - t0,
            start,
            end,
            groups: None,
        })
    }

    /// Teeth held still at `teeth`, at every time.
    pub fn still(teeth: Vec<Capsule>) -> Result<Self, ContactError> {
        for (k, c) in teeth.iter().enumerate() {
            check_capsule(c, k, "rest")?;
        }
        Ok(TeethMotion {
            t0: 0.0,
            duration: 0.0,
            end: teeth.clone(),
            start: teeth,
            groups: None,
        })
    }

    /// The teeth of `brush` carried by the tool pose `pose0` (tool frame to world) at `t0` (s)
    /// and `pose1` at `t1`.
    pub fn from_brush(
        brush: &Brush,
        t0: f64,
        pose0: &Isometry3<f64>,
        t1: f64,
        pose1: &Isometry3<f64>,
    ) -> Result<Self, ContactError> {
        for (pose, at) in [(pose0, "t0"), (pose1, "t1")] {
            let coords = pose
                .translation
                .vector
                .iter()
                .chain(pose.rotation.coords.iter());
            if let Some(&x) = coords.into_iter().find(|x| !x.is_finite()) {
                return Err(ContactError::NonFinite {
                    what: format!("tool pose at {at}"),
                    value: x,
                });
            }
        }
        TeethMotion::new(
            t0,
            brush.teeth_at(pose0).collect(),
            t1,
            brush.teeth_at(pose1).collect(),
        )
    }

    /// The same motion for the teeth `keep` only (indices into this motion, in the order
    /// given); an index out of range is a [`ContactError::TeethCount`].
    pub fn subset(&self, keep: &[usize]) -> Result<Self, ContactError> {
        if let Some(&k) = keep.iter().find(|&&k| k >= self.len()) {
            return Err(ContactError::TeethCount {
                start: self.len(),
                end: k + 1,
            });
        }
        Ok(TeethMotion {
            t0: self.t0,
            duration: self.duration,
            start: keep.iter().map(|&k| self.start[k]).collect(),
            end: keep.iter().map(|&k| self.end[k]).collect(),
            groups: self
                .groups
                .as_ref()
                .map(|g| keep.iter().map(|&k| g[k]).collect()),
        })
    }

    /// These teeth followed by `other`'s (e.g. a brush's and a strand's neighbours, see
    /// [`super::neighbours`]): both over the same frame, or either held still (its teeth then
    /// stay still over the other's frame).
    pub fn join(&self, other: &TeethMotion) -> Result<Self, ContactError> {
        let frame = match (self.duration == 0.0, other.duration == 0.0) {
            (true, _) => other.frame(),
            (false, true) => self.frame(),
            (false, false) if self.frame() == other.frame() => self.frame(),
            _ => {
                let (t0, t1) = other.frame();
                return Err(ContactError::FrameMismatch {
                    frame: self.frame(),
                    other: (t0, t1),
                });
            }
        };
        // Groups stay apart: the other's are numbered after this one's.
        let groups = (self.groups.is_some() || other.groups.is_some()).then(|| {
            let own: Vec<usize> = (0..self.len()).map(|k| self.group(k)).collect();
            let offset = own.iter().max().map_or(0, |g| g + 1);
            let theirs = (0..other.len()).map(|k| offset + other.group(k));
            own.iter().copied().chain(theirs).collect()
        });
        Ok(TeethMotion {
            t0: frame.0,
            duration: frame.1 - frame.0,
            start: [&self.start[..], &other.start[..]].concat(),
            end: [&self.end[..], &other.end[..]].concat(),
            groups,
        })
    }

    /// The same teeth with tooth `k` part of body `groups[k]`: the consecutive chords of one
    /// neighbour strand. Where two teeth of one body touch the strand at nearly the same place
    /// (a crossing at or near the vertex shared by two chords), only the deeper contact acts,
    /// so that the union of the capsules, not each capsule, is what the strand meets.
    pub fn grouped(mut self, groups: Vec<usize>) -> Result<Self, ContactError> {
        if groups.len() != self.len() {
            return Err(ContactError::TeethCount {
                start: self.len(),
                end: groups.len(),
            });
        }
        self.groups = Some(groups);
        Ok(self)
    }

    /// The body of tooth `k` (its own index unless grouped).
    pub fn group(&self, k: usize) -> usize {
        self.groups.as_ref().map_or(k, |g| g[k])
    }

    /// Whether the teeth were grouped into bodies.
    pub fn is_grouped(&self) -> bool {
        self.groups.is_some()
    }

    /// Number of teeth.
    pub fn len(&self) -> usize {
        self.start.len()
    }

    /// Whether there are no teeth.
    pub fn is_empty(&self) -> bool {
        self.start.is_empty()
    }

    /// The frame `(t0, t1)` (s); `t0 == t1` for teeth held still.
    pub fn frame(&self) -> (f64, f64) {
        (self.t0, self.t0 + self.duration)
    }

    /// Tooth `k` at time `t` (s).
    ///
    /// # Panics
    /// If `k >= self.len()`.
    pub fn tooth(&self, k: usize, t: f64) -> ToothState {
        let (c0, c1) = (&self.start[k], &self.end[k]);
        let (a0, b0) = (c0.a.coords, c0.b.coords);
        if self.duration == 0.0 {
            return ToothState {
                a: a0,
                b: b0,
                va: Vector3::zeros(),
                vb: Vector3::zeros(),
                radius: c0.radius,
            };
        }
        let va = (c1.a.coords - a0) / self.duration;
        let vb = (c1.b.coords - b0) / self.duration;
        let dt = t - self.t0;
        ToothState {
            a: a0 + va * dt,
            b: b0 + vb * dt,
            va,
            vb,
            radius: c0.radius,
        }
    }
}

/// A capsule with finite axis ends and a finite radius `>= 0`.
fn check_capsule(c: &Capsule, tooth: usize, at: &str) -> Result<(), ContactError> {
    for (name, p) in [("a", &c.a), ("b", &c.b)] {
        if let Some(&x) = p.iter().find(|x| !x.is_finite()) {
            return Err(ContactError::NonFinite {
                what: format!("tooth {tooth} axis end {name} at {at}"),
                value: x,
            });
        }
    }
    if !(c.radius.is_finite() && c.radius >= 0.0) {
        return Err(ContactError::Radius {
            what: format!("tooth {tooth} at {at}"),
            value: c.radius,
        });
    }
    Ok(())
}

/// A strand's centreline in one state `q`: any point and tangent in O(1) after an O(N) pass.
pub struct Centreline<'a> {
    model: &'a StrandModel,
    q: &'a [f64],
    /// Arclength of each segment start and of the tip (m), `N + 1` entries.
    starts: Vec<f64>,
    /// Placement at each segment start (and the tip).
    placements: Vec<Placement<f64>>,
}

impl<'a> Centreline<'a> {
    /// The centreline of `model` at curvatures `q` (`2N` entries, rad/m).
    pub fn new(model: &'a StrandModel, q: &'a [f64]) -> Self {
        Centreline {
            model,
            q,
            starts: model.segment_starts(),
            placements: placements(model, q),
        }
    }

    /// Total length `L` (m).
    pub fn length(&self) -> f64 {
        self.starts[self.starts.len() - 1]
    }

    /// The segment holding arclength `s` (m): a segment start belongs to that segment, as in
    /// [`StrandModel::locate`].
    pub fn segment_of(&self, s: f64) -> usize {
        let n = self.model.segments();
        self.starts[1..n].partition_point(|&x| x <= s)
    }

    /// The start of segment `k` (m), or the tip for `k = N`.
    pub fn vertex(&self, k: usize) -> Vector3<f64> {
        Vector3::from(self.placements[k].point.values())
    }

    /// Point (m) and unit tangent `n0` at arclength `s` (m, clamped to `[0, L]`); a segment
    /// start belongs to that segment, as in [`StrandModel::locate`].
    pub fn at(&self, s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let seg = self.segment_of(s);
        let u = (s - self.starts[seg]).clamp(0.0, self.model.lengths[seg]);
        self.in_segment(seg, u)
    }

    /// Point and unit tangent at local arclength `u` (m) of segment `seg`.
    fn in_segment(&self, seg: usize, u: f64) -> (Vector3<f64>, Vector3<f64>) {
        let map = Darboux::of(self.model, self.q, seg).map(u);
        let at = self.placements[seg].then(&map);
        (
            Vector3::from(at.point.values()),
            Vector3::from(at.frame.col(0).values()),
        )
    }
}

/// Arclengths (m, increasing) of the local minima of the distance between `tooth`'s axis and
/// the centreline that lie within `reach` (m) of the axis. See the module documentation.
pub fn distance_minima(line: &Centreline<'_>, tooth: &ToothState, reach: f64) -> Vec<f64> {
    let model = line.model;
    // Distances of the segment ends: every point P of a segment of length l from A to B has
    // |P - A| + |P - B| <= l, so its distance to the tooth is at least (d_A + d_B - l) / 2.
    let ends: Vec<f64> = line
        .placements
        .iter()
        .map(|p| tooth.distance(&Vector3::from(p.point.values())))
        .collect();
    let mut found = Vec::new();
    // Samples (s, distance) of a run of consecutive segments near the tooth.
    let mut run: Vec<(f64, f64)> = Vec::new();
    for (seg, &l) in model.lengths.iter().enumerate() {
        if 0.5 * (ends[seg] + ends[seg + 1] - l) > reach {
            scan_run(line, tooth, reach, &run, &mut found);
            run.clear();
            continue;
        }
        // Turning angle of the segment, |w| l, from its curvature coordinates.
        let per = model.coords_per_segment();
        let w = line.q[per * seg..per * (seg + 1)]
            .iter()
            .map(|k| k * k)
            .sum::<f64>()
            .sqrt();
        let turn = l * w / MAX_TURN;
        let intervals = (turn.ceil() as usize).clamp(2, MAX_SAMPLES);
        // The start of a segment is the end of the previous one, already sampled in a run.
        let first = usize::from(!run.is_empty());
        for i in first..=intervals {
            let u = l * i as f64 / intervals as f64;
            let d = match i {
                0 => ends[seg],
                _ if i == intervals => ends[seg + 1],
                _ => tooth.distance(&line.in_segment(seg, u).0),
            };
            run.push((line.starts[seg] + u, d));
        }
    }
    scan_run(line, tooth, reach, &run, &mut found);
    found.sort_by(f64::total_cmp);
    let same = SAME_MINIMUM * line.length();
    found.dedup_by(|b, a| (*b - *a).abs() <= same);
    found
}

/// Refines every sampled local minimum of `run` that may lie within `reach` into `found`.
fn scan_run(
    line: &Centreline<'_>,
    tooth: &ToothState,
    reach: f64,
    run: &[(f64, f64)],
    found: &mut Vec<f64>,
) {
    for (j, &(s, d)) in run.iter().enumerate() {
        let left = j.checked_sub(1).map(|i| run[i]);
        let right = run.get(j + 1).copied();
        if left.is_some_and(|(_, dl)| d > dl) || right.is_some_and(|(_, dr)| d > dr) {
            continue;
        }
        let lo = left.map_or(s, |x| x.0);
        let hi = right.map_or(s, |x| x.0);
        // Distance changes at most as fast as arclength: beyond this no point in [lo, hi] is
        // within reach.
        if d - (s - lo).max(hi - s) > reach {
            continue;
        }
        let best = refine(line, tooth, lo, s, hi);
        if tooth.distance(&line.at(best).0) <= reach {
            found.push(best);
        }
    }
}

/// The minimiser of the distance on `[lo, hi]` around the sampled minimum `mid`.
fn refine(line: &Centreline<'_>, tooth: &ToothState, lo: f64, mid: f64, hi: f64) -> f64 {
    // d/ds of half the squared distance to the (convex) axis segment.
    let slope = |s: f64| {
        let (r, t) = line.at(s);
        (r - tooth.closest(&r).1).dot(&t)
    };
    let g_mid = slope(mid);
    if g_mid == 0.0 {
        return mid;
    }
    let (a, b) = if g_mid > 0.0 { (lo, mid) } else { (mid, hi) };
    if a == b {
        // Increasing from the first sample of a run, or decreasing to its last: an end.
        return mid;
    }
    let (ga, gb) = (slope(a), slope(b));
    if ga < 0.0 && gb > 0.0 {
        return regula_falsi(slope, a, b, ga, gb, ARCLENGTH_TOLERANCE * line.length());
    }
    // No sign change where the samples promised one (a wiggle between samples): search.
    golden_section(|s| tooth.distance(&line.at(s).0), lo, hi)
}

/// A root of `g` in `[a, b]` with `g(a) < 0 < g(b)`, by the Illinois variant of regula falsi.
fn regula_falsi(
    g: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    mut gb: f64,
    tol: f64,
) -> f64 {
    let mut side = 0i8;
    let mut prev = a;
    for _ in 0..100 {
        let c = (a * gb - b * ga) / (gb - ga);
        let gc = g(c);
        if gc == 0.0 || (c - prev).abs() <= tol {
            return c;
        }
        prev = c;
        if gc < 0.0 {
            (a, ga) = (c, gc);
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        } else {
            (b, gb) = (c, gc);
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + b)
}

/// The minimiser of `f` on `[lo, hi]` by golden-section search (to rounding of the bracket).
fn golden_section(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - ratio * (hi - lo);
    let mut x2 = lo + ratio * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..80 {
        if f1 <= f2 {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - ratio * (hi - lo);
            f1 = f(x1);
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + ratio * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 <= f2 {
        x1
    } else {
        x2
    }
}
