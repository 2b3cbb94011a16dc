//! Interactive combing: the haptic and simulation loops, how they exchange state, and how a
//! session runs (threads in real time, or lockstep and replay).
//!
//! Data flow per haptic tick (1 kHz): device sample -> tool pose and velocity (world) ->
//! contact tracker on the latest [`StrandFrame`] -> the frame's [`ToolReaction`] at the tool's
//! state -> [`SafeDevice`](crate::haptics::SafeDevice) renders it -> [`ContactCommand`] to the
//! simulation. Per simulation frame (>= 2 ms): the latest command -> every strand advanced by
//! IDA ([`CoupledStrand`]) under the [`ForceLaw`]: the paper's (`beta w_perp + f w_par` on the
//! tool's velocity relative to the held strand) or contact mechanics (the brush's teeth, moved
//! along the tool's path over the frame, against every strand near them) -> [`StrandFrame`]
//! with the wisp's reaction to the haptic loop (whose guard's watchdog it feeds) and to the
//! user interface. All hand-offs are [triple buffers](triple_buffer): no thread ever waits for
//! another.
//!
//! Safety on this side, each bound exact and tested in `tests/interaction_safety.rs`:
//! - a solver failure is announced on a [`FailureSignal`] the moment IDA gives up, before the
//!   strand restarts and the frame reporting it is finished; the haptic loop reads the signal
//!   just before it sends each force, so every tick whose clock reads later than the
//!   announcement sends zero, and so does every tick after it until a reset
//!   ([`Fault::SolverFailure`](crate::haptics::Fault) is latched);
//! - a stalled simulation stops feeding the watchdog: a tick at time `t` sends zero whenever the
//!   newest frame it has is stamped before `t - watchdog_timeout` (50 ms), so the first zero
//!   comes at most one tick period after the timeout;
//! - every way out of the haptic thread (stop, device loss, panic, Ctrl-C) goes through the
//!   guard's shutdown.

mod clock;
mod coupling;
mod haptic;
mod lod;
mod messages;
#[allow(unsafe_code)]
// libc (signals, thread priority) and an Xlib probe, each with a SAFETY comment
pub mod os;
mod pairs;
mod pointer;
mod runner;
mod schedule;
mod simulation;
mod stats;
mod strokes;
mod triple_buffer;
mod wisp;

pub use self::clock::{Pacer, SessionClock};
pub use self::coupling::{
    contact_velocity, CoupledStrand, CouplingConfig, ForceLaw, StrandShape, StrandTolerances,
    ToolReaction, ToolSegment, RATE_TIME,
};
pub use self::haptic::{coefficients, HapticConfig, HapticLoop, TickReport, ToolMapping};
pub use self::lod::{Bounds, Changes, Lod, LodConfig, LodError, StrandView, Sweep};
pub use self::messages::{
    curl_factor, ease_factor, ContactCommand, ContactPoint, ControlState, Controls, FailureSignal,
    FixReport, SimCounters, SimFault, StrandFrame, StyleControls, StyleNote, ToolState, CURL_STEPS,
    EASE_STEPS,
};
pub use self::pairs::PAIR_SLACK;
pub use self::pointer::{pointer_device, PointerDevice, PointerSample};
pub use self::runner::{
    force_parts, BoxedDevice, DeviceSlot, HapticOutcome, HapticView, Interaction,
    InteractionConfig, InteractionError, InteractionReport, Lockstep, LockstepOutcome,
    LockstepTiming, SimOutcome,
};
pub use self::schedule::{Schedule, ScheduleError, StepLog, TickLog};
pub use self::simulation::{
    settle_on_scalp, DynamicsFactory, SimConfig, SimError, SimLoop, StepReport, StyleFiles,
    DEFAULT_MAX_FRAME,
};
pub use self::stats::{Jitter, PeriodStats};
pub use self::strokes::{comb_session, Block, CombSession, Phase, StrokeSpeeds};
pub use self::triple_buffer::{triple_buffer, Publisher, Subscriber};
pub use self::wisp::{settle, WispConfig, WispError, MAX_FIBRES};
