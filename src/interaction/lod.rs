//! Level of detail for the simulation loop: which strands are integrated in a frame.
//!
//! A head has hundreds of guides and the brush touches a few. A strand far from the brush
//! that is not moving is at rest at an equilibrium (the loop starts every strand at its static
//! equilibrium under gravity), so integrating it only confirms that it stays where it is. Such a
//! strand sleeps: its state is held and its time moves on without a solver step. It wakes when
//! the brush's sweep over the frame, or a moving awake strand, comes within a margin of its
//! bounding sphere, and continues from the held state. Because a strand is put to sleep only
//! when every centreline sample has moved slower than [`LodConfig::sleep_speed`] for
//! [`LodConfig::calm_time`], the state it wakes from differs from the state a full simulation
//! would have by at most that drift: waking does not pop. What it costs in accuracy against
//! simulating everything is measured, not assumed (`benches/head_lod.rs`, README).
//!
//! Distances are in m, speeds in m/s, times in s.

use nalgebra::Vector3;

/// When strands sleep and wake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LodConfig {
    /// Simulate every strand in every frame (no level of detail).
    pub everything: bool,
    /// A sleeping strand wakes when the brush's sweep (teeth included) or a moving awake strand
    /// comes within this distance of its bounding sphere (m). Covers what the brush travels in a
    /// few frames (0.5 m/s x 20 ms = 1 cm), so a strand is awake before it is touched.
    pub wake_margin: f64,
    /// An awake strand may sleep only beyond this distance from the brush (m); larger than
    /// [`wake_margin`](Self::wake_margin) so a strand at the border does not flicker.
    pub sleep_margin: f64,
    /// An awake strand counts as calm while every centreline sample moves slower than this
    /// (m/s). 1 mm/s over a 20 ms frame is 20 um, a third of a fibre's diameter.
    pub sleep_speed: f64,
    /// A strand sleeps after being calm (and far from the brush) for this long (s): long enough
    /// for its swing to have decayed, not only to pass a turning point.
    pub calm_time: f64,
}

impl Default for LodConfig {
    fn default() -> Self {
        LodConfig {
            everything: false,
            wake_margin: 0.02,
            sleep_margin: 0.04,
            sleep_speed: 1e-3,
            calm_time: 0.3,
        }
    }
}

/// A [`LodConfig`] value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("level of detail: {field} = {value} is invalid: {why}")]
pub struct LodError {
    /// The option.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// The rule it breaks.
    pub why: &'static str,
}

impl LodConfig {
    /// Checks every option; the error names the first bad one.
    pub fn validate(&self) -> Result<(), LodError> {
        let finite_positive = |field, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(LodError {
                    field,
                    value,
                    why: "must be finite and >= 0",
                })
            }
        };
        finite_positive("wake_margin", self.wake_margin)?;
        finite_positive("sleep_margin", self.sleep_margin)?;
        finite_positive("sleep_speed", self.sleep_speed)?;
        finite_positive("calm_time", self.calm_time)?;
        if self.sleep_margin < self.wake_margin {
            return Err(LodError {
                field: "sleep_margin",
                value: self.sleep_margin,
                why: "must be >= wake_margin (a strand must not sleep where it would wake)",
            });
        }
        Ok(())
    }
}

/// A sphere that holds a strand's sampled centreline (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Centre (m).
    pub centre: Vector3<f64>,
    /// Radius (m), the strand's own tube included.
    pub radius: f64,
}

impl Bounds {
    /// The sphere around the axis-aligned box of `points`, grown by `tube` (m). Not the smallest
    /// sphere, but within a factor sqrt(3) of it and O(n); `None` without points.
    pub fn of(points: impl IntoIterator<Item = Vector3<f64>>, tube: f64) -> Option<Self> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let (lo, hi) = it.fold((first, first), |(lo, hi), p| (lo.inf(&p), hi.sup(&p)));
        let centre = 0.5 * (lo + hi);
        Some(Bounds {
            centre,
            radius: 0.5 * (hi - lo).norm() + tube,
        })
    }

    /// Distance (m) between this sphere and the segment `a`-`b` thickened by `reach`; zero or
    /// negative when they overlap.
    pub fn gap_to_segment(&self, a: &Vector3<f64>, b: &Vector3<f64>, reach: f64) -> f64 {
        let ab = b - a;
        let len2 = ab.norm_squared();
        let u = if len2 > 0.0 {
            ((self.centre - a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (self.centre - (a + ab * u)).norm() - self.radius - reach
    }

    /// Distance (m) between two spheres; zero or negative when they overlap.
    pub fn gap(&self, other: &Bounds) -> f64 {
        (self.centre - other.centre).norm() - self.radius - other.radius
    }
}

/// The brush over one frame: its reference point moves from `from` to `to`; every tooth lies
/// within `reach` of that path (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    /// Tool point at the frame's start (m).
    pub from: Vector3<f64>,
    /// Tool point at the frame's end (m).
    pub to: Vector3<f64>,
    /// Largest distance of a tooth's surface from the tool point (m).
    pub reach: f64,
}

/// What one strand looks like to the level of detail in a frame: spheres around consecutive
/// pieces of its sampled centreline (a sphere around a whole 10 cm strand would be 5 cm in
/// radius, and every neighbour would lie within it), and how fast it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct StrandView {
    /// A sphere around the whole strand (a quick rejection before the pieces).
    pub whole: Bounds,
    /// Spheres around its pieces, root to tip.
    pub pieces: Vec<Bounds>,
    /// Largest speed of a centreline sample over the last frame (m/s); zero while asleep.
    pub speed: f64,
}

