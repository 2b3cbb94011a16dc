//! Brush–strand collision and the stick / comb / detach state machine of sec. 3.3.
//!
//! Free: the first tooth–strand collision attaches the tool to that strand at arclength `s_c`.
//! Attached: every update re-projects the attached tooth onto the same strand near the previous
//! `s_c` (a window that mostly moves forward), so the contact slides along the strand and never
//! jumps to another strand. Reaching the tip (`s_c >= L`), sliding back to the root (`s_c = 0`:
//! the tool has passed the root, where the strand cannot move and a damper on the tool's
//! velocity would be felt against the scalp), a detach request, an invalid input or a runaway
//! separation frees the tool. Released: the tool must leave contact with every strand
//! (and a short cooldown must pass) before it can attach again, so it does not snap straight back
//! onto the strand it has just combed out.

use super::brush::{closest_points_segments, Brush};
use nalgebra::{Isometry3, Point3, Vector3};

/// A strand centreline as the simulation exposes it for one update.
#[derive(Debug, Clone, Copy)]
pub struct Strand<'a> {
    /// Centreline vertices (m) from the root (s = 0) to the tip (s = L).
    pub points: &'a [Point3<f64>],
    /// Tangent `n0` at each vertex (same length as `points`); interpolated along segments.
    /// `None`: the polyline's segment directions are used.
    pub tangents: Option<&'a [Vector3<f64>]>,
    /// Velocity (m/s) of each vertex, to form the tool velocity relative to the strand.
    /// `None`: the strand velocity is unknown and [`Contact::strand_velocity`] is `None`.
    pub velocities: Option<&'a [Vector3<f64>]>,
}

impl<'a> Strand<'a> {
    /// A strand given only by its vertices.
    pub fn from_points(points: &'a [Point3<f64>]) -> Self {
        Strand {
            points,
            tangents: None,
            velocities: None,
        }
    }

    /// Cumulative arclength (m) at each vertex (first 0, last L).
    fn arclengths(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(self.points.len());
        let mut acc = 0.0;
        for (i, p) in self.points.iter().enumerate() {
            if i > 0 {
                acc += (p - self.points[i - 1]).norm();
            }
            s.push(acc);
        }
        s
    }

    fn is_valid(&self) -> bool {
        self.points.len() >= 2
            && self.points.iter().all(|p| p.iter().all(|c| c.is_finite()))
            && self.tangents.is_none_or(|t| t.len() == self.points.len())
            && self.velocities.is_none_or(|v| v.len() == self.points.len())
    }

    /// Point, unit tangent and velocity on segment `k` at fraction `w`.
    fn eval(&self, k: usize, w: f64) -> (Point3<f64>, Vector3<f64>, Option<Vector3<f64>>) {
        let (p0, p1) = (self.points[k], self.points[k + 1]);
        let point = p0 + (p1 - p0) * w;
        let segment_dir = p1 - p0;
        let tangent = match self.tangents {
            Some(t) => t[k] * (1.0 - w) + t[k + 1] * w,
            None => segment_dir,
        };
        let tangent = tangent
            .try_normalize(f64::MIN_POSITIVE)
            .or_else(|| segment_dir.try_normalize(f64::MIN_POSITIVE))
            .unwrap_or_else(Vector3::zeros);
        let velocity = self.velocities.map(|v| v[k] * (1.0 - w) + v[k + 1] * w);
        (point, tangent, velocity)
    }
}

/// Where the tool holds a strand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Index of the strand in the slice passed to [`ContactTracker::update`].
    pub strand: usize,
    /// Index of the brush tooth that holds it.
    pub tooth: usize,
    /// Arclength of the contact along the strand (m), from the root.
    pub s: f64,
    /// Strand length L (m) (polyline length) at the last update.
    pub length: f64,
    /// Contact point on the centreline (m); `F_hap` is applied to the strand here.
    pub point: Point3<f64>,
    /// Unit strand tangent `n0` at the contact (zero only for a degenerate strand).
    pub tangent: Vector3<f64>,
    /// Closest point on the tooth axis (m) (the tool side of the contact).
    pub tool_point: Point3<f64>,
    /// Distance between tooth axis and centreline (m).
    pub distance: f64,
    /// Strand velocity at the contact (m/s), when the strand provides velocities.
    pub strand_velocity: Option<Vector3<f64>>,
}

