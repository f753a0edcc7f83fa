//! `hexapod profile FILE.mcap`: where the time of a tick goes, from the stamps of a recording.
//!
//! Every sample carries the CLOCK_MONOTONIC time it was published, and every output names the
//! inputs it used (Plan: its Feedback seq; Joints: its Plan and Feedback seqs; the link's
//! Status(n): the time Joints(n) arrived there), so each stage of each tick is measured exactly:
//!
//! * `feedback_to_plan`: link publishes Feedback(n) -> planner publishes Plan(n) (hop 1 + step),
//! * `plan_to_joints`: -> servo publishes Joints(n) (hop 2 + servo),
//! * `joints_to_link`: -> the link has Joints(n) (hop 3),
//! * `feedback_to_joints`: the whole control path, Feedback(n) published to Joints(n) at the link
//!   (to Joints(n) published where the recording has no link Status),
//! * `period_jitter`: |interval between consecutive Feedback - dt|.
//!
//! A deadline miss is a tick whose Joints did not reach the link within one period of its
//! Feedback (the vehicle then steps on old drives), or never did.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use hexapod_recording::recording::{RecordedRun, RecordingError, Sample};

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

/// The samples of one stage, us.
#[derive(Clone, Debug, Default)]
pub struct Stage {
    /// Name as printed.
    pub name: &'static str,
    /// One value per tick, us.
    pub samples_us: Vec<f64>,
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
    /// The per-tick samples (not in the JSON).
    #[serde(skip)]
    pub samples: Vec<Stage>,
    /// What was profiled (the file's name in the text; not in the JSON).
    #[serde(skip)]
    pub name: String,
}

/// Stage names, in path order.
pub const STAGES: [&str; 5] = [
    "feedback_to_plan",
    "plan_to_joints",
    "joints_to_link",
    "feedback_to_joints",
    "period_jitter",
];

/// The timing of one Feedback.
#[derive(Clone, Copy, Debug)]
struct FeedbackTime {
    tick: u64,
    seq: u64,
    t_pub_ns: u64,
}

/// The timing of one Plan.
#[derive(Clone, Copy, Debug)]
struct PlanTime {
    tick: u64,
    seq: u64,
    feedback_seq: u64,
    t_pub_ns: u64,
}

/// The timing of one Joints.
#[derive(Clone, Copy, Debug)]
struct JointsTime {
    tick: u64,
    plan_seq: u64,
    feedback_seq: u64,
    t_pub_ns: u64,
}

/// The stamps of a run, collected live (`hexapod run`) or from a recording, compactly.
#[derive(Clone, Debug, Default)]
pub struct Timing {
    feedback: Vec<FeedbackTime>,
    plans: Vec<PlanTime>,
    joints: Vec<JointsTime>,
    /// Tick -> when its Joints arrived at the link (the link's Status).
    link_rx: BTreeMap<u64, u64>,
}

impl Timing {
    /// Adds a Feedback.
    pub fn feedback(&mut self, f: &hexapod_ipc_types::Feedback) {
        self.feedback.push(FeedbackTime {
            tick: f.stamp.tick,
            seq: f.stamp.seq,
            t_pub_ns: f.stamp.t_pub_ns,
        });
    }

    /// Adds a Status; the link's say when a tick's Joints arrived there.
    pub fn status(&mut self, s: &hexapod_ipc_types::Status) {
        if s.stamp.source == hexapod_ipc_types::Source::Link as u32 {
            self.link_rx.entry(s.stamp.tick).or_insert(s.stamp.t_pub_ns);
        }
    }

    /// Adds a Plan.
    pub fn plan(&mut self, p: &hexapod_ipc_types::Plan) {
        self.plans.push(PlanTime {
            tick: p.stamp.tick,
            seq: p.stamp.seq,
            feedback_seq: p.feedback_seq,
            t_pub_ns: p.stamp.t_pub_ns,
        });
    }

    /// Adds a Joints.
    pub fn joints(&mut self, j: &hexapod_ipc_types::Joints) {
        self.joints.push(JointsTime {
            tick: j.stamp.tick,
            plan_seq: j.plan_seq,
            feedback_seq: j.feedback_seq,
            t_pub_ns: j.stamp.t_pub_ns,
        });
    }

