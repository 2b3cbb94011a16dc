//! Headless mode: the scripted comb session over every hair type on a stepped clock (so every
//! number is reproducible), its table, force traces, plots and frames; and `--replay`.

use crate::raster::{self, hair_color, FrameScene, Panel, Series};
use crate::settings::{config_from_meta, config_to_meta};
use hairhandle::haptics::{Clock, ReplayDevice, SessionRecording, VirtualDevice};
use hairhandle::interaction::{
    comb_session, force_parts, os, CombSession, InteractionConfig, Lockstep, LockstepTiming, Phase,
    Schedule, StrokeSpeeds, TickReport,
};
use hairhandle::model::HairType;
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
    /// Record the session to this file.
    pub record: Option<PathBuf>,
    /// Session settings.
    pub config: InteractionConfig,
}

/// Per hair type results (forces in N, felt by the user).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Row {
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
    /// Time in contact (s).
    pub contact_s: f64,
    /// Peak |F| (N).
    pub peak: f64,
    /// Mean |F| in contact (N).
    pub mean: f64,
    /// Mean perpendicular part in contact (N).
    pub mean_perp: f64,
    /// Mean parallel part in contact (N).
    pub mean_par: f64,
    /// Mean parallel part during the along stroke (N).
    pub along_par: f64,
    /// Mean perpendicular part during the across stroke (N).
    pub across_perp: f64,
    /// Mean haptic tick cost (us).
    pub tick_us: f64,
    /// Haptic rate (Hz; stepped clock).
    pub haptic_hz: f64,
    /// Simulation frames per simulated second (Hz).
    pub sim_hz: f64,
    /// Simulated time per second of simulation compute.
    pub rtf: f64,
    #[serde(skip)]
    contact_ticks: u64,
    #[serde(skip)]
    along_ticks: u64,
    #[serde(skip)]
    across_ticks: u64,
}

#[derive(Serialize)]
struct Summary<'a> {
    rows: &'a [Row],
    across_order_ok: bool,
    along_order_ok: bool,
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

