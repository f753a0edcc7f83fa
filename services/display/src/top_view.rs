//! The operator's top view (the seed's Figure 5.3, L1447-1461) of one tick, as geometry: support
//! feet (X), feet in transfer (o), critical feet (boxed, AX 7.5), the present support polygon, the
//! predicted one (where the transfer tripod will stand), the CG square at the body origin, every
//! leg's reach circle, an Energy Stability Level segment perpendicular to each support edge (its
//! length the edge's level), and the OSP marker in Body Stabilization; beside it the pitch and
//! roll views (the listing's commented-out side views), and the mode, commanded velocity, ESM,
//! static margin and warnings.
//!
//! Everything comes from what the Plan carries (docs/architecture.md: the display does not recompute the
//! planner); only the reach circles come from the vehicle model, and the attitude from Feedback.
//! The console ([`crate::console`]) and the headless frames ([`crate::svg`]) draw this model.

use hexapod_ipc_types::{Feedback, Phase, Plan, RefusalCode, Warnings};
use hexapod_vehicle::{LegId, Vehicle};
use nalgebra::Point2;

/// One foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootMark {
    /// Body-frame position, m.
    pub pos_body_m: [f64; 3],
    /// On the ground and carrying (support phase).
    pub support: bool,
    /// Lifting it would leave the vehicle with less than the static-margin threshold.
    pub critical: bool,
}

/// A support edge and its stability.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeMark {
    /// Its two feet (leg indices 0-5), counter-clockwise.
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
    /// The predicted support polygon (leg indices), Figure 5.3 item 3 (seed L1449): "the shape
    /// that the actual support polygon would have if the leg presently being controlled were
    /// to be placed in the support phase": in Individual Foot Control the support feet with the
    /// selected one; otherwise the feet in transfer where they are going (the tripod that will
    /// stand next).
    pub predicted_polygon: Vec<usize>,
    /// The leg under Individual Foot Control (index 0-5).
    pub selected_leg: Option<usize>,
    /// The support edges with their levels.
    pub edges: Vec<EdgeMark>,
    /// The OSP (Body Stabilization), body-plane (a, b) from where the body is now, m: it meets
    /// the CG square as the body gets there (Figures 5.31, 5.32); none outside mode O.
    pub osp_ab_m: Option<[f64; 2]>,
    /// Mode key.
    pub mode: char,
    /// Commanded velocity (u m/s, v m/s, r rad/s).
    pub velocity: [f64; 3],
    /// The turning centre of the body's motion in the body frame (forward, left), m, when the
    /// joystick assignment is the turning centre's or Vertut's (the console sets it).
    pub turning_centre_m: Option<[f64; 2]>,
    /// Vertut's set heading relative to the body's, rad (counter-clockwise; the console sets it).
    pub heading_set_body_rad: Option<f64>,
    /// The body's commanded rates, linear (m/s) and angular (roll, pitch, yaw rad/s): what
    /// the body does in F, L, A, O and N, and under body accommodation.
    pub body_rates: ([f64; 3], [f64; 3]),
    /// ESM and static margin, m (when the plan had them).
    pub margins_m: Option<(f64, f64)>,
    /// The faults, as the operator reads them (CRITICAL and KINEMATIC LIMIT with their foot and
    /// reason), drawn red.
    pub warnings: Vec<String>,
    /// The states (a SpecialSection running, "LIMITED n%"), drawn cyan as on the console.
    pub states: Vec<String>,
    /// Measured pitch and roll, rad.
    pub attitude_rad: (f64, f64),
    /// The default gait's step height in force, m (`+` and `-` change it); none in the seed's
    /// gait and in recordings made before it was carried.
    pub step_height_m: Option<f64>,
}

/// The faults of a plan as the operator reads them: the warnings, with CRITICAL and KINEMATIC
/// LIMIT naming the foot and the reason when the plan says (older recordings do not).
pub fn faults(p: &Plan, thresholds: &hexapod_vehicle::config::Thresholds) -> Vec<String> {
    let threshold_m = thresholds.static_margin_m;
    let refusal = RefusalCode::from_code(p.refusal);
    let explained = refusal.text(p.refused_leg, p.refusal_margin_m, threshold_m);
    let bare = Warnings(refusal.flag()).texts();
    let mut out: Vec<String> = Warnings(p.warnings & !Warnings::SPECIAL_SECTION)
        .texts()
        .into_iter()
        .map(|t| match &explained {
            Some(e) if bare.contains(&t) => e.clone(),
            _ => t,
        })
        .collect();
    out.dedup();
    // Standing, but on little: in every mode, not only where a safeguard refuses.
    if p.has_stability != 0 && p.esm_m.is_finite() && p.esm_m < thresholds.esm_warning_m {
        // The value is on the ESM line; the warning's text stays the same while it lasts (the
        // console holds a warning by its text).
        out.push(format!(
            "LOW ESM: under {:.1} mm, little energy tips the vehicle",
            thresholds.esm_warning_m * 1e3
        ));
    }
    out
}

