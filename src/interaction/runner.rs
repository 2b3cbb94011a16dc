//! Running a session: free-running threads in real time ([`Interaction`]), or both loops in
//! lockstep on a stepped clock ([`Lockstep`]: deterministic, and the replay of a recorded
//! session's schedule).
//!
//! Threads: the haptic thread ticks at 1 kHz (deadline pacing), the simulation thread advances
//! the wisp as fast as commands arrive (at least one frame period at a time), and the caller's
//! thread (the window) reads both through triple buffers. Nothing the haptic thread touches can
//! block it: its inputs are triple buffers and atomics.

use super::clock::{Pacer, SessionClock};
use super::haptic::{HapticConfig, HapticLoop, TickReport};
use super::messages::{
    ContactCommand, ControlState, Controls, FailureSignal, SimCounters, SimFault, StrandFrame,
    ToolState,
};
use super::schedule::{Schedule, StepLog, TickLog};
use super::simulation::{DynamicsFactory, SimConfig, SimError, SimLoop};
use super::stats::{Jitter, PeriodStats};
use super::triple_buffer::{triple_buffer, Subscriber};
use crate::haptics::{
    Contact, DeviceError, DeviceInfo, DeviceSample, Fault, GuardStats, HapticDevice,
    SessionRecorder, SessionRecording,
};
use crate::model::HairType;
use nalgebra::{Isometry3, Vector3};
use std::collections::VecDeque;
use std::sync::{Arc, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A device for the haptic thread.
pub type BoxedDevice = Box<dyn HapticDevice + Send>;

/// The session's device, wrapped in a [`SessionRecorder`] when recording.
pub enum DeviceSlot {
    /// Not recorded.
    Plain(BoxedDevice),
    /// Every sample read is recorded.
    Recorded(SessionRecorder<BoxedDevice>),
}

impl DeviceSlot {
    fn new(device: BoxedDevice, record: bool) -> Self {
        if record {
            DeviceSlot::Recorded(SessionRecorder::new(device))
        } else {
            DeviceSlot::Plain(device)
        }
    }

    /// The recording so far, when recording.
    pub fn recording(&self) -> Option<&SessionRecording> {
        match self {
            DeviceSlot::Plain(_) => None,
            DeviceSlot::Recorded(r) => Some(r.recording()),
        }
    }
}

impl HapticDevice for DeviceSlot {
    fn info(&self) -> &DeviceInfo {
        match self {
            DeviceSlot::Plain(d) => d.info(),
            DeviceSlot::Recorded(d) => d.info(),
        }
    }
    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        match self {
            DeviceSlot::Plain(d) => d.read(),
            DeviceSlot::Recorded(d) => d.read(),
        }
    }
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        match self {
            DeviceSlot::Plain(d) => d.set_force(f),
            DeviceSlot::Recorded(d) => d.set_force(f),
        }
    }
    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        match self {
            DeviceSlot::Plain(d) => d.enable_force(on),
            DeviceSlot::Recorded(d) => d.enable_force(on),
        }
    }
}

/// Options of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct InteractionConfig {
    /// Haptic loop.
    pub haptic: HapticConfig,
    /// Simulation.
    pub sim: SimConfig,
    /// Haptic period (s).
    pub period: f64,
    /// Shortest simulation frame (s): the simulation waits until the haptic thread is this far
    /// ahead (per-frame overhead is paid once per frame and strand).
    pub sim_frame: f64,
    /// Record the device samples and the schedule (for `--record`).
    pub record: bool,
    /// Stop the session at this haptic time (s).
    pub duration: Option<f64>,
    /// Ask for real-time priority (`SCHED_FIFO`) for the haptic thread; without the privilege
    /// it runs at normal priority (see [`HapticOutcome::priority`]).
    pub realtime_priority: bool,
}

impl Default for InteractionConfig {
    fn default() -> Self {
        InteractionConfig {
            haptic: HapticConfig::default(),
            sim: SimConfig::default(),
            period: 1e-3,
            sim_frame: 2e-3,
            record: false,
            duration: None,
            realtime_priority: true,
        }
    }
}

