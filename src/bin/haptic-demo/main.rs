//! `haptic-demo`: comb virtual Super-Helix hair and feel the hair type.
//!
//! With a display: a 3D window driven by the device `--device` names (by default the Omega when
//! its DHD library finds one, else the mouse).
//! Without one, or with `--headless`: the scripted comb session over every hair type, with its
//! table, force traces (CSV), plots and frames (PNG) in `--out`. `--record FILE` records a
//! session, `--replay FILE` replays it and checks the forces sample for sample.

mod camera;
mod device;
mod draw3d;
mod hair_view;
mod headless;
mod raster;
mod settings;
mod window;

use clap::Parser;
use hairhandle::interaction::{os, ForceLaw, InteractionConfig, SimConfig, WispConfig, MAX_FIBRES};
use hairhandle::model::{HairType, ModelKind};
use hairhandle::solver::SolverKind;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Comb virtual Super-Helix hair with a haptic device (or the mouse) and feel the hair type"
)]
struct Cli {
    /// Run the scripted comb session without a window (the default when there is no display).
    #[arg(long)]
    headless: bool,
    /// Output folder of a headless run or a replay.
    #[arg(long, value_name = "DIR", default_value = "out/haptic-demo")]
    out: PathBuf,
    /// Hair types of the headless session, in order (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "H1,H2,GA1,GC3", value_parser = parse_hair)]
    hair: Vec<HairType>,
    /// Record the session: device samples to FILE, the schedule to FILE.schedule.
    #[arg(long, value_name = "FILE", conflicts_with = "replay")]
    record: Option<PathBuf>,
    /// Replay a recorded session (headless) and check every force against the recording.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// Window: the device. `auto`: the Omega if found, else the mouse; `mouse`: the mouse drives
    /// a virtual omega.3; `virtual`: scripted comb strokes; `omega`: a Force Dimension device
    /// (DHD library); `hid`: a 3D mouse (input only); `position`: the Omega as position input,
    /// force output off.
    #[arg(long, value_enum, default_value_t = device::DeviceChoice::Auto)]
    device: device::DeviceChoice,
    /// Window: render strands drawn, interpolated from the simulated guides (0: the guides only;
    /// default 400 over the wisp, 5000 over a head).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=100_000))]
    render: Option<u32>,
    /// Window: save a screenshot (PNG) when the window quits by --frames or --seconds.
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// Window: quit after this many frames.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    frames: Option<u32>,
    /// Window: quit at this session time (s).
    #[arg(long, value_name = "S", value_parser = parse_seconds)]
    seconds: Option<f64>,
    /// Strands in the wisp.
    #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u32).range(1..=200))]
    strands: u32,
    /// Segments per strand (the generated equations cover every count).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=50))]
    segments: u32,
    /// Wisp scale: real fibres each simulated strand stands for (1 to 1e6). The hand feels the
    /// reaction of all of them.
    #[arg(long, default_value_t = WispConfig::default().fibres, value_parser = parse_fibres)]
    fibres: f64,
    /// Force law(s): `contact` (teeth as solid capsules against every strand: penalty normal
    /// force and Coulomb friction) or `paper` (the paper's damping law on the held strand). The
    /// window uses the first: `paper` by default, because the contact law simulates the 7-strand
    /// wisp below real time on 2 cores (README); the headless session runs each in turn.
    #[arg(long, value_delimiter = ',', default_value = "paper,contact")]
    law: Vec<ForceLaw>,
    /// Strand equations: `generated`, `recursive` (hand-written O(N), plain f64) or `handwritten` (dual-number oracle).
    #[arg(long, default_value = "generated")]
    solver: SolverKind,
    /// Super-Helix model: `super-helix-2` (twist and bend about the major axis, the paper's; the
    /// default, see docs/fidelity.md) or `super-helix-3` (twist and both bends: strands also
    /// bend out of the wisp's plane).
    #[arg(long, default_value = "super-helix-2")]
    model: ModelKind,
}