impl StrandView {
    /// The view of a centreline sampled at `points` (m, root to tip), cut into pieces of
    /// `per_piece` intervals (consecutive pieces share their end point), with the strand's
    /// tube radius `tube` (m). `None` without points.
    pub fn of(points: &[Vector3<f64>], per_piece: usize, tube: f64, speed: f64) -> Option<Self> {
        let whole = Bounds::of(points.iter().copied(), tube)?;
        let step = per_piece.max(1);
        let pieces = (0..points.len().saturating_sub(1).max(1))
            .step_by(step)
            .filter_map(|k| {
                let end = (k + step + 1).min(points.len());
                Bounds::of(points[k..end].iter().copied(), tube)
            })
            .collect();
        Some(StrandView {
            whole,
            pieces,
            speed,
        })
    }

    /// A view that is everywhere (a strand with no samples yet): it always wakes.
    pub fn everywhere() -> Self {
        let whole = Bounds {
            centre: Vector3::zeros(),
            radius: f64::INFINITY,
        };
        StrandView {
            whole,
            pieces: vec![whole],
            speed: 0.0,
        }
    }

    /// Whether some piece comes within `margin` (m) of the segment `a`-`b` thickened by
    /// `reach`.
    pub fn near_segment(
        &self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        reach: f64,
        margin: f64,
    ) -> bool {
        self.whole.gap_to_segment(a, b, reach) <= margin
            && self
                .pieces
                .iter()
                .any(|p| p.gap_to_segment(a, b, reach) <= margin)
    }

    /// Whether some piece of each comes within `margin` (m) of the other.
    pub fn near(&self, other: &StrandView, margin: f64) -> bool {
        self.whole.gap(&other.whole) <= margin
            && self
                .pieces
                .iter()
                .any(|p| other.pieces.iter().any(|o| p.gap(o) <= margin))
    }
}

/// The awake set, updated once per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Lod {
    config: LodConfig,
    awake: Vec<bool>,
    /// Calm time accumulated by each awake strand (s).
    calm: Vec<f64>,
}

/// Strands whose state changed in an [`Lod::update`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Changes {
    /// Strands that woke: integrate them from their held state.
    pub woke: Vec<usize>,
    /// Strands that fell asleep: hold their state.
    pub slept: Vec<usize>,
}

