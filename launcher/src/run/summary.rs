//! The end of a run: what it did, what went wrong, and how it is said (`hexapod run`'s
//! summary, its `--json`, its exit status).

use std::path::PathBuf;

use crate::fault::Fault;
use hexapod_clock::Pace;

use hexapod_ipc_types::{Plan, Truth};
use serde::Serialize;

use super::*;

/// What a run did: the summary `hexapod run` prints (as text, or as JSON with `--json`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunSummary {
    /// Ticks run.
    pub ticks: u64,
    /// Horizontal distance the body travelled (truth), m.
    pub distance_m: f64,
    /// Smallest static margin the plans reported, m.
    pub min_static_margin_m: f64,
    /// Smallest ESM the plans reported, m.
    pub min_esm_m: f64,
    /// Every warning bit seen.
    pub warnings: u32,
    /// SpecialSections.
    pub special_sections: u64,
    /// Whether the vehicle tipped over.
    pub tipped_over: bool,
    /// The tick of the first truth that had it tipped over.
    pub tipped_at_tick: Option<u64>,
    /// Faults (services that died, stalls).
    pub faults: Vec<String>,
    /// Times the control path fell behind the vehicle by more than the late limit (a hung or
    /// starved service), each an Event in the recording.
    pub late_episodes: u32,
    /// Services restarted by the supervision policy: (service, count).
    pub restarts: Vec<(String, u32)>,
    /// Stopped by Ctrl-C (SIGINT) or SIGTERM before the end, or by closing the console.
    pub interrupted: bool,
    /// The operator closed the console before the end.
    pub console_closed: bool,
    /// The control path per tick, Feedback published to Joints at the link: median, us.
    pub latency_p50_us: f64,
    /// Its 99th percentile, us.
    pub latency_p99_us: f64,
    /// Ticks whose Joints came after the period.
    pub deadline_misses: Option<usize>,
    /// The run's timing profile (stages, jitter, deadline misses).
    #[serde(skip)]
    pub profile: Option<hexapod_analysis::profile::Profile>,
    /// Messages recorded.
    pub messages: u64,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The recording, if any (its first file when it was split).
    pub recording: Option<PathBuf>,
    /// Files of the recording (more than one when split: `[recording] split_mb`).
    pub recording_parts: u32,
    /// Of them, the oldest deleted to keep the series within `[recording] max_total_mb`.
    pub recording_rotated: u32,
    /// The flight recorder's snapshots (`[recording] mode = "snapshot"`).
    pub snapshots: Vec<crate::snapshot::Written>,
    /// The run recorded as a flight recorder.
    pub snapshot_mode: bool,
    /// The most the flight recorder held in memory at once, bytes.
    pub snapshot_held_peak_bytes: u64,
    /// The recorder failed (a full disk, a device gone): the recording is lost from this tick.
    pub recording_lost_from_tick: Option<u64>,
    /// Why.
    pub recording_error: Option<String>,
    /// The link's counts at its last Status: frames dropped (or bus answers bad), watchdog
    /// stops (drives off for want of Joints).
    pub link_dropped: u64,
    /// Watchdog stops of the link.
    pub link_watchdog_stops: u64,
    /// Times the vehicle (or its line) went silent for a second or more.
    pub vehicle_silent: u32,
    /// Times the link flagged its Feedback stale (a silent servo bus) and the planner held.
    pub feedback_stale: u32,
    /// Events the launcher could not send (each logged).
    pub unsent_events: u64,
    /// Samples lost on the way to the recorder (it was starved and a subscriber's buffer
    /// overflowed), each an Event in the recording.
    pub recording_gaps: Vec<hexapod_recording::gaps::Gap>,
    /// How the run was paced.
    #[serde(skip)]
    pub pace: Option<Pace>,
}

impl RunSummary {
    /// The summary of a run of `opts` before it starts: no margin seen yet.
    pub(crate) fn of(opts: &RunOptions) -> RunSummary {
        RunSummary {
            min_static_margin_m: f64::INFINITY,
            min_esm_m: f64::INFINITY,
            recording: opts.record.clone(),
            pace: Some(opts.pace()),
            ..RunSummary::default()
        }
    }

