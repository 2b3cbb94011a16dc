//! Passivity observer and controller (Hannaford and Ryu, "Time-domain passivity control of
//! haptic interfaces", IEEE T-RA 18(1), 2002) at the device port.
//!
//! The observer sums the energy the user has put into everything behind the device (virtual
//! coupling, simulated hair, sampling): `E = - sum f_k . (x_{k+1} - x_k)` (J), the work of
//! the force held during each tick against the device's displacement in that tick (exact
//! for a zero-order-held force; `f` is what the device rendered, so the guard's scaling is
//! included). A passive port keeps `E >= 0`. Before each force goes out the controller
//! predicts the tick's energy with the sensed velocity, `E - f . v T`; if that would be
//! negative it adds the damping `alpha = -(E - f . v T) / (|v|^2 T)` (N s/m), `f -> f - alpha
//! v`, which dissipates exactly the deficit, limited to `max_damping`. What `alpha` could not
//! take (the limit, or a prediction error of `v T` against the real displacement) stays in
//! `E` and is dissipated in the next ticks.
//!
//! The reserve restarts at every contact ([`reset_reserve`](PassivityController::reset_reserve)):
//! energy dissipated in an earlier contact (friction, the coupling's damper) would otherwise
//! let a later contact run active until that credit is used up, which for a long combing
//! session is joules against the millijoules of one contact. The price is conservative: a
//! strand still holding energy from the last contact that springs back into the next one is
//! damped as if it were active.

use nalgebra::Vector3;

/// What the controller did in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivityAction {
    /// Damping added (N s/m), 0 when the port stayed passive.
    pub damping: f64,
    /// Energy observed (J) when the force was decided.
    pub energy: f64,
}

