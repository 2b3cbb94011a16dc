//! Window mode (macroquad): the hair in 3D under an orbit camera (right-drag orbits, the wheel
//! zooms), shaded strands (render strands interpolated from the simulated guides, the guides
//! as ribbons), the brush, its contacts and the force arrow, the scalp when the hair is a
//! head's, and a panel with the device, hair type, controls, rates, the force and the window's
//! own frame time. The device is chosen with `--device` ([`crate::device`]).
//!
//! Styling: keys `-`/`=` step the curliness and `[`/`]` the combing ease (mapped by the
//! simulation loop, see [`StyleControls`]); S saves the hairstyle, L loads it, X exports the
//! guides and render strands (OBJ polylines and USD basis curves) to `--out`. The simulation
//! loop autosaves before a load, a fix or a curliness change and when the session ends; the
//! outcome of each operation is shown in the panel and printed (failures on stderr).

use crate::camera::OrbitCamera;
use crate::device::{self, DeviceChoice, Opened, Sources};
use crate::draw3d::{self, ellipsoid_mesh, hair_ribbons, tube};
use crate::hair_view::{HairView, Roots};
use crate::headless::save_recording;
use crate::raster::hair_color;
use hairhandle::export::write_curves;
use hairhandle::haptics::{closest_points_segments, Brush, Capsule, DETACH_BUTTON};
use hairhandle::head::{Ellipsoid, Region, Scalp};
use hairhandle::interaction::{
    curl_factor, ease_factor, os, ForceLaw, HapticView, Interaction, InteractionConfig,
    PointerSample, Publisher, SessionClock, StrandFrame, StyleControls, ToolMapping,
};
use hairhandle::model::HairType;
use macroquad::prelude::*;
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Options of the window.
pub struct Options {
    /// Session settings.
    pub config: InteractionConfig,
    /// The device.
    pub device: DeviceChoice,
    /// Where device backends look.
    pub sources: Sources,
    /// Render strands drawn (0: the guides only; `None`: [`RENDER_WISP`] or [`RENDER_HEAD`]).
    pub render: Option<usize>,
    /// The head the guides grow on: its scalp (ellipsoid or mesh), the ellipsoid its region is
    /// read in, the region; `None` for the wisp.
    pub head: Option<(Scalp, Ellipsoid, Region)>,
    /// Where key X (and `export_at_exit`) writes the exports.
    pub out: PathBuf,
    /// Export when the session ends, as key X does.
    pub export_at_exit: bool,
    /// Record the session to this file.
    pub record: Option<PathBuf>,
    /// Save a screenshot here when the window quits by `frames` or `seconds`.
    pub screenshot: Option<PathBuf>,
    /// Quit after this many frames.
    pub frames: Option<u32>,
    /// Quit at this session time (s).
    pub seconds: Option<f64>,
}

/// Why the window could not run.
pub enum WindowError {
    /// No window could be opened (the caller may run headless instead).
    NoWindow(String),
    /// The session failed.
    Failed(String),
}

/// Render strands by default: over the wisp (7 strands over 3 cm, 3 mm deep), and over
/// a head (17 per guide of a 300-guide head).
pub const RENDER_WISP: usize = 400;
/// See [`RENDER_WISP`].
pub const RENDER_HEAD: usize = 5000;

/// Width (px) of the 3D view; the panel takes the rest of the window.
const VIEW_W: f32 = 700.0;
/// Comb plane (m along the view from the camera's target): in the hair (the teeth cross the
/// wisp's plane) while the left button is held, in front of it otherwise. The front view
/// (yaw 0) gives the 2D window's depths exactly.
const DEPTH_IN: f64 = -0.0075;
const DEPTH_OUT: f64 = -0.040;
/// Keys Q and E move the comb plane by this much (m), for hair that is not at the target.
const DEPTH_STEP: f64 = 0.005;
/// Force arrow length per newton (m/N), and its longest (m) (spikes of the contact law).
const ARROW_PER_N: f64 = 0.08;
const ARROW_MAX: f64 = 0.12;
/// A tooth touches a strand when their axes are this much closer than the tooth radius (m):
/// a hair's radius, 45 um.
const TOUCH: f64 = 45e-6;
/// Width of the exported curves (m): a hair fibre's, about 70 um (USD `widths`).
const FIBRE_WIDTH: f64 = 70e-6;