    /// A plan of the run.
    pub(crate) fn plan(&mut self, m: &Plan) {
        // A real vehicle's tip is the planner's TIPPED (its status word or attitude sensor).
        if hexapod_ipc_types::Warnings(m.warnings).has(hexapod_ipc_types::Warnings::TIPPED)
            && !self.tipped_over
        {
            self.tipped_over = true;
            self.tipped_at_tick = Some(m.stamp.tick);
        }
        if m.has_stability == 1 {
            self.min_static_margin_m = self.min_static_margin_m.min(m.static_margin_m);
            self.min_esm_m = self.min_esm_m.min(m.esm_m);
        }
        self.warnings |= m.warnings;
        self.special_sections = self.special_sections.max(m.special_count);
    }

    /// The vehicle's truth, against where it started.
    pub(crate) fn truth(&mut self, m: &Truth, start_xy: &mut Option<(f64, f64)>) {
        let p = (m.position_world_m.x, m.position_world_m.y);
        let start = *start_xy.get_or_insert(p);
        self.distance_m = self
            .distance_m
            .max(((p.0 - start.0).powi(2) + (p.1 - start.1).powi(2)).sqrt());
        if m.tipped_over != 0 && !self.tipped_over {
            self.tipped_over = true;
            self.tipped_at_tick = Some(m.stamp.tick);
        }
    }

    /// Why the run failed, if it did: its faults, or a vehicle that tipped over (a run that
    /// ends with the vehicle on its side is no success, even without a fault of the graph).
    pub fn failure(&self) -> Option<String> {
        let mut causes: Vec<String> = self.faults.clone();
        if let Some(t) = self.tipped_at_tick {
            causes.push(format!("the vehicle tipped over (at tick {t})"));
        }
        if let (Some(t), Some(why)) = (self.recording_lost_from_tick, &self.recording_error)
            && !self.faults.iter().any(|f| Fault::is_recorder(f))
        {
            causes.push(format!("the recording is lost from tick {t}: {why}"));
        }
        if let Some(first) = self.recording_gaps.first() {
            let lost: u64 = self.recording_gaps.iter().map(|g| g.lost).sum();
            causes.push(format!(
                "the recorder lost {lost} samples in {} gaps (the first: {first})",
                self.recording_gaps.len()
            ));
        }
        (!causes.is_empty()).then(|| causes.join("; "))
    }
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "hexapod run: {} ticks in {:.1} s ({})",
            self.ticks,
            self.wall_s,
            match self.pace {
                Some(Pace::Lockstep) => "lockstep",
                _ => "real time",
            }
        )?;
        writeln!(
            f,
            "  distance walked {:.3} m, tipped over: {}",
            self.distance_m, self.tipped_over
        )?;
        writeln!(
            f,
            "  min static margin {:.1} mm, min ESM {:.1} mm",
            self.min_static_margin_m * 1e3,
            self.min_esm_m * 1e3
        )?;
        writeln!(
            f,
            "  warnings {}; SpecialSections {}, faults {:?}, restarts {:?}{}",
            warning_words(self.warnings),
            self.special_sections,
            self.faults,
            self.restarts,
            if self.console_closed {
                ", console closed"
            } else if self.interrupted {
                ", interrupted"
            } else {
                ""
            }
        )?;
        writeln!(
            f,
            "  control path feedback -> joints at the link: p50 {:.0} us, p99 {:.0} us, deadline misses {}",
            self.latency_p50_us,
            self.latency_p99_us,
            self.deadline_misses.unwrap_or(0)
        )?;
        writeln!(
            f,
            "  link: {} frames dropped, {} watchdog stops; vehicle silent {} times; feedback stale {} times",
            self.link_dropped, self.link_watchdog_stops, self.vehicle_silent, self.feedback_stale
        )?;
        for g in &self.recording_gaps {
            writeln!(f, "  {g}")?;
        }
        if let (Some(t), Some(why)) = (self.recording_lost_from_tick, &self.recording_error) {
            writeln!(f, "  RECORDING LOST from tick {t}: {why}")?;
        }
        if self.unsent_events > 0 {
            writeln!(f, "  {} events could not be sent", self.unsent_events)?;
        }
        if self.snapshot_mode {
            return self.fmt_snapshots(f);
        }
        self.fmt_recording(f)
    }
}

