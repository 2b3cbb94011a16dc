//! One haptic tick: read the device, track the contact on the latest strand frame, render the
//! wisp's reaction through the safety guard, and tell the simulation where the tool is.
//!
//! The force is the paper's law (sec. 3.3: `F = beta w_perp + f(gamma) w_par`, perp and par
//! relative to the strand tangent at the contact) on the tool velocity relative to the strand
//! material there, `w = v_tool - J(s) v`, applied by the simulation to the wisp, of which each
//! simulated strand carries `1 / fibres` ([`WispConfig::fibres`](super::WispConfig)). Every
//! frame publishes the wisp's reaction in its state ([`ToolReaction`]); the tick renders it at
//! the tool's current velocity (the law is linear in it), so at a frame's instant the hand
//! feels exactly minus the fibres times the force on the simulated strand: action equals
//! reaction, up to the guard's limits. A strand that lags behind the tooth (stiffer, nearer the
//! root) pushes back harder.
//!
//! Between frames (the device runs at 1 kHz, the hair at its own frame rate) the tick renders
//! the frame's local linear model `f0 - K (x - x0) - D (v - v0)`, whose `K` and `D` are the
//! law's in series with the strand's mobility `J (cj M + D + K)^-1 J^T` over the frame's
//! horizon ([`crate::haptics::in_series`]). The device is coupled to the simulated tool, a
//! massless proxy, through a virtual coupling ([`VirtualCoupling`], gains passive on an
//! omega.3); a passivity observer and controller ([`PassivityController`]) dissipates any
//! energy the sampled loop would create, its reserve starting again at each contact; the
//! safety guard is the last step before the device.
//! A device sample that is not finite, or that has not advanced for more than
//! [`STALE_SAMPLE_TICKS`] ticks, renders zero through the guard (which then ramps back in).

use super::coupling::{ForceLaw, ToolReaction};
use super::messages::{
    ContactCommand, ContactPoint, ControlState, FailureSignal, StrandFrame, ToolState,
};
use super::triple_buffer::{Publisher, Subscriber};
use crate::haptics::{
    split_velocity, Brush, Contact, ContactConfig, ContactEvent, ContactTracker, CouplingGains,
    DeviceError, DeviceSample, Fault, ForceRequest, ForceSplit, GuardConfig, HapticCoefficients,
    HapticDevice, LinearEnvironment, PassivityAction, PassivityController, SafeDevice, Strand,
    VirtualCoupling, DETACH_BUTTON,
};
use crate::model::HairType;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// `f` split along and across the unit tangent `n` (a zero tangent counts as across).
fn split_force(f: &Vector3<f64>, n: &Vector3<f64>) -> ForceSplit {
    let (parallel, perpendicular) = split_velocity(f, n);
    ForceSplit {
        perpendicular,
        parallel,
    }
}

/// Maps device coordinates to the world of the wisp (scale 1: a metre on the device is a
/// metre on the hair, so the force law's damping is rendered unchanged).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolMapping {
    /// World position (m) of the device origin.
    pub offset: Vector3<f64>,
    /// Rotation from device axes to world axes.
    pub axes: UnitQuaternion<f64>,
    /// Orientation of the brush (tool frame to world).
    pub brush: UnitQuaternion<f64>,
}

impl Default for ToolMapping {
    /// For the default wisp (roots along x at z = 0, hanging along -z): the device origin sits
    /// at mid-length, 7.5 mm in front of the wisp's plane so the 15 mm teeth (along +y) cross
    /// it. Device axes as on an omega.3 seen from the user: x towards the user (world -y),
    /// y to the right (world +x), z up.
    fn default() -> Self {
        ToolMapping {
            offset: Vector3::new(0.0, -0.0075, -0.05),
            axes: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_2),
            brush: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        }
    }
}

impl ToolMapping {
    /// World position (m) of device position `p`.
    pub fn to_world(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.offset + self.axes * p.coords)
    }

    /// Device position of world position `p` (m).
    pub fn to_device(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.axes.inverse() * (p.coords - self.offset))
    }

    /// A device vector (velocity, force) in world axes.
    pub fn vector_to_world(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.axes * v
    }

    /// A world vector in device axes.
    pub fn vector_to_device(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.axes.inverse() * v
    }

    /// Brush pose for a tool point at world position `p`.
    pub fn pose(&self, p: &Point3<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(p.coords), self.brush)
    }
}

/// Consecutive device samples whose time has not advanced that are still rendered; one more
/// and the force goes to zero (3 ms at 1 kHz: a device that stopped updating is not followed
/// for longer than a stroke moves ~0.3 mm).
pub const STALE_SAMPLE_TICKS: u32 = 3;

