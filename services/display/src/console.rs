//! The operator console (seed section 5.3.2, Figure 5.3; AX 11): what the display process shows
//! in the terminal, drawn with ratatui from the newest samples of the graph's topics. The state
//! is plain values ([`Console`] is fed samples and drawn into any ratatui backend), so the
//! drawing is tested without a terminal; `main.rs` owns the terminal and the ports.
//!
//! Layout (the README's "The console"): the top view on the left (reach circles, present and predicted
//! support polygons, energy-level segments, feet X / o in fixed colours with critical feet boxed
//! and the controlled foot highlighted, the CG square, the OSP marker); on the right the pitch
//! and roll views and the vehicle panel: the mode, the warnings (naming the foot and why), the
//! stability numbers, the input line (what the operator holds, who drives, what the stick
//! drives in this mode), the plan's command, the link and the events, then the mode's help.
//! Below [`COMPACT_BELOW`] the pitch and roll views become one line of numbers and the panel's
//! numbers come first; the key help line is shortened per mode so it never wraps.

use std::collections::VecDeque;

use hexapod_ipc_types::{Command, Driver, Event, Feedback, Plan, Source, Status, key_codes};
use hexapod_vehicle::Vehicle;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as Segment, Rectangle};
use ratatui::widgets::{Block, Paragraph, Wrap};

use crate::mode_help;
use crate::top_view::{TopView, faults, mode_name, states};

/// Events kept for the display (the launcher's faults and restarts, the link's counters).
const EVENTS_SHOWN: usize = 4;

/// Frames a warning stays on screen after the last plan that carried it (2 s at 20 Hz): some
/// last a single tick (Tripod Initialize before Normalize Body falls back to Halt at once), and
/// the operator must be able to read them. A held warning shows its age.
pub const WARNING_HOLD_FRAMES: u64 = 40;

/// The console's frame rate the ages of held warnings are told in (the display's `--fps`).
pub const FRAMES_PER_S: f64 = 20.0;

/// Under this many columns, or [`COMPACT_ROWS`] rows, the console is compact: the pitch and roll
/// views collapse into a line of numbers and the numbers panel takes the wider half.
pub const COMPACT_BELOW: u16 = 100;
/// See [`COMPACT_BELOW`].
pub const COMPACT_ROWS: u16 = 30;
/// Under this many columns the top view is left out: the numbers and help take the screen.
const NO_TOP_VIEW_BELOW: u16 = 60;

/// The fixed colours of the top view's markers, whatever is drawn under them.
const SUPPORT_MARK: Color = Color::White;
/// See [`SUPPORT_MARK`].
const TRANSFER_MARK: Color = Color::LightBlue;
/// The controlled foot's marker (Individual Foot Control's leg, Manual Tripod's T tripod).
const CONTROLLED_MARK: Color = Color::LightYellow;

/// A warning on screen: its text and the frame of the last plan that carried it.
#[derive(Clone, Debug, PartialEq)]
struct Held {
    text: String,
    frame: u64,
}

/// The link's counters as last seen, to tell the operator when one moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct LinkCounters {
    dropped_frames: u64,
    skipped_bytes: u64,
    watchdog_stops: u64,
}

/// The operator's last key, and the console's answer when it did nothing.
#[derive(Clone, Debug, PartialEq, Eq)]
struct LastKey {
    key: char,
    /// Why the key did nothing (a character without a meaning, J refused, the step height at
    /// its limit).
    answer: Option<String>,
}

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
    /// The last key the operator typed.
    last_key: Option<LastKey>,
    /// Frames drawn so far.
    frame: u64,
    /// The warnings of the last [`WARNING_HOLD_FRAMES`], oldest first.
    held: Vec<Held>,
    /// The link's counters when last seen.
    counters: Option<LinkCounters>,
    /// The run's clock: its tick period, s, and the script's end when the run waits for its
    /// driver (the countdown); none: ticks only.
    clock: Option<RunClock>,
    /// A servo bus's torque, as its link's events say (none: not a servo bus, or not said).
    torque_on: Option<bool>,
    /// A servo bus's faults so far, by servo ID (its link's ServoFault events).
    servo_faults: std::collections::BTreeMap<i64, u32>,
    /// The link to the other computer, as this side's bridge sees it (a station, or a robot
    /// that listens for one).
    remote_link: Option<hexapod_ipc_types::Link>,
}

/// What the console knows of the run's time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunClock {
    /// The tick period, s.
    pub dt_s: f64,
    /// The script's end tick, when the run goes on past it once the operator takes over.
    pub script_end_tick: Option<u64>,
}

