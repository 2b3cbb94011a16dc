//! Log-log plots: PNG through plotters (lines and markers; text in the bitmap font of
//! [`crate::font`], so that no system font is needed) and a dependency-free SVG with the same
//! content (text rendered by the viewer).

use crate::font;
use plotters::prelude::*;
use std::path::Path;

/// One curve: points `(x, y)`, both positive.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Draw markers only (no connecting line).
    pub markers_only: bool,
}

/// One panel (one scene).
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// Curves.
    pub curves: Vec<Curve>,
}

/// Decade-aligned log range `[10^a, 10^b]` covering every point of the panel.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (1e-3, 1.0);
    }
    // A little room so that points never sit on the frame.
    let (a, b) = ((lo / 1.5).log10().floor(), (hi * 1.5).log10().ceil());
    (10f64.powf(a), 10f64.powf(if b > a { b } else { a + 1.0 }))
}

fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = || panel.curves.iter().flat_map(|c| c.points.iter().copied());
    (decades(pts().map(|p| p.0)), decades(pts().map(|p| p.1)))
}

/// The colour of curve `i` (RGB).
fn colour(i: usize) -> (u8, u8, u8) {
    const C: [(u8, u8, u8); 12] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
        (0, 0, 0),
        (120, 120, 255),
    ];
    C[i % C.len()]
}

/// Panel size (pixels) and the height of its chart; the legend goes below the chart.
const PANEL: (u32, u32) = (800, 700);
const CHART_HEIGHT: u32 = 440;
/// Vertical distance between legend entries (pixels).
const LEGEND_STEP: i32 = 20;

/// Where legend entry `i` goes, relative to the legend area: one column.
fn legend_slot(i: usize) -> (i32, i32) {
    (20, 14 + i as i32 * LEGEND_STEP)
}

/// Decades `10^k` within `[lo, hi]`.
fn decade_exponents(lo: f64, hi: f64) -> std::ops::RangeInclusive<i32> {
    (lo.log10().round() as i32)..=(hi.log10().round() as i32)
}

/// Draws the panels in a two-column grid into a PNG at `path`.
///
/// All text goes through [`crate::font`] (no system font is needed); a panic inside plotters
/// is caught and returned as an error, so a plot never takes a report down.
pub fn png(path: &Path, panels: &[Panel], y_label: &str, x_label: &str) -> Result<(), String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        draw_png(path, panels, y_label, x_label)
    }))
    .unwrap_or_else(|_| Err("plotters panicked while drawing".into()))
}

