//! The `hexapod esm --plot` figure, after the seed's Figures 5.14-5.25: the support boundary
//! (the curve of zero ESM) with the support feet as X's, a family of Level Energy Curves
//! (dotted), optimal paths from several starting points to the Optimally Stable Position, the
//! OSP marker and the present CG. Axes are the body-plane coordinates (a, b): a along body X
//! (forward, to the right), b along body Y (left, up). SVG, or PNG rendered from it.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector2;

use crate::esm::Analysis;

/// Figure size in pixels.
const SIZE_PX: f64 = 820.0;
/// Margin around the drawing in pixels.
const MARGIN_PX: f64 = 70.0;
/// Level curves drawn.
const LEVELS: usize = 6;

/// Maps body-plane metres to figure pixels.
struct Frame {
    centre: Vector2<f64>,
    px_per_m: f64,
}

impl Frame {
    fn px(&self, p: &Vector2<f64>) -> (f64, f64) {
        let d = (p - self.centre) * self.px_per_m;
        (SIZE_PX / 2.0 + d.x, SIZE_PX / 2.0 + 30.0 - d.y)
    }
}

fn polyline(out: &mut String, f: &Frame, points: &[Vector2<f64>], closed: bool, style: &str) {
    let mut d = String::new();
    for (i, p) in points.iter().enumerate() {
        let (x, y) = f.px(p);
        let _ = write!(d, "{}{x:.1},{y:.1} ", if i == 0 { "M" } else { "L" });
    }
    if closed {
        d.push('Z');
    }
    let _ = writeln!(out, r#"<path d="{d}" fill="none" {style}/>"#);
}

fn cross(out: &mut String, f: &Frame, p: &Vector2<f64>, r: f64, style: &str) {
    let (x, y) = f.px(p);
    let _ = writeln!(
        out,
        r#"<path d="M{:.1},{:.1} L{:.1},{:.1} M{:.1},{:.1} L{:.1},{:.1}" {style}/>"#,
        x - r,
        y - r,
        x + r,
        y + r,
        x - r,
        y + r,
        x + r,
        y - r
    );
}

fn text(out: &mut String, x: f64, y: f64, size: f64, anchor: &str, body: &str) {
    let _ = writeln!(
        out,
        r##"<text x="{x:.1}" y="{y:.1}" font-family="DejaVu Sans, sans-serif" font-size="{size}" text-anchor="{anchor}" fill="#222">{body}</text>"##
    );
}

/// The figure as SVG text.
pub fn render_svg(a: &Analysis, title: &str) -> String {
    let feet = a.feet_ab();
    let vertices: Vec<Vector2<f64>> = a.boundary.vertex_feet().iter().map(|&i| feet[i]).collect();
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in feet.iter().chain([Vector2::zeros(), a.osp.ab_m].iter()) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let span = (hi - lo).max().max(1e-6);
    let frame = Frame {
        centre: (lo + hi) / 2.0,
        px_per_m: (SIZE_PX - 2.0 * MARGIN_PX) / (span * 1.15),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{SIZE_PX}" height="{h}" viewBox="0 0 {SIZE_PX} {h}">"#,
        h = SIZE_PX + 60.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    // Body-plane axes through the body origin.
    let (ox, oy) = frame.px(&Vector2::zeros());
    let _ = writeln!(
        s,
        r##"<path d="M{:.1},{oy:.1} L{:.1},{oy:.1} M{ox:.1},{:.1} L{ox:.1},{:.1}" stroke="#bbb" stroke-width="1"/>"##,
        MARGIN_PX / 2.0,
        SIZE_PX - MARGIN_PX / 2.0,
        MARGIN_PX,
        SIZE_PX + 20.0
    );
    text(
        &mut s,
        SIZE_PX - MARGIN_PX / 2.0,
        oy - 6.0,
        13.0,
        "end",
        "a (body X, forward)",
    );
    text(
        &mut s,
        ox + 6.0,
        MARGIN_PX + 4.0,
        13.0,
        "start",
        "b (body Y, left)",
    );
    // Level Energy Curves, dotted.
    for (k, curve) in a.level_curves(LEVELS).iter().enumerate() {
        polyline(
            &mut s,
            &frame,
            &curve.points,
            curve.closed,
            r##"stroke="#3a6fb0" stroke-width="1.2" stroke-dasharray="2,4""##,
        );
        // Labels spread around the curves so they do not pile up on one ray.
        let at = curve.points.len() * k / (LEVELS + 1);
        if let Some(p) = curve.points.get(at) {
            let (x, y) = frame.px(p);
            text(
                &mut s,
                x + 4.0,
                y - 3.0,
                11.0,
                "start",
                &format!("{:.1} mm", curve.level_m * 1000.0),
            );
        }
    }
    // The support boundary: the curve of zero ESM.
    polyline(
        &mut s,
        &frame,
        &vertices,
        true,
        r##"stroke="#111" stroke-width="2""##,
    );
    // Optimal paths.
    for path in a.optimal_paths() {
        polyline(
            &mut s,
            &frame,
            &path.path,
            false,
            r##"stroke="#c0392b" stroke-width="1.6""##,
        );
        if let Some(p) = path.path.first() {
            let (x, y) = frame.px(p);
            let _ = writeln!(
                s,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="#c0392b"/>"##
            );
        }
    }
    // The path from the present CG, and the CG square.
    polyline(
        &mut s,
        &frame,
        &a.osp.path,
        false,
        r##"stroke="#7d3c98" stroke-width="2.2""##,
    );
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="none" stroke="#7d3c98" stroke-width="2"/>"##,
        ox - 5.0,
        oy - 5.0
    );
    // Support feet.
    for (i, p) in feet.iter().enumerate() {
        cross(
            &mut s,
            &frame,
            p,
            8.0,
            r##"stroke="#111" stroke-width="2.5""##,
        );
        let (x, y) = frame.px(p);
        text(
            &mut s,
            x + 10.0,
            y + 16.0,
            14.0,
            "start",
            &format!("{}", a.legs[i]),
        );
    }
    // The OSP.
    cross(
        &mut s,
        &frame,
        &a.osp.ab_m,
        10.0,
        r##"stroke="#1e8449" stroke-width="3.5""##,
    );
    let r = a.report(title);
    text(
        &mut s,
        SIZE_PX / 2.0,
        26.0,
        17.0,
        "middle",
        &escape(&r.name),
    );
    text(
        &mut s,
        SIZE_PX / 2.0,
        48.0,
        13.0,
        "middle",
        &format!(
            "ESM {:.1} mm ({:.0} J), static margin {:.1} mm; OSP a {:.1} mm, b {:.1} mm, ESM {:.1} mm; pitch {:.1} deg, roll {:.1} deg",
            r.esm * 1000.0,
            r.energy_j,
            r.static_margin * 1000.0,
            r.osp.a * 1000.0,
            r.osp.b * 1000.0,
            r.osp.esm * 1000.0,
            a.input.pitch.to_degrees(),
            a.input.roll.to_degrees()
        ),
    );
    text(
        &mut s,
        SIZE_PX - MARGIN_PX / 2.0,
        SIZE_PX + 20.0,
        12.0,
        "end",
        "X: support feet (leg numbers); black: support boundary (ESM 0); dotted: Level Energy Curves",
    );
    text(
        &mut s,
        SIZE_PX - MARGIN_PX / 2.0,
        SIZE_PX + 40.0,
        12.0,
        "end",
        "red: optimal paths; purple: path from the present CG (square); green X: Optimally Stable Position",
    );
    // Scale bar.
    let bar_m = nice_length(span / 5.0);
    let bar_px = bar_m * frame.px_per_m;
    let _ = writeln!(
        s,
        r##"<path d="M{:.1},{:.1} l{bar_px:.1},0" stroke="#111" stroke-width="3"/>"##,
        MARGIN_PX,
        SIZE_PX + 20.0
    );
    text(
        &mut s,
        MARGIN_PX + bar_px / 2.0,
        SIZE_PX + 14.0,
        12.0,
        "middle",
        &format!("{} mm", bar_m * 1000.0),
    );
    s.push_str("</svg>\n");
    s
}

/// 1, 2 or 5 times a power of ten, at most `x`.
fn nice_length(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|k| k * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

/// Text made safe for SVG.
pub(crate) use hexapod_display::svg::escape;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Only `.svg` and `.png` are written.
    #[error("plot file {0} must end in .svg or .png")]
    Extension(String),
    /// The SVG could not be rasterized.
    #[error("cannot render the figure: {0}")]
    Render(String),
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Writes the figure to `path` (`.svg` as text, `.png` rendered).
pub fn write_plot(a: &Analysis, title: &str, path: &Path) -> Result<(), PlotError> {
    write_figure(&render_svg(a, title), path)
}

/// Writes an SVG figure to `path`: `.svg` as text, `.png` rendered.
pub fn write_figure(svg: &str, path: &Path) -> Result<(), PlotError> {
    let shown = path.display().to_string();
    let io = |source| PlotError::Io {
        path: shown.clone(),
        source,
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => std::fs::write(path, svg).map_err(io),
        Some("png") => std::fs::write(path, rasterize(svg)?).map_err(io),
        _ => Err(PlotError::Extension(shown.clone())),
    }
}

/// SVG text to PNG bytes.
pub fn rasterize(svg: &str) -> Result<Vec<u8>, PlotError> {
    use resvg::{tiny_skia, usvg};
    let mut options = usvg::Options::default();
    options.fontdb_mut().load_system_fonts();
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| PlotError::Render(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| PlotError::Render("empty figure".into()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap
        .encode_png()
        .map_err(|e| PlotError::Render(e.to_string()))
}