impl Contact {
    /// Tool velocity relative to the strand at the contact (m/s): `tool_velocity` minus the
    /// strand velocity (taken as zero when the strand provides none).
    pub fn relative_velocity(&self, tool_velocity: &Vector3<f64>) -> Vector3<f64> {
        tool_velocity - self.strand_velocity.unwrap_or_else(Vector3::zeros)
    }
}

/// Why an attached tool was freed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetachReason {
    /// The contact reached the tip: the strand has been combed over its whole length.
    Tip,
    /// The contact slid back to the root: the tool has moved past the strand's root (combing
    /// against the hair), where it touches the scalp, not the strand.
    Root,
    /// The user asked (detach button or [`ContactTracker::request_detach`]).
    Requested,
    /// The tool moved farther than [`ContactConfig::max_separation`] from the strand.
    Separated,
    /// The strand disappeared or became invalid (NaN, fewer than 2 vertices), or the pose was
    /// not finite.
    InvalidInput,
}

/// State of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactState {
    /// Not touching; the next collision attaches.
    Free,
    /// Stuck to a strand.
    Attached(Contact),
    /// Recently freed; must leave contact (and wait the cooldown) before attaching again.
    Released {
        /// Time of the release (s).
        since: f64,
        /// Why it was freed.
        reason: DetachReason,
    },
}

/// A state change reported by [`ContactTracker::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactEvent {
    /// The tool attached (first collision).
    Attached(Contact),
    /// The tool was freed.
    Detached {
        /// The last contact before the release.
        last: Contact,
        /// Why.
        reason: DetachReason,
    },
    /// The tool is free again and may attach on the next collision.
    Rearmed,
}

/// Tunables of the contact state machine (lengths in m, times in s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactConfig {
    /// Strand radius (m) added to the tooth radius in the collision test (hair: ~45 um).
    pub strand_radius: f64,
    /// How far (m) the contact may move back towards the root in one update; small, so the
    /// contact is monotone apart from jitter.
    pub max_backtrack: f64,
    /// How far (m) the contact may move towards the tip in one update; bounds the search so a
    /// curly strand looping back near the tooth cannot make the contact jump along it.
    pub max_advance: f64,
    /// `s_c >= L - tip_tolerance` (m) counts as reaching the tip, and `s_c <= tip_tolerance`,
    /// arrived at from farther along, as reaching the root.
    pub tip_tolerance: f64,
    /// Release when the tooth axis is farther than this (m) from the strand (a runaway);
    /// `f64::INFINITY` to stick whatever happens, as the paper does.
    pub max_separation: f64,
    /// Minimum time (s) in `Released` before re-arming.
    pub cooldown: f64,
    /// Whether re-arming also needs the tool out of contact with every strand.
    pub require_clearance: bool,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            strand_radius: 45e-6,
            max_backtrack: 0.002,
            // 1 m/s tool speed at a 100 Hz update still moves only 10 mm per update.
            max_advance: 0.02,
            tip_tolerance: 1e-6,
            max_separation: 0.05,
            cooldown: 0.1,
            require_clearance: true,
        }
    }
}

/// The brush plus its contact state machine.
#[derive(Debug, Clone)]
pub struct ContactTracker {
    brush: Brush,
    config: ContactConfig,
    state: ContactState,
    detach_pending: bool,
}

/// Best tooth–strand pair found by a search.
struct Hit {
    tooth: usize,
    segment: usize,
    w: f64,
    u: f64,
    distance: f64,
}

impl ContactTracker {
    /// A free tracker for `brush`.
    pub fn new(brush: Brush, config: ContactConfig) -> Self {
        ContactTracker {
            brush,
            config,
            state: ContactState::Free,
            detach_pending: false,
        }
    }

    /// The brush.
    pub fn brush(&self) -> &Brush {
        &self.brush
    }

    /// The configuration.
    pub fn config(&self) -> &ContactConfig {
        &self.config
    }

    /// Current state.
    pub fn state(&self) -> &ContactState {
        &self.state
    }

