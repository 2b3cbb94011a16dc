//! Window mode (macroquad): the wisp in front view with its twist, the brush, the contact and
//! the force, a panel with the hair type, force and rates, and the keys of the demo. The mouse
//! drives a virtual device when no Omega is attached.

use crate::headless::save_recording;
use crate::raster::{hair_color, project, DEPTH_SHEAR};
use hairhandle::haptics::{Brush, DhdDevice, HapticDevice, DETACH_BUTTON};
use hairhandle::interaction::{
    os, pointer_device, BoxedDevice, ForceLaw, Interaction, InteractionConfig, PointerSample,
    Publisher, SessionClock, ToolMapping,
};
use hairhandle::model::HairType;
use macroquad::prelude::*;
use nalgebra::Point3;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Options of the window.
pub struct Options {
    /// Session settings.
    pub config: InteractionConfig,
    /// Record the session to this file.
    pub record: Option<PathBuf>,
    /// Save a screenshot here after `frames` frames, then quit.
    pub screenshot: Option<PathBuf>,
    /// Quit after this many frames.
    pub frames: Option<u32>,
}

/// Why the window could not run.
pub enum WindowError {
    /// No window could be opened (the caller may run headless instead).
    NoWindow(String),
    /// The session failed.
    Failed(String),
}

/// Pixels per metre of the view, and the world point at its top-left corner.
const SCALE: f32 = 5000.0;
const X0: f64 = -0.07;
const Z1: f64 = 0.03;
const VIEW_W: f32 = 700.0;
/// Comb depth (world y of the tool point, m): in the wisp (teeth cross its plane) or in front.
const DEPTH_IN: f64 = -0.0075;
const DEPTH_OUT: f64 = -0.040;

fn px(p: &Point3<f64>) -> (f32, f32) {
    let (x, z) = project(p);
    (
        ((x - X0) * SCALE as f64) as f32,
        ((Z1 - z) * SCALE as f64) as f32,
    )
}

fn color(c: plotters::style::RGBColor) -> Color {
    Color::from_rgba(c.0, c.1, c.2, 255)
}

/// Opens the Omega if there is one, else a mouse-driven virtual device; says which.
fn open_device() -> (
    BoxedDevice,
    Option<Publisher<Option<PointerSample>>>,
    SessionClock,
) {
    match DhdDevice::open() {
        Ok(d) => {
            println!(
                "device: {} via {}",
                d.info().name,
                d.library_path().display()
            );
            (Box::new(d), None, SessionClock::start())
        }
        Err(e) => {
            println!("device: no Force Dimension device ({e}); the mouse drives a virtual device");
            let (tx, dev) = pointer_device();
            let clock = dev.clock();
            (Box::new(dev), Some(tx), clock)
        }
    }
}

/// Runs the window until Esc, the window is closed, `frames` frames, or Ctrl-C.
pub fn run(opts: Options) -> Result<(), WindowError> {
    if std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty()) {
        os::x11_display_opens().map_err(|e| {
            WindowError::NoWindow(format!(
                "DISPLAY={} is set but {e}",
                std::env::var("DISPLAY").unwrap_or_default()
            ))
        })?;
    }
    let (device, pointer, clock) = open_device();
    let mut config = opts.config.clone();
    config.record = opts.record.is_some();
    let interaction = Interaction::start(device, &config, None)
        .map_err(|e| WindowError::Failed(e.to_string()))?;
    let result: Arc<Mutex<Option<Result<(), String>>>> = Arc::new(Mutex::new(None));
    let out = result.clone();
    let conf = macroquad::window::Conf {
        window_title: "hairhandle: haptic hairstyling".to_owned(),
        window_width: 1100,
        window_height: 760,
        ..Default::default()
    };
    let ui = Ui {
        interaction: Some(interaction),
        pointer,
        clock,
        mapping: config.haptic.mapping,
        brush: config.haptic.brush.clone(),
        config,
        opts_record: opts.record,
        screenshot: opts.screenshot,
        frames: opts.frames,
    };
    let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        macroquad::Window::from_config(conf, async move {
            let r = ui.run().await;
            *out.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
        });
    }));
    if ran.is_err() {
        return Err(WindowError::NoWindow(
            "the window library failed to open a window".to_owned(),
        ));
    }
    let r = result.lock().unwrap_or_else(|e| e.into_inner()).take();
    // Closed with the window button: the UI future was dropped, which stopped the session.
    r.unwrap_or(Ok(())).map_err(WindowError::Failed)
}

struct Ui {
    interaction: Option<Interaction>,
    pointer: Option<Publisher<Option<PointerSample>>>,
    clock: SessionClock,
    mapping: ToolMapping,
    brush: Brush,
    config: InteractionConfig,
    opts_record: Option<PathBuf>,
    screenshot: Option<PathBuf>,
    frames: Option<u32>,
}