fn parse_hair(s: &str) -> Result<HairType, String> {
    HairType::parse(s.trim())
        .ok_or_else(|| format!("unknown hair type `{s}` (expected H1, H2, GA1 or GC3)"))
}

fn parse_fibres(s: &str) -> Result<f64, String> {
    let n: f64 = s
        .trim()
        .parse()
        .map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if n.is_finite() && (1.0..=MAX_FIBRES).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} fibres per strand is outside 1..=1e6"))
    }
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    let t: f64 = s
        .trim()
        .parse()
        .map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if t.is_finite() && t > 0.0 && t <= 86_400.0 {
        Ok(t)
    } else {
        Err(format!("{t} s is outside (0, 86400]"))
    }
}

fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()))
}

fn config(cli: &Cli) -> InteractionConfig {
    InteractionConfig {
        sim: SimConfig {
            wisp: WispConfig {
                strands: cli.strands as usize,
                segments: cli.segments as usize,
                fibres: cli.fibres,
                model: cli.model,
                ..WispConfig::default()
            },
            hair: cli.hair.first().copied().unwrap_or(HairType::GA1),
            solver: cli.solver,
            law: cli.law.first().copied().unwrap_or_default(),
            ..SimConfig::default()
        },
        ..InteractionConfig::default()
    }
}

fn headless(cli: &Cli, config: InteractionConfig) -> Result<(), String> {
    if cli.hair.is_empty() {
        return Err("--hair needs at least one hair type".to_owned());
    }
    if cli.law.is_empty() {
        return Err("--law needs at least one of contact, paper".to_owned());
    }
    headless::run(&headless::Options {
        out: cli.out.clone(),
        hairs: cli.hair.clone(),
        laws: cli.law.clone(),
        record: cli.record.clone(),
        config,
    })
}

fn run(cli: &Cli) -> Result<(), String> {
    if let Err(e) = os::install_interrupt_handler() {
        eprintln!("haptic-demo: warning: {e}; Ctrl-C will not stop the session cleanly");
    }
    let config = config(cli);
    if let Some(file) = &cli.replay {
        return headless::replay(file, &cli.out, &config);
    }
    if cli.screenshot.is_some() && cli.frames.is_none() && cli.seconds.is_none() {
        return Err("--screenshot needs --frames or --seconds (when to take it)".to_owned());
    }
    let window_wanted = !cli.headless && has_display();
    let window_only = cli.screenshot.is_some()
        || cli.frames.is_some()
        || cli.seconds.is_some()
        || cli.device != device::DeviceChoice::Auto;
    if !window_wanted {
        if window_only {
            return Err("--device, --screenshot, --frames and --seconds need a window: a display (DISPLAY or WAYLAND_DISPLAY) and no --headless; without one, try xvfb-run -a".to_owned());
        }
        if !cli.headless {
            println!("no display (DISPLAY and WAYLAND_DISPLAY are unset): running the scripted comb session headless");
        }
        return headless(cli, config);
    }
    let opts = window::Options {
        config: config.clone(),
        device: cli.device,
        sources: device::Sources::default(),
        render: cli.render.map(|n| n as usize),
        head: None,
        record: cli.record.clone(),
        screenshot: cli.screenshot.clone(),
        frames: cli.frames,
        seconds: cli.seconds,
    };
    match window::run(opts) {
        Ok(()) => Ok(()),
        Err(window::WindowError::Failed(e)) => Err(e),
        Err(window::WindowError::NoWindow(why)) => {
            if window_only {
                return Err(format!(
                    "no window ({why}): --device, --screenshot, --frames and --seconds need one"
                ));
            }
            println!("no window ({why}): running the scripted comb session headless");
            headless(cli, config)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("haptic-demo: error: {e}");
            ExitCode::FAILURE
        }
    }
}