fn draw_png(path: &Path, panels: &[Panel], y_label: &str, x_label: &str) -> Result<(), String> {
    let rows = panels.len().div_ceil(2).max(1);
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let root = BitMapBackend::new(path, (PANEL.0 * cols as u32, PANEL.1 * rows as u32))
        .into_drawing_area();
    let e = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let ink = RGBColor(0, 0, 0);
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (top, legend) = area.split_vertically(CHART_HEIGHT);
        let ((x0, x1), (y0, y1)) = ranges(panel);
        let mut chart = ChartBuilder::on(&top)
            .margin_top(40)
            .margin_right(25)
            .margin_left(10)
            .x_label_area_size(55)
            .y_label_area_size(95)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|x| e(&x))?;
        // Grid: decades darker, 2..9 lighter; then the frame.
        for d in decade_exponents(x0, x1) {
            for m in 1..10 {
                let x = m as f64 * 10f64.powi(d);
                if x > x0 && x < x1 {
                    let c = if m == 1 {
                        RGBColor(200, 200, 200)
                    } else {
                        RGBColor(238, 238, 238)
                    };
                    chart
                        .draw_series(LineSeries::new([(x, y0), (x, y1)], c))
                        .map_err(|x| e(&x))?;
                }
            }
        }
        for d in decade_exponents(y0, y1) {
            for m in 1..10 {
                let y = m as f64 * 10f64.powi(d);
                if y > y0 && y < y1 {
                    let c = if m == 1 {
                        RGBColor(200, 200, 200)
                    } else {
                        RGBColor(238, 238, 238)
                    };
                    chart
                        .draw_series(LineSeries::new([(x0, y), (x1, y)], c))
                        .map_err(|x| e(&x))?;
                }
            }
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x1, y1)],
                ink.stroke_width(1),
            )))
            .map_err(|x| e(&x))?;
        // Tick labels, axis names and title, in the bitmap font (absolute pixels).
        for d in decade_exponents(x0, x1) {
            let (px, py) = chart.backend_coord(&(10f64.powi(d), y0));
            let t = format!("1e{d}");
            font::draw(&root, &t, (px - font::width(&t, 2) / 2, py + 8), 2, ink)?;
        }
        for d in decade_exponents(y0, y1) {
            let (px, py) = chart.backend_coord(&(x0, 10f64.powi(d)));
            let t = format!("1e{d}");
            font::draw(&root, &t, (px - 8 - font::width(&t, 2), py - 7), 2, ink)?;
        }
        let (left, bottom) = chart.backend_coord(&(x0, y0));
        let (right, upper) = chart.backend_coord(&(x1, y1));
        font::draw(
            &root,
            x_label,
            ((left + right - font::width(x_label, 2)) / 2, bottom + 32),
            2,
            ink,
        )?;
        let (area_x, _) = top.get_pixel_range();
        font::draw_vertical(
            &root,
            y_label,
            (
                area_x.start + 8,
                (upper + bottom + font::width(y_label, 2)) / 2,
            ),
            2,
            ink,
        )?;
        font::draw(
            &root,
            &panel.title,
            (
                (left + right - font::width(&panel.title, 3)) / 2,
                upper - 32,
            ),
            3,
            ink,
        )?;
        // Series.
        for (i, c) in panel.curves.iter().enumerate() {
            let (r, g, b) = colour(i);
            let col = RGBColor(r, g, b);
            if c.markers_only {
                chart
                    .draw_series(
                        c.points
                            .iter()
                            .map(|&p| TriangleMarker::new(p, 7, col.filled())),
                    )
                    .map_err(|x| e(&x))?;
            } else {
                chart
                    .draw_series(LineSeries::new(
                        c.points.iter().copied(),
                        col.stroke_width(2),
                    ))
                    .map_err(|x| e(&x))?;
                chart
                    .draw_series(c.points.iter().map(|&p| Circle::new(p, 3, col.filled())))
                    .map_err(|x| e(&x))?;
            }
        }
        // Legend below the chart.
        let (lx_range, ly_range) = legend.get_pixel_range();
        for (i, c) in panel.curves.iter().enumerate() {
            let (r, g, b) = colour(i);
            let col = RGBColor(r, g, b);
            let (sx, sy) = legend_slot(i);
            let (lx, ly) = (lx_range.start + sx, ly_range.start + sy);
            if c.markers_only {
                root.draw(&TriangleMarker::new((lx + 11, ly), 6, col.filled()))
                    .map_err(|x| e(&x))?;
            } else {
                root.draw(&PathElement::new(
                    vec![(lx, ly), (lx + 22, ly)],
                    col.stroke_width(3),
                ))
                .map_err(|x| e(&x))?;
            }
            font::draw(&root, &c.label, (lx + 32, ly - 7), 2, ink)?;
        }
    }
    root.present().map_err(|x| e(&x))
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The same panels as an SVG document (no fonts or libraries needed).
pub fn svg(panels: &[Panel], y_label: &str, x_label: &str) -> String {
    let (pw, ph) = (PANEL.0 as f64, PANEL.1 as f64);
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let rows = panels.len().div_ceil(2).max(1);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
        pw * cols as f64,
        ph * rows as f64
    );
    for (k, panel) in panels.iter().enumerate() {
        let (ox, oy) = ((k % 2) as f64 * pw, (k / 2) as f64 * ph);
        let (l, r, t, b) = (
            ox + 90.0,
            ox + pw - 20.0,
            oy + 45.0,
            oy + CHART_HEIGHT as f64 - 60.0,
        );
        let ((x0, x1), (y0, y1)) = ranges(panel);
        let (lx0, lx1, ly0, ly1) = (x0.log10(), x1.log10(), y0.log10(), y1.log10());
        let px = |x: f64| l + (x.log10() - lx0) / (lx1 - lx0) * (r - l);
        let py = |y: f64| b - (y.log10() - ly0) / (ly1 - ly0) * (b - t);
        s += &format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"20\" text-anchor=\"middle\">{}</text>\n",
            (l + r) / 2.0,
            oy + 28.0,
            xml(&panel.title)
        );
        s += &format!("<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n", r - l, b - t);
        for d in (lx0 as i32)..=(lx1 as i32) {
            let x = px(10f64.powi(d));
            s += &format!("<line x1=\"{x}\" y1=\"{t}\" x2=\"{x}\" y2=\"{b}\" stroke=\"#ddd\"/><text x=\"{x}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">1e{d}</text>\n", b + 16.0);
        }
        for d in (ly0 as i32)..=(ly1 as i32) {
            let y = py(10f64.powi(d));
            s += &format!("<line x1=\"{l}\" y1=\"{y}\" x2=\"{r}\" y2=\"{y}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"end\">1e{d}</text>\n", l - 6.0, y + 4.0);
        }
        s += &format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"14\" text-anchor=\"middle\">{}</text>\n",
            (l + r) / 2.0,
            b + 40.0,
            xml(x_label)
        );
        s += &format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"14\" text-anchor=\"middle\" transform=\"rotate(-90 {} {})\">{}</text>\n",
            ox + 25.0, (t + b) / 2.0, ox + 25.0, (t + b) / 2.0, xml(y_label)
        );
        for (i, c) in panel.curves.iter().enumerate() {
            let (cr, cg, cb) = colour(i);
            let col = format!("rgb({cr},{cg},{cb})");
            if !c.markers_only && c.points.len() > 1 {
                let pts: Vec<String> = c
                    .points
                    .iter()
                    .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                    .collect();
                s += &format!(
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{col}\" stroke-width=\"2\"/>\n",
                    pts.join(" ")
                );
            }
            for &(x, y) in &c.points {
                if c.markers_only {
                    let (cx, cy) = (px(x), py(y));
                    s += &format!(
                        "<polygon points=\"{},{} {},{} {},{}\" fill=\"{col}\"/>\n",
                        cx,
                        cy - 7.0,
                        cx - 6.0,
                        cy + 5.0,
                        cx + 6.0,
                        cy + 5.0
                    );
                } else {
                    s += &format!(
                        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{col}\"/>\n",
                        px(x),
                        py(y)
                    );
                }
            }
            let (sx, sy) = legend_slot(i);
            let (lx, ly) = (ox + sx as f64, oy + CHART_HEIGHT as f64 + sy as f64);
            s += &format!("<rect x=\"{lx}\" y=\"{}\" width=\"22\" height=\"3\" fill=\"{col}\"/><text x=\"{}\" y=\"{}\" font-size=\"14\">{}</text>\n", ly - 1.5, lx + 30.0, ly + 5.0, xml(&c.label));
        }
    }
    s + "</svg>\n"
}