/// The plan's states (not faults): a SpecialSection running, the velocity governor holding the
/// stick back.
pub fn states(p: &Plan) -> Vec<String> {
    let mut out = Vec::new();
    if p.warnings & Warnings::SPECIAL_SECTION != 0 || p.special_section != 0 {
        out.push("SPECIAL SECTION (tripods interchanging, body stopped)".to_owned());
    }
    out.extend(limited(p));
    out
}

/// "LIMITED n%" while the velocity governor holds the stick back.
pub fn limited(plan: &Plan) -> Option<String> {
    (plan.governor_cut.is_finite() && plan.governor_cut >= LIMITED_SHOWN).then(|| {
        format!(
            "LIMITED {:.0}%",
            (1.0 - plan.governor_cut).clamp(0.0, 1.0) * 100.0
        )
    })
}

/// The least cut of the stick the display shows (under it the walk follows the stick).
const LIMITED_SHOWN: f64 = 0.01;

/// The operator's name of a mode key (AX 4.4).
pub fn mode_name(key: char) -> &'static str {
    match key {
        'H' => "Halt",
        'N' => "Normalize Body",
        'I' => "Tripod Initialize",
        'D' => "Dual Tripod",
        'O' => "Body Stabilization",
        'M' => "Manual Tripod",
        'F' => "Foot Control",
        'L' => "Linear Motion",
        'A' => "Angular Motion",
        _ => "?",
    }
}

impl TopView {
    /// The view of one tick.
    pub fn new(vehicle: &Vehicle, plan: &Plan, feedback: &Feedback) -> TopView {
        let feet: [FootMark; 6] = std::array::from_fn(|i| {
            let p = plan.feet[i].desired_pos_body_m;
            FootMark {
                pos_body_m: [p.x, p.y, p.z],
                support: plan.feet[i].phase == Phase::Support as u8,
                critical: plan.critical_feet & (1 << i) != 0,
            }
        });
        let reach = std::array::from_fn(|i| {
            let r = vehicle.reach(LegId::ALL[i]);
            ([r.centre_xy_m.x, r.centre_xy_m.y], r.radius_m)
        });
        let transfer: Vec<usize> = (0..6).filter(|&i| !feet[i].support).collect();
        let selected_leg = (1..=6)
            .contains(&plan.selected_leg)
            .then(|| usize::from(plan.selected_leg) - 1);
        let predicted = match selected_leg {
            Some(s) => {
                let with: Vec<usize> = (0..6).filter(|&i| feet[i].support || i == s).collect();
                hull(&feet, &with)
            }
            None => hull(&feet, &transfer),
        };
        // The boundary as the planner found it; only sane leg numbers are drawn.
        let n = usize::from(plan.boundary_count).min(6);
        let boundary: Vec<usize> = plan.boundary_legs[..n]
            .iter()
            .map(|&l| usize::from(l))
            .filter(|&l| l < 6)
            .collect();
        let edges = if boundary.len() == n && n >= 3 {
            (0..n)
                .map(|k| EdgeMark {
                    legs: [boundary[k], boundary[(k + 1) % n]],
                    energy_level_m: plan.energy_level_m[k],
                })
                .collect()
        } else {
            Vec::new()
        };
        let v = plan.command_velocity;
        TopView {
            tick: plan.stamp.tick,
            feet,
            reach,
            support_polygon: if edges.is_empty() {
                Vec::new()
            } else {
                boundary
            },
            predicted_polygon: predicted,
            selected_leg,
            edges,
            // The OSP less the progress made towards it, in Body Stabilization only.
            osp_ab_m: (plan.has_osp != 0 && plan.mode == b'O').then(|| {
                let o = plan.osp_ab_m;
                [o[0] - o[2], o[1] - o[3]]
            }),
            mode: char::from(plan.mode),
            velocity: [v.x, v.y, v.z],
            turning_centre_m: None,
            heading_set_body_rad: None,
            body_rates: (
                [
                    plan.body_linear_m_s.x,
                    plan.body_linear_m_s.y,
                    plan.body_linear_m_s.z,
                ],
                [
                    plan.body_angular_rad_s.x,
                    plan.body_angular_rad_s.y,
                    plan.body_angular_rad_s.z,
                ],
            ),
            margins_m: (plan.has_stability != 0).then_some((plan.esm_m, plan.static_margin_m)),
            warnings: faults(plan, &vehicle.config().thresholds),
            states: states(plan),
            attitude_rad: (feedback.pitch_rad, feedback.roll_rad),
            step_height_m: (plan.step_height_m.is_finite() && plan.step_height_m > 0.0)
                .then_some(plan.step_height_m),
        }
    }

