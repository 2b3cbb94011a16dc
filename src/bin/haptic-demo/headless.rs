//! Headless mode: the scripted comb session over every hair type on a stepped clock (so every
//! number is reproducible), its table, force traces, plots and frames; and `--replay`.

use crate::raster::{self, hair_color, FrameScene, Panel, Series};
use crate::settings::{config_from_meta, config_to_meta};
use hairhandle::haptics::{Clock, ReplayDevice, SessionRecording, VirtualDevice};
use hairhandle::interaction::{
    comb_session, force_parts, os, CombSession, ForceLaw, InteractionConfig, Lockstep,
    LockstepTiming, Phase, Schedule, SimCounters, StrokeSpeeds, TickReport,
};
use hairhandle::model::HairType;
use nalgebra::Vector3;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of a headless run.
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// Hair types, in order.
    pub hairs: Vec<HairType>,
    /// Force laws, one session each, in order.
    pub laws: Vec<ForceLaw>,
    /// Record the (first law's) session to this file.
    pub record: Option<PathBuf>,
    /// Session settings.
    pub config: InteractionConfig,
}

/// Per hair type results (forces in N, felt by the user).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Row {
    /// Force law.
    pub law: String,
    /// Hair type.
    pub hair: String,
    /// Bending stiffness (N m^2).
    pub ei: f64,
    /// Fibre friction (cN); H2's is the mean of the others.
    pub friction_cn: f64,
    /// beta (N s/m).
    pub beta: f64,
    /// f(gamma) (N s/m).
    pub f: f64,
    /// Time with a reaction from the simulation (s).
    pub contact_s: f64,
    /// Peak |F| felt (after the guard, N).
    pub peak: f64,
    /// Mean |F| from the simulation while it reacts (N).
    pub mean: f64,
    /// Mean part across the strand (N).
    pub mean_perp: f64,
    /// Mean part along the strand (N).
    pub mean_par: f64,
    /// Mean part along the strand during the along stroke (N).
    pub along_par: f64,
    /// Mean part across the strand during the across stroke (N).
    pub across_perp: f64,
    /// Median |F| during the along stroke with the contact in the root, middle and tip thirds
    /// of the strand (N; 0 where there was none). Medians: a tooth landing on a clamped root
    /// gives short spikes of the rigid root's penalty reaction that would dominate a mean.
    pub by_place: [f64; 3],
    /// Mean haptic tick cost (us).
    pub tick_us: f64,
    /// Haptic rate (Hz; stepped clock).
    pub haptic_hz: f64,
    /// Simulation frames per simulated second (Hz).
    pub sim_hz: f64,
    /// Simulated time per second of simulation compute.
    pub rtf: f64,
    /// IDA steps per simulated second, all strands.
    pub ida_steps: f64,
    #[serde(skip)]
    contact_ticks: u64,
    #[serde(skip)]
    along_ticks: u64,
    #[serde(skip)]
    across_ticks: u64,
    #[serde(skip)]
    place: [Vec<f64>; 3],
}

#[derive(Serialize)]
struct Summary<'a> {
    rows: &'a [Row],
    laws: Vec<&'static str>,
    solver: String,
    ticks: u64,
    wall_s: f64,
    guard_faults: u64,
    solver_failures: u64,
}

fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>, String> {
    std::fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))
}

/// What one law's session left for the summary.
struct Session {
    rows: Vec<Row>,
    solver: String,
    ticks: u64,
    guard_faults: u64,
    solver_failures: u64,
}