/// Longest tick interval (s) the coupling and the passivity controller integrate over; a
/// longer stall is taken as this long (the proxy is implicit, so any value is stable).
const MAX_TICK_DT: f64 = 0.05;

/// Options of the haptic loop.
#[derive(Debug, Clone, PartialEq)]
pub struct HapticConfig {
    /// Device-to-world mapping.
    pub mapping: ToolMapping,
    /// The tool.
    pub brush: Brush,
    /// Contact state machine.
    pub contact: ContactConfig,
    /// Safety limits; `None`: the device's own (see [`GuardConfig::for_device`]).
    pub guard: Option<GuardConfig>,
    /// Virtual coupling between the device and the simulated tool; `None` renders the
    /// frame's local model at the device's own position.
    pub coupling: Option<CouplingGains>,
    /// Whether the passivity controller acts (the observer always runs).
    pub passivity: bool,
}

impl Default for HapticConfig {
    fn default() -> Self {
        HapticConfig {
            mapping: ToolMapping::default(),
            brush: Brush::default(),
            contact: ContactConfig::default(),
            guard: None,
            coupling: Some(CouplingGains::default()),
            passivity: true,
        }
    }
}

/// What one tick did.
#[derive(Debug, Clone, PartialEq)]
pub struct TickReport {
    /// Haptic clock time (s).
    pub time: f64,
    /// The device reading.
    pub sample: DeviceSample,
    /// Whether the reading was usable (finite, not stale); an unusable one renders zero.
    pub sample_ok: bool,
    /// The device in world coordinates.
    pub device_tool: ToolState,
    /// The simulated tool (the coupling's proxy, or the device without a coupling) in world
    /// coordinates: what the simulation is told.
    pub tool: ToolState,
    /// Brush pose (tool frame to world).
    pub pose: Isometry3<f64>,
    /// The contact after this tick, when attached.
    pub contact: Option<Contact>,
    /// A contact state change in this tick.
    pub event: Option<ContactEvent>,
    /// The force on the wisp, minus the wisp's reaction of the latest frame at the current tool
    /// velocity (world, N), split along and across the strand, before the guard; `None` when
    /// free or before the first frame of a contact.
    pub law: Option<ForceSplit>,
    /// The reaction the tick rendered.
    pub reaction: Option<ToolReaction>,
    /// What the passivity controller did.
    pub passivity: PassivityAction,
    /// Force sent to the device (device axes, N).
    pub sent: Vector3<f64>,
    /// The sent force in world axes (N): what the user feels, `-F_hap` after the guard.
    pub felt: Vector3<f64>,
    /// Frame the tick used.
    pub frame_seq: u64,
    /// Solver failures the tick knew of when it sent the force: the frame's count, or more
    /// when the simulation had announced a failure the frame does not report yet.
    pub failures: u64,
    /// Latched fault, if any.
    pub fault: Option<Fault>,
    /// The command published to the simulation.
    pub command: ContactCommand,
}

/// The haptic loop's state; [`tick`](Self::tick) is called at 1 kHz by a thread or, in
/// deterministic runs, by a caller with a stepped clock.
pub struct HapticLoop<D: HapticDevice> {
    device: SafeDevice<D>,
    tracker: ContactTracker,
    mapping: ToolMapping,
    frames: Subscriber<StrandFrame>,
    failure_signal: FailureSignal,
    commands: Publisher<ContactCommand>,
    controls: ControlState,
    previous: Option<DeviceSample>,
    /// Last usable sample.
    last_good: Option<DeviceSample>,
    stale_ticks: u32,
    last_tick: Option<f64>,
    coupling: Option<VirtualCoupling>,
    passivity: PassivityController,
    /// Whether the last tick rendered a reaction (a contact); the passivity observer's reserve
    /// restarts when a new one begins.
    touching: bool,
    /// Device position (m, world) of the last usable sample.
    device_world: Vector3<f64>,
    seq: u64,
    failures_seen: u64,
    /// Reset generation current when a solver failure was latched.
    solver_fault_at: Option<u32>,
}

/// The force law's coefficients of `hair` (N s/m).
pub fn coefficients(hair: HairType) -> HapticCoefficients {
    let p = hair.properties();
    HapticCoefficients {
        beta: p.beta,
        friction: p.friction,
    }
}