    /// The body's commanded rates in words, the axes that move only (`body z +0.010 m/s  pitch
    /// +0.020 rad/s`), or `body still`. Under the tripods (D, M) the planar walk is the plan
    /// line's: only what the body does besides it (height, roll, pitch: accommodation).
    pub fn body_line(&self) -> String {
        const STILL: f64 = 1e-6;
        let (mut lin, mut ang) = self.body_rates;
        if matches!(self.mode, 'D' | 'M') {
            (lin[0], lin[1], ang[2]) = (0.0, 0.0, 0.0);
        }
        // The axes that move, with their unit, or none.
        let moving = |names: [&str; 3], rates: [f64; 3], unit: &str| {
            let axes: Vec<String> = names
                .iter()
                .zip(rates)
                .filter(|(_, r)| r.abs() > STILL)
                .map(|(n, r)| format!("{n} {r:+.3}"))
                .collect();
            (!axes.is_empty()).then(|| format!("{} {unit}", axes.join(" ")))
        };
        let parts: Vec<String> = [
            moving(["x", "y", "z"], lin, "m/s"),
            moving(["roll", "pitch", "yaw"], ang, "rad/s"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if parts.is_empty() {
            "body still".to_owned()
        } else {
            format!("body {}", parts.join("  "))
        }
    }

    /// The step height as the operator reads it.
    pub fn step_line(&self) -> String {
        match self.step_height_m {
            Some(h) => format!("step {:.1} cm", h * 100.0),
            None => "step -".to_owned(),
        }
    }

    /// The half-width of a square around the body that holds every reach circle, m: the scale
    /// both drawings use.
    pub fn extent_m(&self) -> f64 {
        self.reach
            .iter()
            .map(|(c, r)| c[0].abs().max(c[1].abs()) + r)
            .fold(0.1f64, f64::max)
            * 1.15
    }

    /// An energy-level segment: from the edge's midpoint, perpendicular to it toward the CG
    /// side, as long as the level (the CG rise to tumble about that edge); (x, y) body, m.
    pub fn level_segment(&self, e: &EdgeMark) -> ([f64; 2], [f64; 2]) {
        let (a, b) = (
            self.feet[e.legs[0]].pos_body_m,
            self.feet[e.legs[1]].pos_body_m,
        );
        let (mx, my) = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy).max(1e-9);
        let (mut nx, mut ny) = (-dy / len, dx / len);
        if nx * -mx + ny * -my < 0.0 {
            (nx, ny) = (-nx, -ny);
        }
        let l = e.energy_level_m;
        ([mx, my], [mx + nx * l, my + ny * l])
    }
}

/// The convex hull of some feet, in order (empty for fewer than three).
fn hull(feet: &[FootMark; 6], legs: &[usize]) -> Vec<usize> {
    if legs.len() < 3 {
        return Vec::new();
    }
    let pts: Vec<Point2<f64>> = legs
        .iter()
        .map(|&i| Point2::new(feet[i].pos_body_m[0], feet[i].pos_body_m[1]))
        .collect();
    hexapod_vehicle::polygon::convex_hull(&pts)
        .into_iter()
        .map(|k| legs[k])
        .collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::console::tests::{critical_foot_2_refused, plan, vehicle};

    fn feedback(plan: &Plan) -> Feedback {
        Feedback {
            pitch_rad: 0.05,
            roll_rad: -0.02,
            ..crate::console::zeroed_feedback(plan)
        }
    }

    #[test]
    fn the_view_is_what_the_plan_carries() {
        let p = plan(Warnings::SPECIAL_SECTION);
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        assert_eq!(v.support_polygon, [0, 4, 3]);
        assert_eq!(
            v.edges,
            [
                EdgeMark {
                    legs: [0, 4],
                    energy_level_m: 0.05
                },
                EdgeMark {
                    legs: [4, 3],
                    energy_level_m: 0.06
                },
                EdgeMark {
                    legs: [3, 0],
                    energy_level_m: -0.01
                },
            ]
        );
        assert_eq!(v.predicted_polygon.len(), 3);
        let critical: Vec<bool> = v.feet.iter().map(|f| f.critical).collect();
        assert_eq!(critical, [true, false, false, true, true, false]);
        // A SpecialSection is a state, not a fault.
        assert!(v.warnings.is_empty(), "{:?}", v.warnings);
        assert_eq!(
            v.states,
            ["SPECIAL SECTION (tripods interchanging, body stopped)"]
        );
        // The governor's cut of the stick is shown as the share the body follows.
        let mut p = plan(0);
        p.governor_cut = 0.38;
        assert_eq!(states(&p), ["LIMITED 62%"]);
        p.governor_cut = 0.001;
        assert!(states(&p).is_empty(), "a negligible cut is not shown");
        assert_eq!(v.osp_ab_m, None, "the OSP is Body Stabilization's");
        assert_eq!(v.margins_m, Some((0.0456, 0.123)));
        assert_eq!(v.attitude_rad, (0.05, -0.02));
        assert_eq!(v.step_height_m, Some(0.0508));
        assert_eq!(v.step_line(), "step 5.1 cm");
        assert_eq!(mode_name(v.mode), "Dual Tripod");
    }

    /// Figure 5.3 item 3: with the controlled foot in the air, the predicted polygon is the
    /// support feet with it (where they will stand once it is put down).
    #[test]
    fn the_predicted_polygon_holds_the_controlled_foot_in_the_air() {
        let mut p = plan(0);
        p.mode = b'F';
        p.selected_leg = 2; // index 1, in transfer in this plan
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        assert!(!v.feet[1].support);
        let mut got = v.predicted_polygon.clone();
        got.sort_unstable();
        assert_eq!(got, [0, 1, 3, 4], "support 1, 4, 5 and the controlled 2");
        // A supporting selected foot: the present polygon.
        p.selected_leg = 1;
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        let mut got = v.predicted_polygon.clone();
        got.sort_unstable();
        assert_eq!(got, [0, 3, 4]);
    }

    /// The OSP marker shows where the OSP is from the body now: it meets the CG square as the
    /// body arrives (Figures 5.31, 5.32), and only in Body Stabilization.
    #[test]
    fn the_osp_marker_follows_the_progress_in_mode_o() {
        let mut p = plan(0);
        p.mode = b'O';
        p.has_osp = 1;
        p.osp_ab_m = [0.04, -0.02, 0.01, -0.005];
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        let [a, b] = v.osp_ab_m.unwrap();
        assert!(
            (a - 0.03).abs() < 1e-12 && (b + 0.015).abs() < 1e-12,
            "{a} {b}"
        );
        p.osp_ab_m = [0.04, -0.02, 0.04, -0.02];
        assert_eq!(
            TopView::new(&vehicle(), &p, &feedback(&p)).osp_ab_m,
            Some([0.0, 0.0]),
            "arrived: on the CG"
        );
        p.mode = b'H';
        assert_eq!(TopView::new(&vehicle(), &p, &feedback(&p)).osp_ab_m, None);
    }

    #[test]
    fn an_energy_segment_starts_mid_edge_and_points_to_the_cg_for_a_positive_level() {
        let p = plan(0);
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        for e in &v.edges {
            let (a, b) = v.level_segment(e);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            assert!((len - e.energy_level_m.abs()).abs() < 1e-12);
            let toward_cg = (b[0] - a[0]) * -a[0] + (b[1] - a[1]) * -a[1];
            assert_eq!(toward_cg > 0.0, e.energy_level_m > 0.0, "{e:?}");
        }
    }

    #[test]
    fn a_damaged_boundary_draws_no_polygon_and_does_not_panic() {
        let mut p = plan(0);
        p.boundary_legs = [0, 9, 3, 0, 0, 0];
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        assert!(v.edges.is_empty() && v.support_polygon.is_empty());
        p.boundary_count = 200;
        let v = TopView::new(&vehicle(), &p, &feedback(&p));
        assert!(v.edges.is_empty());
        let svg = v.svg("damaged");
        assert!(svg.ends_with("</svg>"));
    }

    #[test]
    fn the_figure_says_a_fault_with_its_reason_in_red_and_a_state_in_the_consoles_cyan() {
        let mut p = critical_foot_2_refused();
        p.governor_cut = 0.38;
        let svg = TopView::new(&vehicle(), &p, &feedback(&p)).svg("refused");
        assert!(
            svg.contains(r##"fill="#c22">CRITICAL: foot 2, lifting it leaves 61 mm &lt; 76 mm"##),
            "{svg}"
        );
        assert!(svg.contains(r##"fill="#08899a">LIMITED 62%"##), "{svg}");
    }
}
