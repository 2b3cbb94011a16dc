//! Force safety: [`ForceGuard`] is the one filter every force passes before a device, and
//! [`SafeDevice`] the device wrapper that enforces it and zeroes the force on every way out.
//!
//! Rules, in the order applied by [`ForceGuard::filter`]:
//! 1. a latched fault (solver failure, device loss, exit) gives zero until cleared;
//! 2. a non-finite force or damping gives zero (counted);
//! 3. no contact gives zero (zero on detach);
//! 4. a simulation state older than the watchdog timeout gives zero;
//! 5. a damping above the device's passive limit scales the force by `max_damping / damping`;
//! 6. after any zero period the force ramps in linearly over `ramp_time`;
//! 7. the magnitude is clamped to `max_force` (direction kept).

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice};
use super::force::HapticCoefficients;
use nalgebra::Vector3;

/// Limits and timings of a [`ForceGuard`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardConfig {
    /// Largest force magnitude sent (N).
    pub max_force: f64,
    /// Largest effective damping (N s/m) of a viscous force law.
    pub max_damping: f64,
    /// Duration of the linear ramp-in after contact (or any zero period) (s).
    pub ramp_time: f64,
    /// Output zero when the simulation state is older than this (s).
    pub watchdog_timeout: f64,
}

impl GuardConfig {
    /// The device's limits, a 50 ms ramp and a 50 ms watchdog.
    ///
    /// 50 ms ramps a 12 N step at 240 N/s, slow enough not to feel like a kick yet well below
    /// the ~200 ms at which the delay becomes noticeable; 50 ms of stale state is 50 missed
    /// 1 kHz ticks, far beyond scheduling jitter.
    pub fn for_device(info: &DeviceInfo) -> Self {
        GuardConfig {
            max_force: if info.has_force { info.max_force } else { 0.0 },
            max_damping: info.max_damping,
            ramp_time: 0.05,
            watchdog_timeout: 0.05,
        }
    }

    /// The same with every value made safe: non-finite or negative limits become 0 (nothing is
    /// rendered), a non-finite ramp or timeout becomes 0.
    fn sanitized(self) -> Self {
        let nonneg = |x: f64| if x.is_finite() && x > 0.0 { x } else { 0.0 };
        GuardConfig {
            max_force: nonneg(self.max_force),
            max_damping: nonneg(self.max_damping),
            ramp_time: nonneg(self.ramp_time),
            watchdog_timeout: nonneg(self.watchdog_timeout),
        }
    }
}

/// Scales `c` so that its effective damping stays within `max_damping` (N s/m).
///
/// Both coefficients are scaled by the same factor, which keeps their ratio (the hair type's
/// across/along signature). Negative coefficients would inject energy and become 0; non-finite
/// ones give zero coefficients.
pub fn limit_damping(c: HapticCoefficients, max_damping: f64) -> HapticCoefficients {
    let none = HapticCoefficients {
        beta: 0.0,
        friction: 0.0,
    };
    // Check before clamping: `f64::max` would quietly turn a NaN into 0.
    if !c.effective_damping().is_finite() {
        return none;
    }
    let c = HapticCoefficients {
        beta: c.beta.max(0.0),
        friction: c.friction.max(0.0),
    };
    let b = c.effective_damping();
    let max_damping = if max_damping.is_finite() {
        max_damping.max(0.0)
    } else {
        0.0
    };
    if b > max_damping {
        c.scaled(max_damping / b)
    } else {
        c
    }
}

/// A reason to hold the force at zero until [`ForceGuard::clear_fault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The strand solver failed; its state cannot be trusted.
    SolverFailure,
    /// The device returned an error or stopped answering.
    DeviceLost,
    /// The application is shutting down.
    Exit,
    /// A panic was caught in the force computation.
    Panic,
}

/// One tick's force request to the guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceRequest {
    /// Force for the device (N): what the user feels (`-F_hap`).
    pub force: Vector3<f64>,
    /// Effective damping (N s/m) of the viscous law that produced `force`
    /// ([`HapticCoefficients::effective_damping`]); 0 for a non-viscous force.
    pub damping: f64,
    /// Whether the tool is attached to a strand; `false` gives zero force.
    pub in_contact: bool,
}