impl Console {
    /// The console of a run with this clock: its head shows the run's time in seconds, and,
    /// while the script drives a run that waits for its driver, how long until the script ends.
    pub fn with_clock(mut self, clock: RunClock) -> Console {
        self.clock = Some(clock);
        self
    }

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
            held: Vec::new(),
            counters: None,
            clock: None,
            torque_on: None,
            servo_faults: std::collections::BTreeMap::new(),
            remote_link: None,
        }
    }

    /// A new plan. Feed every plan, not only the newest: its warnings are held on screen.
    pub fn plan(&mut self, p: Plan) {
        for text in faults(&p, &self.vehicle.config().thresholds) {
            self.held.retain(|h| h.text != text);
            self.held.push(Held {
                text,
                frame: self.frame,
            });
        }
        self.plan = Some(p);
    }

    /// The warnings on screen, oldest first: each a plan carried in the last
    /// [`WARNING_HOLD_FRAMES`] frames, with its age in seconds (0 while plans still carry it).
    pub fn warnings(&self) -> Vec<(String, f64)> {
        self.held
            .iter()
            .filter(|h| self.frame - h.frame < WARNING_HOLD_FRAMES)
            .map(|h| (h.text.clone(), (self.frame - h.frame) as f64 / FRAMES_PER_S))
            .collect()
    }

    /// New feedback; a change of the link's counters becomes an event with what it means.
    pub fn feedback(&mut self, f: Feedback) {
        self.feedback = Some(f);
        self.link_counters(LinkCounters {
            dropped_frames: f.link_dropped_frames,
            skipped_bytes: f.link_skipped_bytes,
            ..self.counters.unwrap_or_default()
        });
    }

    /// A new operator command; a change of the joystick assignment becomes an event.
    pub fn command(&mut self, c: Command) {
        if let Some(before) = self.command
            && before.assignment != c.assignment
            && before.assignment != 0
        {
            self.push_event(format!(
                "tick {}: joystick assignment {} (J)",
                c.stamp.tick,
                assignment_name(c.assignment)
            ));
        }
        self.command = Some(c);
    }

    /// A service's status (the link's is shown).
    pub fn status(&mut self, s: Status) {
        if s.service == Source::Link as u32 {
            self.link = Some(s);
            self.link_counters(LinkCounters {
                watchdog_stops: s.deadline_misses,
                ..self.counters.unwrap_or_default()
            });
        }
    }

    fn link_counters(&mut self, now: LinkCounters) {
        let before = self.counters.replace(now).unwrap_or_default();
        let tick = self.tick();
        let mut say = |n: u64, what: &str| {
            if n > 0 {
                self.events
                    .push_back(format!("tick {tick}: link: {what}, {n} more"));
            }
        };
        say(
            now.dropped_frames.saturating_sub(before.dropped_frames),
            "feedback frames dropped (bad CRC or type)",
        );
        say(
            now.skipped_bytes.saturating_sub(before.skipped_bytes),
            "bytes skipped to find the next frame",
        );
        say(
            now.watchdog_stops.saturating_sub(before.watchdog_stops),
            "watchdog stopped the drives (no joints in time)",
        );
        while self.events.len() > EVENTS_SHOWN {
            self.events.pop_front();
        }
    }

    /// An event: the launcher's (service exits, restarts, a late control path) and the link's
    /// (a servo that fails or recovers). The machine-stall
    /// probe's are for `hexapod profile`, not the operator (a VM has them by the hundred).
    pub fn event(&mut self, e: Event) {
        use hexapod_ipc_types::EventKind as K;
        if [K::MachineStall as u32, K::StallProbe as u32].contains(&e.kind) {
            return;
        }
        if e.kind == K::Torque as u32 {
            self.torque_on = Some(e.value != 0);
        }
        if e.kind == K::ServoFault as u32 {
            *self.servo_faults.entry(e.value).or_default() += 1;
        }
        self.push_event(format!("tick {}: {}", e.stamp.tick, e.text()));
    }

    fn push_event(&mut self, line: String) {
        if self.events.len() == EVENTS_SHOWN {
            self.events.pop_front();
        }
        self.events.push_back(line);
    }

    /// The link to the other computer, from this side's bridge.
    pub fn remote_link(&mut self, l: hexapod_ipc_types::Link) {
        self.remote_link = Some(l);
    }

    /// The link line: who is at the other end, the round trip and the age of its newest
    /// sample, or LINK LOST.
    fn remote_link_line(&self, alarm: Style) -> Option<Line<'static>> {
        let l = self.remote_link?;
        let n = l.peer.iter().position(|&b| b == 0).unwrap_or(l.peer.len());
        let peer = String::from_utf8_lossy(&l.peer[..n]).into_owned();
        let other = if l.side == 1 { "station" } else { "robot" };
        Some(if l.connected == 1 {
            Line::from(format!(
                "LINK {other} {peer} connected  rtt {:.1} ms  newest {:.0} ms ago  dropped {}",
                l.round_trip_ns as f64 / 1e6,
                l.newest_age_ns as f64 / 1e6,
                l.dropped_malformed + l.dropped_late,
            ))
        } else if l.received == 0 {
            Line::styled(format!("LINK: waiting for the {other}"), alarm)
        } else {
            Line::styled(
                format!(
                    "LINK LOST: nothing from the {other} for {:.0} ms",
                    l.newest_age_ns as f64 / 1e6
                ),
                alarm,
            )
        })
    }

    /// Whether the feedback has stopped coming.
    pub fn set_stale(&mut self, stale: bool) {
        self.stale = stale;
    }

    /// A key the console published.
    pub fn key_sent(&mut self, key: char) {
        let answer = match key {
            // J is refused outside Dual Tripod and under a held stick (the input service's rule).
            key_codes::NEXT_ASSIGNMENT => {
                let mode = self.plan.map_or(b'H', |p| p.mode);
                let stick = self.command.map_or([0.0; 3], |c| c.stick);
                key_codes::assignment_switch_refused(mode, stick).map(str::to_owned)
            }
            '+' | '=' => self.step_height_limit(1),
            '-' => self.step_height_limit(-1),
            // The recorder's key: what it does depends on the run's recording mode.
            key_codes::SNAPSHOT => Some(
                "snapshot asked: a flight recorder ([recording] mode = \"snapshot\") writes its last seconds"
                    .to_owned(),
            ),
            _ => None,
        };
        self.last_key = Some(LastKey { key, answer });
    }

    /// "at its highest/lowest" when one more step of the step height goes nowhere.
    fn step_height_limit(&self, steps: i32) -> Option<String> {
        let now_m = self.command.map(|c| c.step_height_m)?;
        let g = self.vehicle.config();
        let range = g.gait.step_height_range(&g.geometry);
        (range.stepped(now_m, steps) == range.clamp(now_m)).then(|| {
            let end = if steps > 0 { "highest" } else { "lowest" };
            format!("the step height is at its {end}, {:.1} cm", now_m * 100.0)
        })
    }

    /// A character the operator typed that has no meaning (not published).
    pub fn key_ignored(&mut self, key: char) {
        self.last_key = Some(LastKey {
            key,
            answer: Some("no meaning here (the keys are on the line below)".to_owned()),
        });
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
        // The faults held on screen for a while, as the panel shows them.
        view.warnings = self.warnings().into_iter().map(|(t, _)| t).collect();
        // The joystick assignment drawn: the turning centre of the body's motion (turning
        // centre and Vertut), and Vertut's set heading.
        if let Some(c) = &self.command
            && plan.mode == b'D'
            && c.assignment >= 2
        {
            view.turning_centre_m = turning_centre(view.velocity);
            if c.assignment == 3 && c.heading_set_rad.is_finite() {
                view.heading_set_body_rad = Some(c.heading_set_rad - plan.odometry.z);
            }
        }
        Some(view)
    }

    /// The foot (index 0-5) the operator controls: the leg in Individual Foot Control.
    fn controlled(&self, v: &TopView) -> [bool; 6] {
        let transfer_tripod = v.mode == 'M' && self.command.is_some_and(|c| c.sub_mode == b'T');
        core::array::from_fn(|i| {
            v.selected_leg == Some(i) || (transfer_tripod && !v.feet[i].support)
        })
    }

    /// Draws the console into the frame; one call per frame (the warnings' clock).
    pub fn draw(&mut self, frame: &mut Frame) {
        let area = frame.area();
        self.draw_in(frame, area);
    }

    /// [`Console::draw`] into a part of the frame (a recording's player keeps a line of its
    /// own below).
    pub fn draw_in(&mut self, frame: &mut Frame, area: ratatui::layout::Rect) {
        self.draw_frame(frame, area);
        self.frame += 1;
        let frame_now = self.frame;
        self.held
            .retain(|h| frame_now - h.frame < WARNING_HOLD_FRAMES);
    }

    /// How the frame of `area` is laid out: whether the top view and the side views are
    /// drawn, the vehicle panel's lines that fit (the most important first, without wrapping
    /// one), and whether the mode pane has room below them.
    fn layout(&self, area: Rect) -> FrameLayout {
        let compact = area.width < COMPACT_BELOW || area.height < COMPACT_ROWS;
        let view = self.view();
        let top_share = if area.width < NO_TOP_VIEW_BELOW {
            0
        } else if compact {
            40
        } else {
            58
        };
        let main_rows = area.height.saturating_sub(1);
        let right_cols = area.width - area.width * top_share / 100;
        let mut lines = self.lines(view.as_ref(), compact);
        let help_lines = self.mode_help_lines(view.as_ref());
        let width = usize::from(right_cols.saturating_sub(2).max(1));
        let help_rows = usize::from(rows(&help_lines, width));
        // The side views only where they leave the panel every line it has (their words'
        // line aside, which they replace) and the mode pane its room: they come last.
        let need = lines.iter().filter(|l| l.id != ATTITUDE).count() as u16;
        let pane_need = if help_lines.is_empty() {
            0
        } else {
            help_rows as u16 + 3
        };
        let sides = !compact && view.is_some() && main_rows >= 2 * SIDE_ROWS + need + 2 + pane_need;
        if sides {
            lines.retain(|l| l.id != ATTITUDE);
        }
        let panel_rows = if sides {
            main_rows - 2 * SIDE_ROWS
        } else {
            main_rows
        };
        let inner = usize::from(panel_rows.saturating_sub(2));
        let (lines, hidden) = fit(lines, inner);
        let pane = !help_lines.is_empty() && inner >= lines.len() + help_rows + 3;
        FrameLayout {
            view,
            top_share,
            sides,
            lines,
            hidden,
            help_lines,
            pane,
        }
    }

    /// What the console shows at `width` x `height`, by line kind (the head, each warning and
    /// state, input, plan, link, each event, the last key, the mode pane): for the layout's
    /// test, which checks that a larger terminal shows all a smaller one does.
    pub fn shown_at(&self, width: u16, height: u16) -> Vec<String> {
        let l = self.layout(Rect::new(0, 0, width, height));
        let mut out: Vec<String> = l.lines.iter().map(|p| p.id.clone()).collect();
        if l.pane {
            out.push("mode pane".to_owned());
        }
        // The side views are pitch and roll as the words' line is.
        if l.sides {
            out.push(ATTITUDE.to_owned());
        }
        out
    }

    fn draw_frame(&self, frame: &mut Frame, area: Rect) {
        let layout = self.layout(area);
        let [main, help] =
            Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).areas(area);
        let view = layout.view;
        let mode = view.as_ref().map_or('H', |v| v.mode);
        frame.render_widget(
            Paragraph::new(mode_help::help_line(mode, usize::from(area.width)))
                .style(Style::new().fg(Color::Gray)),
            help,
        );
        let [left, right] = Layout::horizontal([
            Constraint::Percentage(layout.top_share),
            Constraint::Percentage(100 - layout.top_share),
        ])
        .areas(main);
        let panel = if layout.sides {
            let [pitch, roll, panel] = Layout::vertical([
                Constraint::Length(SIDE_ROWS),
                Constraint::Length(SIDE_ROWS),
                Constraint::Min(6),
            ])
            .areas(right);
            if let Some(v) = &view {
                draw_side(frame, pitch, v, Side::Pitch);
                draw_side(frame, roll, v, Side::Roll);
            }
            panel
        } else {
            right
        };
        if layout.top_share > 0 {
            match &view {
                Some(v) => draw_top(frame, left, v, &self.controlled(v)),
                None => frame.render_widget(
                    Paragraph::new("waiting for the first plan ...")
                        .wrap(Wrap { trim: true })
                        .block(Block::bordered().title(" top view ")),
                    left,
                ),
            }
        }
        let mut numbers: Vec<Line> = layout.lines.into_iter().map(|p| p.line).collect();
        // What does not fit is said, not left out silently.
        let help_waiting = !layout.pane && !layout.help_lines.is_empty();
        if layout.hidden > 0 {
            numbers.push(Line::styled(
                format!(
                    "... {} more{}: a larger terminal shows them",
                    layout.hidden,
                    if help_waiting {
                        " and the mode pane"
                    } else {
                        ""
                    }
                ),
                Style::new().fg(Color::DarkGray),
            ));
        } else if help_waiting && numbers.len() + 2 < usize::from(panel.height) {
            numbers.push(Line::styled(
                "the mode pane: a taller terminal shows it",
                Style::new().fg(Color::DarkGray),
            ));
        }
        // No line wraps: one too long for the panel is cut at its edge.
        if !layout.pane {
            frame.render_widget(
                Paragraph::new(numbers).block(Block::bordered().title(" vehicle ")),
                panel,
            );
        } else {
            let help_lines = layout.help_lines;
            let width = usize::from(panel.width.saturating_sub(2).max(1));
            let numbers_rows = numbers.len() as u16;
            let help_rows = rows(&help_lines, width);
            let [upper, lower] = Layout::vertical([
                Constraint::Min(numbers_rows + 2),
                Constraint::Length(help_rows + 2),
            ])
            .areas(panel);
            frame.render_widget(
                Paragraph::new(numbers).block(Block::bordered().title(" vehicle ")),
                upper,
            );
            frame.render_widget(
                Paragraph::new(help_lines)
                    .style(Style::new().fg(Color::Gray))
                    .block(Block::bordered().title(format!(" mode {mode} ")))
                    .wrap(Wrap { trim: true }),
                lower,
            );
        }
    }

    /// The mode-help pane's lines for the mode in force.
    fn mode_help_lines(&self, view: Option<&TopView>) -> Vec<Line<'static>> {
        let Some(v) = view else {
            return Vec::new();
        };
        let (sub, leg) = self.command.map_or((0, 0), |c| (c.sub_mode, c.leg));
        let normalized = self.plan.is_some_and(|p| p.normalized != 0);
        mode_help::pane(v.mode, sub, leg, normalized)
            .into_iter()
            .map(Line::from)
            .collect()
    }

    /// The numbers and messages of the vehicle panel, in the order they are shown, each with
    /// its kind and priority ([`PanelLine`]): what a panel too small for all shows first.
    fn lines(&self, view: Option<&TopView>, compact: bool) -> Vec<PanelLine> {
        let bold = Style::new().add_modifier(Modifier::BOLD);
        let alarm = Style::new().fg(Color::Red).add_modifier(Modifier::BOLD);
        let state = Style::new().fg(Color::Cyan);
        let mut out = Vec::new();
        if let Some(v) = view {
            let mut head = vec![
                Span::raw(match self.clock {
                    Some(c) => format!("t {:<8} ", format!("{:.1} s", v.tick as f64 * c.dt_s)),
                    None => format!("tick {:<7} ", v.tick),
                }),
                Span::styled(format!("MODE {} {}", v.mode, mode_name(v.mode)), bold),
            ];
            // Sub-mode and leg only where they mean something.
            match (v.mode, self.command) {
                ('M', Some(c)) if c.sub_mode != 0 => {
                    head.push(Span::raw(format!("  sub-mode {}", char::from(c.sub_mode))));
                }
                ('F', _) => head.push(Span::raw(match v.selected_leg {
                    Some(l) => format!("  leg {}", l + 1),
                    None => "  leg -".to_owned(),
                })),
                _ => {}
            }
            out.push(PanelLine::new("head", Priority::Mode, Line::from(head)));
            for (text, age_s) in self.warnings() {
                if age_s > 0.0 {
                    out.push(PanelLine::new(
                        format!("warning {text}"),
                        Priority::Warning,
                        Line::styled(format!("{text}  ({age_s:.1} s ago)"), alarm),
                    ));
                } else {
                    out.push(PanelLine::new(
                        format!("warning {text}"),
                        Priority::Warning,
                        Line::styled(text, alarm),
                    ));
                }
            }
            if let Some(p) = &self.plan {
                for s in states(p) {
                    out.push(PanelLine::new(
                        format!("state {s}"),
                        Priority::State,
                        Line::styled(s, state),
                    ));
                }
            }
            out.push(PanelLine::new(
                "esm",
                Priority::Plan,
                Line::from(match v.margins_m {
                    Some((esm, sm)) => {
                        format!("ESM {:.1} mm   static margin {:.1} mm", esm * 1e3, sm * 1e3)
                    }
                    None => "ESM -   static margin -".to_owned(),
                }),
            ));
            let critical: Vec<String> = (0..6)
                .filter(|&i| v.feet[i].critical)
                .map(|i| (i + 1).to_string())
                .collect();
            out.push(PanelLine::new(
                "critical",
                Priority::Plan,
                Line::from(format!(
                    "critical feet {}",
                    if critical.is_empty() {
                        "-".to_owned()
                    } else {
                        critical.join(" ")
                    }
                )),
            ));
        }
        if self.stale {
            out.push(PanelLine::new(
                "stale",
                Priority::Warning,
                Line::styled("NO FEEDBACK FROM THE VEHICLE", alarm),
            ));
        } else if self.feedback.is_some_and(|f| {
            hexapod_ipc_types::StampFlags(f.stamp.flags)
                .contains(hexapod_ipc_types::StampFlags::STALE)
        }) {
            // The link repeats its last reading: the bus is silent, and the body holds.
            out.push(PanelLine::new(
                "stale",
                Priority::Warning,
                Line::styled("FEEDBACK STALE: the servo bus is silent, holding", alarm),
            ));
        }
        if self.command.is_some_and(|c| {
            hexapod_ipc_types::StampFlags(c.stamp.flags)
                .contains(hexapod_ipc_types::StampFlags::LINK_LOST)
        }) {
            out.push(PanelLine::new(
                "link lost",
                Priority::Warning,
                Line::styled(
                    "LINK LOST: halted until the station re-arms (a mode key, or the deadman again)",
                    alarm,
                ),
            ));
        }
        if let Some(line) = self.remote_link_line(alarm) {
            out.push(PanelLine::new("remote link", Priority::Warning, line));
        }
        if let Some(c) = &self.command {
            out.extend(
                self.input_lines(c, view.map(|v| v.mode))
                    .into_iter()
                    .enumerate()
                    .map(|(i, l)| PanelLine::new(format!("input {i}"), Priority::Input, l)),
            );
        }
        if let Some(v) = view {
            let plan_line = format!(
                "plan u {:+.3} v {:+.3} m/s  r {:+.3} rad/s",
                v.velocity[0], v.velocity[1], v.velocity[2],
            );
            if compact {
                out.push(PanelLine::new(
                    "plan",
                    Priority::Plan,
                    Line::from(plan_line),
                ));
            } else {
                out.push(PanelLine::new(
                    "plan",
                    Priority::Plan,
                    Line::from(format!("{plan_line}  {}", v.step_line())),
                ));
            }
            // Pitch and roll in words, where the side views are not drawn (the layout drops
            // it where they are).
            out.push(PanelLine::new(
                ATTITUDE,
                Priority::Plan,
                Line::from(format!(
                    "pitch {} roll {}  {}",
                    bearing(v.attitude_rad.0, "nose down", "nose up"),
                    bearing(v.attitude_rad.1, "right down", "left down"),
                    v.step_line()
                )),
            ));
            // What the body itself does: the modes that move it, and accommodation under the
            // tripods (the plan line's u v r are the stick's there).
            let body = v.body_line();
            if matches!(v.mode, 'F' | 'L' | 'A' | 'O' | 'N') || body != "body still" {
                out.push(PanelLine::new("body", Priority::Plan, Line::from(body)));
            }
        }
        // A servo bus: its own counters, not the OSU data link's.
        if let Some(bus) = self.link.filter(|s| {
            s.bus_round_trip_ns + s.bus_timeouts + s.bus_bad_checksums + s.bus_servo_errors > 0
        }) {
            let troubled = bus.bus_timeouts + bus.bus_bad_checksums + bus.bus_servo_errors > 0;
            let torque = match self.torque_on {
                Some(true) => "torque on, ",
                Some(false) => "TORQUE OFF, ",
                None => "",
            };
            out.push(PanelLine::new(
                "link",
                Priority::Link,
                Line::styled(
                    format!(
                        "bus {:.2} ms, {torque}{} timeouts, {} bad, {} servo errors",
                        bus.bus_round_trip_ns as f64 / 1e6,
                        bus.bus_timeouts,
                        bus.bus_bad_checksums,
                        bus.bus_servo_errors
                    ),
                    if troubled || self.torque_on == Some(false) {
                        Style::new().fg(Color::Yellow)
                    } else {
                        Style::new()
                    },
                ),
            ));
            if !self.servo_faults.is_empty() {
                let by: Vec<String> = self
                    .servo_faults
                    .iter()
                    .map(|(id, n)| format!("{id} x{n}"))
                    .collect();
                out.push(PanelLine::new(
                    "servo faults",
                    Priority::Link,
                    Line::styled(
                        format!("faults by servo: {}", by.join(", ")),
                        Style::new().fg(Color::Yellow),
                    ),
                ));
            }
        } else if let Some(f) = &self.feedback {
            let watchdog = self.link.map_or(0, |s| s.deadline_misses);
            let style = if f.link_dropped_frames + f.link_skipped_bytes + watchdog > 0 {
                Style::new().fg(Color::Yellow)
            } else {
                Style::new()
            };
            out.push(PanelLine::new(
                "link",
                Priority::Link,
                Line::styled(
                    if compact {
                        format!(
                            "link {} dropped, {} skipped, {} watchdog",
                            f.link_dropped_frames, f.link_skipped_bytes, watchdog
                        )
                    } else {
                        format!(
                            "link: {} frames dropped, {} bytes skipped, {} watchdog stops",
                            f.link_dropped_frames, f.link_skipped_bytes, watchdog
                        )
                    },
                    style,
                ),
            ));
        }
        let n = self.events.len();
        for (i, e) in self.events.iter().enumerate() {
            // The newest event first when not all fit.
            out.push(
                PanelLine::new(
                    format!("event {e}"),
                    Priority::Event,
                    Line::styled(e.clone(), Style::new().fg(Color::Yellow)),
                )
                .rank(n - i),
            );
        }
        if let Some(k) = &self.last_key {
            out.push(PanelLine::new(
                "last key",
                Priority::LastKey,
                match &k.answer {
                    Some(why) => Line::styled(
                        format!("last key {}: {why}", printable(k.key)),
                        Style::new().fg(Color::Yellow),
                    ),
                    None => Line::from(format!("last key {}", printable(k.key))),
                },
            ));
        }
        out
    }

    /// The input line: what the operator holds, who drives, under which assignment, and what
    /// the stick drives in the present mode.
    fn input_lines(&self, c: &Command, mode: Option<char>) -> Vec<Line<'static>> {
        let driver = Driver::from_code(c.driver);
        let who = match driver {
            Driver::Gamepad if c.deadman != 0 => "gamepad, deadman held".to_owned(),
            Driver::Gamepad => "gamepad, deadman released: stick ignored".to_owned(),
            d => d.name().to_owned(),
        };
        // A run that waits for its driver: the script's end counted down while it drives (a
        // line of its own, short enough for the smallest panel); taken over, the run goes on
        // until q, and the line goes.
        let countdown = match self.clock {
            Some(RunClock {
                dt_s,
                script_end_tick: Some(end),
            }) if matches!(driver, Driver::Script | Driver::Unknown) => {
                let left_s = end.saturating_sub(c.stamp.tick) as f64 * dt_s;
                Some(Line::styled(
                    format!("script ends in {left_s:.0} s (a key takes over)"),
                    Style::new().fg(Color::Cyan),
                ))
            }
            _ => None,
        };
        let [lat, fwd, twist] = c.stick;
        let mode = mode.unwrap_or(char::from(c.mode));
        vec![
            Line::from(vec![
                Span::styled(
                    format!("input {who}"),
                    Style::new().add_modifier(Modifier::BOLD),
                ),
                Span::raw(format!("  lat {lat:+.2} fwd {fwd:+.2} twist {twist:+.2}")),
            ]),
            Line::from(format!(
                "J {}  stick drives {}",
                assignment_name(c.assignment),
                mode_help::stick_drives(mode, c.sub_mode, c.leg, &self.vehicle.config().joystick)
            )),
        ]
        .into_iter()
        .chain(countdown)
        .collect()
    }
}