impl Lod {
    /// `strands` strands, all asleep (they start at rest at their equilibrium), or all awake
    /// when the configuration simulates everything.
    pub fn new(config: LodConfig, strands: usize) -> Result<Self, LodError> {
        config.validate()?;
        Ok(Lod {
            config,
            awake: vec![config.everything; strands],
            calm: vec![0.0; strands],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &LodConfig {
        &self.config
    }

    /// Whether strand `i` is integrated.
    pub fn is_awake(&self, i: usize) -> bool {
        self.awake.get(i).copied().unwrap_or(true)
    }

    /// How many strands are awake.
    pub fn awake_count(&self) -> usize {
        self.awake.iter().filter(|&&a| a).count()
    }

    /// Wakes strand `i` (the paper law's held strand, whatever its distance); returns whether
    /// it was asleep.
    pub fn wake(&mut self, i: usize) -> bool {
        match self.awake.get_mut(i) {
            Some(a) if !*a => {
                *a = true;
                self.calm[i] = 0.0;
                true
            }
            _ => false,
        }
    }

    /// Wakes every strand (a reset, a hair type switch: all strands restart).
    pub fn wake_all(&mut self) {
        self.awake.fill(true);
        self.calm.fill(0.0);
    }

    /// Puts every strand to sleep (all of them have just been placed at rest at an
    /// equilibrium), unless the configuration simulates everything.
    pub fn sleep_all(&mut self) {
        self.awake.fill(self.config.everything);
        self.calm.fill(0.0);
    }

    /// Decides the awake set for the next frame, of length `dt` (s), from the brush's sweep
    /// (`None`: no brush) and each strand's view at the frame's start.
    ///
    /// Puts to sleep every awake strand that has been calm for [`LodConfig::calm_time`] and
    /// lies beyond [`LodConfig::sleep_margin`] of the sweep and beyond the wake margin of every
    /// moving strand; wakes every sleeping strand within [`LodConfig::wake_margin`] of the sweep
    /// or of an awake strand that moves (one the brush moves can push its neighbours). Waking
    /// spreads one neighbour per frame, only through strands that actually move: on a head
    /// every strand's sphere touches its neighbours', and waking them all at once would wake
    /// the head. A pushed strand moves by its speed times the frame (micrometres), far less
    /// than the margin, so the wave keeps ahead of the motion.
    pub fn update(&mut self, dt: f64, sweep: Option<&Sweep>, views: &[StrandView]) -> Changes {
        let mut changes = Changes::default();
        if self.config.everything || views.len() != self.awake.len() {
            // Everything, or a strand count that does not match (a programming error upstream):
            // simulating everything is always correct.
            for (i, a) in self.awake.iter_mut().enumerate() {
                if !*a {
                    *a = true;
                    changes.woke.push(i);
                }
            }
            return changes;
        }
        let near_brush = |v: &StrandView, margin: f64| {
            sweep.is_some_and(|s| v.near_segment(&s.from, &s.to, s.reach, margin))
        };
        let c = self.config;
        let moving: Vec<usize> = (0..views.len())
            .filter(|&i| self.awake[i] && views[i].speed >= c.sleep_speed)
            .collect();
        let near_moving = |i: usize| {
            moving
                .iter()
                .any(|&j| j != i && views[i].near(&views[j], c.wake_margin))
        };
        for (i, v) in views.iter().enumerate() {
            if self.awake[i] {
                self.calm[i] = if v.speed < c.sleep_speed {
                    self.calm[i] + dt
                } else {
                    0.0
                };
                if self.calm[i] >= c.calm_time && !near_brush(v, c.sleep_margin) && !near_moving(i)
                {
                    self.awake[i] = false;
                    self.calm[i] = 0.0;
                    changes.slept.push(i);
                }
            } else if near_brush(v, c.wake_margin) || near_moving(i) {
                self.awake[i] = true;
                self.calm[i] = 0.0;
                changes.woke.push(i);
            }
        }
        changes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strand whose samples fill a sphere of radius 1 cm around (x, 0, 0) (two samples on a
    /// diameter along z: one piece).
    fn view(x: f64, speed: f64) -> StrandView {
        let pts = [Vector3::new(x, 0.0, 0.01), Vector3::new(x, 0.0, -0.01)];
        StrandView::of(&pts, 1, 0.0, speed).unwrap()
    }

    fn sweep_at(x: f64) -> Sweep {
        Sweep {
            from: Vector3::new(x, -0.05, 0.0),
            to: Vector3::new(x, 0.05, 0.0),
            reach: 0.005,
        }
    }

    #[test]
    fn bounds_hold_their_points_and_measure_gaps() {
        let pts = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, -0.1),
            Vector3::new(0.03, 0.0, -0.05),
        ];
        let b = Bounds::of(pts, 1e-4).unwrap();
        for p in pts {
            assert!((p - b.centre).norm() <= b.radius - 1e-4 + 1e-15);
        }
        // Segment along y through x = 1: the centre is at x = 0.015, so the gap is
        // 1 - 0.015 - radius - reach exactly.
        let a = Vector3::new(1.0, -1.0, -0.05);
        let c = Vector3::new(1.0, 1.0, -0.05);
        let gap = b.gap_to_segment(&a, &c, 0.002);
        assert!((gap - (1.0 - 0.015 - b.radius - 0.002)).abs() < 1e-15);
        assert!(Bounds::of(std::iter::empty(), 0.0).is_none());
    }

    #[test]
    fn pieces_tell_apart_long_strands_whose_whole_spheres_overlap() {
        // Two straight 10 cm strands hanging 2 cm apart, sampled every 2.5 mm, cut into 1 cm
        // pieces (radius 5 mm): their whole spheres (radius 5 cm) overlap, their pieces are
        // 2 - 0.5 - 0.5 = 1 cm apart.
        let strand = |x: f64| -> Vec<Vector3<f64>> {
            (0..=40)
                .map(|k| Vector3::new(x, 0.0, -0.0025 * k as f64))
                .collect()
        };
        let a = StrandView::of(&strand(0.0), 4, 0.0, 0.0).unwrap();
        let b = StrandView::of(&strand(0.02), 4, 0.0, 0.0).unwrap();
        assert_eq!(a.pieces.len(), 10);
        assert!(a.whole.gap(&b.whole) < 0.0);
        assert!(!a.near(&b, 0.009));
        assert!(a.near(&b, 0.011));
        // A tooth along y level with the last piece's centre (z = -9.5 cm), 1.5 cm to the side:
        // 1.5 - 0.5 = 1 cm from that piece, sqrt(1.5^2 + 1^2) - 0.5 = 1.3 cm from the next.
        let (p, q) = (
            Vector3::new(0.015, -0.01, -0.095),
            Vector3::new(0.015, 0.01, -0.095),
        );
        assert!(a.near_segment(&p, &q, 0.0, 0.0101));
        assert!(!a.near_segment(&p, &q, 0.0, 0.0099));
        assert!(StrandView::everywhere().near(&a, 0.0));
    }

    #[test]
    fn only_strands_near_the_brush_wake() {
        let mut lod = Lod::new(LodConfig::default(), 3).unwrap();
        // Bounds radius 1 cm, reach 5 mm, wake margin 2 cm: a centre within 3.5 cm of the
        // sweep's line wakes.
        let views = [view(0.0, 0.0), view(0.034, 0.0), view(0.036, 0.0)];
        let ch = lod.update(0.01, Some(&sweep_at(0.0)), &views);
        assert_eq!(ch.woke, vec![0, 1]);
        assert_eq!(lod.awake_count(), 2);
        assert!(!lod.is_awake(2));
    }

    #[test]
    fn a_moving_strand_wakes_its_neighbours_one_per_frame_and_a_still_one_does_not() {
        let mut lod = Lod::new(LodConfig::default(), 3).unwrap();
        // Chain 0 - 1 - 2, 3.5 cm between centres (gap 1.5 cm: within the 2 cm wake margin).
        // The brush at x = -2 cm wakes 0 only (gap to 1: 5.5 - 1 - 0.5 = 4 cm).
        let mut views = [view(0.0, 0.0), view(0.035, 0.0), view(0.07, 0.0)];
        let brush = sweep_at(-0.02);
        assert_eq!(lod.update(0.01, Some(&brush), &views).woke, vec![0]);
        // 0 is awake but still: it wakes nobody.
        assert!(lod.update(0.01, Some(&brush), &views).woke.is_empty());
        // 0 moves: it wakes 1, not yet 2; when 1 moves, it wakes 2.
        views[0].speed = 5e-3;
        assert_eq!(lod.update(0.01, Some(&brush), &views).woke, vec![1]);
        views[1].speed = 2e-3;
        assert_eq!(lod.update(0.01, Some(&brush), &views).woke, vec![2]);
        assert_eq!(lod.awake_count(), 3);
    }

    #[test]
    fn a_strand_sleeps_only_when_calm_for_long_enough_and_far_from_the_brush() {
        let c = LodConfig::default();
        let mut lod = Lod::new(c, 1).unwrap();
        lod.wake_all();
        let dt = 0.01;
        let far = sweep_at(1.0);
        // Moving: never sleeps.
        for _ in 0..100 {
            assert!(lod
                .update(dt, Some(&far), &[view(0.0, 2e-3)])
                .slept
                .is_empty());
        }
        // Calm: sleeps after calm_time (0.3 s = 30 frames of 10 ms), not before.
        let mut frames = 0;
        while lod.is_awake(0) {
            lod.update(dt, Some(&far), &[view(0.0, 1e-4)]);
            frames += 1;
            assert!(frames <= 31, "still awake after {frames} calm frames");
        }
        assert!(frames >= 30, "slept after {frames} calm frames");
        // Calm but within the sleep margin (gap 3 cm < 4 cm) of the brush: stays awake.
        lod.wake_all();
        for _ in 0..100 {
            lod.update(dt, Some(&sweep_at(0.045)), &[view(0.0, 0.0)]);
        }
        assert!(lod.is_awake(0));
    }

    #[test]
    fn everything_keeps_every_strand_awake() {
        let c = LodConfig {
            everything: true,
            ..LodConfig::default()
        };
        let mut lod = Lod::new(c, 2).unwrap();
        assert_eq!(lod.awake_count(), 2);
        for _ in 0..100 {
            lod.update(0.01, None, &[view(0.0, 0.0), view(1.0, 0.0)]);
        }
        assert_eq!(lod.awake_count(), 2);
    }

    #[test]
    fn bad_options_are_refused_by_name() {
        let bad = |f: fn(&mut LodConfig)| {
            let mut c = LodConfig::default();
            f(&mut c);
            Lod::new(c, 1).unwrap_err().field
        };
        assert_eq!(bad(|c| c.wake_margin = f64::NAN), "wake_margin");
        assert_eq!(bad(|c| c.sleep_speed = -1.0), "sleep_speed");
        assert_eq!(bad(|c| c.calm_time = f64::INFINITY), "calm_time");
        assert_eq!(bad(|c| c.sleep_margin = 0.01), "sleep_margin");
    }
}