impl ForceRequest {
    /// No force, no contact.
    pub fn none() -> Self {
        ForceRequest {
            force: Vector3::zeros(),
            damping: 0.0,
            in_contact: false,
        }
    }

    /// A viscous force produced by `coefficients`, in contact.
    pub fn viscous(force: Vector3<f64>, coefficients: &HapticCoefficients) -> Self {
        ForceRequest {
            force,
            damping: coefficients.effective_damping(),
            in_contact: true,
        }
    }
}

/// What the guard did to one request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GuardOutcome {
    /// The request had a NaN or infinite component.
    pub non_finite: bool,
    /// The output is zero because of a latched fault.
    pub faulted: bool,
    /// The output is zero because the simulation state was stale.
    pub stale: bool,
    /// The force was scaled down for damping.
    pub damping_limited: bool,
    /// The force was being ramped in.
    pub ramping: bool,
    /// The magnitude was clamped to `max_force`.
    pub clamped: bool,
}

/// Counters since the guard was created.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GuardStats {
    /// Requests processed.
    pub requests: u64,
    /// Requests with a NaN/inf force or damping (replaced by zero).
    pub non_finite: u64,
    /// Requests clamped to `max_force`.
    pub clamped: u64,
    /// Requests scaled for damping.
    pub damping_limited: u64,
    /// Times the watchdog tripped (fresh to stale transitions).
    pub watchdog_trips: u64,
    /// Faults raised.
    pub faults: u64,
}

/// The single filter between force computation and device. See the module docs for the rules.
#[derive(Debug, Clone)]
pub struct ForceGuard {
    config: GuardConfig,
    /// Time of the last simulation update (s), on the caller's clock.
    sim_time: Option<f64>,
    /// Start of the current ramp (s); `None` while the output is held at zero.
    ramp_start: Option<f64>,
    fault: Option<Fault>,
    stale: bool,
    stats: GuardStats,
}

impl ForceGuard {
    /// A guard with `config` (sanitised: bad limits mean zero force). It starts with no
    /// simulation update, so it outputs zero until [`sim_updated`](Self::sim_updated).
    pub fn new(config: GuardConfig) -> Self {
        ForceGuard {
            config: config.sanitized(),
            sim_time: None,
            ramp_start: None,
            fault: None,
            stale: true,
            stats: GuardStats::default(),
        }
    }

    /// The effective configuration.
    pub fn config(&self) -> &GuardConfig {
        &self.config
    }