fn color(c: plotters::style::RGBColor) -> Color {
    Color::from_rgba(c.0, c.1, c.2, 255)
}

fn v3(p: &Point3<f64>) -> Vec3 {
    vec3(p.x as f32, p.y as f32, p.z as f32)
}

/// Runs the window until Esc, the window is closed, `frames` frames, `seconds`, or Ctrl-C.
pub fn run(opts: Options) -> Result<(), WindowError> {
    if std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty()) {
        os::x11_display_opens().map_err(|e| {
            WindowError::NoWindow(format!(
                "DISPLAY={} is set but {e}",
                std::env::var("DISPLAY").unwrap_or_default()
            ))
        })?;
    }
    let mut config = opts.config.clone();
    let Opened {
        device,
        pointer,
        clock,
        label,
    } = device::open(
        opts.device,
        &opts.sources,
        config.sim.hair,
        &config.haptic.mapping,
        config.period,
    )
    .map_err(WindowError::Failed)?;
    println!("device: {label}");
    config.record = opts.record.is_some();
    let interaction = Interaction::start(device, &config, None)
        .map_err(|e| WindowError::Failed(e.to_string()))?;
    let result: Arc<Mutex<Option<Result<(), String>>>> = Arc::new(Mutex::new(None));
    let out = result.clone();
    let conf = macroquad::conf::Conf {
        miniquad_conf: macroquad::window::Conf {
            window_title: "hairhandle: haptic hairstyling".to_owned(),
            window_width: 1100,
            window_height: 760,
            ..Default::default()
        },
        // Room for the hair's meshes in one draw call each (draw3d::MAX_MESH_*).
        draw_call_vertex_capacity: draw3d::MAX_MESH_VERTICES + 1,
        draw_call_index_capacity: draw3d::MAX_MESH_INDICES + 1,
        ..Default::default()
    };
    let (roots, render) = match opts.head {
        Some((scalp, frame, region)) => (
            Roots::Head {
                scalp,
                frame,
                region,
            },
            opts.render.unwrap_or(RENDER_HEAD),
        ),
        // The wisp's strands stand for 1e4 fibres each over a few mm: 3 mm deep.
        None => (
            Roots::Row { half_depth: 0.0015 },
            opts.render.unwrap_or(RENDER_WISP),
        ),
    };
    let ui = Ui {
        interaction: Some(interaction),
        pointer,
        clock,
        mapping: config.haptic.mapping,
        brush: config.haptic.brush.clone(),
        config,
        device_label: label,
        opts_record: opts.record,
        screenshot: opts.screenshot,
        frames: opts.frames,
        seconds: opts.seconds,
        hair: HairView::new(roots, render),
        camera: None,
        comb_offset: 0.0,
        timing: Timing::default(),
        out: opts.out,
        export_at_exit: opts.export_at_exit,
        style: StyleControls::default(),
        seen_note: 0,
        message: None,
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
    device_label: String,
    opts_record: Option<PathBuf>,
    screenshot: Option<PathBuf>,
    frames: Option<u32>,
    seconds: Option<f64>,
    hair: HairView,
    camera: Option<OrbitCamera>,
    /// The comb plane's shift (m along the view) from the target (keys Q and E).
    comb_offset: f64,
    timing: Timing,
    /// Folder of the exports.
    out: PathBuf,
    export_at_exit: bool,
    /// The styling steps asked for (keys).
    style: StyleControls,
    /// The last [`StrandFrame::style_note`] shown.
    seen_note: u64,
    /// The last styling or export message, and whether it is a failure.
    message: Option<(bool, String)>,
}

/// The window's own cost, per frame (s): the whole frame (what the user sees as the rate),
/// the drawing calls on the CPU, and the render strands' interpolation; and the share of the
/// render strands drawn (every `stride`-th) to keep the frame within [`FRAME_BUDGET`].
struct Timing {
    frame: Vec<f64>,
    draw: Vec<f64>,
    interpolate: Vec<f64>,
    last: Option<Instant>,
    stride: usize,
    /// Frames and seconds since the share last changed.
    since: (usize, f64),
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            frame: Vec::new(),
            draw: Vec::new(),
            interpolate: Vec::new(),
            last: None,
            stride: 1,
            since: (0, 0.0),
        }
    }
}