/// The plots written next to a report: `<stem>.svg` always, `<stem>.png` unless plotters
/// fails (then the PNG is removed and a note says why; the SVG has the same content).
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The files written.
    pub files: Vec<std::path::PathBuf>,
    /// The image the Markdown should show (`<stem>.png`, or `<stem>.svg` without a PNG).
    pub image: String,
    /// Notes for the Markdown (a PNG that could not be drawn).
    pub notes: Vec<String>,
}

/// Writes `panels` as `<stem>.svg` and `<stem>.png` into `dir` (see [`Written`]).
pub fn write(
    dir: &Path,
    stem: &str,
    panels: &[Panel],
    y_label: &str,
    x_label: &str,
) -> Result<Written, super::ReportError> {
    let svg = dir.join(format!("{stem}.svg"));
    super::write_file(&svg, &self::svg(panels, y_label, x_label))?;
    let mut out = Written {
        files: vec![svg],
        image: format!("{stem}.png"),
        notes: Vec::new(),
    };
    let png = dir.join(&out.image);
    match self::png(&png, panels, y_label, x_label) {
        Ok(()) => out.files.push(png),
        Err(e) => {
            // Do not leave a half-drawn image behind.
            let _ = std::fs::remove_file(&png);
            out.notes.push(format!(
                "the PNG plot could not be drawn ({e}); the SVG has the same content"
            ));
            out.image = format!("{stem}.svg");
        }
    }
    Ok(out)
}
