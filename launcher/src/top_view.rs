//! The operator's top view (the seed's Figure 5.3, L1447-1461) of one tick, as geometry, and
//! drawn as SVG: support feet (X), feet in transfer (o), the present support polygon, the
//! predicted one (where the transfer tripod will stand), the CG square, every leg's reach circle,
//! an Energy Stability Level segment perpendicular to each support edge (its length the edge's
//! level), and the OSP marker in Body Stabilization; beside it the pitch and roll views (the
//! listing's commented-out side views), and the mode, commanded velocity, ESM, static margin and
//! warnings. `hexapod render` draws it from a recording; the console will draw the same model.

use std::fmt::Write as _;

use hexapod_ipc_types::{Feedback, Plan};
use hexapod_planner::stability::SupportBoundary;
use hexapod_planner::warnings::Warnings;
use hexapod_vehicle::{LegId, Vehicle};
use nalgebra::{Point3, Vector2};

/// One foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootMark {
    /// Body-frame position, m.
    pub pos_body_m: [f64; 3],
    /// On the ground and carrying (support phase).
    pub support: bool,
}

/// A support edge and its stability.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeMark {
    /// Its two feet (leg indices 0-5).
    pub legs: [usize; 2],
    /// Energy Stability Level, m (negative: outside).
    pub energy_level_m: f64,
}

/// Everything the view shows.
#[derive(Clone, Debug, PartialEq)]
pub struct TopView {
    /// The tick.
    pub tick: u64,
    /// The six feet.
    pub feet: [FootMark; 6],
    /// Reach circles: centre and radius, m.
    pub reach: [([f64; 2], f64); 6],
    /// The present support polygon (leg indices, in order).
    pub support_polygon: Vec<usize>,
    /// The predicted support polygon: the feet in transfer where they are going (leg indices).
    pub predicted_polygon: Vec<usize>,
    /// The support edges with their levels.
    pub edges: Vec<EdgeMark>,
    /// The OSP (Body Stabilization), body-plane (a, b), m.
    pub osp_ab_m: Option<[f64; 2]>,
    /// Mode key.
    pub mode: char,
    /// Commanded velocity (u m/s, v m/s, r rad/s).
    pub velocity: [f64; 3],
    /// ESM and static margin, m (when the plan had them).
    pub margins_m: Option<(f64, f64)>,
    /// Warning texts.
    pub warnings: Vec<String>,
    /// Measured pitch and roll, rad.
    pub attitude_rad: (f64, f64),
}

impl TopView {
    /// The view of one tick.
    pub fn new(vehicle: &Vehicle, plan: &Plan, feedback: &Feedback) -> TopView {
        let feet: [FootMark; 6] = std::array::from_fn(|i| {
            let p = plan.feet[i].desired_pos_body_m;
            FootMark {
                pos_body_m: [p.x, p.y, p.z],
                support: plan.feet[i].phase == 0,
            }
        });
        let reach = std::array::from_fn(|i| {
            let r = vehicle.reach(LegId::ALL[i]);
            ([r.centre_xy_m.x, r.centre_xy_m.y], r.radius_m)
        });
        let of = |support: bool| -> Vec<usize> {
            (0..6).filter(|&i| feet[i].support == support).collect()
        };
        let (support, transfer) = (of(true), of(false));
        let polygon = |legs: &[usize]| -> Vec<usize> {
            let pts: Vec<nalgebra::Point2<f64>> = legs
                .iter()
                .map(|&i| nalgebra::Point2::new(feet[i].pos_body_m[0], feet[i].pos_body_m[1]))
                .collect();
            if pts.len() < 3 {
                return Vec::new();
            }
            hexapod_vehicle::polygon::convex_hull(&pts)
                .into_iter()
                .map(|k| legs[k])
                .collect()
        };
        let points: Vec<Point3<f64>> = support
            .iter()
            .map(|&i| Point3::from(feet[i].pos_body_m))
            .collect();
        let edges = SupportBoundary::new(
            &points,
            &Point3::origin(),
            feedback.pitch_rad,
            feedback.roll_rad,
        )
        .map(|b| {
            b.levels(&Vector2::zeros())
                .into_iter()
                .map(|e| EdgeMark {
                    legs: [support[e.from], support[e.to]],
                    energy_level_m: e.energy_level_m,
                })
                .collect()
        })
        .unwrap_or_default();
        let w = Warnings(plan.warnings);
        let mut warnings = Vec::new();
        for (flag, text) in [
            (Warnings::NOT_NORMALIZED, "BODY MUST FIRST BE NORMALIZED"),
            (Warnings::SPECIAL_SECTION, "SPECIAL SECTION"),
            (Warnings::BODY_LIMIT, "BODY LIMIT"),
        ] {
            if w.has(flag) {
                warnings.push(text.to_owned());
            }
        }
        for leg in LegId::ALL {
            if w.has(Warnings::no_ground(leg)) {
                warnings.push(format!("NO GROUND {}", leg.number()));
            }
        }
        let v = plan.command_velocity;
        TopView {
            tick: plan.stamp.tick,
            feet,
            reach,
            support_polygon: polygon(&support),
            predicted_polygon: if transfer.len() >= 3 {
                polygon(&transfer)
            } else {
                Vec::new()
            },
            edges,
            osp_ab_m: (plan.has_osp != 0).then(|| [plan.osp_ab_m[0], plan.osp_ab_m[1]]),
            mode: char::from(plan.mode),
            velocity: [v.x, v.y, v.z],
            margins_m: (plan.has_stability != 0).then_some((plan.esm_m, plan.static_margin_m)),
            warnings,
            attitude_rad: (feedback.pitch_rad, feedback.roll_rad),
        }
    }

