//! The 1 kHz tick with the local model (the law in series with the strand's mobility), the
//! virtual coupling, the passivity controller and the guard, against a wisp of 20 strands x 10
//! segments, for each force law: the paper's (one tracked contact) and the contact law
//! (multipoint: every tooth against every strand it touches, each contact's stiffness in series
//! with its strand's mobility):
//!
//! 1. criterion: one tick in contact (device hovering at a contact, the frame republished
//!    every second tick, as a 500 Hz simulation would), compute time only;
//! 2. a real-time session (the demo's two threads, scripted comb strokes on the wall clock)
//!    with the 20-strand wisp simulated beside it: the haptic rate, its period error, and the
//!    p50 / p99 of the tick's compute time.
//!
//! `cargo bench --bench haptic_tick` (`HAIRHANDLE_TICK_SECONDS`, default 20, sets each
//! session's length; `HAIRHANDLE_TICK_LAWS`, default `paper,contact`, the laws). The numbers go
//! to `docs/haptics-benchmark.md` by hand.

use criterion::Criterion;
use hairhandle::haptics::{
    Clock, DeviceError, DeviceInfo, DeviceSample, HapticDevice, VirtualDevice,
};
use hairhandle::interaction::{
    comb_session, triple_buffer, ContactCommand, ControlState, ForceLaw, HapticLoop, Interaction,
    InteractionConfig, SimLoop, StrandFrame, StrokeSpeeds, WispConfig,
};
use hairhandle::model::HairType;
use nalgebra::Vector3;
use std::hint::black_box;

mod common;
use common::{drive, long_session, print_session};

const STRANDS: usize = 20;

fn config(law: ForceLaw) -> InteractionConfig {
    let mut config = InteractionConfig::default();
    config.sim.law = law;
    config.sim.wisp = WispConfig {
        strands: STRANDS,
        ..WispConfig::default()
    };
    config.sim.hair = HairType::GA1;
    config
}

/// The scripted stroke until `until` s, then hovering there: a 0.5 mm, 5 Hz circle around
/// the last scripted position, on a 1 ms stepped clock.
struct Hover {
    inner: VirtualDevice,
    until: f64,
    at: Option<DeviceSample>,
    reads: u64,
}

impl HapticDevice for Hover {
    fn info(&self) -> &DeviceInfo {
        self.inner.info()
    }
    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        self.reads += 1;
        let s = self.inner.read()?;
        if s.time < self.until {
            return Ok(s);
        }
        let c = *self.at.get_or_insert(s);
        let w = 2.0 * std::f64::consts::PI * 5.0;
        let t = self.reads as f64 * 1e-3;
        let r = 5e-4;
        Ok(DeviceSample {
            time: t,
            position: c.position + Vector3::new(r * (w * t).cos(), r * (w * t).sin(), 0.0),
            velocity: Some(Vector3::new(
                -r * w * (w * t).sin(),
                r * w * (w * t).cos(),
                0.0,
            )),
            buttons: 0,
        })
    }
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        self.inner.set_force(f)
    }
    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        self.inner.enable_force(on)
    }
}