/// The point of the body frame the planar motion (u, v, r) turns about, m (forward, left):
/// where the velocity `(u - r y, v + r x)` is zero; none going straight (no turn).
pub fn turning_centre(velocity: [f64; 3]) -> Option<[f64; 2]> {
    let [u, v, r] = velocity;
    (r.abs() > 1e-6 && u.is_finite() && v.is_finite()).then(|| [-v / r, u / r])
}

/// The rows `lines` take wrapped at `width` columns (a word-wrapping estimate: a line of n
/// characters takes n / width rows, rounded up, plus one for a word pushed over).
fn rows(lines: &[Line], width: usize) -> u16 {
    lines
        .iter()
        .map(|l| {
            let n = l.width();
            if n <= width { 1 } else { n / width + 1 }
        })
        .sum::<usize>()
        .min(usize::from(u16::MAX)) as u16
}

/// An attitude angle with the side that is down ("+0.7 deg nose down"; "level" under 0.05 deg).
fn bearing(angle_rad: f64, positive: &str, negative: &str) -> String {
    let deg = angle_rad.to_degrees();
    if !deg.is_finite() {
        "-".to_owned()
    } else if deg.abs() < 0.05 {
        "level".to_owned()
    } else {
        format!(
            "{deg:+.1} deg {}",
            if deg > 0.0 { positive } else { negative }
        )
    }
}

