//! PNG outputs of the headless demo: rendered frames of the wisp (orthographic front view) and
//! force plots, drawn with plotters' bitmap backend and the demo's bitmap font.

use hairhandle::font;
use hairhandle::haptics::{Brush, Contact};
use hairhandle::interaction::StrandFrame;
use hairhandle::model::HairType;
use nalgebra::{Isometry3, Point3, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Colour of each hair type's strands (shared with the window).
pub fn hair_color(h: HairType) -> RGBColor {
    match h {
        HairType::H1 => RGBColor(140, 90, 45),
        HairType::H2 => RGBColor(95, 60, 35),
        HairType::GA1 => RGBColor(215, 170, 70),
        HairType::GC3 => RGBColor(175, 70, 35),
    }
}

/// Depth (world y, into the picture) drawn up and to the right at this fraction of its length
/// and this angle: a cabinet projection of the front view, so that what points into the
/// picture (the major axes `n1` showing the twist, the teeth) stays visible.
pub const DEPTH_SHEAR: (f64, f64) = (0.5 * 0.866, 0.5 * 0.5);

/// Front view (cabinet projection): world x to the right, world z up, `scale` px per m.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// World x (m) at the left edge.
    pub x0: f64,
    /// World z (m) at the top edge.
    pub z1: f64,
    /// Pixels per metre.
    pub scale: f64,
}

impl View {
    /// Pixel of world point `p`.
    pub fn px(&self, p: &Point3<f64>) -> (i32, i32) {
        let (sx, sz) = project(p);
        (
            ((sx - self.x0) * self.scale).round() as i32,
            ((self.z1 - sz) * self.scale).round() as i32,
        )
    }
}

/// Screen-plane coordinates (m) of world point `p` in the cabinet projection.
pub fn project(p: &Point3<f64>) -> (f64, f64) {
    (p.x + DEPTH_SHEAR.0 * p.y, p.z + DEPTH_SHEAR.1 * p.y)
}

/// What one rendered frame shows.
pub struct FrameScene<'a> {
    /// Strands.
    pub frame: &'a StrandFrame,
    /// Hair type (colour).
    pub hair: HairType,
    /// The brush and its pose.
    pub brush: &'a Brush,
    /// Brush pose (tool frame to world).
    pub pose: Isometry3<f64>,
    /// The contact, if any.
    pub contact: Option<Contact>,
    /// Force felt (world, N).
    pub felt: Vector3<f64>,
    /// Text lines for the top-left corner.
    pub lines: Vec<String>,
}

/// Length (m) of the drawn force arrow per newton.
const ARROW_PER_N: f64 = 0.08;

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("cannot write {}: {e}", path.display())
}

/// Renders `scene` to the PNG at `path` (600 x 720 px).
pub fn render_frame(path: &Path, scene: &FrameScene<'_>) -> Result<(), String> {
    let (w, h) = (600u32, 720u32);
    let view = View {
        x0: -0.065,
        z1: 0.025,
        scale: 600.0 / 0.13,
    };
    let area = BitMapBackend::new(path, (w, h)).into_drawing_area();
    area.fill(&RGBColor(250, 250, 246))
        .map_err(|e| err(path, e))?;
    draw_scene(&area, &view, scene);
    area.present().map_err(|e| err(path, e))
}

fn draw_scene<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    scene: &FrameScene<'_>,
) {
    // Root line (the "scalp").
    let _ = area.draw(&PathElement::new(
        vec![
            view.px(&Point3::new(-0.03, 0.0, 0.0)),
            view.px(&Point3::new(0.03, 0.0, 0.0)),
        ],
        RGBColor(120, 120, 120).stroke_width(3),
    ));
    let color = hair_color(scene.hair);
    let tick = RGBColor(60, 110, 200);
    for s in &scene.frame.strands {
        let pts: Vec<(i32, i32)> = s.points.iter().map(|p| view.px(p)).collect();
        let _ = area.draw(&PathElement::new(pts, color.stroke_width(2)));
        // The major axis n1 as short ticks: their turning shows the twist.
        for (p, n1) in s.points.iter().zip(&s.normals) {
            let q = p + n1 * 0.002;
            let _ = area.draw(&PathElement::new(
                vec![view.px(p), view.px(&q)],
                tick.stroke_width(1),
            ));
        }
    }
    // Brush: handle and teeth (the teeth point into the picture, so they show as dots).
    let handle = scene.brush.handle.transformed(&scene.pose);
    let r = |radius: f64| ((radius * view.scale).round() as u32).max(1);
    let _ = area.draw(&PathElement::new(
        vec![view.px(&handle.a), view.px(&handle.b)],
        RGBColor(90, 90, 100).stroke_width(2 * r(handle.radius)),
    ));
    for t in scene.brush.teeth_at(&scene.pose) {
        let _ = area.draw(&PathElement::new(
            vec![view.px(&t.a), view.px(&t.b)],
            RGBColor(60, 60, 70).stroke_width(2 * r(t.radius)),
        ));
        let _ = area.draw(&Circle::new(
            view.px(&t.b),
            r(t.radius),
            RGBColor(60, 60, 70).filled(),
        ));
    }
    if let Some(c) = scene.contact {
        let p = view.px(&c.point);
        let _ = area.draw(&Circle::new(p, 5, RGBColor(20, 160, 60).filled()));
        let tip = c.point + scene.felt * ARROW_PER_N;
        let _ = area.draw(&PathElement::new(
            vec![p, view.px(&tip)],
            RGBColor(210, 30, 30).stroke_width(3),
        ));
        let _ = area.draw(&Circle::new(
            view.px(&tip),
            4,
            RGBColor(210, 30, 30).filled(),
        ));
    }
    for (i, line) in scene.lines.iter().enumerate() {
        let _ = font::draw(
            area,
            line,
            (10, 10 + 18 * i as i32),
            2,
            RGBColor(30, 30, 30),
        );
    }
}

