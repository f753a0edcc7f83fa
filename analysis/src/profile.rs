//! `hexapod profile FILE.mcap`: where the time of a tick goes, from the stamps of a recording.
//!
//! Every sample carries the CLOCK_MONOTONIC time it was published, and every output names the
//! inputs it used (Plan: its Feedback seq; Joints: its Plan and Feedback seqs; the link's
//! Status(n): the time Joints(n) arrived there), so each stage of each tick is measured exactly:
//!
//! * `feedback_to_plan`: link publishes Feedback(n) -> planner publishes Plan(n) (hop 1 + step),
//! * `planner_step`: the planner took Feedback(n) -> it published Plan(n) (its `t_in_ns`),
//! * `plan_to_joints`: -> servo publishes Joints(n) (hop 2 + servo),
//! * `servo_step`: the servo took Plan(n) -> it published Joints(n),
//! * `joints_to_link`: -> the link has Joints(n) (hop 3),
//! * `bus`: a link on a servo bus: its goals written to the servos read, each tick (the link's
//!   Status `bus_round_trip_ns`; none on the OSU data link),
//! * `feedback_to_joints`: the whole control path, Feedback(n) published to Joints(n) at the link
//!   (to Joints(n) published where the recording has no link Status),
//! * `period_jitter`: |interval between consecutive Feedback - dt|.
//! * `station_to_bridge`: a robot driven from a station on another computer: the station sent
//!   its operator's input -> the robot's bridge passed it on (the network hop; the station's
//!   and the robot's CLOCK_MONOTONIC are one clock only when both run on one machine, as in
//!   the two-namespace test),
//! * `station_to_command`: -> the first Command the station drove after it arrived.
//!
//! A deadline miss is a tick whose Joints did not reach the link within one period of its
//! Feedback (the vehicle then steps on old drives), or never did.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use hexapod_recording::recording::{Each, RecordingError, RunHeader, Sample};

use crate::histogram::Histogram;
use crate::timeline::{Attribution, LatencyTimeline};
use hexapod_ipc_types::EventKind;

/// Percentiles of one stage, us.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Samples.
    pub count: usize,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Of a histogram of ns, in us.
    pub fn of_histogram(h: &Histogram) -> Percentiles {
        let us = |q: f64| h.quantile_ns(q) / 1e3;
        Percentiles {
            count: h.count() as usize,
            p50: us(0.5),
            p90: us(0.9),
            p99: us(0.99),
            p999: us(0.999),
            max: h.max_ns() as f64 / 1e3,
        }
    }

    /// Of a set of samples (sorted here); nearest-rank.
    pub fn of(samples: &mut [f64]) -> Percentiles {
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| {
            if samples.is_empty() {
                return 0.0;
            }
            let rank = (q * samples.len() as f64).ceil() as usize;
            samples[rank.clamp(1, samples.len()) - 1]
        };
        Percentiles {
            count: samples.len(),
            p50: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            p999: at(0.999),
            max: samples.last().copied().unwrap_or(0.0),
        }
    }
}