impl<D: HapticDevice> HapticLoop<D> {
    /// Wraps `device` in its safety guard and enables force output. `frames` and
    /// `failure_signal` come from the same simulation ([`SimLoop::failure_signal`](
    /// super::SimLoop::failure_signal)).
    pub fn new(
        device: D,
        config: &HapticConfig,
        frames: Subscriber<StrandFrame>,
        failure_signal: FailureSignal,
        commands: Publisher<ContactCommand>,
        controls: ControlState,
    ) -> Result<Self, DeviceError> {
        if let Some(g) = &config.coupling {
            g.validate()?;
        }
        let mut device = match config.guard {
            Some(g) => SafeDevice::with_config(device, g),
            None => SafeDevice::new(device),
        };
        if device.info().has_force {
            device.enable()?;
        }
        let max_damping = device.guard().config().max_damping;
        Ok(HapticLoop {
            device,
            tracker: ContactTracker::new(config.brush.clone(), config.contact),
            mapping: config.mapping,
            frames,
            failure_signal,
            commands,
            controls,
            previous: None,
            last_good: None,
            stale_ticks: 0,
            last_tick: None,
            coupling: config.coupling.map(VirtualCoupling::new),
            passivity: PassivityController::new(max_damping, config.passivity),
            touching: false,
            device_world: Vector3::zeros(),
            seq: 0,
            failures_seen: 0,
            solver_fault_at: None,
        })
    }

    /// The guarded device.
    pub fn device(&self) -> &SafeDevice<D> {
        &self.device
    }

    /// The contact state machine.
    pub fn tracker(&self) -> &ContactTracker {
        &self.tracker
    }

    /// The mapping.
    pub fn mapping(&self) -> &ToolMapping {
        &self.mapping
    }

    /// The passivity observer and controller.
    pub fn passivity(&self) -> &PassivityController {
        &self.passivity
    }

    /// Energy (J) stored in the virtual coupling's spring now (0 without a coupling).
    pub fn coupling_energy(&self) -> f64 {
        self.coupling
            .as_ref()
            .map_or(0.0, |c| c.stored_energy(&self.device_world))
    }

    /// A usable version of `raw` and whether `raw` was usable: a reading with a non-finite
    /// time or position, or one whose time has not advanced for more than
    /// [`STALE_SAMPLE_TICKS`] ticks, is replaced by the last usable one standing still.
    fn screen(&mut self, raw: DeviceSample) -> (DeviceSample, bool) {
        let finite = raw.time.is_finite() && raw.position.iter().all(|c| c.is_finite());
        let advanced = self.last_good.is_none_or(|g| raw.time > g.time);
        if finite && advanced {
            self.stale_ticks = 0;
        } else if finite {
            self.stale_ticks = self.stale_ticks.saturating_add(1);
        }
        let ok = finite && self.stale_ticks <= STALE_SAMPLE_TICKS;
        if ok {
            self.last_good = Some(raw);
            return (raw, true);
        }
        let held = self.last_good.unwrap_or(DeviceSample {
            time: 0.0,
            position: Point3::origin(),
            velocity: None,
            buttons: 0,
        });
        (
            DeviceSample {
                velocity: Some(Vector3::zeros()),
                buttons: if finite { raw.buttons } else { held.buttons },
                ..held
            },
            false,
        )
    }

