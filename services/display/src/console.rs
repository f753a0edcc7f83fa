//! The operator console (seed section 5.3.2, Figure 5.3; AX 11): what the display process shows
//! in the terminal, drawn with ratatui from the newest samples of the graph's topics. The state
//! is plain values ([`Console`] is fed samples and drawn into any ratatui backend), so the
//! drawing is tested without a terminal; `main.rs` owns the terminal and the ports.
//!
//! Layout: the top view on the left (reach circles, present and predicted support polygons,
//! energy-level segments, feet X / o with critical feet boxed, the CG square, the OSP marker);
//! on the right the pitch and roll views and the numbers (mode and sub-mode, selected leg,
//! commanded velocity, ESM and static margin, warnings, link and service faults); a key help
//! line at the bottom.

use std::collections::VecDeque;

use hexapod_ipc_types::{Command, Event, Feedback, Plan, Source, Status, Warnings};
use hexapod_vehicle::Vehicle;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as Segment, Rectangle};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::top_view::{TopView, mode_name};

/// Fault events kept for the display.
const EVENTS_SHOWN: usize = 4;

/// Frames a warning stays on screen after the last plan that carried it (2 s at 20 Hz): some
/// last a single tick (Tripod Initialize before Normalize Body falls back to Halt at once), and
/// the operator must be able to read them.
pub const WARNING_HOLD_FRAMES: u64 = 40;

/// The key help line (the listing's keys, AX 4.5, and the console's own).
pub const HELP: &str = "N normalize  I initialize  D dual tripod  O stabilize  M manual (S T)  F foot (1-6)  L linear  A angular  H halt  X stop  arrows < > space: velocity  + - step height  J joystick  q quit";

/// The console's picture of the graph: the newest sample of each topic it shows.
pub struct Console {
    vehicle: Vehicle,
    plan: Option<Plan>,
    feedback: Option<Feedback>,
    command: Option<Command>,
    link: Option<Status>,
    events: VecDeque<String>,
    /// No new feedback for a while (the caller decides how long).
    stale: bool,
    last_key: Option<char>,
    /// Frames drawn so far.
    frame: u64,
    /// Per warning bit: the frame of the last plan that carried it, plus one (0: never).
    warning_seen: [u64; 32],
}

impl Console {
    /// A console for a vehicle (its reach circles), with nothing received yet.
    pub fn new(vehicle: Vehicle) -> Console {
        Console {
            vehicle,
            plan: None,
            feedback: None,
            command: None,
            link: None,
            events: VecDeque::new(),
            stale: false,
            last_key: None,
            frame: 0,
            warning_seen: [0; 32],
        }
    }

    /// A new plan. Feed every plan, not only the newest: its warnings are held on screen.
    pub fn plan(&mut self, p: Plan) {
        for bit in 0..32 {
            if p.warnings & (1 << bit) != 0 {
                self.warning_seen[bit] = self.frame + 1;
            }
        }
        self.plan = Some(p);
    }

    /// The warnings on screen: every one a plan carried in the last [`WARNING_HOLD_FRAMES`].
    pub fn warnings(&self) -> Warnings {
        Warnings((0..32).fold(0, |bits, bit| {
            let seen = self.warning_seen[bit];
            if seen > 0 && self.frame + 1 - seen < WARNING_HOLD_FRAMES {
                bits | 1 << bit
            } else {
                bits
            }
        }))
    }

    /// New feedback.
    pub fn feedback(&mut self, f: Feedback) {
        self.feedback = Some(f);
    }

    /// A new operator command.
    pub fn command(&mut self, c: Command) {
        self.command = Some(c);
    }

    /// A service's status (the link's is shown).
    pub fn status(&mut self, s: Status) {
        if s.service == Source::Link as u32 {
            self.link = Some(s);
        }
    }

    /// A launcher event: service exits, restarts, a late control path.
    pub fn event(&mut self, e: Event) {
        let n = e.text.iter().position(|&b| b == 0).unwrap_or(e.text.len());
        let text = String::from_utf8_lossy(&e.text[..n]).into_owned();
        if self.events.len() == EVENTS_SHOWN {
            self.events.pop_front();
        }
        self.events
            .push_back(format!("tick {}: {text}", e.stamp.tick));
    }

    /// Whether the feedback has stopped coming.
    pub fn set_stale(&mut self, stale: bool) {
        self.stale = stale;
    }