/// The profile of a recording.
#[derive(Clone, Debug, Serialize)]
pub struct Profile {
    /// `lockstep` or `real-time`.
    pub mode: String,
    /// Tick period, s.
    pub dt_s: f64,
    /// Ticks with Feedback.
    pub ticks: usize,
    /// Per-stage percentiles, us, by stage name.
    pub stages: BTreeMap<&'static str, Percentiles>,
    /// Ticks whose Joints reached the link later than one period after their Feedback, or never.
    pub deadline_misses: usize,
    /// Of those, ticks with no Joints at all (the others had theirs late).
    pub missing_joints: usize,
    /// The misses divided between the machine (it stalled meanwhile) and the stack, with the
    /// machine's stalls (`probed`, `machine_stalls`, `stalled_misses`, `stack_misses`).
    #[serde(flatten)]
    pub attribution: Attribution,
    /// The control path over time and the stalls (the plot's timeline; not in the JSON).
    #[serde(skip)]
    pub timeline: LatencyTimeline,
    /// Each stage's histogram, in [`STAGES`] order (not in the JSON).
    #[serde(skip)]
    pub histograms: Vec<(&'static str, Histogram)>,
    /// What was profiled (the file's name in the text; not in the JSON).
    #[serde(skip)]
    pub name: String,
}

/// Stage names, in path order.
pub const STAGES: [&str; 10] = [
    "feedback_to_plan",
    "planner_step",
    "plan_to_joints",
    "servo_step",
    "joints_to_link",
    "bus",
    "feedback_to_joints",
    "period_jitter",
    "station_to_bridge",
    "station_to_command",
];

/// Where each stage's histogram is in [`STAGES`].
mod stage {
    pub const FEEDBACK_TO_PLAN: usize = 0;
    pub const PLANNER_STEP: usize = 1;
    pub const PLAN_TO_JOINTS: usize = 2;
    pub const SERVO_STEP: usize = 3;
    pub const JOINTS_TO_LINK: usize = 4;
    pub const BUS: usize = 5;
    pub const FEEDBACK_TO_JOINTS: usize = 6;
    pub const PERIOD_JITTER: usize = 7;
    pub const STATION_TO_BRIDGE: usize = 8;
    pub const STATION_TO_COMMAND: usize = 9;
}

/// Ticks after a remote sample's tick its Command is looked for in.
const REMOTE_COMMAND_TICKS: u64 = 8;

/// Ticks a tick's samples are kept for after a later tick was seen: the samples of one tick
/// may come in any order within this (a restarted service, a recorder that drains its topics
/// one after the other), and memory stays bounded by it, whatever the run's length.
pub const WINDOW_TICKS: u64 = 4096;

/// The stamps of one tick.
#[derive(Clone, Debug, Default)]
struct TickStamps {
    /// Feedback: (seq, t_pub_ns), in arrival order.
    feedback: Vec<(u64, u64)>,
    /// Plans: (seq, feedback_seq, t_pub_ns, t_in_ns).
    plans: Vec<(u64, u64, u64, u64)>,
    /// Joints: (plan_seq, feedback_seq, t_pub_ns, t_in_ns).
    joints: Vec<(u64, u64, u64, u64)>,
    /// When Joints(tick) arrived at the link (its Status).
    link_rx_ns: Option<u64>,
    /// Remote samples stamped with this tick: (sent by the station, passed on by the bridge).
    remotes: Vec<(u64, u64)>,
    /// Commands of this tick the station drove: their publish times.
    remote_commands: Vec<u64>,
}

/// The stamps of a run, taken live (`hexapod run`) or streamed from a recording: matched tick by
/// tick within a window ([`WINDOW_TICKS`]) and reduced to histograms as the window moves on, so
/// its memory does not grow with the run.
#[derive(Clone, Debug, Default)]
pub struct Timing {
    dt_s: f64,
    /// The ticks within the window.
    open: BTreeMap<u64, TickStamps>,
    newest_tick: u64,
    /// A link Status has been seen: a Joints without one never reached the link.
    link_seen: bool,
    /// The first Feedback of the last tick closed: (tick, t_pub_ns), for the period jitter.
    last_feedback: Option<(u64, u64)>,
    /// When the last tick closed was due ([`due_ns`]).
    last_due_ns: u64,
    /// The last tick closed was missing its joints, when it was due and when its Feedback came
    /// (decided when the next is closed: the run may end before the last tick's Joints reach
    /// the link).
    pending_miss: Option<(bool, u64, u64)>,
    /// The path over time, the misses and the machine's stalls.
    timeline: LatencyTimeline,
    /// A stall probe ran.
    probed: bool,
    stages: [Histogram; STAGES.len()],
    ticks: usize,
    deadline_misses: usize,
    missing_joints: usize,
}

/// When a tick whose Feedback came at `came_ns` was due, the last tick's having come at `last_ns`
/// and been due at `last_due_ns`: where a miss's window begins when it is checked against the
/// machine's stalls.
///
/// A tick that came more than a period after the last one is late: it was due a period after
/// that one came. The ticks right behind it (less than half a period apart) are the line
/// catching up on what it owes (a vehicle that was held up sends its missed ticks back to
/// back; a link that was held up reads them from the line at once), each due a period after
/// the one before, until the catching-up reaches the present. So a miss in such a burst, the
/// planner skipping a tick it got too late, is judged by when its tick was due, which may lie
/// within the stall that caused it. Any other tick was due when it came.
fn due_ns(came_ns: u64, last_ns: u64, last_due_ns: u64, period_ns: u64) -> u64 {
    let spacing_ns = came_ns.saturating_sub(last_ns);
    if spacing_ns > period_ns {
        last_ns + period_ns
    } else if spacing_ns < period_ns / 2 {
        came_ns.min(last_due_ns + period_ns)
    } else {
        came_ns
    }
}

impl Timing {
    /// Stamps of a run at tick period `dt_s`.
    pub fn new(dt_s: f64) -> Timing {
        Timing {
            dt_s,
            ..Timing::default()
        }
    }

    fn tick(&mut self, tick: u64) -> &mut TickStamps {
        if tick > self.newest_tick {
            self.newest_tick = tick;
            self.close_before(tick.saturating_sub(WINDOW_TICKS));
        }
        self.open.entry(tick).or_default()
    }

    /// Adds a Feedback.
    pub fn feedback(&mut self, f: &hexapod_ipc_types::Feedback) {
        let (seq, t) = (f.stamp.seq, f.stamp.t_pub_ns);
        self.tick(f.stamp.tick).feedback.push((seq, t));
    }

    /// Adds a Status; the link's say when a tick's Joints arrived there.
    pub fn status(&mut self, s: &hexapod_ipc_types::Status) {
        if s.stamp.source == hexapod_ipc_types::Source::Link as u32 {
            self.link_seen = true;
            if s.bus_round_trip_ns > 0 {
                self.stages[stage::BUS].add(s.bus_round_trip_ns);
            }
            let t = s.stamp.t_pub_ns;
            self.tick(s.stamp.tick).link_rx_ns.get_or_insert(t);
        }
    }