impl Ui {
    async fn run(mut self) -> Result<(), String> {
        let mut depth = DEPTH_OUT;
        let mut drawn = 0u32;
        let mut rates = Rates::default();
        let result = loop {
            let Some(interaction) = self.interaction.as_mut() else {
                break Ok(());
            };
            if is_key_pressed(KeyCode::Escape) || os::interrupted() || interaction.finished() {
                break Ok(());
            }
            let controls = interaction.controls();
            let keys = [
                (KeyCode::Key1, HairType::H1),
                (KeyCode::Key2, HairType::H2),
                (KeyCode::Key3, HairType::GA1),
                (KeyCode::Key4, HairType::GC3),
            ];
            for (k, h) in keys {
                if is_key_pressed(k) {
                    controls.set_hair(h);
                }
            }
            if is_key_pressed(KeyCode::D) {
                controls.request_detach();
            }
            if is_key_pressed(KeyCode::R) {
                controls.request_reset();
            }
            if is_key_pressed(KeyCode::F) {
                controls.request_fix();
            }
            // Mouse: position in the view plane; left button pushes the comb into the wisp
            // (eased over ~80 ms so the depth change is not a velocity spike).
            let (mx, my) = mouse_position();
            let target = if is_mouse_button_down(MouseButton::Left) {
                DEPTH_IN
            } else {
                DEPTH_OUT
            };
            depth += (target - depth) * (get_frame_time() as f64 / 0.08).min(1.0);
            // The pointer moves the tool in the projected plane at the current depth.
            let (sx, sz) = (X0 + mx as f64 / SCALE as f64, Z1 - my as f64 / SCALE as f64);
            let world = Point3::new(
                sx - DEPTH_SHEAR.0 * depth,
                depth,
                sz - DEPTH_SHEAR.1 * depth,
            );
            let buttons = if is_mouse_button_down(MouseButton::Right) {
                DETACH_BUTTON
            } else {
                0
            };
            if let Some(tx) = self.pointer.as_mut() {
                tx.publish(Some(PointerSample {
                    time: self.clock.now(),
                    position: self.mapping.to_device(&world),
                    buttons,
                }));
            }
            self.draw(&mut rates);
            drawn += 1;
            if self.frames.is_some_and(|n| drawn >= n) {
                if let Some(path) = &self.screenshot {
                    // export_png panics on a write error: check the path first.
                    std::fs::File::create(path)
                        .map_err(|e| format!("cannot write screenshot {}: {e}", path.display()))?;
                    get_screen_data().export_png(&path.display().to_string());
                    println!("screenshot: {}", path.display());
                }
                break Ok(());
            }
            next_frame().await;
        };
        self.finish().and(result)
    }

    fn finish(&mut self) -> Result<(), String> {
        let Some(interaction) = self.interaction.take() else {
            return Ok(());
        };
        let report = interaction.stop().map_err(|e| e.to_string())?;
        let j = report.haptic.period.jitter();
        println!(
            "session: {:.1} s, haptic {:.0} Hz (period error median {:.0} us, p99 {:.0} us, max {:.0} us), simulation {:.0} frames/s, real-time factor {:.2}",
            report.wall,
            report.haptic.period.rate(),
            j.median_us,
            j.p99_us,
            j.max_us,
            report.sim.counters.frames as f64 / report.wall.max(1e-9),
            report.sim.counters.real_time_factor(report.wall)
        );
        if let Some(e) = &report.haptic.error {
            println!("haptic loop ended: {e}");
        }
        if let Some(path) = &self.opts_record {
            let schedule = report.schedule();
            save_recording(path, report.haptic.recording, schedule, &self.config)?;
        }
        Ok(())
    }