    /// One tick at haptic clock time `t` (s) with the user's `controls`. A device error is
    /// returned after the guard has zeroed and disabled the force (device loss is latched).
    pub fn tick(&mut self, t: f64, controls: &ControlState) -> Result<TickReport, DeviceError> {
        self.apply_controls(controls);
        let fresh = self.frames.update();
        let raw = self.device.read()?;
        let (sample, sample_ok) = self.screen(raw);
        let dt = match self.last_tick {
            Some(prev) if t > prev => (t - prev).min(MAX_TICK_DT),
            _ => 1e-3,
        };
        self.last_tick = Some(t);
        let device_tool = if sample_ok {
            self.tool_state(&sample)
        } else {
            ToolState {
                position: self.mapping.to_world(&sample.position),
                velocity: Vector3::zeros(),
            }
        };
        self.previous = Some(sample);
        self.device_world = device_tool.position.coords;
        // The work of the last force over the device's motion since the last tick.
        self.passivity.observe(&sample.position.coords);
        let pose = self.mapping.pose(&device_tool.position);

        let (event, frame_seq, frame_failures) = {
            let frame = self.frames.current();
            if fresh {
                self.device.sim_updated(frame.published_at);
            }
            if let Some(at) = self.solver_fault_at {
                // Cleared by a reset the simulation has carried out after the failure, when no
                // failure came since.
                let newer = self.known_failures(frame.failures) > self.failures_seen;
                if frame.reset != at && frame.reset == self.controls.reset && !newer {
                    self.solver_fault_at = None;
                    self.device.clear_fault();
                    if self.device.info().has_force {
                        self.device.enable()?;
                    }
                }
            }
            let strands: Vec<Strand<'_>> = frame
                .strands
                .iter()
                .map(|s| Strand {
                    points: &s.points,
                    tangents: Some(&s.tangents),
                    velocities: None,
                })
                .collect();
            let detach = sample.pressed(DETACH_BUTTON);
            (
                // An unusable sample keeps the contact as it was (no motion was seen).
                sample_ok
                    .then(|| self.tracker.update(t, &pose, &strands, detach))
                    .flatten(),
                frame.seq,
                frame.failures,
            )
        };

        let contact = self.tracker.contact().copied();
        // The wisp's reaction from the latest frame, at the tool's current state (its local
        // model between frames): under the paper's law for the strand the tool holds; under
        // the contact law whenever a tooth touches (the contacts themselves, not the tracker).
        let reaction = self.frames.current().reaction.filter(|r| match r.law {
            ForceLaw::Contact => true,
            ForceLaw::Paper => contact.is_some_and(|c| c.strand == r.strand),
        });
        let reaction = reaction.filter(|_| sample_ok);
        if reaction.is_some() && !self.touching {
            // A new contact spends no energy dissipated in an earlier one.
            self.passivity.reset_reserve();
        }
        self.touching = reaction.is_some();
        let (x_d, v_d) = (device_tool.position.coords, device_tool.velocity);
        let (felt_world, tool) = match self.coupling.as_mut() {
            Some(c) => {
                let env = reaction.map(|r| LinearEnvironment {
                    force: r.force,
                    stiffness: r.stiffness,
                    damping: r.damping,
                    position: r.tool_position,
                    velocity: r.tool_velocity,
                });
                let step = c.step(dt, &x_d, &v_d, env.as_ref());
                let tool = ToolState {
                    position: Point3::from(step.position),
                    velocity: step.velocity,
                };
                (reaction.map(|_| step.force), tool)
            }
            None => (reaction.map(|r| r.at_state(&x_d, &v_d)), device_tool),
        };
        let law = contact
            .zip(felt_world)
            .map(|(c, f)| split_force(&-f, &c.tangent));
        let v_device = self.mapping.vector_to_device(&device_tool.velocity);
        let (request, passivity) = match (felt_world, reaction) {
            (Some(f), Some(r)) => {
                let (force, action) =
                    self.passivity
                        .control(&self.mapping.vector_to_device(&f), &v_device, dt);
                let request = ForceRequest {
                    force,
                    // The local model is a damper: the guard keeps it, and the controller's
                    // damping, within the device's passive limit.
                    damping: r.damping.symmetric_eigenvalues().amax() + action.damping,
                    in_contact: true,
                };
                (request, action)
            }
            _ => (ForceRequest::none(), PassivityAction::default()),
        };
        // Latest possible: a failure announced up to here is not rendered (the guard gives zero
        // from this tick until a reset).
        let failures = self.known_failures(frame_failures);
        if failures > self.failures_seen {
            self.failures_seen = failures;
            self.device.raise(Fault::SolverFailure);
            self.solver_fault_at = Some(self.controls.reset);
        }
        let sent = self.device.command(t, &request)?;
        self.passivity.sent(&sent, &passivity, &v_device, dt);

        self.seq += 1;
        let command = ContactCommand {
            seq: self.seq,
            time: t,
            tool,
            contact: contact.map(|c| ContactPoint {
                strand: c.strand,
                s: c.s,
            }),
            controls: self.controls,
        };
        self.commands.publish(command);
        Ok(TickReport {
            time: t,
            sample,
            sample_ok,
            device_tool,
            tool,
            pose,
            contact,
            event,
            law,
            reaction,
            passivity,
            sent,
            felt: self.mapping.vector_to_world(&sent),
            frame_seq,
            failures,
            fault: self.device.guard().fault(),
            command,
        })
    }

    /// Solver failures known now: the frame's count, or the simulation's announcement when it
    /// is ahead of its frames.
    fn known_failures(&self, frame_failures: u64) -> u64 {
        frame_failures.max(self.failure_signal.failures())
    }

    fn apply_controls(&mut self, c: &ControlState) {
        let old = self.controls;
        if c.hair != old.hair || c.reset != old.reset {
            // The strands are rebuilt: whatever was held is gone.
            self.tracker.reset();
        }
        if c.detach != old.detach {
            self.tracker.request_detach();
        }
        self.controls = *c;
    }

    fn tool_state(&self, s: &DeviceSample) -> ToolState {
        let velocity = s.velocity.unwrap_or_else(|| match self.previous {
            // No sensed velocity: difference of the last two readings.
            Some(p) if s.time > p.time => (s.position - p.position) / (s.time - p.time),
            _ => Vector3::zeros(),
        });
        let velocity = if velocity.iter().all(|c| c.is_finite()) {
            velocity
        } else {
            Vector3::zeros()
        };
        ToolState {
            position: self.mapping.to_world(&s.position),
            velocity: self.mapping.vector_to_world(&velocity),
        }
    }

    /// Zeroes and disables the force, then releases the device (the explicit form of `Drop`).
    pub fn shutdown(self) -> Result<(), DeviceError> {
        self.device.shutdown()
    }
}
