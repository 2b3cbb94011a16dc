//! Haptic loop benchmark (a report, not a criterion bench): the 1 kHz loop's period and jitter
//! over a real-time session with the default wisp under full simulation load, the simulation's
//! real-time factor, and the real-time factor of a 100 strands x 10 segments wisp on one core;
//! then the same loop beside a head of guides combed over the crown (the simulation far behind
//! real time there: what the haptic thread keeps under that load).
//!
//! `cargo bench --bench haptic_loop -- [SECONDS]` (default 60; `HAIRHANDLE_BENCH_SECONDS` too);
//! the head's guides `HAIRHANDLE_BENCH_HEAD=300` (0: no head session;
//! `HAIRHANDLE_BENCH_HEAD_ONLY=1`: the head session alone).
//! The numbers go to `docs/haptics-benchmark.md` by hand, with the machine they came from.

use hairhandle::dynamics::StrandDynamics;
use hairhandle::haptics::{Clock, StrokeScript, VirtualDevice, Waypoint};
use hairhandle::head::Ellipsoid;
use hairhandle::interaction::{
    comb_session, settle, Interaction, InteractionConfig, Lockstep, Pacer, PeriodStats,
    SessionClock, StrokeSpeeds, ToolMapping, WispConfig,
};
use hairhandle::model::HairType;
use hairhandle::solver::SolverKind;
use nalgebra::{DMatrix, Point3, UnitQuaternion, Vector3};
use std::time::Instant;

fn seconds() -> f64 {
    let arg = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    arg.or_else(|| std::env::var("HAIRHANDLE_BENCH_SECONDS").ok())
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(60.0)
}

mod common;
#[path = "common/head.rs"]
mod head_scene;
use common::{drive, long_session, print_session};
use head_scene::{teeth_down, wavy_head, TIP_ABOVE_SCALP};

fn realtime(seconds: f64) {
    let mut config = InteractionConfig {
        duration: Some(seconds),
        ..InteractionConfig::default()
    };
    config.sim.hair = HairType::ALL[0];
    let session = long_session(&config, seconds + 1.0);
    let device = VirtualDevice::scripted(session.script.clone(), Clock::Wall);
    let mut it = Interaction::start(Box::new(device), &config, None).expect("session starts");
    let in_contact = drive(&mut it, &session);
    let r = it.stop().expect("threads join");
    print_session(
        &format!("{seconds:.0} s, default wisp (7 x 10), scripted comb strokes"),
        &r,
        in_contact,
    );
}