    /// The profile of the stamps collected.
    pub fn profile(&self, dt_s: f64, mode: &str) -> Profile {
        // By (seq, tick): a restarted service counts its seq from 1 again.
        let feedback: BTreeMap<(u64, u64), FeedbackTime> = self
            .feedback
            .iter()
            .map(|f| ((f.seq, f.tick), *f))
            .collect();
        let plans: BTreeMap<(u64, u64), PlanTime> =
            self.plans.iter().map(|p| ((p.seq, p.tick), *p)).collect();
        let link_rx = &self.link_rx;
        let us = |later: u64, earlier: u64| later.saturating_sub(earlier) as f64 / 1e3;
        let stage = |name| Stage {
            name,
            samples_us: Vec::new(),
        };
        let (mut fb_plan, mut plan_joints, mut joints_link, mut e2e, mut jitter) = (
            stage(STAGES[0]),
            stage(STAGES[1]),
            stage(STAGES[2]),
            stage(STAGES[3]),
            stage(STAGES[4]),
        );
        for p in plans.values() {
            if let Some(f) = feedback.get(&(p.feedback_seq, p.tick)) {
                fb_plan.samples_us.push(us(p.t_pub_ns, f.t_pub_ns));
            }
        }
        // Feedback tick -> the control path's time for it, to the link (or to the servo).
        let mut done: BTreeMap<u64, f64> = BTreeMap::new();
        let mut has_joints = std::collections::BTreeSet::new();
        for j in &self.joints {
            let Some(f) = feedback.get(&(j.feedback_seq, j.tick)) else {
                continue;
            };
            has_joints.insert(f.tick);
            if let Some(p) = plans.get(&(j.plan_seq, j.tick)) {
                plan_joints.samples_us.push(us(j.t_pub_ns, p.t_pub_ns));
            }
            let end = match link_rx.get(&j.tick) {
                Some(&rx) => {
                    joints_link.samples_us.push(us(rx, j.t_pub_ns));
                    rx
                }
                None if link_rx.is_empty() => j.t_pub_ns,
                // Never at the link (it was gone, or the run ended first).
                None => continue,
            };
            let total = us(end, f.t_pub_ns);
            done.entry(f.tick).or_insert(total);
            e2e.samples_us.push(total);
        }
        // One Feedback per tick (a restarted link may send a tick again: the first counts).
        let mut first: BTreeMap<u64, &FeedbackTime> = BTreeMap::new();
        for f in feedback.values() {
            first
                .entry(f.tick)
                .and_modify(|e| {
                    if f.t_pub_ns < e.t_pub_ns {
                        *e = f;
                    }
                })
                .or_insert(f);
        }
        let by_tick: Vec<&FeedbackTime> = first.into_values().collect();
        for w in by_tick.windows(2) {
            if w[1].tick == w[0].tick + 1 {
                let period = us(w[1].t_pub_ns, w[0].t_pub_ns);
                jitter.samples_us.push((period - dt_s * 1e6).abs());
            }
        }
        let last_tick = by_tick.last().map_or(0, |f| f.tick);
        let deadline_us = dt_s * 1e6;
        let (mut deadline_misses, mut missing_joints) = (0, 0);
        for f in &by_tick {
            match done.get(&f.tick) {
                Some(&t) if t > deadline_us => deadline_misses += 1,
                Some(_) => {}
                // The run may end before the last tick's Joints are at the link.
                None if f.tick == last_tick => {}
                None => {
                    deadline_misses += 1;
                    missing_joints += usize::from(!has_joints.contains(&f.tick));
                }
            }
        }
        // Sorted in place by the percentiles (the histograms do not care about order).
        let mut samples = vec![fb_plan, plan_joints, joints_link, e2e, jitter];
        let stages = samples
            .iter_mut()
            .map(|s| (s.name, Percentiles::of(&mut s.samples_us)))
            .collect();
        Profile {
            mode: mode.to_owned(),
            dt_s,
            ticks: by_tick.len(),
            stages,
            deadline_misses,
            missing_joints,
            samples,
            name: String::new(),
        }
    }
}