    /// The view as SVG.
    pub fn svg(&self, title: &str) -> String {
        let (w, h, view) = (960.0, 640.0, 600.0);
        // Scale: every reach circle fits, body X up the page, body Y to the left.
        let extent = self
            .reach
            .iter()
            .map(|(c, r)| c[0].abs().max(c[1].abs()) + r)
            .fold(0.1f64, f64::max)
            * 1.15;
        let k = view / 2.0 / extent;
        let (cx, cy) = (20.0 + view / 2.0, 20.0 + view / 2.0);
        let px = |x: f64, y: f64| (cx - y * k, cy - x * k);
        let mut s = String::new();
        let _ = write!(
            s,
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, sans-serif"><rect width="100%" height="100%" fill="white"/><rect x="20" y="20" width="{view}" height="{view}" fill="none" stroke="#bbb"/>"##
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
        poly(
            &mut s,
            &self.predicted_polygon,
            r##"fill="none" stroke="#c77" stroke-width="1.5" stroke-dasharray="6 4""##,
        );
        poly(
            &mut s,
            &self.support_polygon,
            r##"fill="#e8f0fa" stroke="#246" stroke-width="2""##,
        );
        // Energy levels: from each edge's midpoint, perpendicular, inward for a positive level,
        // as long as the level (the CG rise to tumble about that edge) at the plot's scale.
        let level_scale = k;
        for e in &self.edges {
            let (a, b) = (
                self.feet[e.legs[0]].pos_body_m,
                self.feet[e.legs[1]].pos_body_m,
            );
            let (mx, my) = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy).max(1e-9);
            let (mut nx, mut ny) = (-dy / len, dx / len);
            if nx * -mx + ny * -my < 0.0 {
                (nx, ny) = (-nx, -ny); // toward the CG side
            }
            let l = e.energy_level_m * level_scale / k;
            let (x0, y0) = px(mx, my);
            let (x1, y1) = px(mx + nx * l, my + ny * l);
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
                r##"<rect x="{left}" y="{top}" width="{width}" height="{height}" fill="none" stroke="#bbb"/><text x="{:.1}" y="{:.1}" font-size="13">{label} {:+.1} deg</text>"##,
                left + 6.0,
                top + 16.0,
                angle.to_degrees()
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
            format!("tick {}   mode {}", self.tick, self.mode),
            format!(
                "u {:+.3} m/s  v {:+.3} m/s",
                self.velocity[0], self.velocity[1]
            ),
            format!("r {:+.3} rad/s", self.velocity[2]),
        ];
        match self.margins_m {
            Some((esm, sm)) => {
                lines.push(format!("ESM {:.1} mm", esm * 1e3));
                lines.push(format!("static margin {:.1} mm", sm * 1e3));
            }
            None => lines.push("ESM -, static margin -".into()),
        }
        lines.extend(self.warnings.iter().cloned());
        for (i, l) in lines.iter().enumerate() {
            let colour = if i >= 5 { "#c22" } else { "#111" };
            let _ = write!(
                s,
                r#"<text x="650" y="{:.1}" font-size="15" fill="{colour}">{}</text>"#,
                305.0 + 22.0 * i as f64,
                crate::esm_plot::escape(l)
            );
        }
        let _ = write!(
            s,
            r##"<text x="20" y="{:.1}" font-size="12" fill="#333">{}   X support, o transfer, red dashes: predicted polygon, bars: energy levels, square: CG</text></svg>"##,
            h - 8.0,
            crate::esm_plot::escape(title)
        );
        s
    }
}

/// `hexapod render FILE --tick N -o OUT`: the view of one recorded tick, as SVG or PNG.
pub fn render(
    run: &crate::recording::RecordedRun,
    tick: u64,
    title: &str,
) -> Result<String, crate::recording::RecordingError> {
    let vehicle = Vehicle::from_toml_str(
        &run.attachment_text("vehicle.toml")?,
        "recorded vehicle.toml",
    )
    .map_err(|e| run.content(e.to_string()))?;
    let plan = run
        .plans()
        .find(|p| p.stamp.tick == tick)
        .ok_or_else(|| run.content(format!("no plan for tick {tick}")))?;
    let feedback = run
        .feedback()
        .find(|f| f.stamp.seq == plan.feedback_seq)
        .ok_or_else(|| run.content(format!("tick {tick}: its feedback is not in the recording")))?;
    Ok(TopView::new(&vehicle, &plan, &feedback).svg(title))
}