/// Observer state and controller limits.
#[derive(Debug, Clone, PartialEq)]
pub struct PassivityController {
    max_damping: f64,
    enabled: bool,
    energy: f64,
    /// Energy the controller's damping removed (J).
    dissipated: f64,
    /// Ticks in which the observer found the port active before control (`E` predicted < 0).
    active_ticks: u64,
    /// Lowest energy observed (J).
    min_energy: f64,
    /// Device position (m) and force (N) of the last tick.
    last: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl PassivityController {
    /// A controller adding at most `max_damping` (N s/m; non-finite or negative: 0).
    /// `enabled = false` gives the observer alone (it still counts active ticks).
    pub fn new(max_damping: f64, enabled: bool) -> Self {
        PassivityController {
            max_damping: if max_damping.is_finite() {
                max_damping.max(0.0)
            } else {
                0.0
            },
            enabled,
            energy: 0.0,
            dissipated: 0.0,
            active_ticks: 0,
            min_energy: 0.0,
            last: None,
        }
    }

    /// Energy the user has put in so far (J).
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// The lowest [`energy`](Self::energy) seen (J): negative means the port was active.
    pub fn min_energy(&self) -> f64 {
        self.min_energy
    }

    /// Energy the controller dissipated (J).
    pub fn dissipated(&self) -> f64 {
        self.dissipated
    }

    /// Ticks in which the port would have been active without control.
    pub fn active_ticks(&self) -> u64 {
        self.active_ticks
    }

    /// Starts the observer's sum again from zero (at a new contact, see the module
    /// documentation), keeping the last tick's position and force so the next tick's work is
    /// still counted; the statistics ([`min_energy`](Self::min_energy) and the others) run on.
    pub fn reset_reserve(&mut self) {
        self.energy = 0.0;
    }

    /// Observes the device at `position` (m): adds the work of the last force over the
    /// displacement since the last tick. Non-finite positions are skipped (and break the
    /// chain, so the next good sample starts a new interval).
    pub fn observe(&mut self, position: &Vector3<f64>) {
        if !position.iter().all(|c| c.is_finite()) {
            self.last = None;
            return;
        }
        if let Some((x, f)) = self.last {
            let w = -f.dot(&(position - x));
            if w.is_finite() {
                self.energy += w;
                self.min_energy = self.min_energy.min(self.energy);
            }
        }
        self.last = Some((*position, Vector3::zeros()));
    }

    /// The force to request for `force` (N) with the device moving at `velocity` (m/s) over a
    /// tick of `dt` (s), and what was done.
    pub fn control(
        &mut self,
        force: &Vector3<f64>,
        velocity: &Vector3<f64>,
        dt: f64,
    ) -> (Vector3<f64>, PassivityAction) {
        let mut action = PassivityAction {
            damping: 0.0,
            energy: self.energy,
        };
        let finite = force.iter().chain(velocity.iter()).all(|c| c.is_finite());
        if !(finite && dt.is_finite() && dt > 0.0) {
            return (*force, action);
        }
        let predicted = self.energy - force.dot(velocity) * dt;
        let v2 = velocity.norm_squared();
        if predicted < 0.0 {
            self.active_ticks += 1;
            if self.enabled && v2 > 0.0 {
                let alpha = (-predicted / (v2 * dt)).min(self.max_damping);
                if alpha.is_finite() {
                    action.damping = alpha;
                    return (force - velocity * alpha, action);
                }
            }
        }
        (*force, action)
    }

    /// Records the force the device rendered this tick (N), after the guard, and the damping
    /// the controller added with the velocity it acted on (for the dissipation count).
    pub fn sent(
        &mut self,
        force: &Vector3<f64>,
        action: &PassivityAction,
        velocity: &Vector3<f64>,
        dt: f64,
    ) {
        if let Some((_, f)) = self.last.as_mut() {
            *f = if force.iter().all(|c| c.is_finite()) {
                *force
            } else {
                Vector3::zeros()
            };
        }
        let d = action.damping * velocity.norm_squared() * dt;
        if d.is_finite() {
            self.dissipated += d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spring of stiffness `k` sampled with a delay of `delay` ticks: the classic active
    /// rendering (the force lags the motion, so a cycle returns more than it took).
    fn delayed_spring(k: f64, delay: usize, enabled: bool) -> PassivityController {
        let dt = 1e-3;
        let mut pc = PassivityController::new(40.0, enabled);
        let mut history = vec![0.0; delay + 1];
        for i in 0..2000 {
            let t = i as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * 5.0;
            let x = 0.01 * (w * t).sin();
            let v = 0.01 * w * (w * t).cos();
            history.rotate_right(1);
            history[0] = x;
            let p = Vector3::new(x, 0.0, 0.0);
            pc.observe(&p);
            let f = Vector3::new(-k * history[delay], 0.0, 0.0);
            let vel = Vector3::new(v, 0.0, 0.0);
            let (f, a) = pc.control(&f, &vel, dt);
            pc.sent(&f, &a, &vel, dt);
        }
        pc
    }

    #[test]
    fn the_observer_sees_a_delayed_spring_generate_energy_and_the_controller_removes_it() {
        // 1000 N/m held 20 ms (a frame-rate update) on a 1 cm, 5 Hz oscillation.
        let off = delayed_spring(1000.0, 20, false);
        assert!(off.min_energy() < -1e-3, "observer: {}", off.min_energy());
        assert!(off.active_ticks() > 0);
        let on = delayed_spring(1000.0, 20, true);
        println!(
            "off: min {:e} J, end {:e} J; on: min {:e} J, end {:e} J, dissipated {:e} J",
            off.min_energy(),
            off.energy(),
            on.min_energy(),
            on.energy(),
            on.dissipated()
        );
        // Measured: -1.86 J uncontrolled; controlled, -4.3e-3 J at a velocity reversal, where
        // the damping limit binds (v -> 0), taken back in the next ticks, and 4e-19 J at the
        // end. Bounds: 1 % of the uncontrolled deficit (4x the measured), and rounding of a
        // ~1 J sum at the end.
        assert!(
            on.min_energy() > 0.01 * off.min_energy(),
            "controlled: {}",
            on.min_energy()
        );
        assert!(
            on.energy() > -1e-12,
            "controlled, at the end: {}",
            on.energy()
        );
        assert!(on.dissipated() > 0.0);
    }

    /// A damper held for `dissipative` ticks (building a reserve), then the delayed spring of
    /// the test above for 2000 ticks, with the reserve reset between the two or not; returns
    /// the controller and the lowest energy in the spring phase relative to its start.
    fn damper_then_delayed_spring(reset: bool) -> (PassivityController, f64) {
        let dt = 1e-3;
        let w = 2.0 * std::f64::consts::PI * 5.0;
        let mut pc = PassivityController::new(40.0, true);
        let step = |pc: &mut PassivityController, i: usize, force: &dyn Fn(f64) -> f64| {
            let t = i as f64 * dt;
            let (x, v) = (0.01 * (w * t).sin(), 0.01 * w * (w * t).cos());
            pc.observe(&Vector3::new(x, 0.0, 0.0));
            let vel = Vector3::new(v, 0.0, 0.0);
            let (f, a) = pc.control(&Vector3::new(force(t), 0.0, 0.0), &vel, dt);
            pc.sent(&f, &a, &vel, dt);
        };
        let damper = |t: f64| -5.0 * 0.01 * w * (w * t).cos();
        for i in 0..4000 {
            step(&mut pc, i, &damper);
        }
        if reset {
            pc.reset_reserve();
        }
        let e0 = pc.energy();
        let mut lowest = f64::INFINITY;
        let delay = 20.0 * dt;
        let spring = |t: f64| -1000.0 * 0.01 * (w * (t - delay)).sin();
        for i in 4000..6000 {
            step(&mut pc, i, &spring);
            lowest = lowest.min(pc.energy() - e0);
        }
        (pc, lowest)
    }

    #[test]
    fn a_reserve_from_an_earlier_contact_does_not_mask_an_active_one() {
        // 4 s of a 5 N s/m damper at 5 Hz, 1 cm, put in 0.99 J; the delayed spring then gives
        // back 1.9 J in 2 s uncontrolled (the test above). Measured: without the reset the
        // whole reserve is spent first (-0.99 J below the switch) before any damping is added;
        // with it, -4.3e-3 J at a velocity reversal, as for a fresh controller. Bounds: half
        // the reserve, and 1 % of the uncontrolled deficit as above (4.7x the measured).
        let (kept, lowest_kept) = damper_then_delayed_spring(false);
        let (reset, lowest_reset) = damper_then_delayed_spring(true);
        println!(
            "spring phase, lowest energy: reserve kept {lowest_kept:e} J, reset {lowest_reset:e} J; dissipated {:e} J and {:e} J",
            kept.dissipated(),
            reset.dissipated()
        );
        assert!(
            lowest_kept < -0.5,
            "the reserve did not mask: {lowest_kept}"
        );
        assert!(lowest_reset > -0.02, "reset: {lowest_reset}");
        assert!(reset.dissipated() > 1.0, "{}", reset.dissipated());
    }

    #[test]
    fn a_passive_rendering_is_left_alone() {
        // The same spring without delay on a zero-order hold gives back at most the O(k dx^2)
        // sampling error, and a damper is passive: with damping 5 N s/m no control is needed.
        let dt = 1e-3;
        let mut pc = PassivityController::new(40.0, true);
        for i in 0..2000 {
            let t = i as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * 5.0;
            let v = Vector3::new(0.01 * w * (w * t).cos(), 0.0, 0.0);
            let x = Vector3::new(0.01 * (w * t).sin(), 0.0, 0.0);
            pc.observe(&x);
            let (f, a) = pc.control(&(-v * 5.0), &v, dt);
            assert_eq!(f, -v * 5.0);
            pc.sent(&f, &a, &v, dt);
        }
        assert!(pc.energy() > 0.0);
        assert_eq!(pc.dissipated(), 0.0);
    }

    #[test]
    fn non_finite_input_is_skipped() {
        let mut pc = PassivityController::new(f64::NAN, true);
        pc.observe(&Vector3::new(f64::NAN, 0.0, 0.0));
        let (f, a) = pc.control(
            &Vector3::new(1.0, 0.0, 0.0),
            &Vector3::new(f64::NAN, 0.0, 0.0),
            1e-3,
        );
        assert_eq!(f, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(a.damping, 0.0);
        assert_eq!(pc.energy(), 0.0);
    }
}