    /// Counters.
    pub fn stats(&self) -> &GuardStats {
        &self.stats
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// Feeds the watchdog: the simulation state that feeds the force was updated at `t` (s)
    /// (same clock as [`filter`](Self::filter)).
    pub fn sim_updated(&mut self, t: f64) {
        if t.is_finite() {
            self.sim_time = Some(self.sim_time.map_or(t, |old| old.max(t)));
        }
    }

    /// Latches `fault`: zero force until [`clear_fault`](Self::clear_fault).
    pub fn raise(&mut self, fault: Fault) {
        if self.fault.is_none() {
            self.stats.faults += 1;
        }
        self.fault = Some(fault);
        self.ramp_start = None;
    }

    /// Clears a latched fault; the force then ramps in again.
    pub fn clear_fault(&mut self) {
        self.fault = None;
    }

    /// Holds the ramp at its start, so the next non-zero output ramps in from zero.
    pub fn restart_ramp(&mut self) {
        self.ramp_start = None;
    }

    /// [`limit_damping`] with this guard's `max_damping`.
    pub fn limit_damping(&self, c: HapticCoefficients) -> HapticCoefficients {
        limit_damping(c, self.config.max_damping)
    }

    /// The force (N) to send at time `t` (s) for `request`.
    pub fn filter(&mut self, t: f64, request: &ForceRequest) -> Vector3<f64> {
        self.filter_explained(t, request).0
    }

    /// [`filter`](Self::filter), also saying what was done.
    pub fn filter_explained(
        &mut self,
        t: f64,
        request: &ForceRequest,
    ) -> (Vector3<f64>, GuardOutcome) {
        let mut out = GuardOutcome::default();
        self.stats.requests += 1;
        let zero = Vector3::zeros();

        let finite = request.force.iter().all(|c| c.is_finite()) && request.damping.is_finite();
        if !finite {
            out.non_finite = true;
            self.stats.non_finite += 1;
        }
        // A NaN time compares false, so it counts as stale.
        let fresh = self
            .sim_time
            .is_some_and(|ts| (t - ts) <= self.config.watchdog_timeout);
        if !fresh && !self.stale {
            self.stats.watchdog_trips += 1;
        }
        self.stale = !fresh;
        out.stale = !fresh;
        out.faulted = self.fault.is_some();

        if out.faulted || !finite || !request.in_contact || !fresh || !t.is_finite() {
            self.ramp_start = None;
            return (zero, out);
        }

        let mut f = request.force;
        if request.damping > self.config.max_damping {
            // F = B v is linear in B: scaling F is scaling B down to the passive limit.
            f *= self.config.max_damping / request.damping;
            out.damping_limited = true;
            self.stats.damping_limited += 1;
        }

        let start = *self.ramp_start.get_or_insert(t);
        if self.config.ramp_time > 0.0 {
            let k = ((t - start) / self.config.ramp_time).clamp(0.0, 1.0);
            if k < 1.0 {
                out.ramping = true;
                f *= k;
            }
        }

        let (f, clamped) = clamp_magnitude(f, self.config.max_force);
        if clamped {
            out.clamped = true;
            self.stats.clamped += 1;
        }
        (f, out)
    }
}

/// `f` with its magnitude limited to `max` (N); robust to magnitudes that overflow `norm()`.
fn clamp_magnitude(f: Vector3<f64>, max: f64) -> (Vector3<f64>, bool) {
    let m = f.amax();
    if m == 0.0 {
        return (f, false);
    }
    // Scale first: (f / m) has entries in [-1, 1], so its norm cannot overflow.
    let unit_scaled = f / m;
    let n = unit_scaled.norm() * m;
    if n <= max {
        return (f, false);
    }
    // Just under `max`, so rounding in the product can never land above it.
    let target = max * (1.0 - 4.0 * f64::EPSILON);
    (unit_scaled * (target / unit_scaled.norm()), true)
}

/// A device that can only be driven through a [`ForceGuard`].
///
/// Force output starts disabled; [`enable`](Self::enable) turns it on. Any device error latches
/// [`Fault::DeviceLost`], then zeroes and disables the force. `Drop` (also while unwinding from
/// a panic) sends zero force and disables the actuators before the backend itself closes.
pub struct SafeDevice<D: HapticDevice> {
    device: D,
    guard: ForceGuard,
    enabled: bool,
    last_force: Vector3<f64>,
}

impl<D: HapticDevice> SafeDevice<D> {
    /// Wraps `device` with limits from its [`DeviceInfo`].
    pub fn new(device: D) -> Self {
        let config = GuardConfig::for_device(device.info());
        Self::with_config(device, config)
    }

    /// Wraps `device` with `config`; the limits are capped at the device's own.
    pub fn with_config(device: D, config: GuardConfig) -> Self {
        let info = device.info();
        let device_max = if info.has_force { info.max_force } else { 0.0 };
        let config = GuardConfig {
            max_force: config.max_force.min(device_max),
            max_damping: config.max_damping.min(info.max_damping),
            ..config
        };
        SafeDevice {
            device,
            guard: ForceGuard::new(config),
            enabled: false,
            last_force: Vector3::zeros(),
        }
    }

    /// The device's description.
    pub fn info(&self) -> &DeviceInfo {
        self.device.info()
    }

    /// Read-only access to the backend.
    pub fn device(&self) -> &D {
        &self.device
    }