    /// A key the console published.
    pub fn key_sent(&mut self, key: char) {
        self.last_key = Some(key);
    }

    /// The newest tick seen.
    pub fn tick(&self) -> u64 {
        let f = self.feedback.map_or(0, |f| f.stamp.tick);
        f.max(self.plan.map_or(0, |p| p.stamp.tick))
    }

    /// The top view of the newest plan (with the newest feedback's attitude).
    pub fn view(&self) -> Option<TopView> {
        let plan = self.plan.as_ref()?;
        let fb = self.feedback.unwrap_or_else(|| zeroed_feedback(plan));
        let mut view = TopView::new(&self.vehicle, plan, &fb);
        view.warnings = self.warnings().texts();
        view.warnings.extend(crate::top_view::limited(plan));
        Some(view)
    }

    /// Draws the console into the frame; one call per frame (the warnings' clock).
    pub fn draw(&mut self, frame: &mut Frame) {
        self.draw_frame(frame);
        self.frame += 1;
    }

    fn draw_frame(&self, frame: &mut Frame) {
        let [main, help] =
            Layout::vertical([Constraint::Min(10), Constraint::Length(2)]).areas(frame.area());
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(58), Constraint::Percentage(42)])
                .areas(main);
        let [pitch, roll, text] = Layout::vertical([
            Constraint::Length(8),
            Constraint::Length(8),
            Constraint::Min(6),
        ])
        .areas(right);
        let view = self.view();
        match &view {
            Some(v) => {
                draw_top(frame, left, v);
                draw_side(frame, pitch, v, "pitch", v.attitude_rad.0, 0);
                draw_side(frame, roll, v, "roll", v.attitude_rad.1, 1);
            }
            None => frame.render_widget(
                Paragraph::new("waiting for the first plan ...")
                    .block(Block::bordered().title(" top view ")),
                left,
            ),
        }
        frame.render_widget(
            Paragraph::new(self.lines(view.as_ref()))
                .block(Block::bordered().title(" vehicle "))
                .wrap(Wrap { trim: true }),
            text,
        );
        frame.render_widget(
            Paragraph::new(HELP)
                .style(Style::new().fg(Color::Gray))
                .wrap(Wrap { trim: true }),
            help,
        );
    }

    /// The numbers and messages of the right panel.
    fn lines(&self, view: Option<&TopView>) -> Vec<Line<'static>> {
        let bold = Style::new().add_modifier(Modifier::BOLD);
        let alarm = Style::new().fg(Color::Red).add_modifier(Modifier::BOLD);
        let mut out = Vec::new();
        if let Some(v) = view {
            out.push(Line::from(vec![
                Span::raw(format!("tick {:<7} ", v.tick)),
                Span::styled(format!("MODE {} {}", v.mode, mode_name(v.mode)), bold),
            ]));
        }
        if let Some(c) = &self.command {
            let show = |b: u8| {
                if b == 0 {
                    "-".to_owned()
                } else if b < 10 {
                    b.to_string()
                } else {
                    char::from(b).to_string()
                }
            };
            out.push(Line::from(format!(
                "operator {}  sub-mode {}  leg {}  deadman {}",
                char::from(c.mode),
                show(c.sub_mode),
                show(c.leg),
                if c.deadman != 0 { "held" } else { "-" },
            )));
        }
        if let Some(v) = view {
            out.push(Line::from(format!(
                "u {:+.3} m/s  v {:+.3} m/s  r {:+.3} rad/s  {}",
                v.velocity[0],
                v.velocity[1],
                v.velocity[2],
                v.step_line()
            )));
            out.push(Line::from(match v.margins_m {
                Some((esm, sm)) => {
                    format!("ESM {:.1} mm   static margin {:.1} mm", esm * 1e3, sm * 1e3)
                }
                None => "ESM -   static margin -".to_owned(),
            }));
            let critical: Vec<String> = (0..6)
                .filter(|&i| v.feet[i].critical)
                .map(|i| (i + 1).to_string())
                .collect();
            out.push(Line::from(format!(
                "critical feet {}",
                if critical.is_empty() {
                    "-".to_owned()
                } else {
                    critical.join(" ")
                }
            )));
            for w in &v.warnings {
                out.push(Line::styled(w.clone(), alarm));
            }
        }
        if self.stale {
            out.push(Line::styled("NO FEEDBACK FROM THE VEHICLE", alarm));
        }
        if let Some(f) = &self.feedback {
            let watchdog = self.link.map_or(0, |s| s.deadline_misses);
            let style = if f.link_dropped_frames + f.link_skipped_bytes + watchdog > 0 {
                Style::new().fg(Color::Yellow)
            } else {
                Style::new()
            };
            out.push(Line::styled(
                format!(
                    "link: {} frames dropped, {} bytes skipped, {} watchdog stops",
                    f.link_dropped_frames, f.link_skipped_bytes, watchdog
                ),
                style,
            ));
        }
        for e in &self.events {
            out.push(Line::styled(e.clone(), Style::new().fg(Color::Yellow)));
        }
        if let Some(k) = self.last_key {
            out.push(Line::from(format!("last key {}", printable(k))));
        }
        out
    }
}