/// The 1 kHz loop for `seconds` beside a head of `guides` wavy GA1 guides (12 to 20 cm, 10
/// segments, 300 fibres each, settled on the scalp, level of detail and contact between guides
/// on, as a head from a scene), the virtual device combing from the forehead over the crown
/// and back at 0.1 m/s with the teeth's tips [`TIP_ABOVE_SCALP`] over the scalp's top, in the hair
/// lying there (the 15 mm teeth catch what stands off the scalp).
fn head_session(guides: usize, seconds: f64) {
    let head = wavy_head(guides);
    let mut config = InteractionConfig {
        duration: Some(seconds),
        ..InteractionConfig::default()
    };
    config.sim.hair = HairType::GA1;
    config.sim.wisp.fibres = 300.0;
    config.sim.head = Some(head);
    config.sim.lod.everything = false;
    config.sim.strand_contact = true;
    // Device axes as the world's; its origin over the crown; the teeth pointing down (-z).
    let top = Ellipsoid::head().radii.z + TIP_ABOVE_SCALP + 0.015;
    config.haptic.mapping = ToolMapping {
        offset: Vector3::new(0.0, 0.0, top),
        axes: UnitQuaternion::identity(),
        brush: teeth_down(),
    };
    let waypoint = |x: f64, pause: f64| Waypoint {
        position: Point3::new(x, 0.0, 0.0),
        speed: 0.1,
        pause,
    };
    let strokes = (seconds / 2.2).ceil().max(1.0) as usize;
    let waypoints: Vec<Waypoint> = std::iter::once(waypoint(0.05, 0.1))
        .chain((0..strokes).flat_map(|_| [waypoint(-0.05, 0.1), waypoint(0.05, 0.1)]))
        .collect();
    let script = StrokeScript::new("over the crown", waypoints, Vec::new()).expect("a stroke");
    let device = VirtualDevice::scripted(script, Clock::Wall);
    let setup = Instant::now();
    let mut it = Interaction::start(Box::new(device), &config, None).expect("the head starts");
    let setup = setup.elapsed().as_secs_f64();
    let (mut contact_ticks, mut seen) = (0u64, 0u64);
    while !it.finished() {
        let v = it.view();
        if v.ticks > seen {
            contact_ticks += u64::from(v.contact.is_some()) * (v.ticks - seen);
            seen = v.ticks;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let r = it.stop().expect("threads join");
    print_session(
        &format!(
            "{seconds:.0} s, a head of {guides} guides combed over the crown (set-up {setup:.1} s)"
        ),
        &r,
        contact_ticks as f64 / seen.max(1) as f64,
    );
}

/// Mean time (s) of `f` over `n` calls.
fn time_it(n: u32, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_secs_f64() / n as f64
}

fn big_wisp(settled: bool, sim_seconds: f64) -> hairhandle::interaction::SimCounters {
    let mut config = InteractionConfig::default();
    config.sim.wisp = WispConfig {
        strands: 100,
        ..WispConfig::default()
    };
    config.sim.settle = settled;
    config.sim.hair = HairType::GA1;
    let session = comb_session(
        &config.haptic.mapping,
        &[HairType::GA1],
        StrokeSpeeds::default(),
    )
    .expect("one hair type");
    let device =
        VirtualDevice::scripted(session.script.clone(), Clock::Stepped { dt: config.period });
    let mut ls = Lockstep::new(Box::new(device), &config, None).expect("wisp builds");
    let ticks = (sim_seconds / config.period) as u64;
    let wall = Instant::now();
    let mut held = 0u64;
    for _ in 0..ticks {
        let c = session.controls_at(ls.time());
        held += u64::from(ls.tick(&c).expect("virtual device").contact.is_some());
    }
    let wall = wall.elapsed().as_secs_f64();
    let timing = ls.timing();
    let counters = ls.sim().frame().counters;
    println!(
        "{}: simulated {:.2} s in {:.2} s of simulation compute (one thread): real-time factor {:.3}; a strand held {:.0} % of the time; {} IDA steps ({:.0} per strand per simulated s)",
        if settled { "100 x 10, at rest except the held strand (combing)" } else { "100 x 10, all released from their rest shape (swinging)" },
        counters.sim_time,
        timing.sim,
        counters.sim_time / timing.sim,
        100.0 * held as f64 / ticks as f64,
        counters.ida_steps,
        counters.ida_steps as f64 / 100.0 / counters.sim_time,
    );
    println!(
        "    integration {:.2} s, frame output (shapes, copies) {:.2} s",
        counters.compute_time,
        timing.sim - counters.compute_time
    );
    let (res, jac) = (counters.ida_residuals as f64, counters.ida_jacobians as f64);
    println!(
        "    {res:.0} residual and {jac:.0} Jacobian evaluations ({:.1} and {:.2} per step); {:.1} us of compute per IDA step",
        res / counters.ida_steps.max(1) as f64,
        jac / counters.ida_steps.max(1) as f64,
        timing.sim / counters.ida_steps.max(1) as f64 * 1e6
    );
    let _ = wall;
    counters
}

fn kernels() -> (f64, f64) {
    // What one strand's IDA step costs: residual and Jacobian evaluations of the solver.
    let w = WispConfig::default();
    let m = w.model(HairType::GA1, 0);
    let q = settle(&m).expect("equilibrium");
    let n = m.dofs();
    let y: Vec<f64> = q
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.01, n))
        .collect();
    let yp = vec![0.0; 2 * n];
    let mut res = vec![0.0; 2 * n];
    let mut jac = DMatrix::zeros(2 * n, 2 * n);
    let mut generated = (0.0, 0.0);
    for kind in [SolverKind::Generated, SolverKind::Handwritten] {
        let mut d: Box<dyn StrandDynamics> =
            hairhandle::solver::solver_for(&m, kind).expect("solver");
        let r = time_it(2000, || d.residual(&y, &yp, &mut res));
        let j = time_it(200, || d.jacobian(1e3, &y, &yp, &mut jac));
        println!(
            "  {}: residual {:.1} us, Jacobian {:.1} us (N = 10)",
            d.name(),
            r * 1e6,
            j * 1e6
        );
        if kind == SolverKind::Generated {
            generated = (r, j);
        }
    }
    let lu = time_it(2000, || {
        let _ = jac.clone().lu();
    });
    println!(
        "  dense LU of the 40 x 40 iteration matrix (nalgebra, as a stand-in for IDA's): {:.1} us",
        lu * 1e6
    );
    generated
}