/// Runs the session and writes everything to `opts.out`.
pub fn run(opts: &Options) -> Result<(), String> {
    let wall = Instant::now();
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("cannot create output folder {}: {e}", opts.out.display()))?;
    let mut config = opts.config.clone();
    config.sim.hair = opts.hairs[0];
    config.record = opts.record.is_some();
    let session = comb_session(&config.haptic.mapping, &opts.hairs, StrokeSpeeds::default())
        .ok_or("no hair types given")?;
    let device =
        VirtualDevice::scripted(session.script.clone(), Clock::Stepped { dt: config.period });
    println!(
        "device: scripted virtual device ({} s of comb strokes, {} hair types, stepped clock)",
        (session.duration() * 10.0).round() / 10.0,
        opts.hairs.len()
    );
    let mut ls = Lockstep::new(Box::new(device), &config, None).map_err(|e| e.to_string())?;
    let solver = ls.sim().solver().to_owned();
    println!(
        "wisp: {} strands x {} segments, each standing for {:.0} fibres (wisp scale), solver {solver}",
        config.sim.wisp.strands, config.sim.wisp.segments, config.sim.wisp.fibres
    );

    let csv_path = opts.out.join("forces.csv");
    let mut csv = create(&csv_path)?;
    let csv_err = |e: std::io::Error| format!("cannot write {}: {e}", csv_path.display());
    writeln!(
        csv,
        "hair,t_s,phase,attached,strand,s_m,fx_N,fy_N,fz_N,f_N,f_perp_N,f_par_N"
    )
    .map_err(csv_err)?;

    let mut rows: Vec<Row> = opts.hairs.iter().map(|&h| row_for(h)).collect();
    let mut along: Vec<Vec<(f64, f64)>> = vec![Vec::new(); rows.len()];
    let mut across: Vec<Vec<(f64, f64)>> = vec![Vec::new(); rows.len()];
    let mut shots = frame_times(&session);
    let ticks = (session.duration() / config.period).ceil() as u64;
    let mut block_start = (0usize, ls.timing(), 0u64, 0.0f64);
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
            block_start = (
                b,
                ls.timing(),
                ls.sim().frame().counters.frames,
                ls.sim().frame().counters.sim_time,
            );
        }
        let (perp, par) = r.contact.map_or((0.0, 0.0), |c| force_parts(&r.felt, &c));
        let row = &mut rows[b];
        if r.contact.is_some() {
            let f = r.felt.norm();
            row.contact_ticks += 1;
            row.peak = row.peak.max(f);
            row.mean += f;
            row.mean_perp += perp;
            row.mean_par += par;
            if phase == Phase::Along {
                row.along_ticks += 1;
                row.along_par += par;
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
        write_row(&mut csv, blk.hair, t, phase, &r, perp, par).map_err(csv_err)?;
        if shots.first().is_some_and(|(ts, _)| t >= *ts) {
            let (_, name) = shots.remove(0);
            render(&opts.out.join(&name), &mut ls, &config, blk.hair, &r, t)?;
        }
    }
    finish_block(&mut rows[block_start.0], &ls, &block_start, config.period);
    csv.flush().map_err(csv_err)?;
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
        &opts.out.join("forces.png"),
        &[
            Panel {
                title: "Along the strands (root to tip, 10 cm/s): parallel force f(gamma) v".into(),
                axes: ("time since stroke start (s)".into(), "F_par (N)".into()),
                series: series(&along),
            },
            Panel {
                title: "Across the held strand (5 cm/s): perpendicular force beta v".into(),
                axes: ("time since stroke start (s)".into(), "F_perp (N)".into()),
                series: series(&across),
            },
        ],
    )?;

    let (across_ok, along_ok, table) = table(&rows);
    print!("{table}");
    std::fs::write(opts.out.join("table.txt"), &table)
        .map_err(|e| format!("cannot write {}: {e}", opts.out.join("table.txt").display()))?;
    let summary = Summary {
        rows: &rows,
        across_order_ok: across_ok,
        along_order_ok: along_ok,
        solver,
        ticks,
        wall_s: wall.elapsed().as_secs_f64(),
        guard_faults: outcome.guard.faults,
        solver_failures: outcome.failures,
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(opts.out.join("summary.json"), json).map_err(|e| {
        format!(
            "cannot write {}: {e}",
            opts.out.join("summary.json").display()
        )
    })?;
    if let Some(path) = &opts.record {
        save_recording(path, outcome.recording, outcome.schedule, &config)?;
    }
    println!(
        "wrote {} (forces.csv, forces.png, frame_*.png, table.txt, summary.json) in {:.1} s",
        opts.out.display(),
        wall.elapsed().as_secs_f64()
    );
    Ok(())
}

