//! Head benchmark (a report, not a criterion bench): a head of 50, 100, 300 and 1000 guides of
//! 10 segments combed over the crown by the brush, with level of detail (strands far from the
//! brush sleep at rest) and with every strand simulated, so the factor is visible; for each,
//! the set-up time (growing the guides, their equilibrium on the scalp), the real-time factor
//! of the stroke (simulated time / wall time, on all cores), the awake strands and IDA's work.
//!
//! `cargo bench --bench head_lod` (guides `HAIRHANDLE_HEAD_GUIDES=50,100,300,1000`, laws
//! `HAIRHANDLE_HEAD_LAWS=paper,contact`, stroke length `HAIRHANDLE_HEAD_SECONDS=1`, contact
//! between the guides `HAIRHANDLE_HEAD_PAIRS=on` (`on,off` for both, as a head from a scene
//! has it on), which strands are simulated `HAIRHANDLE_HEAD_SIMULATED=lod,all`, the fibres per
//! guide `HAIRHANDLE_HEAD_FIBRES=300`; the full
//! run of 1000 guides with everything simulated takes minutes). The loop is driven frame by
//! frame in 2 ms frames as the haptic clock would, without the haptic thread, so the figures
//! are the simulation's own capacity; `haptic_loop` measures the 1 kHz thread beside it. Under
//! the paper law the held strand is the one the haptic loop's contact tracker
//! (`haptics::ContactTracker`) holds, updated once a frame: it sticks, combs to the tip and
//! lets go, as in the demo.

use hairhandle::haptics::{ContactTracker, Strand};
use hairhandle::head::Ellipsoid;
use hairhandle::interaction::{
    triple_buffer, ContactCommand, ContactPoint as SimContact, ControlState, ForceLaw,
    HapticConfig, LodConfig, SimConfig, SimLoop, ToolState, WispConfig,
};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use std::time::Instant;

#[path = "common/head.rs"]
mod head_scene;
use head_scene::{teeth_down, wavy_head, TIP_ABOVE_SCALP};

const FRAME: f64 = 2e-3;

fn env_list(name: &str, default: &str) -> Vec<String> {
    std::env::var(name)
        .unwrap_or_else(|_| default.to_owned())
        .split(',')
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

/// Real fibres per guide, the wisp scale (`HAIRHANDLE_HEAD_FIBRES`, default 300 as
/// `scenes/head.toml`): the paper law's damping on each simulated strand is the law's divided
/// by it.
fn fibres() -> f64 {
    std::env::var("HAIRHANDLE_HEAD_FIBRES")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|f| f.is_finite() && *f >= 1.0)
        .unwrap_or(300.0)
}

fn config(n: usize, law: ForceLaw, everything: bool, strand_contact: bool) -> SimConfig {
    SimConfig {
        wisp: WispConfig {
            fibres: fibres(),
            ..WispConfig::default()
        },
        head: Some(wavy_head(n)),
        law,
        brush_orientation: teeth_down(),
        lod: LodConfig {
            everything,
            ..LodConfig::default()
        },
        strand_contact,
        ..SimConfig::default()
    }
}

/// The comb from the forehead over the crown to the back at 0.1 m/s, its teeth's tips
/// [`TIP_ABOVE_SCALP`] over the scalp's top.
fn path(t: f64) -> Vector3<f64> {
    let top = Ellipsoid::head().radii.z;
    Vector3::new(0.05 - 0.1 * t, 0.0, top + TIP_ABOVE_SCALP + 0.015)
}

struct Outcome {
    setup: f64,
    rtf: f64,
    awake_mean: f64,
    awake_peak: usize,
    steps: u64,
    critical: u64,
    failures: u64,
    touched: usize,
    pairs_peak: usize,
    fallbacks: u64,
}