/// The name of a joystick assignment number (services/input assignment.rs).
pub fn assignment_name(n: u8) -> &'static str {
    match n {
        1 => "velocity",
        2 => "turning centre",
        3 => "Vertut",
        _ => "-",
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
    Feedback {
        stamp: plan.stamp,
        ..Feedback::default()
    }
}

/// The top view: body X up the screen, body Y to the left (canvas x = -Y, y = X), square on a
/// terminal whose cells are about twice as tall as wide.
/// The panel line of pitch and roll in words.
const ATTITUDE: &str = "attitude";

/// Rows of each side view (pitch, roll).
const SIDE_ROWS: u16 = 8;

/// How much a line of the vehicle panel matters: a panel too small for all of them shows the
/// first kinds first (the mode pane, below the panel, comes last of all).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Priority {
    Mode,
    Warning,
    State,
    Input,
    Plan,
    Link,
    Event,
    LastKey,
}

/// One line of the vehicle panel: what kind it is, how much it matters, and the line.
struct PanelLine {
    id: String,
    priority: Priority,
    /// Within its priority, lower first (the newest event before older ones).
    rank: usize,
    line: Line<'static>,
}

impl PanelLine {
    fn new(id: impl Into<String>, priority: Priority, line: Line<'static>) -> PanelLine {
        PanelLine {
            id: id.into(),
            priority,
            rank: 0,
            line,
        }
    }