/// Runs the session once per law and writes everything to `opts.out`.
pub fn run(opts: &Options) -> Result<(), String> {
    let wall = Instant::now();
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("cannot create output folder {}: {e}", opts.out.display()))?;
    let csv_path = opts.out.join("forces.csv");
    let mut csv = create(&csv_path)?;
    let csv_err = |e: std::io::Error| format!("cannot write {}: {e}", csv_path.display());
    writeln!(
        csv,
        "law,hair,t_s,phase,attached,strand,s_m,fx_N,fy_N,fz_N,f_N,f_perp_N,f_par_N,contacts"
    )
    .map_err(csv_err)?;
    let mut sessions = Vec::new();
    for (k, &law) in opts.laws.iter().enumerate() {
        // Only the first law's session is recorded (a recording is one session).
        let record = if k == 0 { opts.record.as_deref() } else { None };
        sessions.push(session(opts, law, record, &mut csv).map_err(|e| format!("{law}: {e}"))?);
    }
    csv.flush().map_err(csv_err)?;
    let rows: Vec<Row> = sessions.iter().flat_map(|s| s.rows.clone()).collect();
    let table = table(&rows);
    print!("{table}");
    std::fs::write(opts.out.join("table.txt"), &table)
        .map_err(|e| format!("cannot write {}: {e}", opts.out.join("table.txt").display()))?;
    let summary = Summary {
        rows: &rows,
        laws: opts.laws.iter().map(|l| l.name()).collect(),
        solver: sessions[0].solver.clone(),
        ticks: sessions.iter().map(|s| s.ticks).sum(),
        wall_s: wall.elapsed().as_secs_f64(),
        guard_faults: sessions.iter().map(|s| s.guard_faults).sum(),
        solver_failures: sessions.iter().map(|s| s.solver_failures).sum(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(opts.out.join("summary.json"), json).map_err(|e| {
        format!(
            "cannot write {}: {e}",
            opts.out.join("summary.json").display()
        )
    })?;
    println!(
        "wrote {} (forces.csv, forces_<law>.png, frame_<law>_*.png, table.txt, summary.json) in {:.1} s",
        opts.out.display(),
        wall.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The scripted session under `law`: its rows, its CSV lines (into `csv`), plot and frames.
fn session(
    opts: &Options,
    law: ForceLaw,
    record: Option<&Path>,
    csv: &mut impl std::io::Write,
) -> Result<Session, String> {
    let mut config = opts.config.clone();
    config.sim.hair = opts.hairs[0];
    config.sim.law = law;
    config.record = record.is_some();
    let session = comb_session(&config.haptic.mapping, &opts.hairs, StrokeSpeeds::default())
        .ok_or("no hair types given")?;
    let device =
        VirtualDevice::scripted(session.script.clone(), Clock::Stepped { dt: config.period });
    println!(
        "law {law}: scripted virtual device ({} s of comb strokes, {} hair types, stepped clock)",
        (session.duration() * 10.0).round() / 10.0,
        opts.hairs.len()
    );
    let mut ls = Lockstep::new(Box::new(device), &config, None).map_err(|e| e.to_string())?;
    let solver = ls.sim().solver().to_owned();
    println!(
        "wisp: {} strands x {} segments of {}, each standing for {:.0} fibres (wisp scale), solver {solver}, law {law}",
        config.sim.wisp.strands, config.sim.wisp.segments, config.sim.wisp.model, config.sim.wisp.fibres
    );
    let csv_err = |e: std::io::Error| format!("cannot write forces.csv: {e}");
    let length = config.sim.wisp.length;
    let mut rows: Vec<Row> = opts.hairs.iter().map(|&h| row_for(h, law)).collect();
    let mut along: Vec<Vec<(f64, f64)>> = vec![Vec::new(); rows.len()];
    let mut across: Vec<Vec<(f64, f64)>> = vec![Vec::new(); rows.len()];
    let mut shots = frame_times(&session, law);
    let ticks = (session.duration() / config.period).ceil() as u64;
    let mut block_start = (0usize, ls.timing(), SimCounters::default());
    for _ in 0..ticks {
        if os::interrupted() {
            return Err("interrupted".to_owned());
        }
        let t = ls.time();
        let controls = session.controls_at(t);
        let r = ls.tick(&controls).map_err(|e| format!("device: {e}"))?;
        let Some((b, phase)) = session.phase_at(t) else {
            continue;
        };
        if b != block_start.0 {
            finish_block(&mut rows[block_start.0], &ls, &block_start, config.period);
            block_start = (b, ls.timing(), ls.sim().frame().counters);
        }
        // The simulation's force on the tool in the frame this tick rendered, split along and
        // across the strand where it acts.
        let sim = simulated(&r, &mut ls, length);
        let (perp, par) = sim.map_or((0.0, 0.0), |(f, tangent, _)| {
            let par = tangent.dot(&f);
            ((f - tangent * par).norm(), par.abs())
        });
        let row = &mut rows[b];
        if let Some((f, _, s)) = sim {
            let f = f.norm();
            row.contact_ticks += 1;
            row.peak = row.peak.max(r.felt.norm());
            row.mean += f;
            row.mean_perp += perp;
            row.mean_par += par;
            if phase == Phase::Along {
                row.along_ticks += 1;
                row.along_par += par;
                let third = ((s / length * 3.0).floor().max(0.0) as usize).min(2);
                row.place[third].push(f);
            }
            if phase == Phase::Across {
                row.across_ticks += 1;
                row.across_perp += perp;
            }
        }
        let blk = &session.blocks[b];
        match phase {
            Phase::Along => along[b].push((t - blk.along.0, par)),
            Phase::Across => across[b].push((t - blk.across.0, perp)),
            Phase::Approach => {}
        }
        write_row(csv, law, blk.hair, t, phase, &r, sim, perp, par).map_err(csv_err)?;
        if shots.first().is_some_and(|(ts, _)| t >= *ts) {
            let (_, name) = shots.remove(0);
            render(&opts.out.join(&name), &mut ls, &config, blk.hair, &r, t)?;
        }
    }
    finish_block(&mut rows[block_start.0], &ls, &block_start, config.period);
    let outcome = ls.finish().map_err(|e| e.to_string())?;

    let series = |data: &[Vec<(f64, f64)>]| -> Vec<Series> {
        data.iter()
            .zip(&opts.hairs)
            .map(|(points, &h)| Series {
                label: h.name().to_owned(),
                color: hair_color(h),
                points: points.clone(),
            })
            .collect()
    };
    raster::plot(
        &opts.out.join(format!("forces_{law}.png")),
        &[
            Panel {
                title: format!(
                    "Along the strands (root to tip, 10 cm/s), law {law}: parallel force"
                ),
                axes: ("time since stroke start (s)".into(), "F_par (N)".into()),
                series: series(&along),
            },
            Panel {
                title: format!("Across the wisp (5 cm/s), law {law}: perpendicular force"),
                axes: ("time since stroke start (s)".into(), "F_perp (N)".into()),
                series: series(&across),
            },
        ],
    )?;
    if let Some(path) = record {
        save_recording(path, outcome.recording, outcome.schedule, &config)?;
    }
    Ok(Session {
        rows,
        solver,
        ticks,
        guard_faults: outcome.guard.faults,
        solver_failures: outcome.failures,
    })
}

/// The simulation's force on the tool in the frame tick `r` rendered (N, world; the wisp's
/// reaction in the frame's state, before the local model and the guard), the strand's unit
/// tangent where it acts, and the arclength (m):
/// the tracked contact's tangent, or (contact law, tracker free) the published strand's
/// sampled tangent nearest the contact. `None` without a reaction.
fn simulated(
    r: &TickReport,
    ls: &mut Lockstep,
    length: f64,
) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    let reaction = r.reaction?;
    let f = reaction.force;
    if let Some(c) = r.contact.filter(|c| c.strand == reaction.strand) {
        return Some((f, c.tangent, c.s));
    }
    let frame = ls.frame();
    let shape = frame.strands.get(reaction.strand)?;
    let n = shape.tangents.len();
    if n < 2 {
        return None;
    }
    // Samples are evenly spaced in arclength, root (0) to tip (L).
    let i = ((reaction.s / length) * (n - 1) as f64).round() as usize;
    Some((f, shape.tangents[i.min(n - 1)], reaction.s))
}

fn row_for(hair: HairType, law: ForceLaw) -> Row {
    let p = hair.properties();
    Row {
        law: law.name().to_owned(),
        hair: hair.name().to_owned(),
        ei: p.ei,
        friction_cn: hair.friction_cn(),
        beta: p.beta,
        f: p.friction,
        ..Row::default()
    }
}

fn finish_block(
    row: &mut Row,
    ls: &Lockstep,
    start: &(usize, LockstepTiming, SimCounters),
    period: f64,
) {
    let (t0, t1) = (start.1, ls.timing());
    let c = ls.sim().frame().counters;
    let ticks = (t1.ticks - t0.ticks).max(1) as f64;
    let sim_time = c.sim_time - start.2.sim_time;
    row.tick_us = (t1.haptic - t0.haptic) / ticks * 1e6;
    row.haptic_hz = 1.0 / period;
    let per_second = |x: u64| {
        if sim_time > 0.0 {
            x as f64 / sim_time
        } else {
            0.0
        }
    };
    row.sim_hz = per_second(c.frames - start.2.frames);
    row.ida_steps = per_second(c.ida_steps - start.2.ida_steps);
    row.rtf = if t1.sim > t0.sim {
        sim_time / (t1.sim - t0.sim)
    } else {
        0.0
    };
    let n = row.contact_ticks.max(1) as f64;
    row.contact_s = row.contact_ticks as f64 * period;
    row.mean /= n;
    row.mean_perp /= n;
    row.mean_par /= n;
    row.along_par /= row.along_ticks.max(1) as f64;
    row.across_perp /= row.across_ticks.max(1) as f64;
    for (f, v) in row.by_place.iter_mut().zip(&mut row.place) {
        v.sort_by(f64::total_cmp);
        *f = v.get(v.len() / 2).copied().unwrap_or(0.0);
    }
}

#[allow(clippy::too_many_arguments)]
fn write_row(
    w: &mut impl std::io::Write,
    law: ForceLaw,
    hair: HairType,
    t: f64,
    phase: Phase,
    r: &TickReport,
    sim: Option<(Vector3<f64>, Vector3<f64>, f64)>,
    perp: f64,
    par: f64,
) -> std::io::Result<()> {
    let phase = match phase {
        Phase::Along => "along",
        Phase::Across => "across",
        Phase::Approach => "approach",
    };
    let (strand, s) = match (r.reaction, sim) {
        (Some(re), Some((_, _, s))) => (re.strand.to_string(), format!("{s:.6}")),
        _ => (String::new(), String::new()),
    };
    let f = r.felt;
    writeln!(
        w,
        "{law},{},{t:.3},{phase},{},{strand},{s},{:.6},{:.6},{:.6},{:.6},{perp:.6},{par:.6},{}",
        hair.name(),
        u8::from(sim.is_some()),
        f.x,
        f.y,
        f.z,
        f.norm(),
        r.reaction.map_or(0, |re| re.contacts)
    )
}

/// When to render frames: each block mid-way down the along stroke and near the end of the
/// across stroke (where the held strand is dragged furthest).
fn frame_times(s: &CombSession, law: ForceLaw) -> Vec<(f64, String)> {
    let mut v: Vec<(f64, String)> = s
        .blocks
        .iter()
        .flat_map(|b| {
            let name = b.hair.name();
            [
                (
                    b.along.0 + 0.6 * (b.along.1 - b.along.0),
                    format!("frame_{law}_{name}_along.png"),
                ),
                (b.across.1 - 0.05, format!("frame_{law}_{name}_across.png")),
            ]
        })
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn render(
    path: &Path,
    ls: &mut Lockstep,
    config: &InteractionConfig,
    hair: HairType,
    r: &TickReport,
    t: f64,
) -> Result<(), String> {
    let frame = ls.frame().clone();
    let (perp, par) = r.contact.map_or((0.0, 0.0), |c| force_parts(&r.felt, &c));
    let lines = vec![
        format!("{}  t = {t:.2} s", hair.name()),
        format!("|F| = {:.3} N  perp {perp:.3}  par {par:.3}", r.felt.norm()),
        match r.contact {
            Some(c) => format!("contact: strand {} at s = {:.1} mm", c.strand, c.s * 1e3),
            None => "contact: free".to_owned(),
        },
    ];
    raster::render_frame(
        path,
        &FrameScene {
            frame: &frame,
            hair,
            brush: &config.haptic.brush,
            pose: r.pose,
            contact: r.contact,
            felt: r.felt,
            lines,
        },
    )
}

/// The table text: per law and hair type, the simulation's forces across and along the
/// strands and by where along the strand the tool acts, with the orderings they show (measured,
/// next to Table 1's).
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nForces of the simulated wisp on the tool while combing (scripted strokes; N, before the guard):"
    );
    let _ = writeln!(
        s,
        "{:<7} {:<4} {:>7} {:>7} | {:>7} {:>9} {:>9} | {:>10} {:>11} | {:>9} {:>9} {:>9} | {:>7} {:>8} {:>6}",
        "law", "hair", "EI nNm2", "fric cN", "contact", "peak felt", "mean", "along:par",
        "across:perp", "root 1/3", "mid 1/3", "tip 1/3", "sim Hz", "steps/s", "RTF"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<7} {:<4} {:>7.2} {:>7.3} | {:>6.2}s {:>9.2e} {:>9.2e} | {:>10.2e} {:>11.2e} | {:>9.2e} {:>9.2e} {:>9.2e} | {:>7.0} {:>8.0} {:>6.2}",
            r.law, r.hair, r.ei * 1e9, r.friction_cn, r.contact_s, r.peak, r.mean, r.along_par,
            r.across_perp, r.by_place[0], r.by_place[1], r.by_place[2], r.sim_hz, r.ida_steps, r.rtf
        );
    }
    let names = |v: &[&Row]| {
        v.iter()
            .map(|r| r.hair.as_str())
            .collect::<Vec<_>>()
            .join(" > ")
    };
    let mut laws: Vec<&str> = rows.iter().map(|r| r.law.as_str()).collect();
    laws.dedup();
    let by = |law: &str, key: &dyn Fn(&Row) -> f64| {
        let mut v: Vec<&Row> = rows.iter().filter(|r| r.law == law).collect();
        v.sort_by(|a, b| key(b).total_cmp(&key(a)));
        names(&v)
    };
    if let Some(first) = laws.first() {
        let _ = writeln!(
            s,
            "Table 1: by EI {}; by friction {}",
            by(first, &|r| r.ei),
            by(first, &|r| r.friction_cn)
        );
    }
    for law in &laws {
        let _ = writeln!(
            s,
            "measured, law {law}: by across:perp {}; by along:par {}",
            by(law, &|r| r.across_perp),
            by(law, &|r| r.along_par)
        );
    }
    if rows.iter().any(|r| r.hair == "H2") {
        let _ = writeln!(s, "  (H2 has no friction measurement in Table 1: the mean of the others, 0.693 cN, is used)");
    }
    let _ = writeln!(
        s,
        "forces: the simulation's reaction on the tool in the frame each 1 kHz tick rendered, split along\n\
         and across the strand where it acts; root/mid/tip 1/3: median |F| during the along stroke by\n\
         where the contact is. sim: frames per simulated second, IDA steps (all strands) per simulated\n\
         second, RTF = simulated time / simulation compute time (one core)."
    );
    s
}