/// Profiles a decoded recording.
pub fn profile(run: &RecordedRun) -> Result<Profile, RecordingError> {
    let dt_s = run.dt_s()?;
    let mut timing = Timing::default();
    for (_, s) in &run.samples {
        match s {
            Sample::Feedback(f) => timing.feedback(f),
            Sample::Plan(p) => timing.plan(p),
            Sample::Joints(j) => timing.joints(j),
            Sample::Status(st) => timing.status(st),
            _ => {}
        }
    }
    if timing.feedback.is_empty() {
        return Err(run.content("no feedback to profile"));
    }
    Ok(timing.profile(dt_s, run.run.get("mode").map_or("", String::as_str)))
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
        let _ = writeln!(
            out,
            "  stage, us            count      p50      p90      p99    p99.9      max"
        );
        for name in STAGES {
            let p = &self.stages[name];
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
        let (w, panel_h, left, top) = (760.0, 120.0, 70.0, 40.0);
        let plot_w = w - left - 20.0;
        let h = top + panel_h * STAGES.len() as f64 + 40.0;
        let all: Vec<f64> = self
            .samples
            .iter()
            .flat_map(|s| s.samples_us.iter().copied())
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
        for (i, stage) in self.samples.iter().enumerate() {
            let y0 = top + panel_h * i as f64;
            let base = y0 + panel_h - 25.0;
            let mut counts = vec![0usize; bins];
            for &v in &stage.samples_us {
                let f = (v.max(lo).log10() - l0) / (l1 - l0);
                counts[((f * bins as f64) as usize).min(bins - 1)] += 1;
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
                stage.name,
                self.stages[stage.name].p50,
                self.stages[stage.name].p99,
                self.stages[stage.name].max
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
            if stage.name != "period_jitter" {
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
            r##"<text x="{}" y="{}" font-size="12" text-anchor="middle">us per tick (log scale); dashed: the period (deadline); bar height: log count</text></svg>"##,
            left + plot_w / 2.0,
            h - 8.0
        );
        s
    }
}

/// Loads, profiles and optionally plots a recording.
pub fn profile_file(path: &Path) -> Result<Profile, RecordingError> {
    let mut p = profile(&RecordedRun::load(path)?)?;
    p.name = path.display().to_string();
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 kHz run of `n` ticks where each stage takes the given us.
    fn run(n: u64, stage_us: impl Fn(u64) -> Option<[u64; 3]>) -> Timing {
        run_restarted(n, None, stage_us)
    }

    /// The same with every service restarted at tick `restart` (its seqs from 1 again).
    fn run_restarted(
        n: u64,
        restart: Option<u64>,
        stage_us: impl Fn(u64) -> Option<[u64; 3]>,
    ) -> Timing {
        let mut t = Timing::default();
        for tick in 0..n {
            let fb_ns = 1_000_000 + tick * 1_000_000;
            let seq = match restart {
                Some(r) if tick >= r => tick - r + 1,
                _ => tick + 1,
            };
            t.feedback.push(FeedbackTime {
                tick,
                seq,
                t_pub_ns: fb_ns,
            });
            let Some([plan, joints, link]) = stage_us(tick) else {
                continue;
            };
            let plan_ns = fb_ns + plan * 1000;
            let joints_ns = plan_ns + joints * 1000;
            t.plans.push(PlanTime {
                tick,
                seq,
                feedback_seq: seq,
                t_pub_ns: plan_ns,
            });
            t.joints.push(JointsTime {
                tick,
                plan_seq: seq,
                feedback_seq: seq,
                t_pub_ns: joints_ns,
            });
            t.link_rx.insert(tick, joints_ns + link * 1000);
        }
        t
    }

    #[test]
    fn stages_add_up_per_tick_and_percentiles_are_nearest_rank() {
        let p = run(1000, |tick| Some([10 + tick % 10, 20, 5])).profile(0.001, "real-time");
        assert_eq!(p.ticks, 1000);
        assert_eq!(p.deadline_misses, 0);
        let e2e = &p.stages["feedback_to_joints"];
        assert_eq!(e2e.count, 1000);
        assert_eq!((e2e.p50, e2e.max), (39.0, 44.0));
        let plan = &p.stages["feedback_to_plan"];
        assert_eq!(
            (plan.count, plan.p50, plan.p90, plan.max),
            (1000, 14.0, 18.0, 19.0)
        );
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
        let p = run_restarted(1000, Some(400), |_| Some([10, 20, 5])).profile(0.001, "real-time");
        assert_eq!(p.ticks, 1000);
        assert_eq!(p.stages["feedback_to_joints"].count, 1000);
        assert_eq!(p.deadline_misses, 0);
    }

    #[test]
    fn late_and_missing_joints_are_deadline_misses() {
        // Tick 100: the path takes 1.2 ms (late); tick 200: no plan at all; tick 300: the
        // Joints never reach the link.
        let mut t = run(400, |tick| match tick {
            100 => Some([400, 400, 400]),
            200 => None,
            _ => Some([10, 10, 10]),
        });
        t.link_rx.remove(&300);
        let p = t.profile(0.001, "real-time");
        assert_eq!(p.deadline_misses, 3, "{p:?}");
        assert_eq!(p.missing_joints, 1);
        assert!(p.stages["feedback_to_joints"].max >= 1200.0);
        assert!(p.to_string().contains("deadline misses 3 (no joints 1)"));
        let svg = p.svg("x");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("feedback_to_plan (").count(), 1);
    }
}
