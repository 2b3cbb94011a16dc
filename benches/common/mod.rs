//! Pieces shared by the haptic benches.

use hairhandle::interaction::{
    comb_session, CombSession, Interaction, InteractionConfig, InteractionReport, StrokeSpeeds,
};
use hairhandle::model::HairType;

/// The comb session repeated (cycling the hair types) until it lasts `seconds`.
pub fn long_session(config: &InteractionConfig, seconds: f64) -> CombSession {
    let one = comb_session(
        &config.haptic.mapping,
        &HairType::ALL,
        StrokeSpeeds::default(),
    )
    .expect("four hair types");
    let reps = (seconds / one.duration()).ceil().max(1.0) as usize;
    let hairs: Vec<HairType> = HairType::ALL
        .iter()
        .copied()
        .cycle()
        .take(4 * reps)
        .collect();
    comb_session(&config.haptic.mapping, &hairs, StrokeSpeeds::default()).expect("hair types")
}

/// Drives the script's hair-type switches (a reset per block, as the headless demo does)
/// until the session ends; returns the fraction of ticks in contact.
pub fn drive(it: &mut Interaction, session: &CombSession) -> f64 {
    let clock = it.clock();
    let mut block = 0;
    let (mut contact_ticks, mut seen) = (0u64, 0u64);
    while !it.finished() {
        if let Some((b, _)) = session.phase_at(clock.now()) {
            if b != block {
                block = b;
                it.controls().set_hair(session.blocks[b].hair);
                it.controls().request_reset();
            }
        }
        {
            let v = it.view();
            if v.ticks > seen {
                contact_ticks += u64::from(v.contact.is_some()) * (v.ticks - seen);
                seen = v.ticks;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    contact_ticks as f64 / seen.max(1) as f64
}

/// Prints what a real-time session measured: the haptic thread's rate, period error and tick
/// compute time, the guard, and the simulation's pace and work. `title` names the session.
pub fn print_session(title: &str, r: &InteractionReport, in_contact: f64) {
    let h = &r.haptic;
    let (j, c) = (h.period.jitter(), h.tick_compute.jitter());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\n== real-time session: {title} (load average {}) ==",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "haptic thread: {}; real-time priority: {}",
        h.error.as_deref().unwrap_or("ran to the end"),
        match &h.priority {
            Some(Ok(())) => "yes".to_owned(),
            Some(Err(e)) => format!("no, {e}"),
            None => "not requested".to_owned(),
        }
    );
    println!(
        "haptic: {} ticks, {:.1} Hz; period error median {:.0} us, p99 {:.0} us, max {:.0} us; {} periods > 2 ms, {} deadlines skipped",
        h.period.count() + 1,
        h.period.rate(),
        j.median_us,
        j.p99_us,
        j.max_us,
        h.period.overruns(),
        h.skipped
    );
    println!(
        "tick compute: p50 {:.0} us, p99 {:.0} us (1 us bins, upper edges), mean {:.1} us, max {:.0} us; in contact {:.0} % of the ticks; guard: {} watchdog trips, {} faults",
        c.median_us,
        c.p99_us,
        h.tick_mean * 1e6,
        c.max_us,
        100.0 * in_contact,
        h.guard.watchdog_trips,
        h.guard.faults
    );
    let s = r.sim.counters;
    println!(
        "simulation: {} frames ({:.0} frames/s), real-time factor {:.3} (simulated {:.2} s in {:.2} s), capacity {:.2}x real time (busy {:.0} %), {:.0} IDA steps per simulated s, {:.2} s slipped (behind by more than a max_frame), {} solver failures",
        s.frames,
        s.frames as f64 / r.wall,
        s.real_time_factor(r.wall),
        s.sim_time,
        r.wall,
        s.capacity(),
        100.0 * s.compute_time / r.wall,
        s.ida_steps as f64 / s.sim_time.max(1e-9),
        s.slipped,
        r.sim.failures
    );
}