impl InteractionConfig {
    /// The simulation's options with the haptic loop's brush and its orientation: the teeth
    /// that touch the strands under the contact law are the ones the tool carries.
    pub fn sim_config(&self) -> SimConfig {
        SimConfig {
            brush: self.haptic.brush.clone(),
            brush_orientation: self.haptic.mapping.brush,
            ..self.sim.clone()
        }
    }
}

/// Why a session could not run.
#[derive(Debug, thiserror::Error)]
pub enum InteractionError {
    /// The simulation did not start.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// The device failed.
    #[error("device: {0}")]
    Device(#[from] DeviceError),
    /// A thread panicked (the guard zeroed the force while unwinding).
    #[error("{0} thread panicked")]
    Panic(&'static str),
    /// A replay's schedule does not match its recording.
    #[error("replay: {0}")]
    Replay(String),
}

/// What the haptic thread shows the user interface (published every tick).
#[derive(Debug, Clone, PartialEq)]
pub struct HapticView {
    /// Haptic clock time (s).
    pub time: f64,
    /// The tool (world).
    pub tool: ToolState,
    /// Brush pose.
    pub pose: Isometry3<f64>,
    /// The contact, when attached.
    pub contact: Option<Contact>,
    /// Force felt (world axes, N).
    pub felt: Vector3<f64>,
    /// Its parts perpendicular and parallel to the strand (N), when attached.
    pub parts: Option<(f64, f64)>,
    /// Hair type of the force law.
    pub hair: HairType,
    /// Latched fault.
    pub fault: Option<Fault>,
    /// Achieved rate (Hz).
    pub rate: f64,
    /// Period jitter (refreshed every 0.2 s).
    pub jitter: Jitter,
    /// Ticks so far.
    pub ticks: u64,
    /// Whether the haptic thread runs with real-time priority.
    pub realtime: bool,
}

impl Default for HapticView {
    fn default() -> Self {
        HapticView {
            time: 0.0,
            tool: ToolState::default(),
            pose: Isometry3::identity(),
            contact: None,
            felt: Vector3::zeros(),
            parts: None,
            hair: HairType::GA1,
            fault: None,
            rate: 0.0,
            jitter: Jitter::default(),
            ticks: 0,
            realtime: false,
        }
    }
}

/// Perpendicular and parallel magnitudes (N) of `f` relative to the contact tangent.
pub fn force_parts(f: &Vector3<f64>, contact: &Contact) -> (f64, f64) {
    let par = contact.tangent.dot(f);
    ((f - contact.tangent * par).norm(), par.abs())
}

impl HapticView {
    fn update(&mut self, r: &TickReport, hair: HairType) {
        self.time = r.time;
        self.tool = r.tool;
        self.pose = r.pose;
        self.contact = r.contact;
        self.felt = r.felt;
        self.parts = r.contact.map(|c| force_parts(&r.felt, &c));
        self.hair = hair;
        self.fault = r.fault;
        self.ticks += 1;
    }
}

/// The haptic thread's results.
#[derive(Debug, Clone)]
pub struct HapticOutcome {
    /// Period statistics.
    pub period: PeriodStats,
    /// Deadlines skipped because the loop was late.
    pub skipped: u64,
    /// Guard counters.
    pub guard: GuardStats,
    /// Why the loop stopped early (device error), if it did.
    pub error: Option<String>,
    /// Device samples, when recording.
    pub recording: Option<SessionRecording>,
    /// Ticks, when recording.
    pub ticks: Vec<TickLog>,
    /// Whether real-time priority was obtained (`Err` says why not), when requested.
    pub priority: Option<Result<(), String>>,
    /// Mean compute time of a tick (s).
    pub tick_mean: f64,
    /// Longest compute time of a tick (s).
    pub tick_max: f64,
    /// Compute time of every tick, as a histogram at 1 us (nominal 0, so its
    /// [`jitter`](PeriodStats::jitter) gives the median and p99 compute time).
    pub tick_compute: PeriodStats,
}

/// The simulation thread's results.
#[derive(Debug, Clone)]
pub struct SimOutcome {
    /// Loop counters.
    pub counters: SimCounters,
    /// Frames, when recording.
    pub steps: Vec<StepLog>,
    /// Solver failures.
    pub failures: u64,
    /// The last failure.
    pub fault: Option<SimFault>,
    /// The hairstyle autosaved when the loop ended ([`SimLoop::autosave`]): the file, or why
    /// it was not written; `None` without [`SimConfig::style_files`].
    pub autosave: Option<Result<std::path::PathBuf, String>>,
    /// The last frame (the state autosaved).
    pub frame: StrandFrame,
}

/// A finished session.
#[derive(Debug, Clone)]
pub struct InteractionReport {
    /// Haptic thread.
    pub haptic: HapticOutcome,
    /// Simulation thread.
    pub sim: SimOutcome,
    /// Wall time of the session (s).
    pub wall: f64,
}

impl InteractionReport {
    /// The schedule, when recording.
    pub fn schedule(&self) -> Schedule {
        Schedule {
            meta: Vec::new(),
            ticks: self.haptic.ticks.clone(),
            steps: self.sim.steps.clone(),
        }
    }
}

/// A running session (two threads). Dropping it stops them (force zeroed).
pub struct Interaction {
    controls: Arc<Controls>,
    frames: Subscriber<StrandFrame>,
    view: Subscriber<HapticView>,
    haptic: Option<JoinHandle<HapticOutcome>>,
    sim: Option<JoinHandle<SimOutcome>>,
    clock: SessionClock,
    device_name: String,
}

impl Interaction {
    /// Builds the wisp and the haptic loop (force enabled) on this thread, then starts both
    /// threads. `factory` replaces the strand equations (tests).
    pub fn start(
        device: BoxedDevice,
        config: &InteractionConfig,
        factory: Option<DynamicsFactory>,
    ) -> Result<Self, InteractionError> {
        let hair = config.sim.hair;
        let controls = Arc::new(Controls::new(hair));
        let (cmd_tx, cmd_rx) = triple_buffer(ContactCommand::initial(hair));
        let (frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
        let (ui_tx, ui_rx) = triple_buffer(StrandFrame::default());
        let (mut view_tx, view_rx) = triple_buffer(HapticView::default());
        let mut sim = match factory {
            Some(f) => {
                SimLoop::with_factory(config.sim_config(), f, cmd_rx, vec![frame_tx, ui_tx], 0.0)?
            }
            None => SimLoop::new(config.sim_config(), cmd_rx, vec![frame_tx, ui_tx], 0.0)?,
        };
        let device_name = device.info().name.clone();
        let haptic = HapticLoop::new(
            DeviceSlot::new(device, config.record),
            &config.haptic,
            frame_rx,
            sim.failure_signal(),
            cmd_tx,
            controls.snapshot(),
        )?;
        // Frame 0 is stamped 0: the session clock starts now that the wisp is built.
        let clock = SessionClock::start();

        let (period, record, duration, rt) = (
            config.period,
            config.record,
            config.duration,
            config.realtime_priority,
        );
        let c = controls.clone();
        let haptic_thread = std::thread::Builder::new()
            .name("haptic".into())
            .spawn(move || {
                // First, so it is dropped last: after the device has been shut down.
                let _active = super::os::ActiveLoop::enter();
                // A local declared after it: on a panic it is dropped (force zeroed) first.
                let mut haptic = haptic;
                let priority = rt.then(super::os::request_realtime_priority);
                let mut pacer = Pacer::new(clock, period);
                let mut stats = PeriodStats::new(period);
                let mut ticks = Vec::new();
                let mut view = HapticView {
                    realtime: matches!(priority, Some(Ok(()))),
                    ..HapticView::default()
                };
                let mut last = None;
                let mut error = None;
                let (mut tick_sum, mut tick_max) = (0.0f64, 0.0f64);
                let mut tick_compute = PeriodStats::new(0.0);
                while !c.stop_requested() && !super::os::must_stop() {
                    let t = pacer.wait();
                    if duration.is_some_and(|d| t >= d) {
                        break;
                    }
                    if let Some(p) = last {
                        stats.record(t - p);
                    }
                    last = Some(t);
                    let controls = c.snapshot();
                    let started = Instant::now();
                    let tick = haptic.tick(t, &controls);
                    let spent = started.elapsed().as_secs_f64();
                    tick_sum += spent;
                    tick_max = tick_max.max(spent);
                    tick_compute.record(spent);
                    match tick {
                        Ok(r) => {
                            if record {
                                ticks.push(TickLog {
                                    time: t,
                                    frame_seq: r.frame_seq,
                                    failures: r.failures,
                                    controls,
                                    sent: r.sent,
                                });
                            }
                            view.update(&r, controls.hair);
                            view.rate = stats.rate();
                            if view.ticks.is_multiple_of(200) {
                                view.jitter = stats.jitter();
                            }
                            view_tx.publish_with(|v| v.clone_from(&view));
                        }
                        Err(e) => {
                            error = Some(e.to_string());
                            break;
                        }
                    }
                }
                // Stop the simulation too, whatever ended this loop.
                c.request_stop();
                let recording = haptic.device().device().recording().cloned();
                let guard = *haptic.device().guard().stats();
                if let Err(e) = haptic.shutdown() {
                    error.get_or_insert(format!("shutdown: {e}"));
                }
                HapticOutcome {
                    tick_mean: tick_sum / (stats.count() + 1) as f64,
                    tick_max,
                    tick_compute,
                    skipped: pacer.skipped(),
                    period: stats,
                    guard,
                    error,
                    recording,
                    ticks,
                    priority,
                }
            })
            .map_err(|_| InteractionError::Panic("haptic (spawn)"))?;

        let c = controls.clone();
        let sim_frame = config.sim_frame;
        let sim_thread = std::thread::Builder::new()
            .name("simulation".into())
            .spawn(move || {
                let mut steps = Vec::new();
                while !c.stop_requested() {
                    let ready = {
                        let latest = sim.peek_command();
                        latest.seq > 0
                            && (latest.time - sim.time() >= sim_frame
                                || sim.has_requests(&latest.controls))
                    };
                    if !ready {
                        std::thread::sleep(Duration::from_micros(200));
                        continue;
                    }
                    if let Some(r) = sim.step(&mut || clock.now()) {
                        if record {
                            steps.push(StepLog {
                                command_seq: r.command_seq,
                                published_at: r.published_at,
                            });
                        }
                    }
                }
                SimOutcome {
                    counters: sim.frame().counters,
                    failures: sim.frame().failures,
                    fault: sim.frame().fault.clone(),
                    steps,
                    autosave: sim.autosave(),
                    frame: sim.frame().clone(),
                }
            })
            .map_err(|_| InteractionError::Panic("simulation (spawn)"))?;

        Ok(Interaction {
            controls,
            frames: ui_rx,
            view: view_rx,
            haptic: Some(haptic_thread),
            sim: Some(sim_thread),
            clock,
            device_name,
        })
    }

    /// The user's controls.
    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    /// Latest strand frame.
    pub fn frame(&mut self) -> MutexGuard<'_, StrandFrame> {
        self.frames.latest()
    }

    /// Latest haptic view.
    pub fn view(&mut self) -> MutexGuard<'_, HapticView> {
        self.view.latest()
    }

    /// The session clock.
    pub fn clock(&self) -> SessionClock {
        self.clock
    }

    /// Name of the device.
    pub fn device_name(&self) -> &str {
        &self.device_name
    }

    /// Whether the haptic loop has ended (device lost, duration reached, interrupted).
    pub fn finished(&self) -> bool {
        self.haptic.as_ref().is_none_or(|h| h.is_finished())
    }

    /// Stops both threads (the force is zeroed and disabled before this returns).
    pub fn stop(mut self) -> Result<InteractionReport, InteractionError> {
        self.join()
    }

    fn join(&mut self) -> Result<InteractionReport, InteractionError> {
        self.controls.request_stop();
        let wall = self.clock.now();
        let haptic = self.haptic.take().map(|h| h.join());
        let sim = self.sim.take().map(|h| h.join());
        let haptic = match haptic {
            Some(Ok(h)) => h,
            _ => return Err(InteractionError::Panic("haptic")),
        };
        let sim = match sim {
            Some(Ok(s)) => s,
            _ => return Err(InteractionError::Panic("simulation")),
        };
        Ok(InteractionReport { haptic, sim, wall })
    }
}

impl Drop for Interaction {
    fn drop(&mut self) {
        if self.haptic.is_some() || self.sim.is_some() {
            let _ = self.join();
        }
    }
}

/// Compute time of a lockstep run (s of wall time spent in each loop).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LockstepTiming {
    /// Haptic ticks run.
    pub ticks: u64,
    /// Wall time in haptic ticks (s).
    pub haptic: f64,
    /// Longest haptic tick (s).
    pub haptic_max: f64,
    /// Wall time in simulation frames (s).
    pub sim: f64,
}