/// Writes the device samples to `path` and the schedule (with the settings) to `path.schedule`.
pub fn save_recording(
    path: &Path,
    recording: Option<SessionRecording>,
    mut schedule: Schedule,
    config: &InteractionConfig,
) -> Result<(), String> {
    let recording = recording.ok_or("nothing was recorded")?;
    recording.save(path).map_err(|e| e.to_string())?;
    schedule.meta = config_to_meta(config);
    let sched = schedule_path(path);
    schedule.save(&sched).map_err(|e| e.to_string())?;
    println!(
        "recorded {} samples to {} (schedule: {})",
        recording.samples.len(),
        path.display(),
        sched.display()
    );
    Ok(())
}

/// `FILE.schedule` next to a recording `FILE`.
pub fn schedule_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".schedule");
    PathBuf::from(s)
}

/// Replays a recording; with its schedule, checks every force against the recorded one.
pub fn replay(path: &Path, out: &Path, base: &InteractionConfig) -> Result<(), String> {
    let recording = SessionRecording::load(path).map_err(|e| e.to_string())?;
    let sched_path = schedule_path(path);
    let schedule = if sched_path.exists() {
        Some(Schedule::load(&sched_path).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let mut config = match &schedule {
        Some(s) => config_from_meta(&s.meta, base)?,
        None => base.clone(),
    };
    config.record = false;
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create output folder {}: {e}", out.display()))?;
    let samples = recording.samples.len();
    let device = ReplayDevice::new(recording);
    let mut ls = Lockstep::new(Box::new(device), &config, None).map_err(|e| e.to_string())?;
    let csv_path = out.join("replay_forces.csv");
    let mut csv = create(&csv_path)?;
    let csv_err = |e: std::io::Error| format!("cannot write {}: {e}", csv_path.display());
    writeln!(csv, "t_s,fx_N,fy_N,fz_N").map_err(csv_err)?;
    let (mut ticks, mut mismatch) = (0usize, None);
    match &schedule {
        Some(s) => {
            if s.ticks.len() != samples {
                return Err(format!(
                    "{} has {samples} samples but its schedule {} ticks",
                    path.display(),
                    s.ticks.len()
                ));
            }
            for log in &s.ticks {
                if os::interrupted() {
                    return Err("interrupted".to_owned());
                }
                let r = ls.replay_tick(log, &s.steps).map_err(|e| e.to_string())?;
                let same = r
                    .sent
                    .iter()
                    .zip(log.sent.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                if !same && mismatch.is_none() {
                    mismatch = Some((ticks, log.sent, r.sent));
                }
                writeln!(csv, "{},{},{},{}", log.time, r.sent.x, r.sent.y, r.sent.z)
                    .map_err(csv_err)?;
                ticks += 1;
            }
        }
        None => {
            println!("{} not found: replaying on the default lockstep schedule (deterministic, but not the recorded interleaving)", sched_path.display());
            let controls = hairhandle::interaction::ControlState::new(config.sim.hair);
            while ticks < samples {
                let t = ls.time();
                let r = ls.tick(&controls).map_err(|e| format!("device: {e}"))?;
                writeln!(csv, "{t},{},{},{}", r.sent.x, r.sent.y, r.sent.z).map_err(csv_err)?;
                ticks += 1;
            }
        }
    }
    csv.flush().map_err(csv_err)?;
    ls.finish().map_err(|e| e.to_string())?;
    match (schedule.is_some(), mismatch) {
        (true, None) => {
            println!("replay: {ticks} ticks, every force identical to the recording (bit for bit); forces in {}", csv_path.display());
            Ok(())
        }
        (true, Some((i, want, got))) => Err(format!(
            "replay differs from the recording at tick {i}: recorded {:?} N, replayed {:?} N",
            want.as_slice(),
            got.as_slice()
        )),
        (false, _) => {
            println!("replay: {ticks} ticks; forces in {}", csv_path.display());
            Ok(())
        }
    }
}