fn row_for(hair: HairType) -> Row {
    let p = hair.properties();
    Row {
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
    start: &(usize, LockstepTiming, u64, f64),
    period: f64,
) {
    let (t0, t1) = (start.1, ls.timing());
    let c = ls.sim().frame().counters;
    let ticks = (t1.ticks - t0.ticks).max(1) as f64;
    let sim_time = c.sim_time - start.3;
    row.tick_us = (t1.haptic - t0.haptic) / ticks * 1e6;
    row.haptic_hz = 1.0 / period;
    row.sim_hz = if sim_time > 0.0 {
        (c.frames - start.2) as f64 / sim_time
    } else {
        0.0
    };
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
}

fn write_row(
    w: &mut impl std::io::Write,
    hair: HairType,
    t: f64,
    phase: Phase,
    r: &TickReport,
    perp: f64,
    par: f64,
) -> std::io::Result<()> {
    let phase = match phase {
        Phase::Along => "along",
        Phase::Across => "across",
        Phase::Approach => "approach",
    };
    let (strand, s) = r.contact.map_or((String::new(), String::new()), |c| {
        (c.strand.to_string(), format!("{:.6}", c.s))
    });
    let f = r.felt;
    writeln!(
        w,
        "{},{t:.3},{phase},{},{strand},{s},{:.6},{:.6},{:.6},{:.6},{perp:.6},{par:.6}",
        hair.name(),
        u8::from(r.contact.is_some()),
        f.x,
        f.y,
        f.z,
        f.norm()
    )
}

/// When to render frames: each block mid-way down the along stroke and near the end of the
/// across stroke (where the held strand is dragged furthest).
fn frame_times(s: &CombSession) -> Vec<(f64, String)> {
    let mut v: Vec<(f64, String)> = s
        .blocks
        .iter()
        .flat_map(|b| {
            let name = b.hair.name();
            [
                (
                    b.along.0 + 0.6 * (b.along.1 - b.along.0),
                    format!("frame_{name}_along.png"),
                ),
                (b.across.1 - 0.05, format!("frame_{name}_across.png")),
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

/// The table text and whether the across and along orderings follow Table 1.
pub fn table(rows: &[Row]) -> (bool, bool, String) {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nForces felt while combing the default wisp (scripted strokes; forces in N):"
    );
    let _ = writeln!(
        s,
        "{:<4} {:>8} {:>8} {:>6} {:>6} | {:>7} {:>7} {:>7} {:>7} {:>7} | {:>10} {:>10} | {:>7} {:>8} {:>7} {:>6}",
        "hair", "EI nNm2", "fric cN", "beta", "f", "contact", "peak", "mean", "perp", "par",
        "along:par", "across:perp", "tick us", "haptic", "sim Hz", "RTF"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<4} {:>8.2} {:>8.3} {:>6.2} {:>6.2} | {:>6.2}s {:>7.3} {:>7.3} {:>7.3} {:>7.3} | {:>10.3} {:>11.3} | {:>7.1} {:>6.0}Hz {:>7.0} {:>6.2}",
            r.hair, r.ei * 1e9, r.friction_cn, r.beta, r.f, r.contact_s, r.peak, r.mean,
            r.mean_perp, r.mean_par, r.along_par, r.across_perp, r.tick_us, r.haptic_hz, r.sim_hz, r.rtf
        );
    }
    let order = |key: &dyn Fn(&Row) -> f64| {
        let mut v: Vec<&Row> = rows.iter().collect();
        v.sort_by(|a, b| key(b).total_cmp(&key(a)));
        v
    };
    let names = |v: &[&Row]| {
        v.iter()
            .map(|r| r.hair.as_str())
            .collect::<Vec<_>>()
            .join(" > ")
    };
    let by_ei = order(&|r| r.ei);
    let by_perp = order(&|r| r.across_perp);
    let by_fric = order(&|r| r.friction_cn);
    let by_par = order(&|r| r.along_par);
    let across_ok = names(&by_ei) == names(&by_perp);
    let along_ok = names(&by_fric) == names(&by_par);
    let verdict = |ok| if ok { "OK" } else { "DIFFERENT" };
    let _ = writeln!(
        s,
        "Table 1 check (stiffer hair resists more across the strand):"
    );
    let _ = writeln!(s, "  by EI:                 {}", names(&by_ei));
    let _ = writeln!(
        s,
        "  by across:perp force:  {}   {}",
        names(&by_perp),
        verdict(across_ok)
    );
    let _ = writeln!(
        s,
        "Table 1 check (higher friction resists more along the strand):"
    );
    let _ = writeln!(s, "  by friction:           {}", names(&by_fric));
    let _ = writeln!(
        s,
        "  by along:par force:    {}   {}",
        names(&by_par),
        verdict(along_ok)
    );
    if rows.iter().any(|r| r.hair == "H2") {
        let _ = writeln!(s, "  (H2 has no friction measurement in Table 1: the mean of the others, 0.693 cN, is used)");
    }
    let _ = writeln!(
        s,
        "haptic: stepped clock (1 kHz of session time), 'tick us' = compute per tick; sim: frames per\n\
         simulated second, RTF = simulated time / simulation compute time (one core)."
    );
    (across_ok, along_ok, s)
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