    /// Adds a Plan.
    pub fn plan(&mut self, p: &hexapod_ipc_types::Plan) {
        let v = (p.stamp.seq, p.feedback_seq, p.stamp.t_pub_ns, p.t_in_ns);
        self.tick(p.stamp.tick).plans.push(v);
    }

    /// Adds a remote station's sample as the robot's bridge passed it on.
    pub fn remote(&mut self, r: &hexapod_ipc_types::Remote) {
        if r.station_sent_ns > 0 && r.stamp.t_pub_ns >= r.station_sent_ns {
            let v = (r.station_sent_ns, r.stamp.t_pub_ns);
            self.tick(r.stamp.tick).remotes.push(v);
        }
    }

    /// Adds a Command (those the station drove give the network stages their end).
    pub fn command(&mut self, c: &hexapod_ipc_types::Command) {
        if c.driver == hexapod_ipc_types::Driver::Remote as u8 {
            let t = c.stamp.t_pub_ns;
            self.tick(c.stamp.tick).remote_commands.push(t);
        }
    }

    /// Adds a Joints.
    pub fn joints(&mut self, j: &hexapod_ipc_types::Joints) {
        let v = (j.plan_seq, j.feedback_seq, j.stamp.t_pub_ns, j.t_in_ns);
        self.tick(j.stamp.tick).joints.push(v);
    }

    /// Whether any Feedback was taken.
    pub fn is_empty(&self) -> bool {
        self.ticks == 0 && self.open.values().all(|t| t.feedback.is_empty())
    }

    /// Reduces every tick before `tick` to the histograms.
    fn close_before(&mut self, tick: u64) {
        while let Some(entry) = self.open.first_entry() {
            if *entry.key() >= tick {
                break;
            }
            let (n, stamps) = entry.remove_entry();
            self.close(n, &stamps);
        }
    }

    /// One tick's stages (by (seq, tick): a restarted service counts its seq from 1 again).
    fn close(&mut self, tick: u64, t: &TickStamps) {
        let ns = |later: u64, earlier: u64| later.saturating_sub(earlier);
        for &(sent, passed) in &t.remotes {
            self.stages[stage::STATION_TO_BRIDGE].add(ns(passed, sent));
            let first_command = t
                .remote_commands
                .iter()
                .chain(
                    self.open
                        .range(tick..=tick + REMOTE_COMMAND_TICKS)
                        .flat_map(|(_, s)| &s.remote_commands),
                )
                .filter(|&&c| c >= passed)
                .min();
            if let Some(&c) = first_command {
                self.stages[stage::STATION_TO_COMMAND].add(ns(c, sent));
            }
        }
        let feedback = |seq: u64| t.feedback.iter().find(|f| f.0 == seq).map(|f| f.1);
        for &(_, fseq, plan_ns, in_ns) in &t.plans {
            if let Some(fb) = feedback(fseq) {
                self.stages[stage::FEEDBACK_TO_PLAN].add(ns(plan_ns, fb));
            }
            // Older recordings have no step times (zero).
            if in_ns != 0 {
                self.stages[stage::PLANNER_STEP].add(ns(plan_ns, in_ns));
            }
        }
        let mut done: Option<u64> = None;
        let mut has_joints = false;
        for &(pseq, fseq, joints_ns, in_ns) in &t.joints {
            let Some(fb) = feedback(fseq) else { continue };
            has_joints = true;
            if let Some(&(_, _, plan_ns, _)) = t.plans.iter().find(|p| p.0 == pseq) {
                self.stages[stage::PLAN_TO_JOINTS].add(ns(joints_ns, plan_ns));
            }
            if in_ns != 0 {
                self.stages[stage::SERVO_STEP].add(ns(joints_ns, in_ns));
            }
            let end = match t.link_rx_ns {
                Some(rx) => {
                    self.stages[stage::JOINTS_TO_LINK].add(ns(rx, joints_ns));
                    rx
                }
                None if !self.link_seen => joints_ns,
                // Never at the link (it was gone, or the run ended first).
                None => continue,
            };
            let total = ns(end, fb);
            done.get_or_insert(total);
            self.stages[stage::FEEDBACK_TO_JOINTS].add(total);
        }
        // One Feedback per tick (a restarted link may send a tick again: the first counts).
        let Some(first) = t.feedback.iter().map(|f| f.1).min() else {
            return;
        };
        let period_ns = (self.dt_s * 1e9) as u64;
        let mut due = first;
        if let Some((last_tick, last_ns)) = self.last_feedback
            && tick == last_tick + 1
        {
            let period = ns(first, last_ns);
            self.stages[stage::PERIOD_JITTER]
                .add((period as f64 - self.dt_s * 1e9).abs().round() as u64);
            due = due_ns(first, last_ns, self.last_due_ns, period_ns);
        }
        self.last_feedback = Some((tick, first));
        self.last_due_ns = due;
        self.ticks += 1;
        if let Some((missing, at, came)) = self.pending_miss.take() {
            self.deadline_misses += 1;
            self.missing_joints += usize::from(missing);
            // It never closed: its path is taken to have run until the next tick's was due.
            // (Miss windows are kept only to be checked against a probe's stalls; a tick closes
            // a window of ticks after it came, by when the probe's start has been seen.)
            if self.probed {
                self.timeline.miss(at, came + 2 * period_ns);
            }
        }
        self.timeline.path(first, done);
        match done {
            Some(total) if total > period_ns => {
                self.deadline_misses += 1;
                if self.probed {
                    self.timeline.miss(due, first + total);
                }
            }
            Some(_) => {}
            None => self.pending_miss = Some((!has_joints, due, first)),
        }
    }