/// The pacer alone (real-time priority, no device, no simulation): the machine's own timer
/// and scheduling jitter, the floor under the haptic loop's.
fn baseline(seconds: f64) {
    let handle = std::thread::spawn(move || {
        let priority = hairhandle::interaction::os::request_realtime_priority();
        let clock = SessionClock::start();
        let mut pacer = Pacer::new(clock, 1e-3);
        let mut stats = PeriodStats::new(1e-3);
        let mut last = pacer.wait();
        while last < seconds {
            let t = pacer.wait();
            stats.record(t - last);
            last = t;
        }
        (stats, priority)
    });
    let (stats, priority) = handle.join().expect("baseline thread");
    let j = stats.jitter();
    println!(
        "== baseline: the 1 kHz pacer alone for {seconds:.0} s (real-time priority: {}) ==",
        if priority.is_ok() { "yes" } else { "no" }
    );
    println!(
        "period error median {:.0} us, p99 {:.0} us, max {:.0} us; {} periods > 2 ms\n",
        j.median_us,
        j.p99_us,
        j.max_us,
        stats.overruns()
    );
}

/// CPU time stolen by the hypervisor so far (s, all CPUs), from /proc/stat (0 if unavailable).
fn steal() -> f64 {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let cpu = stat.lines().next().unwrap_or_default();
    // Fields after "cpu": user nice system idle iowait irq softirq steal (in 1/100 s).
    cpu.split_whitespace()
        .nth(8)
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(0.0)
        / 100.0
}

fn main() {
    // `cargo bench` passes `--bench`; any other flag is ignored.
    let s = seconds();
    let guides = match std::env::var("HAIRHANDLE_BENCH_HEAD") {
        Err(_) => 300,
        Ok(g) => match g.trim().parse::<usize>() {
            Ok(n) => n,
            Err(_) => {
                eprintln!("HAIRHANDLE_BENCH_HEAD = {g:?}: a number of guides (0: no head session)");
                std::process::exit(2);
            }
        },
    };
    if std::env::var("HAIRHANDLE_BENCH_HEAD_ONLY").is_ok_and(|v| v.trim() == "1") {
        if guides > 0 {
            head_session(guides, s);
        } else {
            eprintln!("HAIRHANDLE_BENCH_HEAD_ONLY=1 with HAIRHANDLE_BENCH_HEAD=0: nothing to run");
        }
        return;
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "machine: {} CPUs, load average {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let st0 = steal();
    baseline(s.min(10.0));
    let st1 = steal();
    realtime(s);
    let st2 = steal();
    println!(
        "hypervisor steal: {:.1} % of a CPU during the baseline, {:.1} % during the session",
        100.0 * (st1 - st0) / s.min(10.0),
        100.0 * (st2 - st1) / s
    );
    println!("\n== 100 strands x 10 segments on one core (lockstep, no haptic thread) ==");
    big_wisp(true, 2.0);
    let swing = big_wisp(false, 0.5);
    println!("per-strand kernels:");
    let (r, j) = kernels();
    let (res, jac) = (swing.ida_residuals as f64, swing.ida_jacobians as f64);
    let kernel = res * r + jac * j;
    println!(
        "swinging wisp: the solver kernels account for about {:.2} s of the {:.2} s (residuals {:.2} s, Jacobians {:.2} s); the rest is IDA (LU, BDF), the tool coupling and frame output",
        kernel,
        swing.compute_time,
        res * r,
        jac * j
    );
    if guides > 0 {
        head_session(guides, s);
    }
}
