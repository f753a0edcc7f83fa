//! The top view drawn as SVG: the headless frames of `hexapod render` (for documentation and
//! the reference-image tests), from the same [`TopView`] the console draws.

use std::fmt::Write as _;

use crate::top_view::TopView;

/// A fault's colour (the console's red).
const FAULT_COLOUR: &str = "#c22";
/// A state's colour (the console's cyan, dark enough on white).
const STATE_COLOUR: &str = "#08899a";

/// Text for SVG: the three characters XML gives meaning to.
pub fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl TopView {
    /// The view as SVG.
    pub fn svg(&self, title: &str) -> String {
        let (w, h, view) = (960.0, 640.0, 600.0);
        // Scale: every reach circle fits, body X up the page, body Y to the left.
        let extent = self.extent_m();
        let k = view / 2.0 / extent;
        let (cx, cy) = (20.0 + view / 2.0, 20.0 + view / 2.0);
        let px = |x: f64, y: f64| (cx - y * k, cy - x * k);
        let mut s = String::new();
        let _ = write!(
            s,
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, sans-serif"><rect width="100%" height="100%" fill="white"/><rect x="20" y="20" width="{view}" height="{view}" fill="none" stroke="#bbb"/><text x="26" y="36" font-size="13">top view (front up)</text>"##
        );
        for (c, r) in &self.reach {
            let (x, y) = px(c[0], c[1]);
            let _ = write!(
                s,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="none" stroke="#9ab" stroke-dasharray="3 3"/>"##,
                r * k
            );
        }
        let poly = |s: &mut String, legs: &[usize], style: &str| {
            if legs.len() < 3 {
                return;
            }
            let pts: Vec<String> = legs
                .iter()
                .map(|&i| {
                    let (x, y) = px(self.feet[i].pos_body_m[0], self.feet[i].pos_body_m[1]);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = write!(s, r#"<polygon points="{}" {style}/>"#, pts.join(" "));
        };
        // The predicted polygon over the present one: in foot control it shares most edges.
        poly(
            &mut s,
            &self.support_polygon,
            r##"fill="#e8f0fa" stroke="#246" stroke-width="2""##,
        );
        poly(
            &mut s,
            &self.predicted_polygon,
            r##"fill="none" stroke="#c44" stroke-width="2" stroke-dasharray="6 4""##,
        );
        // Energy levels: from each edge's midpoint, perpendicular, inward for a positive level,
        // as long as the level at the plot's scale.
        for e in &self.edges {
            let ([mx, my], [ex, ey]) = self.level_segment(e);
            let (x0, y0) = px(mx, my);
            let (x1, y1) = px(ex, ey);
            let colour = if e.energy_level_m >= 0.0 {
                "#2a7"
            } else {
                "#c22"
            };
            let _ = write!(
                s,
                r#"<line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{colour}" stroke-width="3"/>"#
            );
        }
        for (i, f) in self.feet.iter().enumerate() {
            let (x, y) = px(f.pos_body_m[0], f.pos_body_m[1]);
            if f.support {
                let _ = write!(
                    s,
                    r##"<path d="M{:.1},{:.1}L{:.1},{:.1}M{:.1},{:.1}L{:.1},{:.1}" stroke="#111" stroke-width="2.5"/>"##,
                    x - 7.0,
                    y - 7.0,
                    x + 7.0,
                    y + 7.0,
                    x - 7.0,
                    y + 7.0,
                    x + 7.0,
                    y - 7.0
                );
            } else {
                let _ = write!(
                    s,
                    r##"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="white" stroke="#111" stroke-width="2"/>"##
                );
            }
            if f.critical {
                // The seed's 14x14 box around a critical foot (L6238-6368).
                let _ = write!(
                    s,
                    r##"<rect x="{:.1}" y="{:.1}" width="22" height="22" fill="none" stroke="#c60" stroke-width="2"/>"##,
                    x - 11.0,
                    y - 11.0
                );
            }
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="13" fill="#333">{}</text>"##,
                x + 9.0,
                y - 8.0,
                i + 1
            );
        }
        let (x, y) = px(0.0, 0.0);
        let _ = write!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="#111"/>"##,
            x - 5.0,
            y - 5.0
        );
        if let Some([a, b]) = self.osp_ab_m {
            let (x, y) = px(a, b);
            let _ = write!(
                s,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="7" fill="none" stroke="#b50" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="12" fill="#b50">OSP</text>"##,
                x + 9.0,
                y + 14.0
            );
        }
        // Pitch and roll views: the body as a bar, the feet at their heights.
        let side = |s: &mut String, top: f64, label: &str, angle: f64, axis: usize| {
            let (left, width, height) = (650.0, 290.0, 120.0);
            let (mx, my) = (left + width / 2.0, top + 24.0);
            // The same scale both ways, small enough for the lowest foot to fit.
            let depth = self
                .feet
                .iter()
                .map(|f| f.pos_body_m[2].abs())
                .fold(0.1f64, f64::max);
            let kk = (width / 2.0 / extent).min((height / 2.0 - 6.0) / (depth * 1.1));
            let (c, sn) = (angle.cos(), angle.sin());
            let _ = write!(
                s,
                r##"<rect x="{left}" y="{top}" width="{width}" height="{height}" fill="none" stroke="#bbb"/><text x="{:.1}" y="{:.1}" font-size="13">{label} {:+.1} deg</text><text x="{:.1}" y="{:.1}" font-size="11" fill="#666">{}</text><text x="{:.1}" y="{:.1}" font-size="11" fill="#666" text-anchor="end">{}</text>"##,
                left + 6.0,
                top + 16.0,
                angle.to_degrees(),
                left + 6.0,
                top + height - 6.0,
                if axis == 0 { "rear" } else { "left" },
                left + width - 6.0,
                top + height - 6.0,
                if axis == 0 { "front" } else { "right" },
            );
            let half = extent * 0.6;
            let _ = write!(
                s,
                r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#246" stroke-width="6"/>"##,
                mx - half * kk * c,
                my + half * kk * sn,
                mx + half * kk * c,
                my - half * kk * sn
            );
            for f in &self.feet {
                let (u, z) = (
                    if axis == 0 {
                        f.pos_body_m[0]
                    } else {
                        -f.pos_body_m[1]
                    },
                    f.pos_body_m[2],
                );
                let (x, y) = (mx + (u * c + z * sn) * kk, my - (-u * sn + z * c) * kk);
                let _ = write!(
                    s,
                    r##"<circle cx="{x:.1}" cy="{y:.1}" r="3.5" fill="{}"/>"##,
                    if f.support { "#111" } else { "#999" }
                );
            }
        };
        side(&mut s, 20.0, "pitch", self.attitude_rad.0, 0);
        side(&mut s, 150.0, "roll", self.attitude_rad.1, 1);
        let mut lines = vec![
            match self.selected_leg {
                Some(l) => format!("tick {}   mode {}   leg {}", self.tick, self.mode, l + 1),
                None => format!("tick {}   mode {}", self.tick, self.mode),
            },
            format!(
                "u {:+.3} m/s  v {:+.3} m/s",
                self.velocity[0], self.velocity[1]
            ),
            format!("r {:+.3} rad/s   {}", self.velocity[2], self.step_line()),
        ];
        match self.margins_m {
            Some((esm, sm)) => {
                lines.push(format!("ESM {:.1} mm", esm * 1e3));
                lines.push(format!("static margin {:.1} mm", sm * 1e3));
            }
            None => lines.push("ESM -, static margin -".into()),
        }
        // What the body does, as the console says it.
        let body = self.body_line();
        if matches!(self.mode, 'F' | 'L' | 'A' | 'O' | 'N') || body != "body still" {
            lines.push(body);
        }
        let numbers = lines.len();
        lines.extend(self.warnings.iter().cloned());
        let faults = lines.len();
        lines.extend(self.states.iter().cloned());
        for (i, l) in lines.iter().enumerate() {
            // The console's colours: faults red, states cyan.
            let colour = if i >= faults {
                STATE_COLOUR
            } else if i >= numbers {
                FAULT_COLOUR
            } else {
                "#111"
            };
            let _ = write!(
                s,
                r#"<text x="650" y="{:.1}" font-size="15" fill="{colour}">{}</text>"#,
                305.0 + 22.0 * i as f64,
                escape(l)
            );
        }
        let _ = write!(
            s,
            r##"<text x="20" y="{:.1}" font-size="12" fill="#333">{}   X support, o transfer, boxed: critical, red dashes: predicted polygon, bars: energy levels, square: CG</text></svg>"##,
            h - 8.0,
            escape(title)
        );
        s
    }
}