    /// The stall probe ran in this run.
    pub fn probe_started(&mut self) {
        self.probed = true;
    }

    /// The probe woke at `woke_ns`, `late_ns` late: the machine was away meanwhile.
    pub fn stall(&mut self, woke_ns: u64, late_ns: u64) {
        self.probed = true;
        self.timeline
            .stall(woke_ns.saturating_sub(late_ns), woke_ns);
    }

    /// The profile of the stamps taken so far.
    pub fn profile(&self, mode: &str) -> Profile {
        let mut all = self.clone();
        all.close_before(u64::MAX);
        let stages = STAGES
            .iter()
            .zip(&all.stages)
            .map(|(&name, h)| (name, Percentiles::of_histogram(h)))
            .collect();
        Profile {
            mode: mode.to_owned(),
            dt_s: self.dt_s,
            ticks: all.ticks,
            stages,
            deadline_misses: all.deadline_misses,
            missing_joints: all.missing_joints,
            attribution: all.timeline.attribute(all.deadline_misses, all.probed),
            timeline: all.timeline,
            histograms: STAGES.iter().copied().zip(all.stages).collect(),
            name: String::new(),
        }
    }
}

/// Profiles a recording, streamed: memory is bounded by the window, not by the file.
/// A recording split into parts is profiled as one.
pub fn profile_file(path: &Path) -> Result<Profile, RecordingError> {
    let shown = path.display().to_string();
    profile_with(&shown, |each| {
        hexapod_recording::recording::stream(path, each)
    })
}

/// [`profile_file`] of any source; `shown` names it.
pub fn profile_stream(source: impl std::io::Read, shown: &str) -> Result<Profile, RecordingError> {
    profile_with(shown, |each| {
        hexapod_recording::recording::stream_from(source, shown, each)
    })
}

/// The profile of what `read` streams.
fn profile_with(
    shown: &str,
    read: impl FnOnce(&mut Each<'_>) -> Result<RunHeader, RecordingError>,
) -> Result<Profile, RecordingError> {
    let mut timing: Option<Timing> = None;
    let header = read(&mut |header, _, s| {
        let t = match &mut timing {
            Some(t) => t,
            None => timing.insert(Timing::new(header.dt_s().map_err(|e| e.to_string())?)),
        };
        match s {
            Sample::Feedback(f) => t.feedback(&f),
            Sample::Plan(p) => t.plan(&p),
            Sample::Joints(j) => t.joints(&j),
            Sample::Remote(r) => t.remote(&r),
            Sample::Command(c) => t.command(&c),
            Sample::Status(st) => t.status(&st),
            Sample::Event(e) if e.kind == EventKind::StallProbe as u32 => t.probe_started(),
            Sample::Event(e) if e.kind == EventKind::MachineStall as u32 => {
                t.stall(e.stamp.t_pub_ns, e.value.max(0) as u64);
            }
            _ => {}
        }
        Ok(())
    })?;
    let timing = match timing {
        Some(t) if !t.is_empty() => t,
        _ => return Err(header.content("no feedback to profile")),
    };
    let mut p = timing.profile(header.run.get("mode").map_or("", String::as_str));
    p.name = shown.to_owned();
    Ok(p)
}

impl std::fmt::Display for Profile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = &self.name;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{name}: {} ticks, {} at {:.0} Hz; deadline misses {} (no joints {})",
            self.ticks,
            self.mode,
            1.0 / self.dt_s,
            self.deadline_misses,
            self.missing_joints
        );
        let a = &self.attribution;
        if a.probed {
            let _ = writeln!(
                out,
                "  machine stalls {}; of the misses {} came while the machine stalled, {} the stack's",
                a.machine_stalls, a.stalled_misses, a.stack_misses
            );
        } else {
            let _ = writeln!(
                out,
                "  no stall probe in this run: every miss counts as the stack's"
            );
        }
        let _ = writeln!(
            out,
            "  stage, us            count      p50      p90      p99    p99.9      max"
        );
        for name in STAGES {
            let p = &self.stages[name];
            if p.count == 0 && name.starts_with("station") {
                continue; // not driven from a station
            }
            let _ = writeln!(
                out,
                "  {name:<20} {:>6} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1}",
                p.count, p.p50, p.p90, p.p99, p.p999, p.max
            );
        }
        f.write_str(&out)
    }
}