/// A key as the help line names it.
fn printable(k: char) -> String {
    match k {
        ' ' => "space".to_owned(),
        c => c.to_string(),
    }
}

/// A feedback with only the stamp of the plan (attitude level), for a plan seen first.
pub(crate) fn zeroed_feedback(plan: &Plan) -> Feedback {
    let zero_j = hexapod_ipc_types::Joint3 {
        q0: 0.0,
        q1: 0.0,
        q2: 0.0,
    };
    let zero_v = hexapod_ipc_types::Vec3 {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    Feedback {
        stamp: plan.stamp,
        joint_position: [zero_j; 6],
        joint_rate: [zero_j; 6],
        foot_force_body_n: [zero_v; 6],
        pitch_rad: 0.0,
        roll_rad: 0.0,
        status_flags: 0,
        words: [0; 72],
        link_dropped_frames: 0,
        link_skipped_bytes: 0,
    }
}

/// The top view: body X up the screen, body Y to the left (canvas x = -Y, y = X), square on a
/// terminal whose cells are about twice as tall as wide.
fn draw_top(frame: &mut Frame, area: Rect, v: &TopView) {
    let extent = v.extent_m();
    let inner_w = f64::from(area.width.saturating_sub(2).max(1));
    let inner_h = f64::from(area.height.saturating_sub(2).max(1));
    let aspect = inner_w / (2.0 * inner_h);
    let (xr, yr) = if aspect >= 1.0 {
        (extent * aspect, extent)
    } else {
        (extent, extent / aspect)
    };
    let at = |p: &[f64; 3]| (-p[1], p[0]);
    let canvas = Canvas::default()
        .block(Block::bordered().title(" top view: X support  o transfer  [] critical "))
        .marker(Marker::Braille)
        .x_bounds([-xr, xr])
        .y_bounds([-yr, yr])
        .paint(|ctx| {
            for (c, r) in &v.reach {
                ctx.draw(&Circle {
                    x: -c[1],
                    y: c[0],
                    radius: *r,
                    color: Color::DarkGray,
                });
            }
            polygon(ctx, v, &v.support_polygon, Color::Cyan);
            polygon(ctx, v, &v.predicted_polygon, Color::LightRed);
            for e in &v.edges {
                let (a, b) = v.level_segment(e);
                ctx.draw(&Segment::new(
                    -a[1],
                    a[0],
                    -b[1],
                    b[0],
                    if e.energy_level_m >= 0.0 {
                        Color::Green
                    } else {
                        Color::Red
                    },
                ));
            }
            // The CG square at the body origin.
            let s = extent * 0.03;
            ctx.draw(&Rectangle {
                x: -s,
                y: -s,
                width: 2.0 * s,
                height: 2.0 * s,
                color: Color::White,
            });
            let b = extent * 0.07;
            for (i, f) in v.feet.iter().enumerate() {
                let (x, y) = at(&f.pos_body_m);
                if f.critical {
                    ctx.draw(&Rectangle {
                        x: x - b,
                        y: y - b,
                        width: 2.0 * b,
                        height: 2.0 * b,
                        color: Color::Yellow,
                    });
                }
                let mark = if f.support { "X" } else { "o" };
                ctx.print(
                    x,
                    y,
                    Span::styled(mark, Style::new().add_modifier(Modifier::BOLD)),
                );
                ctx.print(
                    x + 1.6 * b,
                    y + 1.6 * b,
                    Span::styled((i + 1).to_string(), Style::new().fg(Color::Gray)),
                );
            }
            if let Some([a, bb]) = v.osp_ab_m {
                ctx.print(
                    -bb,
                    a,
                    Span::styled("+OSP", Style::new().fg(Color::Magenta)),
                );
            }
        });
    frame.render_widget(canvas, area);
}

fn polygon(ctx: &mut Context, v: &TopView, legs: &[usize], color: Color) {
    if legs.len() < 3 {
        return;
    }
    for k in 0..legs.len() {
        let (a, b) = (
            v.feet[legs[k]].pos_body_m,
            v.feet[legs[(k + 1) % legs.len()]].pos_body_m,
        );
        ctx.draw(&Segment::new(-a[1], a[0], -b[1], b[0], color));
    }
}

/// A side view (pitch: body X to the right; roll: body Y to the left), the body a bar tilted
/// by the measured angle, the feet at their heights (support filled, transfer hollow).
fn draw_side(frame: &mut Frame, area: Rect, v: &TopView, label: &str, angle: f64, axis: usize) {
    let extent = v.extent_m();
    let depth = v
        .feet
        .iter()
        .map(|f| f.pos_body_m[2].abs())
        .fold(0.1f64, f64::max)
        * 1.2;
    let (c, s) = (angle.cos(), angle.sin());
    let canvas = Canvas::default()
        .block(Block::bordered().title(format!(" {label} {:+.1} deg ", angle.to_degrees())))
        .marker(Marker::Braille)
        .x_bounds([-extent, extent])
        .y_bounds([-depth, depth * 0.3])
        .paint(move |ctx| {
            let half = extent * 0.6;
            ctx.draw(&Segment::new(
                -half * c,
                half * s,
                half * c,
                -half * s,
                Color::Cyan,
            ));
            for f in &v.feet {
                let u = if axis == 0 {
                    f.pos_body_m[0]
                } else {
                    -f.pos_body_m[1]
                };
                let z = f.pos_body_m[2];
                let (x, y) = (u * c + z * s, -u * s + z * c);
                ctx.print(x, y, if f.support { "*" } else { "o" });
            }
        });
    frame.render_widget(canvas, area);
}

#[cfg(test)]
pub(crate) mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use hexapod_ipc_types::{FootPlan, Stamp, Vec3};
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    pub fn vehicle() -> Vehicle {
        Vehicle::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/vehicles/osu-hexapod.toml"
        ))
        .unwrap()
    }

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3 { x, y, z }
    }

    /// Dual Tripod on tripod 1-4-5, the other tripod in transfer, walking forward.
    pub fn plan(warnings: u32) -> Plan {
        let xy = [
            (0.45, 0.35),
            (0.45, -0.35),
            (0.0, 0.45),
            (0.0, -0.45),
            (-0.45, 0.35),
            (-0.45, -0.35),
        ];
        let support = [true, false, false, true, true, false];
        Plan {
            stamp: Stamp {
                tick: 1234,
                seq: 1234,
                t_pub_ns: 0,
                source: Source::Planner as u32,
                flags: 0,
            },
            command_seq: 1,
            feedback_seq: 1,
            mode: b'D',
            normalized: 1,
            special_section: 0,
            has_stability: 1,
            warnings,
            feet: core::array::from_fn(|i| FootPlan {
                desired_pos_body_m: v(xy[i].0, xy[i].1, if support[i] { -0.6 } else { -0.5 }),
                desired_rate_body_m_s: v(0.0, 0.0, 0.0),
                phase: u8::from(!support[i]),
                transfer: if support[i] { 0 } else { 2 },
                contact: u8::from(support[i]),
            }),
            body_linear_m_s: v(0.05, 0.0, 0.0),
            body_angular_rad_s: v(0.0, 0.0, 0.0),
            command_velocity: v(0.05, 0.0, 0.0),
            static_margin_m: 0.123,
            esm_m: 0.0456,
            special_count: 0,
            interchange_count: 7,
            odometry: v(1.0, 0.0, 0.0),
            has_osp: 1,
            osp_ab_m: [0.02, 0.0, 0.0, 0.0],
            boundary_count: 3,
            boundary_legs: [0, 4, 3, 0, 0, 0],
            energy_level_m: [0.05, 0.06, -0.01, 0.0, 0.0, 0.0],
            critical_feet: 0b11001,
            selected_leg: 0,
            governor_cut: 0.0,
            step_height_m: 0.0508,
            lost_foot_count: 0,
        }
    }

    fn screen(console: &mut Console, w: u16, h: u16) -> String {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| console.draw(f)).unwrap();
        let buf = t.backend().buffer();
        (0..h)
            .map(|y| (0..w).map(|x| buf[(x, y)].symbol()).collect::<String>())
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn before_the_first_plan_the_console_says_it_waits() {
        let mut c = Console::new(vehicle());
        let s = screen(&mut c, 120, 40);
        assert!(s.contains("waiting for the first plan"), "{s}");
        assert!(s.contains("q quit"));
    }

    #[test]
    fn the_console_shows_every_item_of_figure_5_3() {
        let mut c = Console::new(vehicle());
        c.plan(plan(Warnings::BODY_LIMIT | Warnings::no_ground(1)));
        let s = screen(&mut c, 140, 44);
        // The top view's box, below its title.
        let top: String = s
            .lines()
            .skip(1)
            .map(|l| l.chars().take(80).collect::<String>())
            .collect();
        assert_eq!(top.matches('X').count(), 3, "three support feet:\n{s}");
        assert!(
            top.matches('o').count() >= 3,
            "three feet in transfer:\n{s}"
        );
        assert!(!top.contains("OSP"), "no OSP marker outside mode O:\n{s}");
        let mut stabilizing = plan(0);
        stabilizing.mode = b'O';
        let mut o = Console::new(vehicle());
        o.plan(stabilizing);
        let so = screen(&mut o, 140, 44);
        assert!(so.contains("OSP"), "the OSP marker in mode O:\n{so}");
        let braille = top
            .chars()
            .filter(|c| ('\u{2801}'..='\u{28ff}').contains(c))
            .count();
        assert!(
            braille > 300,
            "polygons, circles, boxes and segments are drawn:\n{s}"
        );
        for text in [
            "MODE D Dual Tripod",
            "u +0.050 m/s",
            "ESM 45.6 mm",
            "static margin 123.0 mm",
            "critical feet 1 4 5",
            "BODY LIMIT",
            "NO GROUND 2",
            "pitch +0.0 deg",
            "roll +0.0 deg",
        ] {
            assert!(s.contains(text), "{text:?} missing:\n{s}");
        }
    }

    #[test]
    fn critical_boxes_and_polygons_change_the_picture() {
        let mut a = Console::new(vehicle());
        a.plan(plan(0));
        let mut no_critical = plan(0);
        no_critical.critical_feet = 0;
        let mut b = Console::new(vehicle());
        b.plan(no_critical);
        assert_ne!(screen(&mut a, 140, 44), screen(&mut b, 140, 44));
        let mut no_boundary = plan(0);
        no_boundary.boundary_count = 0;
        let mut c = Console::new(vehicle());
        c.plan(no_boundary);
        let mut d = Console::new(vehicle());
        d.plan(plan(0));
        assert_ne!(screen(&mut c, 140, 44), screen(&mut d, 140, 44));
    }

    #[test]
    fn a_one_tick_warning_is_held_on_screen_for_two_seconds_of_frames() {
        let mut c = Console::new(vehicle());
        c.plan(plan(Warnings::NOT_NORMALIZED));
        c.plan(plan(0));
        for frame in 0..WARNING_HOLD_FRAMES {
            let s = screen(&mut c, 140, 44);
            assert!(s.contains("BODY MUST FIRST BE NORMALIZED"), "frame {frame}");
        }
        let s = screen(&mut c, 140, 44);
        assert!(!s.contains("BODY MUST FIRST BE NORMALIZED"), "{s}");
    }

    #[test]
    fn link_and_service_faults_are_shown() {
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        let mut text = [0u8; 64];
        text[..25].copy_from_slice(b"hexapod-planner restarted");
        c.event(Event {
            stamp: plan(0).stamp,
            kind: hexapod_ipc_types::EventKind::ServiceRestarted as u32,
            service: Source::Planner as u32,
            value: 1,
            text,
        });
        c.set_stale(true);
        let s = screen(&mut c, 140, 44);
        assert!(s.contains("tick 1234: hexapod-planner restarte"), "{s}");
        assert!(s.contains("NO FEEDBACK FROM THE VEHICLE"), "{s}");
    }

    #[test]
    fn a_tiny_terminal_does_not_break_the_console() {
        let mut c = Console::new(vehicle());
        c.plan(plan(Warnings::BODY_LIMIT));
        for (w, h) in [(1, 1), (10, 5), (40, 12), (300, 100)] {
            let _ = screen(&mut c, w, h);
        }
    }
}