    fn draw(&mut self, rates: &mut Rates) {
        let Some(interaction) = self.interaction.as_mut() else {
            return;
        };
        let device = interaction.device_name().to_owned();
        let view = interaction.view().clone();
        let frame = interaction.frame().clone();
        let wall = interaction.clock().now();
        rates.update(wall, &frame.counters);

        clear_background(Color::from_rgba(24, 28, 36, 255));
        let (a, b) = (
            px(&Point3::new(-0.03, 0.0, 0.0)),
            px(&Point3::new(0.03, 0.0, 0.0)),
        );
        draw_line(a.0, a.1, b.0, b.1, 4.0, GRAY);
        let hair = frame.hair.unwrap_or(view.hair);
        let strand = color(hair_color(hair));
        let tick = Color::from_rgba(90, 150, 255, 255);
        for s in &frame.strands {
            for w in s.points.windows(2) {
                let (p, q) = (px(&w[0]), px(&w[1]));
                draw_line(p.0, p.1, q.0, q.1, 2.5, strand);
            }
            for (p, n1) in s.points.iter().zip(&s.normals) {
                let (p0, p1) = (px(p), px(&(p + n1 * 0.002)));
                draw_line(p0.0, p0.1, p1.0, p1.1, 1.0, tick);
            }
        }
        let handle = self.brush.handle.transformed(&view.pose);
        let (h0, h1) = (px(&handle.a), px(&handle.b));
        let in_wisp = view.tool.position.y > 0.5 * (DEPTH_IN + DEPTH_OUT);
        let brush_color = if in_wisp {
            Color::from_rgba(200, 200, 210, 255)
        } else {
            Color::from_rgba(110, 110, 120, 255)
        };
        draw_line(
            h0.0,
            h0.1,
            h1.0,
            h1.1,
            (2.0 * handle.radius * SCALE as f64) as f32,
            brush_color,
        );
        for t in self.brush.teeth_at(&view.pose) {
            let (p, q) = (px(&t.a), px(&t.b));
            let r = (t.radius * SCALE as f64) as f32;
            draw_line(p.0, p.1, q.0, q.1, 2.0 * r, brush_color);
            draw_circle(q.0, q.1, r, brush_color);
        }
        if let Some(c) = view.contact {
            let p = px(&c.point);
            draw_circle(p.0, p.1, 5.0, GREEN);
            let q = px(&(c.point + view.felt * 0.08));
            draw_line(p.0, p.1, q.0, q.1, 3.0, RED);
            draw_circle(q.0, q.1, 4.0, RED);
        }

        // Panel.
        draw_rectangle(
            VIEW_W,
            0.0,
            screen_width() - VIEW_W,
            screen_height(),
            Color::from_rgba(34, 38, 48, 255),
        );
        let p = hair.properties();
        let (perp, par) = view.parts.unwrap_or((0.0, 0.0));
        let fault = match view.fault {
            None => "none".to_owned(),
            Some(f) => format!("{f:?}: force off (R resets)"),
        };
        let lines = [
            "hairhandle: haptic hairstyling".to_owned(),
            format!("device: {device}"),
            String::new(),
            format!("hair: {}   (keys 1-4: H1 H2 GA1 GC3)", hair.name()),
            format!(
                "  EI {:.2e} N m2, friction {:.3} cN{}",
                p.ei,
                hair.friction_cn(),
                if hair.friction_measured() {
                    ""
                } else {
                    " (mean)"
                }
            ),
            format!(
                "  beta {:.2} N s/m, f(gamma) {:.2} N s/m",
                p.beta, p.friction
            ),
            format!(
                "  wisp scale {:.0} fibres/strand, law: {}",
                self.config.sim.wisp.fibres,
                match self.config.sim.law {
                    ForceLaw::Paper => "paper (relative velocity)",
                    ForceLaw::Contact => "contact (teeth, penalty + friction)",
                }
            ),
            format!("  model {}", self.config.sim.wisp.model),
            String::new(),
            format!("force |F| {:.3} N", view.felt.norm()),
            format!("  across {perp:.3} N, along {par:.3} N"),
            match view.contact {
                Some(c) => format!("contact: strand {} at s = {:.1} mm", c.strand, c.s * 1e3),
                None => "contact: free".to_owned(),
            },
            format!("fault: {fault}"),
            String::new(),
            format!(
                "haptic: {:.0} Hz{}",
                view.rate,
                if view.realtime {
                    " (real-time priority)"
                } else {
                    ""
                }
            ),
            format!("  period error p99 {:.0} us,", view.jitter.p99_us),
            format!(
                "  median {:.0} us, max {:.0} us",
                view.jitter.median_us, view.jitter.max_us
            ),
            format!(
                "simulation: {:.0} frames/s, RTF {:.2}",
                rates.frames_per_s, rates.rtf
            ),
            format!(
                "  capacity {:.2}x real time, {:.2} s slipped",
                frame.counters.capacity(),
                frame.counters.slipped
            ),
            format!("  {}", frame.solver),
            format!("  solver failures: {}", frame.failures),
            match &frame.fix_report {
                None => "style: not fixed yet".to_owned(),
                Some(r) => format!("style: {} fixed, {} unstable", r.fixed, r.refused.len()),
            },
            String::new(),
            "mouse: hold left button to comb,".to_owned(),
            "  right button detaches".to_owned(),
            "keys: D detach, R reset,".to_owned(),
            "  F fix hairstyle, Esc quit".to_owned(),
        ];
        for (i, line) in lines.iter().enumerate() {
            draw_text(line, VIEW_W + 14.0, 28.0 + 24.0 * i as f32, 20.0, WHITE);
        }
    }
}

impl Drop for Ui {
    /// Closing the window drops the UI without `finish`: stop the session and save it here.
    fn drop(&mut self) {
        if let Err(e) = self.finish() {
            eprintln!("haptic-demo: error: {e}");
        }
    }
}

/// Simulation rates over the last half second of wall time.
#[derive(Default)]
struct Rates {
    at: f64,
    frames: u64,
    sim_time: f64,
    frames_per_s: f64,
    rtf: f64,
}

impl Rates {
    fn update(&mut self, wall: f64, c: &hairhandle::interaction::SimCounters) {
        let dt = wall - self.at;
        if dt >= 0.5 {
            self.frames_per_s = (c.frames - self.frames.min(c.frames)) as f64 / dt;
            self.rtf = (c.sim_time - self.sim_time) / dt;
            (self.at, self.frames, self.sim_time) = (wall, c.frames, c.sim_time);
        }
    }
}