/// Both loops on one thread with a stepped clock: tick `k` runs at `k * period`, and a
/// simulation frame follows every `sim_every`-th tick. Fully deterministic.
pub struct Lockstep {
    haptic: HapticLoop<DeviceSlot>,
    sim: SimLoop,
    frames: Subscriber<StrandFrame>,
    period: f64,
    sim_every: u64,
    tick: u64,
    schedule: Schedule,
    record: bool,
    timing: LockstepTiming,
    history: VecDeque<ContactCommand>,
    history_base: u64,
    /// The simulation's, shared with the haptic loop; a replay announces what each recorded
    /// tick knew.
    failure_signal: FailureSignal,
}

impl Lockstep {
    /// A lockstep session of `device` (simulation frame = `sim_frame` rounded to ticks).
    pub fn new(
        device: BoxedDevice,
        config: &InteractionConfig,
        factory: Option<DynamicsFactory>,
    ) -> Result<Self, InteractionError> {
        let hair = config.sim.hair;
        let (cmd_tx, cmd_rx) = triple_buffer(ContactCommand::initial(hair));
        let (frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
        let (ui_tx, ui_rx) = triple_buffer(StrandFrame::default());
        let sim = match factory {
            Some(f) => {
                SimLoop::with_factory(config.sim_config(), f, cmd_rx, vec![frame_tx, ui_tx], 0.0)?
            }
            None => SimLoop::new(config.sim_config(), cmd_rx, vec![frame_tx, ui_tx], 0.0)?,
        };
        let failure_signal = sim.failure_signal();
        let haptic = HapticLoop::new(
            DeviceSlot::new(device, config.record),
            &config.haptic,
            frame_rx,
            failure_signal.clone(),
            cmd_tx,
            ControlState::new(hair),
        )?;
        let sim_every = ((config.sim_frame / config.period).round() as u64).max(1);
        let mut history = VecDeque::new();
        history.push_back(ContactCommand::initial(hair));
        Ok(Lockstep {
            haptic,
            sim,
            frames: ui_rx,
            period: config.period,
            sim_every,
            tick: 0,
            schedule: Schedule::default(),
            record: config.record,
            timing: LockstepTiming::default(),
            history,
            history_base: 0,
            failure_signal,
        })
    }

    /// Haptic time of the next tick (s).
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.period
    }