/// One line of a plot.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a plot.
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Axis descriptions (x, y).
    pub axes: (String, String),
    /// Lines.
    pub series: Vec<Series>,
}

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `n` ticks over `span`.
fn tick_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-12);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag)
}

fn label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Draws `panels` stacked vertically into the PNG at `path` (900 px wide, 330 px per panel).
pub fn plot(path: &Path, panels: &[Panel]) -> Result<(), String> {
    let (w, ph) = (900u32, 330u32);
    let root = BitMapBackend::new(path, (w, ph * panels.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let all = p.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    // No finite points (or a single time): any range will do.
    if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
        (x0, x1) = (0.0, 1.0);
    }
    let y1 = if y1 > 0.0 { y1 * 1.15 } else { 1.0 };
    let (left, top, right, bottom) = (70, 34, 170, 42);
    let mut chart = ChartBuilder::on(area)
        .margin_left(left)
        .margin_top(top)
        .margin_right(right)
        .margin_bottom(bottom)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(|e| e.to_string())?;
    let dark = RGBColor(40, 40, 40);
    let grid = RGBColor(225, 225, 225);
    let (xs, ys) = (tick_step(x1 - x0, 8.0), tick_step(y1, 5.0));
    // Chart coordinates are absolute pixels; drawing on `area` is relative to its corner.
    let (bx, by) = area.get_base_pixel();
    let at = |x: f64, y: f64| {
        let (px, py) = chart.backend_coord(&(x, y));
        (px - bx, py - by)
    };
    // Grid, ticks and their labels.
    let mut x = (x0 / xs).ceil() * xs;
    while x <= x1 + 1e-12 {
        let (px, py0) = at(x, 0.0);
        let (_, py1) = at(x, y1);
        let _ = area.draw(&PathElement::new(
            vec![(px, py0), (px, py1)],
            grid.stroke_width(1),
        ));
        let text = label(x, xs);
        let _ = font::draw(
            area,
            &text,
            (px - font::width(&text, 1) / 2, py0 + 6),
            1,
            dark,
        );
        x += xs;
    }
    let mut y = 0.0;
    while y <= y1 + 1e-12 {
        let (px0, py) = at(x0, y);
        let (px1, _) = at(x1, y);
        let _ = area.draw(&PathElement::new(
            vec![(px0, py), (px1, py)],
            grid.stroke_width(1),
        ));
        let text = label(y, ys);
        let _ = font::draw(
            area,
            &text,
            (px0 - font::width(&text, 1) - 6, py - 3),
            1,
            dark,
        );
        y += ys;
    }
    let (ox, oy) = at(x0, 0.0);
    let (ex, ey) = at(x1, y1);
    let _ = area.draw(&PathElement::new(
        vec![(ox, ey), (ox, oy), (ex, oy)],
        dark.stroke_width(1),
    ));
    for s in &p.series {
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                s.color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
    }
    let _ = font::draw(area, &p.title, (ox, 4), 2, dark);
    let _ = font::draw(
        area,
        &p.axes.0,
        (ex - font::width(&p.axes.0, 1), oy + 22),
        1,
        dark,
    );
    let _ = font::draw(area, &p.axes.1, (8, ey - 10), 1, dark);
    for (i, s) in p.series.iter().enumerate() {
        let (lx, ly) = (ex + 16, ey + 10 + 22 * i as i32);
        let _ = area.draw(&PathElement::new(
            vec![(lx, ly + 6), (lx + 24, ly + 6)],
            s.color.stroke_width(3),
        ));
        let _ = font::draw(area, &s.label, (lx + 32, ly), 2, dark);
    }
    Ok(())
}