fn run(n: usize, law: ForceLaw, everything: bool, pairs: bool, seconds: f64) -> Outcome {
    let c = config(n, law, everything, pairs);
    let hair = c.hair;
    let (_tx, rx) = triple_buffer(ContactCommand::initial(hair));
    let t0 = Instant::now();
    let mut sim = SimLoop::new(c, rx, Vec::new(), 0.0).expect("the head starts");
    let setup = t0.elapsed().as_secs_f64();
    let frames = (seconds / FRAME).round() as u64;
    let (mut awake_sum, mut awake_peak, mut touched) = (0usize, 0usize, 0usize);
    let mut pairs_peak = 0;
    // The paper law holds the strand the haptic loop's contact tracker holds (stick and comb
    // to the tip, then free until the teeth leave every strand), updated once per frame.
    let brush = HapticConfig::default().brush;
    let mut tracker = ContactTracker::new(brush, Default::default());
    let orientation = teeth_down();
    let start = Instant::now();
    for k in 1..=frames {
        let t = k as f64 * FRAME;
        let x = path(t);
        let contact = if law == ForceLaw::Paper {
            let strands: Vec<Strand<'_>> = sim
                .frame()
                .strands
                .iter()
                .map(|shape| Strand::from_points(&shape.points))
                .collect();
            let pose = Isometry3::from_parts(Translation3::from(x), orientation);
            tracker.update(t, &pose, &strands, false);
            tracker.contact().map(|c| SimContact {
                strand: c.strand,
                s: c.s,
            })
        } else {
            None
        };
        let cmd = ContactCommand {
            seq: k,
            time: t,
            tool: ToolState {
                position: Point3::from(x),
                velocity: (x - path(t - FRAME)) / FRAME,
            },
            contact,
            controls: ControlState::new(hair),
        };
        sim.step_with(&cmd, &mut || t);
        let f = sim.frame();
        awake_sum += f.awake;
        awake_peak = awake_peak.max(f.awake);
        if f.reaction.is_some() {
            touched += 1;
        }
        pairs_peak = pairs_peak.max(f.strand_pairs);
    }
    let wall = start.elapsed().as_secs_f64();
    let f = sim.frame();
    Outcome {
        setup,
        rtf: f.counters.sim_time / wall,
        awake_mean: awake_sum as f64 / frames.max(1) as f64,
        awake_peak,
        steps: f.counters.ida_steps,
        critical: f.counters.critical_steps,
        failures: f.failures,
        touched,
        pairs_peak,
        fallbacks: f.counters.pair_fallbacks,
    }
}

fn main() {
    let guides: Vec<usize> = env_list("HAIRHANDLE_HEAD_GUIDES", "50,100,300,1000")
        .iter()
        .filter_map(|s| s.parse().ok())
        .collect();
    let laws: Vec<ForceLaw> = env_list("HAIRHANDLE_HEAD_LAWS", "paper,contact")
        .iter()
        .filter_map(|s| s.parse().ok())
        .collect();
    let seconds = std::env::var("HAIRHANDLE_HEAD_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(1.0);
    let pairs: Vec<bool> = env_list("HAIRHANDLE_HEAD_PAIRS", "on")
        .iter()
        .filter_map(|s| match s.as_str() {
            "on" => Some(true),
            "off" => Some(false),
            _ => None,
        })
        .collect();
    let simulated: Vec<bool> = env_list("HAIRHANDLE_HEAD_SIMULATED", "lod,all")
        .iter()
        .filter_map(|s| match s.as_str() {
            "lod" => Some(false),
            "all" => Some(true),
            _ => None,
        })
        .collect();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\n== head: {seconds} s comb stroke over the crown, 2 ms frames, {} threads, load average {} ==",
        rayon::current_num_threads(),
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    println!(
        "| guides | law | strand contact | strands simulated | set-up (s) | real-time factor | awake mean / peak | IDA steps | critical steps | frames in contact | chord pairs (peak) | frames without neighbours | failures |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &n in &guides {
        for &law in &laws {
            let runs = pairs
                .iter()
                .flat_map(|p| simulated.iter().map(move |&everything| (p, everything)));
            for (&p, everything) in runs {
                let o = run(n, law, everything, p, seconds);
                println!(
                    "| {n} | {} | {} | {} | {:.1} | {:.3} | {:.1} / {} | {} | {} | {} | {} | {} | {} |",
                    law.name(),
                    if p { "on" } else { "off" },
                    if everything {
                        "all"
                    } else {
                        "near the brush (LOD)"
                    },
                    o.setup,
                    o.rtf,
                    o.awake_mean,
                    o.awake_peak,
                    o.steps,
                    o.critical,
                    o.touched,
                    o.pairs_peak,
                    o.fallbacks,
                    o.failures
                );
            }
        }
    }
}