fn tick_in_contact(c: &mut Criterion, law: ForceLaw) {
    let config = config(law);
    let hair = config.sim.hair;
    let session = comb_session(&config.haptic.mapping, &[hair], StrokeSpeeds::default())
        .expect("one hair type");
    let block = session.blocks[0];
    let (cmd_tx, cmd_rx) = triple_buffer(ContactCommand::initial(hair));
    let (sim_tx, mut sim_rx) = triple_buffer(StrandFrame::default());
    let (mut frame_tx, frame_rx) = triple_buffer(StrandFrame::default());
    let mut sim = SimLoop::new(config.sim.clone(), cmd_rx, vec![sim_tx], 0.0).expect("wisp");
    let hold = block.across.0 + 0.3;
    let device = Hover {
        inner: VirtualDevice::scripted(
            session.script.clone(),
            Clock::Stepped { dt: config.period },
        ),
        until: hold,
        at: None,
        reads: 0,
    };
    let controls = ControlState::new(hair);
    let mut haptic = HapticLoop::new(
        device,
        &config.haptic,
        frame_rx,
        sim.failure_signal(),
        cmd_tx,
        controls,
    )
    .expect("device");
    // Lockstep into the across stroke, 300 ms into it: attached, ramps over.
    let mut k = 0u64;
    let mut in_contact = false;
    while (k as f64) * 1e-3 < hold + 0.1 {
        let t = k as f64 * 1e-3;
        let r = haptic.tick(t, &controls).expect("tick");
        in_contact = r.reaction.is_some() && r.sent != Vector3::zeros();
        if k % 2 == 1 {
            sim.step(&mut || t);
            let f = sim_rx.latest().clone();
            frame_tx.publish_with(|slot| slot.copy_from(&f));
        }
        k += 1;
    }
    assert!(in_contact, "the comb does not hold a strand at {hold} s");
    let mut frame = sim_rx.latest().clone();
    c.bench_function(
        &format!("haptic tick in contact, law {law}, local model + coupling + passivity + guard ({STRANDS} strands)"),
        |b| {
            b.iter(|| {
                let t = k as f64 * 1e-3;
                if k.is_multiple_of(2) {
                    // What the simulation thread would do: a new frame every other tick.
                    frame.published_at = t;
                    frame_tx.publish_with(|slot| slot.copy_from(&frame));
                }
                k += 1;
                black_box(haptic.tick(t, &controls).expect("tick"))
            })
        },
    );
    // The benchmark measured what it says only if the tool was still holding a strand.
    let mut held = 0;
    for _ in 0..1000 {
        let t = k as f64 * 1e-3;
        if k.is_multiple_of(2) {
            frame.published_at = t;
            frame_tx.publish_with(|slot| slot.copy_from(&frame));
        }
        k += 1;
        let r = haptic.tick(t, &controls).expect("tick");
        held += usize::from(r.reaction.is_some() && r.sent != Vector3::zeros());
    }
    let contacts = frame.reaction.map_or(0, |r| r.contacts);
    println!(
        "after the benchmark: {held} of 1000 ticks held a strand with a force on; the frame rendered has {contacts} contact(s)"
    );
}

fn session(seconds: f64, law: ForceLaw) {
    let mut config = InteractionConfig {
        duration: Some(seconds),
        ..config(law)
    };
    config.sim.hair = HairType::ALL[0];
    let session = long_session(&config, seconds + 1.0);
    let device = VirtualDevice::scripted(session.script.clone(), Clock::Wall);
    let mut it = Interaction::start(Box::new(device), &config, None).expect("session starts");
    let in_contact = drive(&mut it, &session);
    let r = it.stop().expect("threads join");
    print_session(
        &format!(
            "{seconds:.0} s, law {law}, {STRANDS} strands x 10 segments, scripted comb strokes"
        ),
        &r,
        in_contact,
    );
}

/// The laws to measure (`HAIRHANDLE_TICK_LAWS`, comma-separated names; both by default).
fn laws() -> Vec<ForceLaw> {
    let names = std::env::var("HAIRHANDLE_TICK_LAWS").unwrap_or_else(|_| "paper,contact".into());
    names
        .split(',')
        .map(|n| {
            n.trim().parse().unwrap_or_else(|e| {
                eprintln!("HAIRHANDLE_TICK_LAWS={names}: {e}");
                std::process::exit(2)
            })
        })
        .collect()
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(30)
        .measurement_time(std::time::Duration::from_secs(3))
        .configure_from_args();
    let laws = laws();
    for &law in &laws {
        tick_in_contact(&mut c, law);
    }
    c.final_summary();
    let seconds = std::env::var("HAIRHANDLE_TICK_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(20.0);
    for &law in &laws {
        session(seconds, law);
    }
}