    /// The haptic loop.
    pub fn haptic(&self) -> &HapticLoop<DeviceSlot> {
        &self.haptic
    }

    /// The simulation.
    pub fn sim(&self) -> &SimLoop {
        &self.sim
    }

    /// Latest strand frame.
    pub fn frame(&mut self) -> MutexGuard<'_, StrandFrame> {
        self.frames.latest()
    }

    /// Compute time so far.
    pub fn timing(&self) -> LockstepTiming {
        self.timing
    }

    /// One haptic tick, then a simulation frame if one is due.
    pub fn tick(&mut self, controls: &ControlState) -> Result<TickReport, DeviceError> {
        let t = self.time();
        let r = self.timed_tick(t, controls)?;
        if self.tick.is_multiple_of(self.sim_every) {
            let start = Instant::now();
            let s = self.sim.step(&mut || t);
            self.timing.sim += start.elapsed().as_secs_f64();
            if let (Some(s), true) = (s, self.record) {
                self.schedule.steps.push(StepLog {
                    command_seq: s.command_seq,
                    published_at: s.published_at,
                });
            }
        }
        Ok(r)
    }

    fn timed_tick(&mut self, t: f64, controls: &ControlState) -> Result<TickReport, DeviceError> {
        let start = Instant::now();
        let r = self.haptic.tick(t, controls)?;
        let dt = start.elapsed().as_secs_f64();
        self.timing.haptic += dt;
        self.timing.haptic_max = self.timing.haptic_max.max(dt);
        self.timing.ticks += 1;
        self.tick += 1;
        if self.record {
            self.schedule.ticks.push(TickLog {
                time: t,
                frame_seq: r.frame_seq,
                failures: r.failures,
                controls: *controls,
                sent: r.sent,
            });
        }
        Ok(r)
    }

    /// Replays one recorded tick: first the simulation frames the original tick had seen,
    /// each from the command it was computed from, then the tick at its recorded time, knowing
    /// of the solver failures the original tick knew of (a failure is announced before the
    /// frame that reports it, so a free-running tick can know of one its frame does not show).
    pub fn replay_tick(
        &mut self,
        log: &TickLog,
        steps: &[StepLog],
    ) -> Result<TickReport, InteractionError> {
        while self.sim.frame().seq < log.frame_seq {
            let j = self.sim.frame().seq + 1;
            let step = steps.get((j - 1) as usize).ok_or_else(|| {
                InteractionError::Replay(format!(
                    "tick at t = {} s used frame {} but the schedule has {} frames",
                    log.time,
                    log.frame_seq,
                    steps.len()
                ))
            })?;
            // Commands older than this one are never needed again.
            while self.history_base < step.command_seq && self.history.len() > 1 {
                self.history.pop_front();
                self.history_base += 1;
            }
            let cmd = step
                .command_seq
                .checked_sub(self.history_base)
                .and_then(|i| self.history.get(i as usize))
                .copied()
                .ok_or_else(|| {
                    InteractionError::Replay(format!(
                        "frame {j} was computed from tick {} which comes after the tick using it",
                        step.command_seq
                    ))
                })?;
            let start = Instant::now();
            let stamp = step.published_at;
            self.sim.step_with(&cmd, &mut || stamp);
            self.timing.sim += start.elapsed().as_secs_f64();
        }
        // The replayed frames announced at most what the original tick knew.
        self.failure_signal.announce(log.failures);
        let r = self.timed_tick(log.time, &log.controls)?;
        self.history.push_back(r.command);
        Ok(r)
    }

    /// Ends the session (force zeroed and disabled) and returns what was recorded.
    pub fn finish(self) -> Result<LockstepOutcome, InteractionError> {
        let recording = self.haptic.device().device().recording().cloned();
        let guard = *self.haptic.device().guard().stats();
        let counters = self.sim.frame().counters;
        let failures = self.sim.frame().failures;
        self.haptic.shutdown()?;
        Ok(LockstepOutcome {
            recording,
            schedule: self.schedule,
            guard,
            counters,
            failures,
            timing: self.timing,
        })
    }
}

/// What a lockstep session leaves.
#[derive(Debug, Clone)]
pub struct LockstepOutcome {
    /// Device samples, when recording.
    pub recording: Option<SessionRecording>,
    /// The schedule, when recording.
    pub schedule: Schedule,
    /// Guard counters.
    pub guard: GuardStats,
    /// Simulation counters.
    pub counters: SimCounters,
    /// Solver failures.
    pub failures: u64,
    /// Compute time.
    pub timing: LockstepTiming,
}
