//! `haptic-demo [SCENE.toml]`: comb virtual Super-Helix hair and feel the hair type.
//!
//! With a display: a 3D window over the head of `SCENE.toml` (by default the head of
//! `scenes/demo.toml`, built in; `--wisp` or `--strands N`: the row of strands instead),
//! driven by the device `--device` names (by default the Omega when its DHD library finds
//! one, else the mouse), with styling controls, hairstyle save and load, autosave and export.
//! Without one, or with `--headless`: the scripted comb session over every hair type on the
//! wisp, with its table, force traces (CSV), plots and frames (PNG) in `--out`. `--record
//! FILE` records a session, `--replay FILE` replays it and checks the forces sample for sample.

mod camera;
mod device;
mod draw3d;
mod hair_view;
mod headless;
mod raster;
mod settings;
mod window;

use clap::Parser;
use hairhandle::interaction::{
    os, ForceLaw, InteractionConfig, SimConfig, StyleFiles, WispConfig, MAX_FIBRES,
};
use hairhandle::model::{HairType, ModelKind};
use hairhandle::scene::{HeadScene, Scene};
use hairhandle::solver::SolverKind;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "Comb virtual Super-Helix hair with a haptic device (or the mouse) and feel the hair type"
)]
struct Cli {
    /// Window: the scene whose head to comb (its `[head]` section; errors name the file, line
    /// and field). Default: the built-in scenes/demo.toml (60 short guides).
    #[arg(value_name = "SCENE.toml")]
    scene: Option<PathBuf>,
    /// Window: comb the row of strands (the wisp, `--strands`) instead of a head.
    #[arg(long, conflicts_with = "scene")]
    wisp: bool,
    /// Run the scripted comb session without a window (the default when there is no display).
    /// It always combs the wisp (its table compares the hair types on the same strands).
    #[arg(long)]
    headless: bool,
    /// Output folder of a headless run or a replay; in the window, where the autosave, the
    /// hairstyle file and the exports go (unless --style / --autosave say otherwise).
    #[arg(long, value_name = "DIR", default_value = "out/haptic-demo")]
    out: PathBuf,
    /// Window: the hairstyle file key S saves to and key L loads from (default OUT/hairstyle.json).
    #[arg(long, value_name = "FILE")]
    style: Option<PathBuf>,
    /// Window: the autosave, written before a load, a fix or a curliness change and when the
    /// demo exits (default OUT/autosave.json; never the --style file).
    #[arg(long, value_name = "FILE")]
    autosave: Option<PathBuf>,
    /// Window: also export the guides and render strands (OBJ, USD) to OUT when the demo exits,
    /// as key X does.
    #[arg(long)]
    export_at_exit: bool,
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
    /// Strands in the wisp (default 7); in the window, implies --wisp.
    #[arg(long, conflicts_with = "scene", value_parser = clap::value_parser!(u32).range(1..=200))]
    strands: Option<u32>,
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

/// The options only the window uses.
const WINDOW_ONLY: &str =
    "SCENE.toml, --device, --screenshot, --frames, --seconds, --style, --autosave and --export-at-exit";

fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|d| !d.is_empty()))
}

fn config(cli: &Cli) -> InteractionConfig {
    InteractionConfig {
        sim: SimConfig {
            wisp: WispConfig {
                strands: cli.strands.unwrap_or(7) as usize,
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

/// The built-in default head (scenes/demo.toml).
const DEMO_SCENE: &str = include_str!("../../../scenes/demo.toml");

/// The head the window combs: `SCENE.toml`'s, the built-in demo head, or none for the wisp.
fn head_scene(cli: &Cli) -> Result<Option<HeadScene>, String> {
    if cli.wisp || cli.strands.is_some() {
        return Ok(None);
    }
    let scene = match &cli.scene {
        Some(path) => Scene::load(path).map_err(|e| e.to_string())?,
        None => {
            Scene::parse(DEMO_SCENE, "scenes/demo.toml (built in)").map_err(|e| e.to_string())?
        }
    };
    match scene.head {
        Some(head) => Ok(Some(head)),
        None => Err(format!(
            "{}: no [head] section: haptic-demo combs a head (see scenes/head.toml), or the row              of strands with --wisp; `hairhandle simulate {0}` runs this scene's strands",
            cli.scene
                .as_deref()
                .unwrap_or(std::path::Path::new("scenes/demo.toml"))
                .display()
        )),
    }
}

/// The hairstyle files of a window session: `--style` and `--autosave` (or their defaults in
/// `--out`), refused when they are the same file (the autosave would overwrite the user's).
fn style_files(cli: &Cli) -> Result<StyleFiles, String> {
    let files = StyleFiles {
        file: cli
            .style
            .clone()
            .unwrap_or_else(|| cli.out.join("hairstyle.json")),
        autosave: cli
            .autosave
            .clone()
            .unwrap_or_else(|| cli.out.join("autosave.json")),
    };
    let absolute = |p: &PathBuf| std::path::absolute(p).unwrap_or_else(|_| p.clone());
    if absolute(&files.file) == absolute(&files.autosave) {
        return Err(format!(
            "--autosave {} is the hairstyle file (--style): the autosave would overwrite it",
            files.autosave.display()
        ));
    }
    for dir in [
        Some(cli.out.as_path()),
        files.file.parent(),
        files.autosave.parent(),
    ]
    .into_iter()
    .flatten()
    .filter(|d| !d.as_os_str().is_empty())
    {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create folder {}: {e}", dir.display()))?;
    }
    Ok(files)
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
        || cli.device != device::DeviceChoice::Auto
        || cli.scene.is_some()
        || cli.style.is_some()
        || cli.autosave.is_some()
        || cli.export_at_exit;
    if !window_wanted {
        if window_only {
            return Err(format!("{WINDOW_ONLY} need a window: a display (DISPLAY or WAYLAND_DISPLAY) and no --headless; without one, try xvfb-run -a"));
        }
        if !cli.headless {
            println!("no display (DISPLAY and WAYLAND_DISPLAY are unset): running the scripted comb session headless (on the wisp)");
        }
        return headless(cli, config);
    }
    let head = head_scene(cli)?;
    if head.is_some() && cli.record.is_some() {
        return Err("--record records the wisp's sessions only (a replay rebuilds the wisp from the schedule's settings): add --wisp".to_owned());
    }
    let files = style_files(cli)?;
    let mut window_config = config.clone();
    if let Some(h) = &head {
        window_config.sim = window_config.sim.with_head(h);
    }
    window_config.sim.style_files = Some(files);
    let opts = window::Options {
        config: window_config,
        device: cli.device,
        sources: device::Sources::default(),
        render: cli.render.map(|n| n as usize),
        head: head.map(|h| (h.scalp, h.head.scalp, h.head.region)),
        out: cli.out.clone(),
        export_at_exit: cli.export_at_exit,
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
                return Err(format!("no window ({why}): {WINDOW_ONLY} need one"));
            }
            println!("no window ({why}): running the scripted comb session headless (on the wisp)");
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