    fn rank(mut self, rank: usize) -> PanelLine {
        self.rank = rank;
        self
    }
}

/// The lines that fit in `rows`, the most important first, shown in their own order; and how
/// many did not fit (then the last row is kept to say so).
fn fit(lines: Vec<PanelLine>, rows: usize) -> (Vec<PanelLine>, usize) {
    if lines.len() <= rows {
        return (lines, 0);
    }
    let room = rows.saturating_sub(1);
    let mut order: Vec<usize> = (0..lines.len()).collect();
    order.sort_by_key(|&i| (lines[i].priority, lines[i].rank, i));
    let mut keep = vec![false; lines.len()];
    for &i in order.iter().take(room) {
        keep[i] = true;
    }
    let hidden = lines.len() - room;
    let kept = lines
        .into_iter()
        .zip(keep)
        .filter_map(|(l, k)| k.then_some(l))
        .collect();
    (kept, hidden)
}

/// A frame's layout ([`Console::shown_at`]).
struct FrameLayout {
    /// The top view of the newest plan, drawn from (none before the first).
    view: Option<TopView>,
    top_share: u16,
    sides: bool,
    lines: Vec<PanelLine>,
    hidden: usize,
    /// The mode pane's lines, shown when `pane`.
    help_lines: Vec<Line<'static>>,
    pane: bool,
}

/// The joystick assignment's marks on the top view: the turning centre, Vertut's heading.
const ASSIGNMENT_MARK: Color = Color::Magenta;