impl Profile {
    /// Histograms of the stages as an SVG figure (log-spaced bins, counts on a log axis).
    pub fn svg(&self, title: &str) -> String {
        // Room on the right for the last decade's label, centred on the axis's end.
        let (w, panel_h, left, top) = (760.0, 120.0, 70.0, 40.0);
        let plot_w = w - left - 40.0;
        let timeline_h = 150.0;
        // A stage the run never had (the servo bus's, on the OSU data link) has no panel.
        let shown: Vec<&(&'static str, Histogram)> = self
            .histograms
            .iter()
            .filter(|(_, h)| h.count() > 0)
            .collect();
        let h = top + panel_h * shown.len() as f64 + 40.0 + timeline_h;
        let all: Vec<f64> = self
            .histograms
            .iter()
            .flat_map(|(_, h)| h.buckets().map(|(ns, _)| ns / 1e3))
            .filter(|v| *v > 0.0)
            .collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min).max(0.1);
        let hi = all.iter().copied().fold(0.0, f64::max).max(lo * 10.0);
        let (l0, l1) = (lo.log10().floor(), hi.log10().ceil());
        let x = |v: f64| left + (v.max(lo).log10() - l0) / (l1 - l0) * plot_w;
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, sans-serif"><rect width="100%" height="100%" fill="white"/>"#
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{} ({} ticks, {:.0} Hz, {} deadline misses)</text>"#,
            w / 2.0,
            crate::esm_plot::escape(title),
            self.ticks,
            1.0 / self.dt_s,
            self.deadline_misses
        );
        let bins = 60;
        for (i, (name, histogram)) in shown.into_iter().enumerate() {
            let y0 = top + panel_h * i as f64;
            let base = y0 + panel_h - 25.0;
            let mut counts = vec![0usize; bins];
            for (ns, n) in histogram.buckets() {
                let f = ((ns / 1e3).max(lo).log10() - l0) / (l1 - l0);
                counts[((f * bins as f64) as usize).min(bins - 1)] += n as usize;
            }
            let cmax = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
            let bh = |c: usize| {
                if c == 0 {
                    0.0
                } else {
                    (1.0 + (c as f64).log10()) / (1.0 + cmax.log10()) * (panel_h - 40.0)
                }
            };
            let _ = write!(
                s,
                r##"<line x1="{left}" y1="{base}" x2="{}" y2="{base}" stroke="#444"/><text x="{left}" y="{}" font-size="12">{} (p50 {:.1} us, p99 {:.1} us, max {:.1} us)</text>"##,
                left + plot_w,
                y0 + 12.0,
                name,
                self.stages[name].p50,
                self.stages[name].p99,
                self.stages[name].max
            );
            let bw = plot_w / bins as f64;
            for (b, &c) in counts.iter().enumerate() {
                let hgt = bh(c);
                if hgt > 0.0 {
                    let _ = write!(
                        s,
                        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{hgt:.1}" fill="#3a6ea5"/>"##,
                        left + bw * b as f64,
                        base - hgt,
                        bw - 1.0
                    );
                }
            }
            if !["period_jitter", "station_to_bridge", "station_to_command"].contains(name) {
                let d = x(self.dt_s * 1e6);
                let _ = write!(
                    s,
                    r##"<line x1="{d:.1}" y1="{}" x2="{d:.1}" y2="{base}" stroke="#c0392b" stroke-dasharray="4 3"/>"##,
                    y0 + 16.0
                );
            }
            let mut e = l0;
            while e <= l1 {
                let v = 10f64.powf(e);
                let _ = write!(
                    s,
                    r##"<line x1="{0:.1}" y1="{base}" x2="{0:.1}" y2="{1}" stroke="#444"/><text x="{0:.1}" y="{2}" font-size="10" text-anchor="middle">{3}</text>"##,
                    x(v),
                    base + 4.0,
                    base + 15.0,
                    if v >= 1.0 {
                        format!("{v:.0}")
                    } else {
                        format!("{v}")
                    }
                );
                e += 1.0;
            }
        }
        let _ = write!(
            s,
            r##"<text x="{}" y="{}" font-size="12" text-anchor="middle">us per tick (log scale); dashed: the period (deadline); bar height: log count</text>"##,
            left + plot_w / 2.0,
            h - 8.0 - timeline_h
        );
        self.svg_timeline(
            &mut s,
            left,
            plot_w,
            h - timeline_h + 10.0,
            timeline_h - 50.0,
        );
        s.push_str("</svg>");
        s
    }

    /// The control path of every tick over the run (each bucket's largest, log scale) and the
    /// machine's stalls as red bands: a miss under a band was the machine's.
    fn svg_timeline(&self, s: &mut String, left: f64, plot_w: f64, y0: f64, plot_h: f64) {
        let points = self.timeline.points();
        let (Some(first), Some(last)) = (points.first(), points.last()) else {
            return;
        };
        let (t0, t1) = (first.0, last.0.max(first.0 + 1));
        let span_s = (t1 - t0) as f64 / 1e9;
        let tx = |t: u64| left + (t.saturating_sub(t0) as f64 / (t1 - t0) as f64).min(1.0) * plot_w;
        let (lo, hi) = (
            1.0f64,
            (points.iter().map(|p| p.1).max().unwrap_or(1) as f64 / 1e3).max(self.dt_s * 2e6),
        );
        let (l0, l1) = (lo.log10(), hi.log10().ceil());
        let base = y0 + plot_h;
        let vy = |us: f64| base - (us.max(lo).log10() - l0) / (l1 - l0) * plot_h;
        let a = &self.attribution;
        let _ = write!(
            s,
            r##"<text x="{left}" y="{}" font-size="12">control path over the run, {:.1} s ({}; red: the machine stalled)</text><line x1="{left}" y1="{base}" x2="{}" y2="{base}" stroke="#444"/>"##,
            y0 - 4.0,
            span_s,
            if a.probed {
                format!(
                    "{} stalls, {} misses the machine's, {} the stack's",
                    a.machine_stalls, a.stalled_misses, a.stack_misses
                )
            } else {
                "no stall probe".to_owned()
            },
            left + plot_w
        );
        for &(from, to) in self.timeline.stalls() {
            if to < t0 || from > t1 {
                continue;
            }
            let (x0, x1) = (tx(from), tx(to));
            let _ = write!(
                s,
                r##"<rect class="stall" x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{plot_h:.1}" fill="#e74c3c" fill-opacity="0.6"/>"##,
                (x1 - x0).max(1.0)
            );
        }
        let mut path = String::new();
        for (k, &(t, v)) in points.iter().enumerate() {
            let _ = write!(
                path,
                "{}{:.1},{:.1}",
                if k == 0 { "M" } else { " L" },
                tx(t),
                vy(v as f64 / 1e3)
            );
        }
        let d = vy(self.dt_s * 1e6);
        let _ = write!(
            s,
            r##"<path d="{path}" fill="none" stroke="#3a6ea5" stroke-width="1"/><line x1="{left}" y1="{d:.1}" x2="{}" y2="{d:.1}" stroke="#c0392b" stroke-dasharray="4 3"/><text x="{}" y="{:.1}" font-size="10" text-anchor="end">{:.0} us</text><text x="{}" y="{:.1}" font-size="10" text-anchor="end">{:.0} us</text><text x="{}" y="{}" font-size="11" text-anchor="middle">s from the first tick: 0 to {span_s:.1}; path us per tick on a log scale, dashed: the period</text>"##,
            left + plot_w,
            left - 4.0,
            d + 3.0,
            self.dt_s * 1e6,
            left - 4.0,
            y0 + 8.0,
            hi,
            left + plot_w / 2.0,
            base + 16.0
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_ipc_types::{Feedback, Joints, Plan, Source, Stamp, Status};

    fn stamp(tick: u64, seq: u64, t_pub_ns: u64, source: Source) -> Stamp {
        Stamp {
            tick,
            seq,
            t_pub_ns,
            source: source as u32,
            flags: 0,
        }
    }

    /// A 1 kHz run of `n` ticks where each stage takes the given us (None: no plan or joints;
    /// a link time of None: the Joints never reached the link).
    fn run(n: u64, stage_us: impl Fn(u64) -> Option<[Option<u64>; 3]>) -> Timing {
        run_restarted(n, None, stage_us)
    }

    /// The same with every service restarted at tick `restart` (its seqs from 1 again).
    fn run_restarted(
        n: u64,
        restart: Option<u64>,
        stage_us: impl Fn(u64) -> Option<[Option<u64>; 3]>,
    ) -> Timing {
        run_timed(n, restart, |tick| 1_000_000 + tick * 1_000_000, stage_us)
    }

    /// The same with tick n's Feedback at `feedback_ns(n)`.
    fn run_timed(
        n: u64,
        restart: Option<u64>,
        feedback_ns: impl Fn(u64) -> u64,
        stage_us: impl Fn(u64) -> Option<[Option<u64>; 3]>,
    ) -> Timing {
        let mut t = Timing::new(0.001);
        for tick in 0..n {
            let fb_ns = feedback_ns(tick);
            let seq = match restart {
                Some(r) if tick >= r => tick - r + 1,
                _ => tick + 1,
            };
            t.feedback(&Feedback {
                stamp: stamp(tick, seq, fb_ns, Source::Link),
                ..Feedback::default()
            });
            let Some([Some(plan), Some(joints), link]) = stage_us(tick) else {
                continue;
            };
            let plan_ns = fb_ns + plan * 1000;
            let joints_ns = plan_ns + joints * 1000;
            t.plan(&Plan {
                stamp: stamp(tick, seq, plan_ns, Source::Planner),
                feedback_seq: seq,
                ..Plan::default()
            });
            t.joints(&Joints {
                stamp: stamp(tick, seq, joints_ns, Source::Servo),
                plan_seq: seq,
                feedback_seq: seq,
                ..Joints::default()
            });
            if let Some(link) = link {
                t.status(&Status {
                    stamp: stamp(tick, seq, joints_ns + link * 1000, Source::Link),
                    ..Status::default()
                });
            }
        }
        t
    }

    fn all(plan: u64, joints: u64, link: u64) -> Option<[Option<u64>; 3]> {
        Some([Some(plan), Some(joints), Some(link)])
    }

    #[test]
    fn stages_add_up_per_tick_and_percentiles_are_nearest_rank() {
        let p = run(1000, |tick| all(10 + tick % 10, 20, 5)).profile("real-time");
        assert_eq!(p.ticks, 1000);
        assert_eq!(p.deadline_misses, 0);
        let e2e = &p.stages["feedback_to_joints"];
        assert_eq!(e2e.count, 1000);
        let near = |got: f64, want: f64| (got - want).abs() <= want / 2048.0;
        assert!(near(e2e.p50, 39.0) && e2e.max == 44.0, "{e2e:?}");
        let plan = &p.stages["feedback_to_plan"];
        assert_eq!((plan.count, plan.max), (1000, 19.0));
        assert!(near(plan.p50, 14.0) && near(plan.p90, 18.0), "{plan:?}");
        assert_eq!(p.stages["period_jitter"].max, 0.0);
        let mut v: Vec<f64> = (1..=1000).map(f64::from).collect();
        let q = Percentiles::of(&mut v);
        assert_eq!(
            (q.p50, q.p90, q.p99, q.p999, q.max),
            (500.0, 900.0, 990.0, 999.0, 1000.0)
        );
        assert_eq!(Percentiles::of(&mut []), Percentiles::default());
    }

    #[test]
    fn a_restart_that_counts_seqs_from_one_again_loses_no_tick() {
        let p = run_restarted(1000, Some(400), |_| all(10, 20, 5)).profile("real-time");
        assert_eq!(p.ticks, 1000);
        assert_eq!(p.stages["feedback_to_joints"].count, 1000);
        assert_eq!(p.deadline_misses, 0);
    }

    #[test]
    fn late_and_missing_joints_are_deadline_misses() {
        // Tick 100: the path takes 1.2 ms (late); tick 200: no plan at all; tick 300: the
        // Joints never reach the link.
        let t = run(400, |tick| match tick {
            100 => all(400, 400, 400),
            200 => None,
            300 => Some([Some(10), Some(10), None]),
            _ => all(10, 10, 10),
        });
        let p = t.profile("real-time");
        assert_eq!(p.deadline_misses, 3, "{p:?}");
        assert_eq!(p.missing_joints, 1);
        assert!(p.stages["feedback_to_joints"].max >= 1200.0);
        assert!(p.to_string().contains("deadline misses 3 (no joints 1)"));
        let svg = p.svg("x");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("feedback_to_plan (").count(), 1);
        // A run without a servo bus has no bus panel.
        assert_eq!(p.stages["bus"].p50, 0.0);
        assert!(!svg.contains(">bus ("), "an empty bus panel");
        // Every label, centred or not, within the figure's width.
        let width: f64 = 760.0;
        for piece in svg.split("<text x=\"").skip(1) {
            let x: f64 = piece
                .split('"')
                .next()
                .unwrap_or("0")
                .parse()
                .unwrap_or(0.0);
            assert!(
                x <= width - 15.0,
                "a label at x = {x} is cut at the right edge"
            );
        }
    }

    #[test]
    fn a_miss_while_the_machine_stalled_is_the_machines() {
        // Ticks 100 and 300 are late (1.2 ms); the probe saw the machine away during tick 100's
        // path only (tick n's Feedback is at 1 + n ms).
        let mut t = run(400, |tick| match tick {
            100 | 300 => all(400, 400, 400),
            _ => all(10, 10, 10),
        });
        t.stall(101_500_000, 900_000);
        t.stall(250_000_000, 300_000);
        let p = t.profile("real-time");
        assert_eq!(p.deadline_misses, 2);
        assert_eq!(
            p.attribution,
            Attribution {
                probed: true,
                machine_stalls: 2,
                stalled_misses: 1,
                stack_misses: 1,
            }
        );
        assert!(p.to_string().contains(
            "machine stalls 2; of the misses 1 came while the machine stalled, 1 the stack's"
        ));
        let svg = p.svg("x");
        assert_eq!(
            svg.matches(r#"class="stall""#).count(),
            2,
            "both stalls on the timeline"
        );
        assert!(svg.contains("control path over the run") && svg.ends_with("</svg>"));
        // Without a probe, nothing is the machine's.
        let p = run(400, |tick| match tick {
            100 => all(400, 400, 400),
            _ => all(10, 10, 10),
        })
        .profile("real-time");
        assert!(!p.attribution.probed && p.attribution.stack_misses == 1);
        assert!(p.to_string().contains("no stall probe"));
    }

    /// The vehicle was held up from 100.5 ms to 106 ms, so ticks 100-105 (due at 101-106 ms)
    /// come at 106.2 ms, back to back; the planner plans tick 100, skips 101-104 (it got them
    /// too late) and plans 105. The probe saw the machine away from 100.6 to 105.9 ms: the
    /// four skipped ticks were due within that stall, though they came after it, so their
    /// misses are the machine's.
    #[test]
    fn ticks_skipped_in_the_burst_after_a_stall_are_the_machines() {
        let feedback_ns = |tick: u64| match tick {
            100..=105 => 106_200_000 + (tick - 100) * 10_000,
            _ => 1_000_000 + tick * 1_000_000,
        };
        let burst = |tick: u64| match tick {
            101..=104 => None,
            _ => all(10, 10, 10),
        };
        let mut t = run_timed(200, None, feedback_ns, burst);
        t.stall(105_900_000, 5_300_000);
        let p = t.profile("real-time");
        assert_eq!((p.deadline_misses, p.missing_joints), (4, 4), "{p:?}");
        assert_eq!(
            p.attribution,
            Attribution {
                probed: true,
                machine_stalls: 1,
                stalled_misses: 4,
                stack_misses: 0,
            }
        );
        // The same burst with no stall seen: the stack's (the vehicle's clock was starved).
        let mut t = run_timed(200, None, feedback_ns, burst);
        t.probe_started();
        assert_eq!(t.profile("real-time").attribution.stack_misses, 4);
        // A skip in steady ticks long after the stall stays the stack's.
        let mut t = run(200, |tick| if tick == 150 { None } else { all(10, 10, 10) });
        t.stall(105_900_000, 5_300_000);
        assert_eq!(t.profile("real-time").attribution.stack_misses, 1);
    }

    #[test]
    fn a_tick_is_due_a_period_after_the_last_when_it_came_late_or_in_a_burst() {
        const P: u64 = 1_000_000;
        // On time (or early, or a little late): due when it came.
        assert_eq!(due_ns(10 * P, 9 * P, 9 * P, P), 10 * P);
        assert_eq!(due_ns(10 * P - 300_000, 9 * P, 9 * P, P), 10 * P - 300_000);
        // Late: a period after the last came.
        assert_eq!(due_ns(15 * P, 9 * P, 9 * P, P), 10 * P);
        // Catching up: a period after the last was due, never after it came.
        assert_eq!(due_ns(15 * P + 10, 15 * P, 10 * P, P), 11 * P);
        assert_eq!(due_ns(15 * P + 10, 15 * P, 15 * P, P), 15 * P + 10);
    }

    #[test]
    fn the_steps_inside_their_processes_are_measured_where_recorded() {
        let mut t = Timing::new(0.001);
        for tick in 0..10u64 {
            let fb = 1_000_000 * (tick + 1);
            t.feedback(&Feedback {
                stamp: stamp(tick, tick + 1, fb, Source::Link),
                ..Feedback::default()
            });
            t.plan(&Plan {
                stamp: stamp(tick, tick + 1, fb + 10_000, Source::Planner),
                feedback_seq: tick + 1,
                t_in_ns: fb + 6_000,
                ..Plan::default()
            });
            t.joints(&Joints {
                stamp: stamp(tick, tick + 1, fb + 25_000, Source::Servo),
                plan_seq: tick + 1,
                feedback_seq: tick + 1,
                t_in_ns: fb + 23_000,
                ..Joints::default()
            });
        }
        let p = t.profile("real-time");
        assert_eq!(p.stages["planner_step"].count, 10);
        assert_eq!(p.stages["planner_step"].max, 4.0);
        assert_eq!(p.stages["servo_step"].max, 2.0);
        // A recording from before the step times has none.
        let p = run(10, |_| all(10, 20, 5)).profile("real-time");
        assert_eq!(p.stages["planner_step"].count, 0);
    }

    #[test]
    fn memory_is_bounded_by_the_window_and_order_within_it_does_not_matter() {
        let t = run(3 * WINDOW_TICKS + 7, |_| all(10, 20, 5));
        assert!(t.open.len() as u64 <= WINDOW_TICKS + 1, "{}", t.open.len());
        let p = t.profile("lockstep");
        assert_eq!(p.ticks as u64, 3 * WINDOW_TICKS + 7);
        assert_eq!(p.stages["feedback_to_joints"].count, p.ticks);
        // A tick's samples in reverse order (its Joints first) are matched all the same.
        let mut t = Timing::new(0.001);
        for tick in 0..100u64 {
            let fb = 1_000_000 * (tick + 1);
            t.status(&Status {
                stamp: stamp(tick, tick + 1, fb + 30_000, Source::Link),
                ..Status::default()
            });
            t.joints(&Joints {
                stamp: stamp(tick, tick + 1, fb + 25_000, Source::Servo),
                plan_seq: tick + 1,
                feedback_seq: tick + 1,
                ..Joints::default()
            });
            t.plan(&Plan {
                stamp: stamp(tick, tick + 1, fb + 10_000, Source::Planner),
                feedback_seq: tick + 1,
                ..Plan::default()
            });
            t.feedback(&Feedback {
                stamp: stamp(tick, tick + 1, fb, Source::Link),
                ..Feedback::default()
            });
        }
        let p = t.profile("lockstep");
        assert_eq!(p.stages["feedback_to_joints"].count, 100);
        assert_eq!(p.stages["feedback_to_joints"].max, 30.0);
        assert_eq!(p.deadline_misses, 0);
    }
}