    /// The guard (configuration, stats, fault).
    pub fn guard(&self) -> &ForceGuard {
        &self.guard
    }

    /// The last force actually sent (N).
    pub fn last_force(&self) -> Vector3<f64> {
        self.last_force
    }

    /// Whether force output is enabled.
    pub fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// Sends zero force, then enables the actuators. Refused while a fault is latched.
    pub fn enable(&mut self) -> Result<(), DeviceError> {
        if let Some(fault) = self.guard.fault() {
            return Err(DeviceError::Lost {
                device: self.device.info().name.clone(),
                reason: format!("force not enabled: fault {fault:?} is latched"),
            });
        }
        self.checked(|d| d.set_force(Vector3::zeros()))?;
        self.last_force = Vector3::zeros();
        self.checked(|d| d.enable_force(true))?;
        self.enabled = true;
        Ok(())
    }

    /// Sends zero force and disables the actuators.
    pub fn disable(&mut self) -> Result<(), DeviceError> {
        let zeroed = self.device.set_force(Vector3::zeros());
        self.last_force = Vector3::zeros();
        let disabled = self.device.enable_force(false);
        self.enabled = false;
        zeroed
            .and(disabled)
            .inspect_err(|_| self.guard.raise(Fault::DeviceLost))
    }

    /// Reads the device; an error is treated as device loss.
    pub fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        self.checked(|d| d.read())
    }

    /// Feeds the watchdog (see [`ForceGuard::sim_updated`]).
    pub fn sim_updated(&mut self, t: f64) {
        self.guard.sim_updated(t);
    }

    /// Latches `fault` and immediately sends zero force and disables (errors ignored: the
    /// fault is already the reason to stop).
    pub fn raise(&mut self, fault: Fault) {
        self.guard.raise(fault);
        let _ = self.disable();
    }

    /// Clears a latched fault. Force stays disabled until [`enable`](Self::enable).
    pub fn clear_fault(&mut self) {
        self.guard.clear_fault();
    }

    /// Filters `request` at time `t` (s) and sends the result; returns the force sent (N).
    /// While disabled, zero is sent.
    pub fn command(&mut self, t: f64, request: &ForceRequest) -> Result<Vector3<f64>, DeviceError> {
        let f = self.guard.filter(t, request);
        let f = if self.enabled {
            f
        } else {
            // Disabled time is a zero period too: ramp in again once enabled.
            self.guard.restart_ramp();
            Vector3::zeros()
        };
        self.checked(|d| d.set_force(f))?;
        self.last_force = f;
        Ok(f)
    }

    /// Zeroes and disables, reporting errors (the explicit counterpart of `Drop`).
    pub fn shutdown(mut self) -> Result<(), DeviceError> {
        self.guard.raise(Fault::Exit);
        self.disable()
    }

    /// Runs a device call; on error latches device loss and makes a best effort to zero and
    /// disable before returning the error.
    fn checked<T>(
        &mut self,
        call: impl FnOnce(&mut D) -> Result<T, DeviceError>,
    ) -> Result<T, DeviceError> {
        match call(&mut self.device) {
            Ok(v) => Ok(v),
            Err(e) => {
                self.guard.raise(Fault::DeviceLost);
                let _ = self.device.set_force(Vector3::zeros());
                let _ = self.device.enable_force(false);
                self.last_force = Vector3::zeros();
                self.enabled = false;
                Err(e)
            }
        }
    }
}

impl<D: HapticDevice> Drop for SafeDevice<D> {
    fn drop(&mut self) {
        // Errors cannot be reported from Drop; the backend's own Drop zeroes again anyway.
        let _ = self.device.set_force(Vector3::zeros());
        let _ = self.device.enable_force(false);
    }
}

impl<D: HapticDevice + std::fmt::Debug> std::fmt::Debug for SafeDevice<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SafeDevice")
            .field("device", &self.device)
            .field("guard", &self.guard)
            .field("enabled", &self.enabled)
            .field("last_force", &self.last_force)
            .finish()
    }
}