    /// The contact, when attached.
    pub fn contact(&self) -> Option<&Contact> {
        match &self.state {
            ContactState::Attached(c) => Some(c),
            _ => None,
        }
    }

    /// Asks to free the tool at the next [`update`](Self::update).
    pub fn request_detach(&mut self) {
        self.detach_pending = true;
    }

    /// Back to `Free` at once, forgetting any contact (e.g. after a scene reset).
    pub fn reset(&mut self) {
        self.state = ContactState::Free;
        self.detach_pending = false;
    }

    /// Advances the state machine to time `t` (s) with the tool at `pose` (tool frame to world)
    /// and the strands as they are now. `detach` is the detach request (e.g. the button state);
    /// while it is held the tool will not attach.
    pub fn update(
        &mut self,
        t: f64,
        pose: &Isometry3<f64>,
        strands: &[Strand<'_>],
        detach: bool,
    ) -> Option<ContactEvent> {
        let detach = detach || std::mem::take(&mut self.detach_pending);
        let pose_ok = pose.translation.vector.iter().all(|c| c.is_finite())
            && pose.rotation.coords.iter().all(|c| c.is_finite());
        match self.state {
            ContactState::Free => {
                if detach || !pose_ok {
                    return None;
                }
                let contact = self.first_collision(pose, strands)?;
                self.state = ContactState::Attached(contact);
                Some(ContactEvent::Attached(contact))
            }
            ContactState::Attached(prev) => {
                let release = |me: &mut Self, last: Contact, reason| {
                    me.state = ContactState::Released { since: t, reason };
                    Some(ContactEvent::Detached { last, reason })
                };
                if detach {
                    return release(self, prev, DetachReason::Requested);
                }
                let strand = match strands.get(prev.strand) {
                    Some(s) if pose_ok && s.is_valid() => s,
                    _ => return release(self, prev, DetachReason::InvalidInput),
                };
                let contact = self.slide(pose, strand, &prev);
                if contact.distance > self.config.max_separation {
                    return release(self, contact, DetachReason::Separated);
                }
                if contact.s >= contact.length - self.config.tip_tolerance {
                    return release(self, contact, DetachReason::Tip);
                }
                // Only arriving at the root releases: an attach right at the root holds.
                if contact.s <= self.config.tip_tolerance && prev.s > self.config.tip_tolerance {
                    return release(self, contact, DetachReason::Root);
                }
                self.state = ContactState::Attached(contact);
                None
            }
            ContactState::Released { since, .. } => {
                let cooled = t - since >= self.config.cooldown;
                let clear = !self.config.require_clearance
                    || !pose_ok
                    || self.first_collision(pose, strands).is_none();
                if cooled && clear {
                    self.state = ContactState::Free;
                    Some(ContactEvent::Rearmed)
                } else {
                    None
                }
            }
        }
    }

    /// The deepest tooth–strand collision (lowest strand index on ties), if any.
    fn first_collision(&self, pose: &Isometry3<f64>, strands: &[Strand<'_>]) -> Option<Contact> {
        let teeth: Vec<_> = self.brush.teeth_at(pose).collect();
        let reach = teeth.iter().map(|c| c.radius).fold(0.0, f64::max) + self.config.strand_radius;
        // Tool bounding box, grown by the contact reach, for a cheap per-strand reject.
        let mut lo = Point3::from(Vector3::repeat(f64::INFINITY));
        let mut hi = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
        for c in &teeth {
            lo = lo.inf(&c.a).inf(&c.b);
            hi = hi.sup(&c.a).sup(&c.b);
        }
        lo -= Vector3::repeat(reach);
        hi += Vector3::repeat(reach);

        let mut best: Option<(usize, Hit)> = None;
        for (si, strand) in strands.iter().enumerate() {
            if !strand.is_valid() {
                continue;
            }
            let s_lo = strand
                .points
                .iter()
                .fold(Point3::from(Vector3::repeat(f64::INFINITY)), |m, p| {
                    m.inf(p)
                });
            let s_hi = strand
                .points
                .iter()
                .fold(Point3::from(Vector3::repeat(f64::NEG_INFINITY)), |m, p| {
                    m.sup(p)
                });
            if (0..3).any(|i| s_hi[i] < lo[i] || s_lo[i] > hi[i]) {
                continue;
            }
            for (ti, tooth) in teeth.iter().enumerate() {
                for k in 0..strand.points.len() - 1 {
                    let (p, q) = (strand.points[k], strand.points[k + 1]);
                    let (u, w) = closest_points_segments(&tooth.a, &tooth.b, &p, &q);
                    let d = (tooth.axis_point(u) - (p + (q - p) * w)).norm();
                    if d <= tooth.radius + self.config.strand_radius
                        && best.as_ref().is_none_or(|(_, h)| d < h.distance)
                    {
                        best = Some((
                            si,
                            Hit {
                                tooth: ti,
                                segment: k,
                                w,
                                u,
                                distance: d,
                            },
                        ));
                    }
                }
            }
        }
        best.map(|(si, hit)| {
            let strand = &strands[si];
            let s = strand.arclengths();
            let length = *s.last().unwrap_or(&0.0);
            self.make_contact(si, strand, &s, length, pose, &hit)
        })
    }

    /// Re-projects the attached tooth onto the strand in the window
    /// `[s_prev - max_backtrack, s_prev + max_advance]`.
    fn slide(&self, pose: &Isometry3<f64>, strand: &Strand<'_>, prev: &Contact) -> Contact {
        let tooth = self.brush.teeth[prev.tooth].transformed(pose);
        let s = strand.arclengths();
        let length = *s.last().unwrap_or(&0.0);
        let lo = (prev.s - self.config.max_backtrack).clamp(0.0, length);
        let hi = (prev.s + self.config.max_advance).clamp(0.0, length);
        let mut best: Option<Hit> = None;
        for k in 0..strand.points.len() - 1 {
            let (s0, s1) = (s[k], s[k + 1]);
            if s1 < lo || s0 > hi || s1 <= s0 {
                continue;
            }
            // Restrict the segment to the window, then map the sub-segment parameter back.
            let (w_lo, w_hi) = (
                ((lo - s0) / (s1 - s0)).max(0.0),
                ((hi - s0) / (s1 - s0)).min(1.0),
            );
            let (p, q) = (strand.points[k], strand.points[k + 1]);
            let (a, b) = (p + (q - p) * w_lo, p + (q - p) * w_hi);
            let (u, v) = closest_points_segments(&tooth.a, &tooth.b, &a, &b);
            let w = w_lo + (w_hi - w_lo) * v;
            let d = (tooth.axis_point(u) - (p + (q - p) * w)).norm();
            let s_here = s0 + (s1 - s0) * w;
            // On (near) ties keep the candidate closest to the previous contact.
            let better = match &best {
                None => true,
                Some(h) => {
                    let s_best = s[h.segment] + (s[h.segment + 1] - s[h.segment]) * h.w;
                    d < h.distance - 1e-12
                        || (d <= h.distance + 1e-12
                            && (s_here - prev.s).abs() < (s_best - prev.s).abs())
                }
            };
            if better {
                best = Some(Hit {
                    tooth: prev.tooth,
                    segment: k,
                    w,
                    u,
                    distance: d,
                });
            }
        }
        match best {
            Some(hit) => self.make_contact(prev.strand, strand, &s, length, pose, &hit),
            // Zero-length window (degenerate strand): stay where we were.
            None => *prev,
        }
    }

    fn make_contact(
        &self,
        strand_index: usize,
        strand: &Strand<'_>,
        s: &[f64],
        length: f64,
        pose: &Isometry3<f64>,
        hit: &Hit,
    ) -> Contact {
        let (point, tangent, strand_velocity) = strand.eval(hit.segment, hit.w);
        let tooth = self.brush.teeth[hit.tooth].transformed(pose);
        Contact {
            strand: strand_index,
            tooth: hit.tooth,
            s: (s[hit.segment] + (s[hit.segment + 1] - s[hit.segment]) * hit.w).min(length),
            length,
            point,
            tangent,
            tool_point: tooth.axis_point(hit.u),
            distance: hit.distance,
            strand_velocity,
        }
    }
}