/// The frame time (s) the window keeps to by drawing fewer render strands (20 frames/s: the
/// least for orbiting and combing by eye), and the time below which it draws more again.
const FRAME_BUDGET: f64 = 0.05;
const FRAME_SLACK: f64 = 0.025;
/// At least every 16th render strand is drawn, however slow the machine: below that the
/// render strands no longer read as hair, and a window slow without them (software GL) gains
/// nothing from dropping more.
const MAX_STRIDE: usize = 16;
/// The share of render strands drawn changes at most every 30 frames or every second,
/// whichever comes first (a slow window adapts in seconds, not in 30 slow frames).
const ADAPT_EVERY: (usize, f64) = (30, 1.0);

fn median_and_p99(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

impl Timing {
    /// The last `n` frames' values of `v`.
    fn recent(v: &[f64], n: usize) -> &[f64] {
        &v[v.len().saturating_sub(n)..]
    }

    /// After a frame of `dt` (s), every [`ADAPT_EVERY`]: half the render strands when the
    /// median frame time since the last change is over budget, twice as many (up to all) when
    /// it is well under.
    fn adapt(&mut self, dt: f64, strands: usize) {
        self.since = (self.since.0 + 1, self.since.1 + dt);
        if self.since.0 < ADAPT_EVERY.0 && self.since.1 < ADAPT_EVERY.1 {
            return;
        }
        let (median, _) = median_and_p99(Self::recent(&self.frame, self.since.0));
        self.since = (0, 0.0);
        if median > FRAME_BUDGET && self.stride < MAX_STRIDE.min(strands.max(1)) {
            self.stride *= 2;
        } else if median < FRAME_SLACK && self.stride > 1 {
            self.stride /= 2;
        }
    }

    fn summary(&self) -> String {
        let ms = |v: &[f64]| {
            let (m, p) = median_and_p99(v);
            format!("median {:.1} ms, p99 {:.1} ms", m * 1e3, p * 1e3)
        };
        format!(
            "window: {} frames; frame {}; drawing (CPU) {}; render strands {} (drawn at the end: every {})",
            self.frame.len() + 1,
            ms(&self.frame),
            ms(&self.draw),
            ms(&self.interpolate),
            self.stride
        )
    }
}

/// The comb plane's depth and the pointer's state across frames.
struct Pointer {
    depth: f64,
    last_world: Option<Point3<f64>>,
    drag_from: Option<(f32, f32)>,
}

impl Ui {
    async fn run(mut self) -> Result<(), String> {
        let mut pointer = Pointer {
            depth: DEPTH_OUT,
            last_world: None,
            drag_from: None,
        };
        let mut drawn = 0u32;
        let mut rates = Rates::default();
        let result = loop {
            let Some(interaction) = self.interaction.as_mut() else {
                break Ok(());
            };
            if is_key_pressed(KeyCode::Escape) || os::interrupted() || interaction.finished() {
                break Ok(());
            }
            let session = interaction.clock();
            if keys(interaction, &mut self.style) {
                let frame = interaction.frame().clone();
                let r = self.export(&frame);
                self.tell(r);
            }
            self.input(&mut pointer);
            let started = Instant::now();
            self.draw(&mut rates);
            self.timing.draw.push(started.elapsed().as_secs_f64());
            let now = Instant::now();
            if let Some(t) = self.timing.last.replace(now) {
                let dt = (now - t).as_secs_f64();
                self.timing.frame.push(dt);
                self.timing.adapt(dt, self.hair.count());
            }
            drawn += 1;
            let by_frames = self.frames.is_some_and(|n| drawn >= n);
            let by_time = self.seconds.is_some_and(|s| session.now() >= s);
            if by_frames || by_time {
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
        println!("{}", self.timing.summary());
        self.finish().and(result)
    }

    /// Mouse: right-drag orbits, the wheel zooms; over the view the pointer moves the tool in
    /// the comb plane (facing the camera), the left button pushes the comb into the hair
    /// (eased over ~80 ms so the depth change is not a velocity spike) and the middle button
    /// detaches. Q and E move the comb plane away from or towards the camera.
    fn input(&mut self, p: &mut Pointer) {
        let (mx, my) = mouse_position();
        let h = screen_height() as f64;
        if let Some(cam) = self.camera.as_mut() {
            if is_mouse_button_down(MouseButton::Right) {
                if let Some((x0, y0)) = p.drag_from {
                    cam.orbit((mx - x0) as f64, (my - y0) as f64);
                }
                p.drag_from = Some((mx, my));
            } else {
                p.drag_from = None;
            }
            let (_, wheel) = mouse_wheel();
            if wheel != 0.0 {
                cam.zoom(wheel.signum() as f64);
            }
        }
        if is_key_pressed(KeyCode::Q) {
            self.comb_offset += DEPTH_STEP;
        }
        if is_key_pressed(KeyCode::E) {
            self.comb_offset -= DEPTH_STEP;
        }
        let target = if is_mouse_button_down(MouseButton::Left) {
            DEPTH_IN
        } else {
            DEPTH_OUT
        };
        p.depth += (target - p.depth) * (get_frame_time() as f64 / 0.08).min(1.0);
        let (Some(cam), Some(tx)) = (self.camera.as_ref(), self.pointer.as_mut()) else {
            return;
        };
        // The tool stays where it was while the camera turns (the plane turns with it).
        let world = if p.drag_from.is_some() {
            p.last_world
        } else {
            let x = mx.clamp(0.0, VIEW_W) as f64;
            Some(cam.pointer_on_plane(x, my as f64, VIEW_W as f64, h, p.depth + self.comb_offset))
        };
        let Some(world) = world else { return };
        p.last_world = Some(world);
        let buttons = if is_mouse_button_down(MouseButton::Middle) {
            DETACH_BUTTON
        } else {
            0
        };
        tx.publish(Some(PointerSample {
            time: self.clock.now(),
            position: self.mapping.to_device(&world),
            buttons,
        }));
    }

    fn finish(&mut self) -> Result<(), String> {
        let Some(interaction) = self.interaction.take() else {
            return Ok(());
        };
        let report = interaction.stop().map_err(|e| e.to_string())?;
        match &report.sim.autosave {
            Some(Ok(path)) => println!("hairstyle autosaved: {}", path.display()),
            Some(Err(e)) => eprintln!("haptic-demo: error: {e}"),
            None => {}
        }
        if self.export_at_exit {
            let r = self.export(&report.sim.frame);
            self.tell(r);
        }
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

    /// Writes the guides of `frame` and their render strands as `guides.obj`/`.usda` and
    /// `render.obj`/`.usda` in the export folder; returns what was written.
    fn export(&mut self, frame: &StrandFrame) -> Result<String, String> {
        let guides: Vec<Vec<Vector3<f64>>> = frame
            .strands
            .iter()
            .map(|s| s.points.iter().map(|p| p.coords).collect())
            .collect();
        self.hair.update(&frame.strands);
        let r = &self.hair.strands;
        let render: Vec<Vec<Vector3<f64>>> = match r.samples {
            0 => Vec::new(),
            n => r
                .points
                .chunks(n)
                .map(|c| c.iter().map(|p| p.coords).collect())
                .collect(),
        };
        let dir: &Path = &self.out;
        let mut written = write_curves(dir, "guides", &guides, FIBRE_WIDTH)
            .map_err(|e| format!("export: {e}"))?
            .to_vec();
        if !render.is_empty() {
            written.extend(
                write_curves(dir, "render", &render, FIBRE_WIDTH)
                    .map_err(|e| format!("export: {e}"))?,
            );
        }
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        Ok(format!(
            "exported {} guides, {} render strands: {}",
            guides.len(),
            render.len(),
            names.join(", ")
        ))
    }

    /// The autosave's file name, for the panel.
    fn autosave_name(&self) -> String {
        match &self.config.sim.style_files {
            Some(f) => f.autosave.display().to_string(),
            None => "off".to_owned(),
        }
    }

    /// Shows `r` in the panel and prints it (a failure on stderr).
    fn tell(&mut self, r: Result<String, String>) {
        match &r {
            Ok(m) => println!("{m}"),
            Err(e) => eprintln!("haptic-demo: error: {e}"),
        }
        self.message = Some(match r {
            Ok(m) => (false, m),
            Err(e) => (true, e),
        });
    }

    fn draw(&mut self, rates: &mut Rates) {
        let Some(interaction) = self.interaction.as_mut() else {
            return;
        };
        let view = interaction.view().clone();
        let frame = interaction.frame().clone();
        let wall = interaction.clock().now();
        if let Some(n) = frame.style_note.as_ref().filter(|n| n.seq > self.seen_note) {
            self.seen_note = n.seq;
            let r = if n.failed {
                Err(n.message.clone())
            } else {
                Ok(n.message.clone())
            };
            self.tell(r);
        }
        rates.update(wall, &frame.counters);
        if self.camera.is_none() {
            if let Some(c) = HairView::centre(&frame.strands) {
                let size = frame
                    .strands
                    .iter()
                    .flat_map(|s| s.points.iter())
                    .map(|p| (p - c).norm())
                    .fold(0.0, f64::max);
                let cam = OrbitCamera::new(c, 4.5 * size.max(0.02));
                if self.hair.scalp().is_some() {
                    // A head's hair is far in front of the target (the head's middle): put the
                    // comb plane through the hair nearest the camera.
                    let f = cam.basis().forward;
                    self.comb_offset = frame
                        .strands
                        .iter()
                        .flat_map(|s| s.points.iter())
                        .map(|p| (p - c).dot(&f))
                        .fold(0.0, f64::min);
                }
                self.camera = Some(cam);
            }
        }
        self.hair.update(&frame.strands);
        self.timing.interpolate.push(self.hair.interpolate_s);

        clear_background(Color::from_rgba(24, 28, 36, 255));
        let hair = frame.hair.unwrap_or(view.hair);
        let overlay = self
            .camera
            .map(|cam| (cam, self.draw_scene(&cam, &frame, &view, hair)));
        set_default_camera();
        if let Some((cam, o)) = overlay {
            self.overlay(&cam, &o, view.felt.norm());
        }
        self.panel(&frame, &view, hair, rates);
    }

    /// Draws the 3D view; returns what goes over it.
    fn draw_scene(
        &self,
        cam: &OrbitCamera,
        frame: &StrandFrame,
        view: &HapticView,
        hair: HairType,
    ) -> Overlay {
        let h = screen_height();
        let b = cam.basis();
        set_camera(&Camera3D {
            position: v3(&b.eye),
            target: v3(&cam.target),
            up: vec3(0.0, 0.0, 1.0),
            fovy: cam.fovy as f32,
            aspect: Some(VIEW_W / h),
            viewport: Some((0, 0, VIEW_W as i32, h as i32)),
            z_near: 0.002,
            z_far: 20.0,
            ..Default::default()
        });
        let light = draw3d::light_for(&b);
        let skin = Color::from_rgba(222, 190, 165, 255);
        match self.hair.scalp() {
            Some(Scalp::Ellipsoid(e)) => draw_mesh(&ellipsoid_mesh(e, skin, &light)),
            Some(Scalp::Mesh(m)) => draw3d::triangle_mesh(m, skin, &light),
            None => {}
        }
        let strand = color(hair_color(hair));
        let px = cam.pixel_at_target(h as f64);
        let drawn = self.hair.strands.iter().step_by(self.timing.stride);
        hair_ribbons(drawn, px, strand, true, &b, cam.distance);
        // The simulated guides, wider and brighter among the render strands.
        let guides = frame.strands.iter().map(|s| s.points.as_slice());
        let (width, guide) = if self.hair.count() > 0 {
            (2.0, draw3d::scaled(strand, 1.3))
        } else {
            (2.5, strand)
        };
        hair_ribbons(guides, width * px, guide, false, &b, cam.distance);
        if frame.strands.len() <= 50 {
            // The major axes n1 show the twist of the few strands of a wisp.
            let tick = Color::from_rgba(90, 150, 255, 255);
            for s in &frame.strands {
                for (p, n1) in s.points.iter().zip(&s.normals) {
                    draw_line_3d(v3(p), v3(&(p + n1 * 0.002)), tick);
                }
            }
        }

        let touching = view.contact.is_some() || frame.reaction.is_some();
        let grey = if touching { 210 } else { 130 };
        let brush = Color::from_rgba(grey, grey, grey + 10, 255);
        let handle = self.brush.handle.transformed(&view.pose);
        tube(
            &handle.a,
            &handle.b,
            handle.radius,
            handle.radius,
            brush,
            &light,
        );
        let teeth: Vec<Capsule> = self.brush.teeth_at(&view.pose).collect();
        for t in &teeth {
            tube(&t.a, &t.b, t.radius, t.radius, brush, &light);
            draw_sphere(v3(&t.b), t.radius as f32, None, brush);
        }
        Overlay {
            touches: touch_points(&teeth, frame),
            contact: view.contact.map(|c| c.point),
            arrow: arrow_of(view),
        }
    }

    /// Contacts and the force arrow over the 3D view (not hidden by the hair they act in).
    fn overlay(&self, cam: &OrbitCamera, o: &Overlay, felt: f64) {
        let h = screen_height() as f64;
        let at = |p: &Point3<f64>| {
            cam.project(p, VIEW_W as f64, h)
                .map(|(x, y)| (x as f32, y as f32))
        };
        let touch = Color::from_rgba(255, 170, 40, 255);
        for p in o.touches.iter().filter_map(at) {
            draw_circle(p.0, p.1, 2.5, touch);
        }
        if let Some(p) = o.contact.as_ref().and_then(at) {
            draw_circle(p.0, p.1, 5.0, GREEN);
        }
        let Some((from, to)) = o.arrow else { return };
        let (Some(a), Some(b)) = (at(&from), at(&to)) else {
            return;
        };
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len > 1.0 {
            // Shaft to the head's base, then the head: 12 px long, 10 px wide.
            let (ux, uy) = (dx / len, dy / len);
            let head = len.min(12.0);
            let base = (b.0 - ux * head, b.1 - uy * head);
            draw_line(a.0, a.1, base.0, base.1, 3.0, RED);
            draw_triangle(
                vec2(b.0, b.1),
                vec2(base.0 - uy * 5.0, base.1 + ux * 5.0),
                vec2(base.0 + uy * 5.0, base.1 - ux * 5.0),
                RED,
            );
        }
        draw_text(format!("{felt:.2} N"), b.0 + 8.0, b.1, 20.0, RED);
    }

    fn panel(&self, frame: &StrandFrame, view: &HapticView, hair: HairType, rates: &Rates) {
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
        let ms = |v: &[f64]| median_and_p99(Timing::recent(v, 120)).0 * 1e3;
        let lines = [
            "hairhandle: haptic hairstyling".to_owned(),
            format!("device {}", self.device_label),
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
                self.config.sim.wisp.fibres * ease_factor(frame.style.ease),
                match self.config.sim.law {
                    ForceLaw::Paper => "paper",
                    ForceLaw::Contact => "contact",
                }
            ),
            format!(
                "  {} guides ({}), {} render strands",
                frame.strands.len(),
                self.config.sim.wisp.model,
                match self.timing.stride {
                    1 => self.hair.count().to_string(),
                    k => format!("{} of {}", self.hair.count().div_ceil(k), self.hair.count()),
                }
            ),
            String::new(),
            format!("force |F| {:.3} N", view.felt.norm()),
            format!("  across {perp:.3} N, along {par:.3} N"),
            match (view.contact, frame.reaction) {
                (Some(c), _) => format!("contact: strand {} at s = {:.1} mm", c.strand, c.s * 1e3),
                (None, Some(r)) => format!("contact: {} tooth contacts", r.contacts),
                (None, None) => "contact: free".to_owned(),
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
            format!(
                "  period error median {:.0}, p99 {:.0} us",
                view.jitter.median_us, view.jitter.p99_us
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
            format!(
                "  curliness {:+} (rest x{:.2}), combing ease {:+}",
                frame.style.curl,
                curl_factor(frame.style.curl),
                frame.style.ease
            ),
            format!(
                "  (friction and wisp scale x{})",
                ease_factor(frame.style.ease)
            ),
            format!(
                "window: frame {:.1} ms (draw {:.1}, render {:.1})",
                ms(&self.timing.frame),
                ms(&self.timing.draw),
                ms(&self.timing.interpolate)
            ),
            String::new(),
            "mouse: left button combs, middle detaches,".to_owned(),
            "  right-drag orbits, wheel zooms".to_owned(),
            format!(
                "keys: Q/E comb plane ({:+.0} mm), D detach,",
                self.comb_offset * 1e3
            ),
            "  R reset, F fix hairstyle, Esc quit".to_owned(),
            "  - = curliness, [ ] combing ease,".to_owned(),
            "  S save, L load, X export (OBJ, USD)".to_owned(),
            format!("autosave: {}", self.autosave_name()),
        ];
        let mut y = 26.0;
        for line in &lines {
            draw_text(line, VIEW_W + 10.0, y, 17.0, WHITE);
            y += if line.is_empty() { 9.0 } else { 20.0 };
        }
        if let Some(problem) = &self.hair.problem {
            draw_text(problem, VIEW_W + 12.0, y + 10.0, 16.0, ORANGE);
            y += 20.0;
        }
        if let Some((failed, m)) = &self.message {
            // Wrapped to the panel's width (about 45 characters of 15 px text).
            let colour = if *failed { ORANGE } else { GREEN };
            let chars: Vec<char> = m.chars().collect();
            for line in chars.chunks(45).take(6) {
                let line: String = line.iter().collect();
                draw_text(&line, VIEW_W + 10.0, y + 10.0, 15.0, colour);
                y += 17.0;
            }
        }
    }
}

/// What is drawn over the 3D view (m, world).
struct Overlay {
    touches: Vec<Point3<f64>>,
    contact: Option<Point3<f64>>,
    arrow: Option<(Point3<f64>, Point3<f64>)>,
}

/// The force the hand feels as an arrow from the tracked contact (or, under the contact law
/// without one, from the tool point), `ARROW_PER_N` long per newton up to `ARROW_MAX`.
fn arrow_of(view: &HapticView) -> Option<(Point3<f64>, Point3<f64>)> {
    let from = match view.contact {
        Some(c) => c.point,
        None if view.felt.norm() > 1e-4 => view.tool.position,
        None => return None,
    };
    let mut d = view.felt * ARROW_PER_N;
    if d.norm() > ARROW_MAX {
        d *= ARROW_MAX / d.norm();
    }
    Some((from, from + d))
}

/// Hair type keys and the demo's requests (the styling steps kept in `style`); returns
/// whether an export was asked for (key X).
fn keys(interaction: &Interaction, style: &mut StyleControls) -> bool {
    let controls = interaction.controls();
    let steps = [
        (KeyCode::Minus, -1, 0),
        (KeyCode::Equal, 1, 0),
        (KeyCode::LeftBracket, 0, -1),
        (KeyCode::RightBracket, 0, 1),
    ];
    for (k, curl, ease) in steps {
        if is_key_pressed(k) {
            style.curl = controls.set_curl(style.curl.saturating_add(curl));
            style.ease = controls.set_ease(style.ease.saturating_add(ease));
        }
    }
    if is_key_pressed(KeyCode::S) {
        controls.request_save();
    }
    if is_key_pressed(KeyCode::L) {
        controls.request_load();
    }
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
    is_key_pressed(KeyCode::X)
}

/// Points of guide segments within a tooth's radius (plus a hair's) of its axis.
fn touch_points(teeth: &[Capsule], frame: &StrandFrame) -> Vec<Point3<f64>> {
    let mut out = Vec::new();
    for t in teeth {
        let reach = t.radius + TOUCH;
        for s in &frame.strands {
            for w in s.points.windows(2) {
                let (u, v) = closest_points_segments(&t.a, &t.b, &w[0], &w[1]);
                let on_tooth = t.a + (t.b - t.a) * u;
                let on_strand = w[0] + (w[1] - w[0]) * v;
                if (on_tooth - on_strand).norm() < reach {
                    out.push(on_strand);
                }
            }
        }
    }
    out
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