fn draw_top(frame: &mut Frame, area: Rect, v: &TopView, controlled: &[bool; 6]) {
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
    let title = if area.width >= 50 {
        " top view: X support  o transfer  [] critical "
    } else {
        " X support  o transfer "
    };
    let canvas = Canvas::default()
        .block(Block::bordered().title(title))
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
                if controlled[i] {
                    ctx.draw(&Circle {
                        x,
                        y,
                        radius: 1.4 * b,
                        color: CONTROLLED_MARK,
                    });
                }
            }
            if let Some(h) = v.heading_set_body_rad {
                ctx.draw(&Segment::new(
                    0.0,
                    0.0,
                    -h.sin() * extent * 0.5,
                    h.cos() * extent * 0.5,
                    ASSIGNMENT_MARK,
                ));
            }
            // The markers over everything, in their own colours: the layer is drawn after
            // the lines, and a styled span keeps its colour whatever braille is under it.
            ctx.layer();
            for (i, f) in v.feet.iter().enumerate() {
                let (x, y) = at(&f.pos_body_m);
                let (mark, colour) = if f.support {
                    ("X", SUPPORT_MARK)
                } else {
                    ("o", TRANSFER_MARK)
                };
                let style = if controlled[i] {
                    Style::new()
                        .fg(Color::Black)
                        .bg(CONTROLLED_MARK)
                        .add_modifier(Modifier::BOLD)
                } else {
                    Style::new().fg(colour).add_modifier(Modifier::BOLD)
                };
                ctx.print(x, y, Span::styled(mark, style));
                ctx.print(
                    x + 1.6 * b,
                    y + 1.6 * b,
                    Span::styled((i + 1).to_string(), Style::new().fg(Color::Gray)),
                );
            }
            // The turning centre (a + where it is, or an arrow at the edge towards it) and
            // Vertut's set heading (a line from the body centre).
            if let Some([cx, cy]) = v.turning_centre_m {
                let (x, y) = (-cy, cx);
                if x.abs() < xr && y.abs() < yr {
                    ctx.print(
                        x,
                        y,
                        Span::styled(
                            "+",
                            Style::new()
                                .fg(ASSIGNMENT_MARK)
                                .add_modifier(Modifier::BOLD),
                        ),
                    );
                } else {
                    let k = (xr / x.abs()).min(yr / y.abs()) * 0.92;
                    ctx.print(
                        x * k,
                        y * k,
                        Span::styled("+>", Style::new().fg(ASSIGNMENT_MARK)),
                    );
                }
            }
            if let Some(h) = v.heading_set_body_rad {
                ctx.print(
                    -h.sin() * extent * 0.55,
                    h.cos() * extent * 0.55,
                    Span::styled(
                        "H",
                        Style::new()
                            .fg(ASSIGNMENT_MARK)
                            .add_modifier(Modifier::BOLD),
                    ),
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

/// Which side view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// Seen from the right: body X to the right (front), pitch tilts it.
    Pitch,
    /// Seen from behind: body -Y to the right (the right side), roll tilts it.
    Roll,
}

/// The least tilt of the body bar drawn, in braille dots across the bar: a smaller one would
/// show as a one-dot break in the middle of a level bar (the title gives the exact angle).
const LEAST_DRAWN_RISE_DOTS: f64 = 2.0;

/// A side view: the body a bar tilted by the measured angle, the feet at their heights (support
/// filled, transfer hollow), the ground line under the support feet, and the bearings (front
/// and rear, or left and right) at the ends.
fn draw_side(frame: &mut Frame, area: Rect, v: &TopView, side: Side) {
    let extent = v.extent_m();
    let depth = v
        .feet
        .iter()
        .map(|f| f.pos_body_m[2].abs())
        .fold(0.1f64, f64::max)
        * 1.2;
    let (label, angle, ends) = match side {
        Side::Pitch => ("pitch", v.attitude_rad.0, ("rear", "front")),
        Side::Roll => ("roll", v.attitude_rad.1, ("left", "right")),
    };
    let half = extent * 0.6;
    // The bar's rise across its length in braille dots (4 a row over 1.3 depth).
    let dots_per_m = f64::from(area.height.saturating_sub(2).max(1)) * 4.0 / (1.3 * depth);
    let drawn = if (2.0 * half * angle.sin() * dots_per_m).abs() < LEAST_DRAWN_RISE_DOTS {
        0.0
    } else {
        angle
    };
    let (c, s) = (drawn.cos(), drawn.sin());
    let along = |f: &crate::top_view::FootMark| match side {
        Side::Pitch => f.pos_body_m[0],
        Side::Roll => -f.pos_body_m[1],
    };
    // Level-frame position of a body-frame point (u along the view, z up).
    let level = move |u: f64, z: f64| (u * c + z * s, -u * s + z * c);
    let support_z: Vec<f64> = v
        .feet
        .iter()
        .filter(|f| f.support)
        .map(|f| level(along(f), f.pos_body_m[2]).1)
        .collect();
    let ground =
        (!support_z.is_empty()).then(|| support_z.iter().sum::<f64>() / support_z.len() as f64);
    let canvas = Canvas::default()
        .block(Block::bordered().title(format!(" {label} {:+.1} deg ", angle.to_degrees())))
        .marker(Marker::Braille)
        .x_bounds([-extent, extent])
        .y_bounds([-depth, depth * 0.3])
        .paint(move |ctx| {
            if let Some(g) = ground {
                ctx.draw(&Segment::new(-extent, g, extent, g, Color::DarkGray));
            }
            ctx.draw(&Segment::new(
                -half * c,
                half * s,
                half * c,
                -half * s,
                Color::Cyan,
            ));
            ctx.layer();
            for f in &v.feet {
                let (x, y) = level(along(f), f.pos_body_m[2]);
                let (mark, colour) = if f.support {
                    ("*", SUPPORT_MARK)
                } else {
                    ("o", TRANSFER_MARK)
                };
                ctx.print(x, y, Span::styled(mark, Style::new().fg(colour)));
            }
            ctx.print(
                -extent,
                depth * 0.3,
                Span::styled(ends.0, Style::new().fg(Color::Gray)),
            );
            ctx.print(
                extent * 0.75,
                depth * 0.3,
                Span::styled(ends.1, Style::new().fg(Color::Gray)),
            );
        });
    frame.render_widget(canvas, area);
}

#[cfg(test)]
pub(crate) mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use hexapod_ipc_types::{FootPlan, RefusalCode, Stamp, Vec3, Warnings};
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
            refused_leg: 0,
            refusal: 0,
            refusal_margin_m: 0.0,
            t_in_ns: 0,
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
    fn a_run_that_waits_for_its_driver_shows_its_time_and_counts_the_script_down() {
        let clock = RunClock {
            dt_s: 0.01,
            script_end_tick: Some(9_000),
        };
        let mut c = Console::new(vehicle()).with_clock(clock);
        let mut p = plan(0);
        p.stamp.tick = 4_250;
        c.plan(p);
        let mut cmd = command(b'D', 0, 0, Driver::Script, [0.0; 3]);
        cmd.stamp.tick = 4_250;
        c.command(cmd);
        let s = screen(&mut c, 80, 24);
        assert!(s.contains("t 42.5 s"), "the run's time in seconds:\n{s}");
        assert!(s.contains("script ends in 48 s (a key takes over)"), "{s}");
        // Taken over: the countdown goes (the run is the operator's until q).
        c.command(Command {
            driver: Driver::Keys as u8,
            ..cmd
        });
        let s = screen(&mut c, 80, 24);
        assert!(!s.contains("script ends in"), "{s}");
        // Without a clock (a recording's frame): ticks, as before.
        let mut r = Console::new(vehicle());
        r.plan(p);
        assert!(screen(&mut r, 80, 24).contains("tick 4250"));
    }

    #[test]
    fn every_size_shows_at_least_what_the_next_smaller_one_shows() {
        let mut c = Console::new(vehicle()).with_clock(RunClock {
            dt_s: 0.01,
            script_end_tick: Some(9_000),
        });
        let mut p = plan(Warnings::BODY_LIMIT);
        p.special_section = 1;
        p.governor_cut = 0.3;
        c.plan(p);
        c.command(command(b'D', 0, 0, Driver::Script, [0.1, 0.5, 0.0]));
        c.feedback(zeroed_feedback(&p));
        for k in 0..3 {
            c.push_event(format!("tick {k}: an event"));
        }
        c.key_sent('D');
        let sizes = [(60, 20), (80, 24), (100, 30), (120, 40), (160, 48)];
        let shown: Vec<Vec<String>> = sizes.iter().map(|&(w, h)| c.shown_at(w, h)).collect();
        for (k, pair) in shown.windows(2).enumerate() {
            for id in &pair[0] {
                assert!(
                    pair[1].contains(id),
                    "{:?} shows {id:?}, {:?} does not: {:?} vs {:?}",
                    sizes[k],
                    sizes[k + 1],
                    pair[0],
                    pair[1]
                );
            }
        }
        // Even 80x24 shows the mode, warnings and states, the input and the plan; 100x30 the
        // events and the last key as well (it showed neither).
        for id in ["head", "warning BODY LIMIT", "input 0", "plan"] {
            assert!(
                shown[1].iter().any(|s| s == id),
                "80x24 lacks {id}: {:?}",
                shown[1]
            );
        }
        assert!(
            shown[1].iter().any(|s| s.starts_with("state ")),
            "{:?}",
            shown[1]
        );
        for id in ["event tick 2: an event", "last key"] {
            assert!(
                shown[2].iter().any(|s| s == id),
                "100x30 lacks {id}: {:?}",
                shown[2]
            );
        }
        assert!(shown[4].iter().any(|s| s == "mode pane"), "{:?}", shown[4]);
        // No line wraps: each is one row, cut at the panel's edge.
        let screen80 = screen(&mut c, 80, 24);
        assert!(
            screen80.lines().all(|l| l.chars().count() == 80),
            "{screen80}"
        );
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
        let lines: Vec<&str> = s.lines().collect();
        let top: String = lines[1..lines.len() - 1]
            .iter()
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
            "plan u +0.050",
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
    fn a_tipped_vehicle_is_said_first_in_red() {
        let mut c = Console::new(vehicle());
        c.plan(plan(Warnings::TIPPED | Warnings::UNSTABLE));
        let s = screen(&mut c, 140, 44);
        let tipped = s.find("TIPPED").expect("TIPPED on the screen");
        let unstable = s.find("UNSTABLE").expect("UNSTABLE on the screen");
        assert!(tipped < unstable, "TIPPED comes first: {s}");
        let lines = c.lines(c.view().as_ref(), false);
        let line = lines
            .iter()
            .find(|l| l.line.to_string().starts_with("TIPPED"))
            .expect("a line of its own");
        assert_eq!(line.line.style.fg, Some(Color::Red));
    }

    #[test]
    fn stale_feedback_is_said_until_fresh_feedback_comes() {
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        let mut fb = Feedback::default();
        fb.stamp.flags = hexapod_ipc_types::StampFlags::STALE.0;
        c.feedback(fb);
        let s = screen(&mut c, 140, 44);
        assert!(s.contains("FEEDBACK STALE"), "{s}");
        c.feedback(Feedback::default());
        let s = screen(&mut c, 140, 44);
        assert!(!s.contains("FEEDBACK STALE"), "{s}");
    }

    #[test]
    fn the_link_to_the_other_computer_and_link_lost_are_said() {
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        let mut peer = [0u8; 32];
        peer[..3].copy_from_slice(b"osu");
        let link = hexapod_ipc_types::Link {
            connected: 1,
            side: 2,
            round_trip_ns: 2_300_000,
            newest_age_ns: 15_000_000,
            received: 40,
            peer,
            ..hexapod_ipc_types::Link::default()
        };
        c.remote_link(link);
        let s = screen(&mut c, 140, 44);
        assert!(
            s.contains("LINK robot osu connected  rtt 2.3 ms  newest 15 ms ago"),
            "{s}"
        );
        c.remote_link(hexapod_ipc_types::Link {
            connected: 0,
            newest_age_ns: 450_000_000,
            ..link
        });
        // The robot's own word: its Commands are Halt, flagged LINK_LOST.
        let mut halted = command(b'H', 0, 0, Driver::Remote, [0.0; 3]);
        halted.stamp.flags = hexapod_ipc_types::StampFlags::LINK_LOST.0;
        c.command(halted);
        let s = screen(&mut c, 140, 44);
        assert!(
            s.contains("LINK LOST: nothing from the robot for 450 ms"),
            "{s}"
        );
        assert!(
            s.contains("LINK LOST: halted until the station re-arms"),
            "{s}"
        );
        c.command(command(b'D', 0, 0, Driver::Remote, [0.0, 1.0, 0.0]));
        let s = screen(&mut c, 140, 44);
        assert!(!s.contains("halted until the station re-arms"), "{s}");
    }

    #[test]
    fn a_tiny_terminal_does_not_break_the_console() {
        let mut c = Console::new(vehicle());
        c.plan(plan(Warnings::BODY_LIMIT));
        for (w, h) in [(1, 1), (10, 5), (40, 12), (300, 100)] {
            let _ = screen(&mut c, w, h);
        }
    }

    fn command(mode: u8, sub_mode: u8, leg: u8, driver: Driver, stick: [f64; 3]) -> Command {
        Command {
            stamp: plan(0).stamp,
            mode,
            sub_mode,
            leg,
            deadman: 1,
            axes: stick,
            step_height_m: 0.05,
            stick,
            assignment: 1,
            driver: driver as u8,
            heading_set_rad: 0.0,
        }
    }

    /// The cell of the first `text` on screen (column, row).
    fn find(t: &Terminal<TestBackend>, text: &str) -> Option<(u16, u16)> {
        let buf = t.backend().buffer();
        let (w, h) = (buf.area.width, buf.area.height);
        (0..h).find_map(|y| {
            let row: String = (0..w).map(|x| buf[(x, y)].symbol().to_owned()).collect();
            row.find(text)
                .map(|at| (row[..at].chars().count() as u16, y))
        })
    }

    #[test]
    fn the_input_line_shows_the_held_stick_who_drives_and_what_it_drives() {
        let mut c = Console::new(vehicle());
        let mut halted = plan(0);
        halted.mode = b'H';
        halted.command_velocity = v(0.0, 0.0, 0.0);
        c.plan(halted);
        c.command(command(b'H', 0, 0, Driver::Keys, [0.0, 0.3, 0.0]));
        let s = screen(&mut c, 200, 55);
        for text in [
            "input keys",
            "input keys  lat +0.00 fwd +0.30 twist +0.00",
            "J velocity",
            "stick drives H: nothing (held)",
            "plan u +0.000",
            "X stop, zeroes stick",
        ] {
            assert!(s.contains(text), "{text:?} missing:\n{s}");
        }
        // J: the assignment by name, and an event saying so.
        let mut j = command(b'H', 0, 0, Driver::Keys, [0.0, 0.3, 0.0]);
        j.assignment = 2;
        c.command(j);
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("J turning centre"), "{s}");
        assert!(s.contains("joystick assignment turning centre (J)"), "{s}");
        // A gamepad's deadman as it is; the script named.
        let mut pad = command(b'D', 0, 0, Driver::Gamepad, [0.0; 3]);
        pad.deadman = 0;
        c.command(pad);
        assert!(screen(&mut c, 200, 55).contains("gamepad, deadman released"));
        c.command(command(b'D', 0, 0, Driver::Script, [0.0; 3]));
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("input script") && !s.contains("deadman"), "{s}");
    }

    /// A Foot Control plan that refused lifting the critical foot 2 (61 mm left).
    pub(crate) fn critical_foot_2_refused() -> Plan {
        let mut p = plan(Warnings::CRITICAL);
        p.mode = b'F';
        p.selected_leg = 2;
        p.refused_leg = 2;
        p.refusal = RefusalCode::Critical as u8;
        p.refusal_margin_m = 0.0612;
        p
    }

    /// A console in Foot Control whose plan refused lifting the critical foot 2.
    fn lifting_critical_foot_2() -> Console {
        let mut c = Console::new(vehicle());
        c.plan(critical_foot_2_refused());
        c.command(command(b'F', 0, 2, Driver::Keys, [0.0; 3]));
        c
    }

    #[test]
    fn a_key_that_did_nothing_is_answered_on_the_last_key_line() {
        let mut c = Console::new(vehicle());
        let mut halt = plan(0);
        halt.mode = b'H';
        c.plan(halt);
        c.command(command(b'H', 0, 0, Driver::Keys, [0.0; 3]));
        c.key_ignored('W');
        let s = screen(&mut c, 120, 40);
        assert!(s.contains("last key W: no meaning here"), "{s}");
        c.key_sent('J');
        let s = screen(&mut c, 120, 40);
        assert!(s.contains("last key J: only in Dual Tripod (D)"), "{s}");
        let mut d = plan(0);
        d.mode = b'D';
        c.plan(d);
        c.command(command(b'D', 0, 0, Driver::Keys, [0.0, 0.3, 0.0]));
        c.key_sent('J');
        let s = screen(&mut c, 120, 40);
        assert!(s.contains("last key J: centre the stick first"), "{s}");
        c.command(command(b'D', 0, 0, Driver::Keys, [0.0; 3]));
        c.key_sent('J');
        let s = screen(&mut c, 120, 40);
        assert!(
            s.contains("last key J") && !s.contains("last key J:"),
            "{s}"
        );
        // The step height at its highest: + says so; - is answered by the step it takes.
        let g = vehicle().config().clone();
        let range = g.gait.step_height_range(&g.geometry);
        let mut top = command(b'D', 0, 0, Driver::Keys, [0.0; 3]);
        top.step_height_m = range.max_m;
        c.command(top);
        c.key_sent('+');
        let s = screen(&mut c, 120, 40);
        assert!(
            s.contains("last key +: the step height is at its highest"),
            "{s}"
        );
        c.key_sent('-');
        let s = screen(&mut c, 120, 40);
        assert!(
            s.contains("last key -") && !s.contains("last key -:"),
            "{s}"
        );
    }

    #[test]
    fn a_refusal_names_the_foot_and_a_held_one_its_age() {
        let mut c = lifting_critical_foot_2();
        let s = screen(&mut c, 200, 55);
        assert!(
            s.contains("CRITICAL: foot 2, lifting it leaves 61 mm < 76 mm"),
            "{s}"
        );
        assert!(!s.contains("s ago"), "a present warning has no age:\n{s}");
        // The operator switches to leg 1: the warning about foot 2 is held, with its age.
        let mut q = plan(0);
        q.mode = b'F';
        q.selected_leg = 1;
        c.plan(q);
        for _ in 0..9 {
            let _ = screen(&mut c, 200, 55);
        }
        let s = screen(&mut c, 200, 55);
        assert!(
            s.contains("CRITICAL: foot 2, lifting it leaves 61 mm < 76 mm  (0.5 s ago)"),
            "{s}"
        );
        assert!(s.contains("MODE F Foot Control  leg 1"), "{s}");
    }

    #[test]
    fn the_body_s_own_rates_are_shown_where_the_body_moves() {
        let mut c = Console::new(vehicle());
        let mut p = plan(0);
        p.mode = b'A';
        p.body_linear_m_s = hexapod_ipc_types::Vec3::default();
        p.body_angular_rad_s = hexapod_ipc_types::Vec3 {
            x: 0.02,
            y: -0.015,
            z: 0.0,
        };
        c.plan(p);
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("body roll +0.020 pitch -0.015 rad/s"), "{s}");
        let still = Plan {
            mode: b'F',
            body_linear_m_s: hexapod_ipc_types::Vec3::default(),
            body_angular_rad_s: hexapod_ipc_types::Vec3::default(),
            ..plan(0)
        };
        c.plan(still);
        assert!(screen(&mut c, 200, 55).contains("body still"));
        // Accommodation under the tripods: the body rises while the stick is the plan's.
        let mut p = still;
        p.mode = b'D';
        p.body_linear_m_s.z = 0.01;
        p.body_linear_m_s.x = 0.03;
        c.plan(p);
        let s = screen(&mut c, 200, 55);
        assert!(
            s.contains("body z +0.010 m/s") && !s.contains("body x"),
            "{s}"
        );
        // Walking level: the walk is the plan line's, no body line.
        p.body_linear_m_s.z = 0.0;
        c.plan(p);
        let s = screen(&mut c, 200, 55);
        assert!(!s.contains("body z") && !s.contains("body still"), "{s}");
    }

    #[test]
    fn the_turning_centre_and_vertut_s_heading_are_drawn_on_the_top_view() {
        assert_eq!(turning_centre([0.1, 0.0, 0.2]), Some([0.0, 0.5]));
        assert_eq!(turning_centre([0.1, 0.0, 0.0]), None, "straight on");
        let top = |c: &mut Console| -> String {
            let s = screen(c, 140, 44);
            s.lines()
                .skip(1)
                .take(40)
                .map(|l| l.chars().take(80).collect::<String>())
                .collect()
        };
        let mut p = plan(0);
        p.mode = b'D';
        p.command_velocity = hexapod_ipc_types::Vec3 {
            x: 0.02,
            y: 0.0,
            z: 0.2,
        };
        let mut c = Console::new(vehicle());
        c.plan(p);
        let mut cmd = command(b'D', 0, 0, Driver::Keys, [0.0, 0.5, 0.5]);
        assert!(
            !top(&mut c).contains('+'),
            "no assignment mark before a command"
        );
        cmd.assignment = 2;
        c.command(cmd);
        assert!(top(&mut c).contains('+'), "the turning centre");
        assert!(!top(&mut c).contains('H'), "no heading outside Vertut");
        cmd.assignment = 3;
        cmd.heading_set_rad = 0.6;
        c.command(cmd);
        let t = top(&mut c);
        assert!(
            t.contains('+') && t.contains('H'),
            "centre and heading:\n{t}"
        );
        cmd.assignment = 1;
        c.command(cmd);
        assert!(!top(&mut c).contains('H'), "velocity: neither");
    }

    #[test]
    fn a_servo_bus_shows_its_own_counters_torque_and_faults_by_servo() {
        use hexapod_ipc_types::EventKind;
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        c.feedback(zeroed_feedback(&plan(0)));
        c.status(Status {
            service: Source::Link as u32,
            bus_round_trip_ns: 1_800_000,
            ..Status::default()
        });
        let s = screen(&mut c, 200, 55);
        assert!(
            s.contains("bus 1.80 ms, 0 timeouts, 0 bad, 0 servo errors"),
            "{s}"
        );
        assert!(
            !s.contains("frames dropped"),
            "not the OSU link's counters: {s}"
        );
        let event = |kind: EventKind, value: i64, text: &str| {
            hexapod_ipc_types::Event::new(5, kind, Source::Link, value, text)
        };
        c.event(event(EventKind::Torque, 1, "torque on"));
        for _ in 0..2 {
            c.event(event(
                EventKind::ServoFault,
                7,
                "servo 7 (leg 3 knee): no answer",
            ));
        }
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("bus 1.80 ms, torque on, 0 timeouts"), "{s}");
        assert!(s.contains("faults by servo: 7 x2"), "{s}");
        c.event(event(EventKind::Torque, 0, "no Joints: torque off"));
        assert!(screen(&mut c, 200, 55).contains("TORQUE OFF"));
    }

    #[test]
    fn a_low_esm_is_a_warning_in_every_mode() {
        for mode in [b'F', b'H', b'D'] {
            let mut c = Console::new(vehicle());
            let mut p = plan(0);
            p.mode = mode;
            p.esm_m = 0.009;
            c.plan(p);
            let s = screen(&mut c, 200, 55);
            assert!(
                s.contains("LOW ESM: under 12.7 mm, little energy tips the vehicle"),
                "{}: {s}",
                char::from(mode)
            );
        }
        let mut c = Console::new(vehicle());
        let mut p = plan(0);
        p.esm_m = 0.069;
        c.plan(p);
        assert!(!screen(&mut c, 200, 55).contains("LOW ESM"));
    }

    #[test]
    fn special_section_and_limited_are_states_not_faults() {
        let mut c = Console::new(vehicle());
        let mut p = plan(Warnings::SPECIAL_SECTION);
        p.special_section = 1;
        p.governor_cut = 0.38;
        c.plan(p);
        let mut t = Terminal::new(TestBackend::new(200, 55)).unwrap();
        t.draw(|f| c.draw(f)).unwrap();
        for text in ["SPECIAL SECTION", "LIMITED 62%"] {
            let (x, y) = find(&t, text).unwrap_or_else(|| panic!("{text} missing"));
            assert_eq!(t.backend().buffer()[(x, y)].fg, Color::Cyan, "{text}");
        }
        let mut faulted = Console::new(vehicle());
        faulted.plan(plan(Warnings::BODY_LIMIT));
        let mut t = Terminal::new(TestBackend::new(200, 55)).unwrap();
        t.draw(|f| faulted.draw(f)).unwrap();
        let (x, y) = find(&t, "BODY LIMIT").unwrap();
        assert_eq!(t.backend().buffer()[(x, y)].fg, Color::Red);
        // A state ends the tick its cause does: the next plan without it clears it at once
        // (a fault is held on screen a while; a state is not).
        let mut next = plan(0);
        next.mode = b'H';
        next.stamp.tick += 1;
        c.plan(next);
        let s = screen(&mut c, 200, 55);
        assert!(
            !s.contains("SPECIAL SECTION") && !s.contains("LIMITED"),
            "{s}"
        );
    }

    #[test]
    fn markers_keep_their_colours_and_the_controlled_foot_stands_out() {
        let mut c = Console::new(vehicle());
        let mut p = plan(0);
        p.mode = b'F';
        p.selected_leg = 2;
        c.plan(p);
        c.command(command(b'F', 0, 2, Driver::Keys, [0.0; 3]));
        let mut t = Terminal::new(TestBackend::new(140, 44)).unwrap();
        t.draw(|f| c.draw(f)).unwrap();
        let buf = t.backend().buffer();
        let (mut support, mut transfer, mut controlled) = (0, 0, 0);
        for y in 1..43 {
            for x in 1..80 {
                let cell = &buf[(x, y)];
                match (cell.symbol(), cell.bg) {
                    ("X" | "o", CONTROLLED_MARK) => controlled += 1,
                    ("X", _) => {
                        assert_eq!(cell.fg, SUPPORT_MARK);
                        support += 1;
                    }
                    ("o", _) => {
                        assert_eq!(cell.fg, TRANSFER_MARK);
                        transfer += 1;
                    }
                    _ => {}
                }
            }
        }
        // Foot 2 (in transfer) is the controlled one.
        assert_eq!((support, transfer, controlled), (3, 2, 1));
    }

    #[test]
    fn sub_mode_and_leg_are_shown_only_where_they_mean_something() {
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        c.command(command(b'D', b'S', 1, Driver::Keys, [0.0; 3]));
        let s = screen(&mut c, 200, 55);
        assert!(!s.contains("sub-mode") && !s.contains("leg 1"), "{s}");
        let mut m = plan(0);
        m.mode = b'M';
        c.plan(m);
        c.command(command(b'M', b'T', 1, Driver::Keys, [0.0; 3]));
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("MODE M Manual Tripod  sub-mode T"), "{s}");
        assert!(s.contains("M/T: transfer tripod x y z"), "{s}");
    }

    #[test]
    fn at_80x24_the_numbers_warnings_and_help_come_first() {
        let mut c = lifting_critical_foot_2();
        let s = screen(&mut c, 80, 24);
        for text in [
            "MODE F",
            "CRITICAL: foot 2",
            "ESM 45.6 mm",
            "static margin 123.0 mm",
            "pitch level roll level",
            "input keys",
        ] {
            assert!(s.contains(text), "{text:?} missing at 80x24:\n{s}");
        }
        let last = s.lines().last().unwrap();
        assert!(
            last.starts_with("q quit  H halt, holds stick  X stop") && last.contains("1-6 foot"),
            "{last}"
        );
        assert!(!s.contains("pitch +0.0 deg ─"), "no pitch view box:\n{s}");
    }

    #[test]
    fn a_small_tilt_is_drawn_level_and_the_views_have_bearings() {
        let mut c = Console::new(vehicle());
        let p = plan(0);
        c.plan(p);
        let mut fb = zeroed_feedback(&p);
        fb.pitch_rad = 0.7f64.to_radians();
        c.feedback(fb);
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("pitch +0.7 deg"), "{s}");
        for bearing in ["rear", "front", "left", "right"] {
            assert!(s.contains(bearing), "{bearing}:\n{s}");
        }
        // The body bar is one straight braille run in the pitch view (no one-dot step).
        let bar_rows = s.lines().take(8).filter(|l| l.contains("⠒⠒⠒⠒⠒")).count();
        assert_eq!(bar_rows, 1, "{s}");
        // A large tilt is drawn tilted.
        fb.pitch_rad = 10f64.to_radians();
        c.feedback(fb);
        let s = screen(&mut c, 200, 55);
        assert!(s.contains("pitch +10.0 deg"));
    }

    #[test]
    fn a_change_of_a_link_counter_is_an_event_saying_what_it_means() {
        let mut c = Console::new(vehicle());
        c.plan(plan(0));
        let mut fb = zeroed_feedback(&plan(0));
        c.feedback(fb);
        fb.link_dropped_frames = 3;
        c.feedback(fb);
        let s = screen(&mut c, 200, 55);
        assert!(
            s.contains("link: feedback frames dropped (bad CRC or type), 3 more"),
            "{s}"
        );
    }
}