impl RunSummary {
    /// The flight recorder's lines: what it held, and each snapshot written.
    fn fmt_snapshots(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  flight recorder: at most {:.1} MB held",
            self.snapshot_held_peak_bytes as f64 / f64::from(1u32 << 20)
        )?;
        if self.snapshots.is_empty() {
            return writeln!(
                f,
                "  flight recorder: nothing asked for a snapshot, nothing written"
            );
        }
        for w in &self.snapshots {
            writeln!(
                f,
                "  snapshot {} ({} messages, ticks {} on; {}): {}",
                w.path.display(),
                w.messages,
                w.first_tick,
                match w.first_replayable_tick {
                    Some(t) => format!("replay --check from tick {t}"),
                    None => "no checkpoint: not replayable".to_owned(),
                },
                w.reason
            )?;
        }
        Ok(())
    }

    /// The recording's line: where it is, and in how many files.
    fn fmt_recording(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.recording {
            Some(r) => writeln!(
                f,
                "  recording {} ({} messages{})",
                r.display(),
                self.messages,
                if self.recording_rotated > 0 {
                    format!(
                        ", in {} files from the oldest kept: {} older ones rotated away (max_total_mb)",
                        self.recording_parts - self.recording_rotated,
                        self.recording_rotated
                    )
                } else if self.recording_parts > 1 {
                    format!(
                        ", in {} files: the first and its .partNNN.mcap",
                        self.recording_parts
                    )
                } else {
                    String::new()
                }
            ),
            None => writeln!(f, "  not recorded"),
        }
    }
}

/// The end of a run: the control path's latency from its timing profile.
pub(crate) fn summarise(
    s: &mut RunSummary,
    timing: &hexapod_analysis::profile::Timing,
    opts: &RunOptions,
) {
    let profile = timing.profile(opts.pace().name());
    let e2e = &profile.stages["feedback_to_joints"];
    s.latency_p50_us = e2e.p50;
    s.latency_p99_us = e2e.p99;
    s.deadline_misses = Some(profile.deadline_misses);
    s.profile = Some(profile);
}

/// The warnings a run raised, in the operator's words ("none" for none); a SpecialSection is
/// counted on its own, not listed as a warning.
fn warning_words(bits: u32) -> String {
    let texts =
        hexapod_ipc_types::Warnings(bits & !hexapod_ipc_types::Warnings::SPECIAL_SECTION).texts();
    if texts.is_empty() {
        "none".to_owned()
    } else {
        texts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_keeps_the_worst_of_the_plans_and_the_truth() {
        let mut s = RunSummary {
            min_static_margin_m: f64::INFINITY,
            ..RunSummary::default()
        };
        let mut plan = Plan {
            has_stability: 1,
            static_margin_m: 0.1,
            warnings: 0b10,
            ..Plan::default()
        };
        s.plan(&plan);
        plan.static_margin_m = 0.2;
        plan.warnings = 0b01;
        s.plan(&plan);
        assert_eq!(s.min_static_margin_m, 0.1);
        assert_eq!(s.warnings, 0b11);
        let mut start = None;
        let mut t = Truth::default();
        s.truth(&t, &mut start);
        t.position_world_m.x = 3.0;
        t.position_world_m.y = 4.0;
        s.truth(&t, &mut start);
        t.position_world_m.x = 0.0;
        t.position_world_m.y = 0.0;
        s.truth(&t, &mut start);
        assert_eq!(s.distance_m, 5.0, "the farthest from the start");
        // The summary's JSON has the keys scripts read.
        let json = serde_json::to_value(&s).unwrap();
        for key in [
            "ticks",
            "latency_p50_us",
            "deadline_misses",
            "recording",
            "restarts",
        ] {
            assert!(json.get(key).is_some(), "{key}");
        }
        assert!(json.get("profile").is_none());
    }

    #[test]
    fn the_summary_says_the_warnings_in_words() {
        use hexapod_ipc_types::Warnings;
        assert_eq!(super::warning_words(0), "none");
        assert_eq!(
            super::warning_words(
                Warnings::SPECIAL_SECTION | Warnings::UNSTABLE | Warnings::at_limit(1)
            ),
            "UNSTABLE, AT-LIMIT 2"
        );
    }
}
