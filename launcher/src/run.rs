//! `hexapod run`: the process graph (docs/architecture.md). The launcher spawns the services of
//! the graph spec ([`crate::graph_spec`]): the simulated vehicle (which opens the pseudo-terminal), the link driver on it, the planner, the servo and
//! the input service, each a separate process in this run's own iceoryx2 prefix; records every
//! topic to MCAP; stops the graph at the end of the scenario; and summarizes the run.
//!
//! Supervision: a control service that exits before the end is restarted with a doubling
//! backoff (`[supervision] policy = "restart"`, up to `max_restarts`), or stops the graph
//! (`"stop"`); the simulated vehicle is never restarted. Lockstep runs are exactly
//! deterministic: the simulator answers each drive frame at once, and stops integrating at the
//! scenario's end tick.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::fault::Fault;
use anyhow::{Context as _, bail};
use hexapod_clock::{Clock, Pace};
use hexapod_input::Timeline;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Event, EventKind, Plan, Source, Stamp, Status, Truth};
use hexapod_runtime::graph::{
    Graph, GraphError, Pub, clean_stale_prefix, pin_thread, remove_prefix_leftovers,
};
use hexapod_runtime::idle_poll::IdlePoller;
use hexapod_runtime::monotonic_ns;
use hexapod_runtime::stall_probe::{ProbeOptions, Stall, StallProbe};
use serde::Serialize;

use crate::drain::{Drain, DrainOptions};
use crate::events::Events;
use crate::graph_config::{Ipc, OnRecordError, Scheduling, Supervision};
use crate::graph_spec::{self, Launch};
use crate::record::Loop;
use crate::recording_file::RecordingFile;
use crate::supervisor::{Services, event};
use hexapod_recording::recorder::Recorder;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The scenario file.
    pub scenario: PathBuf,
    /// How the run's ticks are paced (its period is `dt_s`).
    pub pace: Pace,
    /// The recording to write; `None` runs unrecorded (to measure what recording costs).
    pub record: Option<PathBuf>,
    /// An existing recording at `record` may be replaced.
    pub overwrite: bool,
    /// The graph file the run was configured from (never recorded over).
    pub config: Option<PathBuf>,
    /// What a write error of the recorder does.
    pub on_record_error: OnRecordError,
    /// Start a new file of the recording at about this size (`[recording] split_mb`).
    pub split_bytes: Option<u64>,
    /// ... and every this many seconds of ticks (`[recording] split_s`).
    pub split_s: Option<f64>,
    /// Keep the series under this many bytes, deleting its oldest parts
    /// (`[recording] max_total_mb`).
    pub max_total_bytes: Option<u64>,
    /// A flight recorder keeping this many seconds instead of a continuous recording
    /// (`[recording] mode = "snapshot"`, `snapshot_s`).
    pub snapshot_s: Option<f64>,
    /// Run this many ticks instead of the scenario's duration.
    pub ticks: Option<u64>,
    /// The console's run: once the operator has taken over from the script (a Command of
    /// another driver), it goes on past the script's end until the console closes; untaken, it
    /// ends with the script. The simulator and the input then run without an end of their own.
    pub open_end: bool,
    /// Tick period, s.
    pub dt_s: f64,
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// Test aid: the simulator puts line noise on the wire before every Nth feedback frame.
    pub line_noise_every: Option<u64>,
    /// The serial device of a real vehicle; `None` runs the simulator on a pseudo-terminal.
    pub device: Option<String>,
    /// Baud rate of a real device.
    pub baud: u32,
    /// A servo bus instead of the OSU data link: its protocol, the robot's servo map, and what
    /// a servo fault does.
    pub bus: Option<(
        crate::graph_config::LinkProtocol,
        PathBuf,
        crate::graph_config::BusPolicy,
    )>,
    /// Test aid, on a simulated servo bus: servos on the map but not on the line.
    pub missing_servos: Vec<u8>,
    /// On a servo bus: when its Feedback is stale, and when its drives go off.
    pub stale: crate::graph_config::StaleLimits,
    /// What to do when a control service exits early.
    pub supervision: Supervision,
    /// The run's iceoryx2 prefix (default: unique per run).
    pub prefix: Option<String>,
    /// CPU placement of the processes.
    pub scheduling: Scheduling,
    /// How subscribers are woken (every process of the run uses the same).
    pub ipc: Ipc,
    /// The operator file for the input service (assignment, deadzone, gamepad mapping).
    pub operator: Option<PathBuf>,
    /// Let the input service read a gamepad.
    pub gamepad: bool,
    /// Open the operator console in this terminal (`hexapod-display`); closing it ends the run.
    pub console: bool,
    /// Serve the live Foxglove view at this HOST:PORT (`hexapod-foxglove`).
    pub foxglove: Option<String>,
    /// The Foxglove view takes teleop even when served off this machine.
    pub foxglove_network_teleop: bool,
    /// The services' log filter (`--log-level`, else `RUST_LOG`, else `info`).
    pub log_level: String,
    /// Record the 3D view (`/scene`, `/tf`, `/joint_states`) beside the graph's topics.
    pub view3d: bool,
}

impl RunOptions {
    /// The run's clock: its period and pace.
    pub fn clock(&self) -> Clock {
        Clock::new(self.dt_s, self.pace)
    }
}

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
            return Ok(());
        }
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

/// The run's recorder until it fails; then the tick from which the recording is lost.
pub(crate) struct Sink<'a> {
    rec: Option<Recorder<std::io::BufWriter<std::fs::File>>>,
    /// The recording's file (its partial file, lock and parts).
    file: Option<RecordingFile>,
    on_error: OnRecordError,
    lost: Option<(u64, String)>,
    /// Messages written before it failed, or into the parts finished.
    written: u64,
    /// Split into parts (by size, by ticks, or both), and what a new part is made from.
    split: Option<(Split, &'a RunOptions, &'a Setup)>,
    /// The first tick recorded into the part being written.
    part_first_tick: Option<u64>,
    /// The part's size at the last look, and the most it grew between two looks: the
    /// budget keeps that much room, so the series is within it between looks too.
    part_bytes_seen: (u64, u64),
    /// Lockstep: where the launcher tells the link how far it has drained (and recorded) the
    /// graph, so the link never runs more than `topics::RECORDER_LAG_TICKS` ahead of it.
    progress: Option<Pub<Status>>,
    /// The tick last told, and when.
    progress_tick: Option<(u64, Instant)>,
    /// The 3D view written beside the raw topics (`/scene`, `/tf`, `/joint_states`), a frame
    /// every this many ticks; none when not recording.
    view: Option<(hexapod_foxglove::View3d, u64)>,
    /// Sequence numbers of the 3D messages.
    view_seq: u32,
    /// `[recording] mode = "snapshot"`: the flight recorder holds what `rec` would write, and
    /// the run's options and setup its snapshots are opened with.
    flight: Option<(crate::snapshot::FlightRecorder, &'a RunOptions, &'a Setup)>,
}

/// The 3D view's frames a second in a recording (every tick at 100 Hz; a 1 kHz run keeps one
/// in ten).
const VIEW_HZ: f64 = 100.0;

/// How often the launcher repeats its lockstep progress when it has not moved.
const PROGRESS_REPEAT: Duration = Duration::from_millis(20);

/// Messages between two looks at the size of a part being written.
const SPLIT_CHECK_EVERY: u64 = 1024;

/// When a part of the recording is finished and the next begun (`[recording] split_mb`,
/// `split_s`), and what the series may hold in all (`max_total_mb`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Split {
    /// A part this many bytes long is finished.
    pub bytes: Option<u64>,
    /// A part is finished at the first sample this many ticks after its first.
    pub ticks: Option<u64>,
    /// The series' budget, bytes.
    pub budget_bytes: Option<u64>,
}

impl Split {
    /// The run's split, if it has one.
    pub(crate) fn of(opts: &RunOptions) -> Option<Split> {
        let ticks = opts
            .split_s
            .map(|s| ((s / opts.dt_s).round() as u64).max(1));
        (opts.split_bytes.is_some() || ticks.is_some()).then_some(Split {
            bytes: opts.split_bytes,
            ticks,
            budget_bytes: opts.max_total_bytes,
        })
    }
}

impl Sink<'_> {
    /// Lockstep: every sample up to the Joints of `tick` is drained (and recorded if recording).
    pub(crate) fn progress(&mut self, tick: u64) -> Result<(), GraphError> {
        let Some(p) = &self.progress else {
            return Ok(());
        };
        // Told again now and then though nothing moved: a link restarted meanwhile (its reader
        // new) learns where the launcher is, instead of waiting for news that never comes while
        // the graph waits for it.
        if self
            .progress_tick
            .is_some_and(|(t, at)| t >= tick && at.elapsed() < PROGRESS_REPEAT)
        {
            return Ok(());
        }
        self.progress_tick = Some((tick, Instant::now()));
        p.send(Status {
            stamp: Stamp {
                tick,
                seq: tick + 1,
                t_pub_ns: monotonic_ns(),
                source: Source::Launcher as u32,
                flags: 0,
            },
            service: Source::Launcher as u32,
            state: 1,
            ..Status::default()
        })
    }

    /// Records a message. A write error stops the recorder (what it wrote stays in the file)
    /// and is returned once, as the Event to publish; with `on_error = "stop"` it is a fault.
    /// The parts a split rotated away are returned as Events too.
    pub(crate) fn write<T: hexapod_ipc_types::Stamped>(
        &mut self,
        topic: topics::Topic<T>,
        msg: &T,
    ) -> Result<Vec<Event>, Fault> {
        if let Some((f, _, _)) = self.flight.as_mut() {
            let stamp = msg.stamp();
            let now = monotonic_ns();
            f.hold(
                crate::snapshot::Channel::Graph(topic.name()),
                stamp.tick,
                stamp.seq as u32,
                now,
                stamp.t_pub_ns,
                msg.to_cdr(),
            );
            return Ok(Vec::new());
        }
        let Some(r) = self.rec.as_mut() else {
            return Ok(Vec::new());
        };
        let tick = msg.stamp().tick;
        let why = match r.write(topic, msg, monotonic_ns()) {
            Ok(()) => match self.split_if_due(tick) {
                Ok(rotated) => return Ok(rotated),
                Err(e) => e.to_string(),
            },
            Err(e) => e.to_string(),
        };
        Ok(self.failed(tick, why)?.into_iter().collect())
    }

    /// Records a log line as `/log` (`foxglove.Log`) at `tick`. A log line is not worth a
    /// fault: one that cannot be written is left out (a raw topic's write reports the error).
    pub(crate) fn log(&mut self, line: &crate::service_log::LogLine, tick: u64) {
        let now = monotonic_ns();
        let _ = self.raw_out().put(
            crate::service_log::LOG_TOPIC,
            tick,
            now,
            line.encoded(tick, now),
        );
    }

    /// Where a raw channel's message goes now (see [`RawOut`]).
    fn raw_out(&mut self) -> RawOut<'_> {
        RawOut {
            rec: self.rec.as_mut(),
            flight: self.flight.as_mut().map(|(f, _, _)| f),
            seq: &mut self.view_seq,
        }
    }

    /// Feeds the 3D view a plan, feedback or truth (a no-op when not recording).
    pub(crate) fn view(&mut self, feed: impl FnOnce(&mut hexapod_foxglove::View3d)) {
        if let Some((v, _)) = self.view.as_mut() {
            feed(v);
        }
    }

    /// Writes the 3D frames of every plan whose feedback and truth are in. A write error
    /// stops the recorder as for a raw topic.
    pub(crate) fn write_view(&mut self) -> Result<Option<Event>, Fault> {
        let Some((view, every)) = self.view.as_mut() else {
            return Ok(None);
        };
        let now = monotonic_ns();
        let every = *every;
        let mut out = RawOut {
            rec: self.rec.as_mut(),
            flight: self.flight.as_mut().map(|(f, _, _)| f),
            seq: &mut self.view_seq,
        };
        // Each frame written (or held) as it is drawn: a backlog's frames are never held at
        // once.
        let written = view.draw_ready(
            now,
            |t| t % every == 0,
            |tick, messages| {
                for (topic, data) in messages {
                    out.put(topic, tick, now, data)
                        .map_err(|e| (tick, e.to_string()))?;
                }
                Ok(())
            },
        );
        match written {
            Ok(()) => Ok(None),
            Err((tick, why)) => self.failed(tick, why),
        }
    }

    /// The flight recorder takes a sample the loop took (its replay goes on, a fault is a
    /// trigger); a snapshot whose second after the trigger is in is written, and its Event
    /// returned.
    pub(crate) fn flight_take(&mut self, sample: &hexapod_recording::Sample) -> Option<Event> {
        let (f, _, _) = self.flight.as_mut()?;
        f.take(sample);
        if f.due() {
            return self.flight_write();
        }
        None
    }

    /// `hexapod snapshot` (SIGUSR1) asked for a snapshot at `tick`.
    pub(crate) fn flight_trigger(&mut self, tick: u64, reason: &str) {
        if let Some((f, _, _)) = self.flight.as_mut() {
            f.trigger(crate::snapshot::Trigger {
                tick,
                reason: reason.to_owned(),
            });
        }
    }

    /// Writes the flight recorder's pending snapshot, if any: its Event (written, or failed).
    pub(crate) fn flight_write(&mut self) -> Option<Event> {
        let (f, opts, setup) = self.flight.as_mut()?;
        if !f.pending() {
            return None;
        }
        let (opts, setup) = (*opts, *setup);
        Some(match f.write(|p| open_recording(p, opts, setup, 0)) {
            Ok(Some(w)) => event(
                w.trigger_tick,
                EventKind::SnapshotWritten,
                Source::Launcher,
                w.first_replayable_tick.map_or(-1, |t| t as i64),
                &format!("snapshot {} ({})", w.path.display(), w.reason),
            ),
            Ok(None) => return None,
            Err(e) => {
                let why = format!("{e:#}");
                tracing::error!(why, "flight recorder: the snapshot could not be written");
                self.lost = Some((0, why.clone()));
                event(
                    0,
                    EventKind::RecordingFailed,
                    Source::Launcher,
                    0,
                    &format!("snapshot not written: {why}"),
                )
            }
        })
    }

    /// The snapshots written.
    pub(crate) fn snapshots(&self) -> Vec<crate::snapshot::Written> {
        self.flight
            .as_ref()
            .map(|(f, _, _)| f.written().to_vec())
            .unwrap_or_default()
    }

    /// Where the recording was lost, and why, if the recorder failed.
    pub(crate) fn lost(&self) -> Option<(u64, String)> {
        self.lost.clone()
    }

    /// The recorder failed at `tick`: it is stopped, and the Event (or fault) returned.
    fn failed(&mut self, tick: u64, why: String) -> Result<Option<Event>, Fault> {
        self.written += self.rec.as_ref().map_or(0, Recorder::message_count);
        tracing::error!(tick, why, "hexapod run: the recorder stopped");
        self.rec = None;
        self.lost = Some((tick, why.clone()));
        match self.on_error {
            OnRecordError::Continue => Ok(Some(event(
                tick,
                EventKind::RecordingFailed,
                Source::Launcher,
                tick as i64,
                "recording failed; control goes on",
            ))),
            OnRecordError::Stop => Err(Fault::RecorderFailed { tick, why }),
        }
    }

    /// `[recording] split_mb`, `split_s`: once the part being written has grown to the size,
    /// or a sample of `tick` is the split's ticks after its first, it is finished (summary and
    /// index: a complete file) and put in place, and the next part begins with the run's
    /// metadata and attachments. Under `max_total_mb` (looked at with the size), the oldest
    /// parts go until the series fits: each one an Event (in the part being written).
    fn split_if_due(&mut self, tick: u64) -> anyhow::Result<Vec<Event>> {
        let (Some((split, opts, setup)), Some(file), Some(rec)) =
            (self.split, self.file.as_mut(), self.rec.as_ref())
        else {
            return Ok(Vec::new());
        };
        let first = *self.part_first_tick.get_or_insert(tick);
        let by_ticks = split.ticks.is_some_and(|n| tick >= first + n);
        // Sizes are looked at now and then, not at every message.
        let look = rec.message_count().is_multiple_of(SPLIT_CHECK_EVERY);
        let part_bytes = if look {
            std::fs::metadata(file.partial()).map_or(0, |m| m.len())
        } else {
            0
        };
        if look {
            let (seen, growth) = self.part_bytes_seen;
            self.part_bytes_seen = (part_bytes, growth.max(part_bytes.saturating_sub(seen)));
        }
        let by_bytes = look && split.bytes.is_some_and(|limit| part_bytes >= limit);
        if !by_ticks && !by_bytes && !look {
            return Ok(Vec::new());
        }
        if by_ticks || by_bytes {
            if let Some(done) = self.rec.take() {
                self.written += done.message_count();
                done.finish()?;
            }
            file.next_part()?;
            self.part_first_tick = Some(tick);
            self.part_bytes_seen.0 = 0;
            self.rec = Some(open_recording(
                file.partial(),
                opts,
                setup,
                file.parts() - 1,
            )?);
        }
        // The budget is kept as the part grows too, so the series stays within it by more
        // than a part's size only when one part alone is larger.
        Ok(self.rotate(tick))
    }

    /// Room the budget keeps for what the files do not show yet: the chunk in the writer's
    /// memory (at most a chunk's bytes uncompressed) and two looks' growth (the next look's,
    /// and the summary a part ends with).
    fn budget_room(&self) -> u64 {
        hexapod_recording::recorder::CHUNK_BYTES + 2 * self.part_bytes_seen.1
    }

    /// `[recording] max_total_mb`: the oldest parts go until the series fits with
    /// [`Sink::budget_room`] to spare; each one an Event.
    fn rotate(&mut self, tick: u64) -> Vec<Event> {
        let room = self.budget_room();
        let (Some((split, _, _)), Some(file)) = (self.split, self.file.as_mut()) else {
            return Vec::new();
        };
        let rotated = split
            .budget_bytes
            .map(|b| file.rotate(b.saturating_sub(room)))
            .unwrap_or_default();
        rotated
            .iter()
            .map(|r| {
                let name = r.path.file_name().map_or_else(
                    || r.path.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                tracing::debug!(part = %name, bytes = r.bytes, "recording: rotated away");
                event(
                    tick,
                    EventKind::RecordingRotated,
                    Source::Launcher,
                    r.bytes as i64,
                    &format!("rotated away {name} (max_total_mb)"),
                )
            })
            .collect()
    }

    /// The run is over: a last rotation before the part being written is finished, its
    /// Events written into that part (the graph is stopped; they go straight to the file).
    pub(crate) fn finish_within_budget(&mut self, tick: u64) {
        for e in self.rotate(tick) {
            if let Some(r) = self.rec.as_mut() {
                let _ = r.write(topics::EVENT, &e, monotonic_ns());
            }
        }
    }
}

/// Where the messages of the raw channels (the 3D view's, the log's) go: the flight
/// recorder holds them, or the recorder writes them, under one sequence of numbers.
struct RawOut<'a> {
    rec: Option<&'a mut Recorder<std::io::BufWriter<std::fs::File>>>,
    flight: Option<&'a mut crate::snapshot::FlightRecorder>,
    seq: &'a mut u32,
}

impl RawOut<'_> {
    /// One message of `topic` for `tick`, received at `now` (ns).
    fn put(
        &mut self,
        topic: &'static str,
        tick: u64,
        now: u64,
        data: Vec<u8>,
    ) -> Result<(), hexapod_recording::RecorderError> {
        if let Some(f) = self.flight.as_mut() {
            *self.seq = self.seq.wrapping_add(1);
            f.hold(
                crate::snapshot::Channel::Raw(topic),
                tick,
                *self.seq,
                now,
                now,
                data,
            );
            return Ok(());
        }
        let Some(rec) = self.rec.as_mut() else {
            return Ok(());
        };
        let Some(id) = rec.raw_channel(topic) else {
            return Ok(());
        };
        *self.seq = self.seq.wrapping_add(1);
        rec.write_raw(id, *self.seq, now, &data)
    }
}

/// What a run is made of before anything starts: its scenario, timeline and vehicle, its
/// iceoryx2 prefix and its work folder.
struct Setup {
    scenario_text: String,
    timeline: Timeline,
    vehicle_path: PathBuf,
    vehicle_text: String,
    prefix: String,
    work: PathBuf,
    /// `vehicle_path` is the vehicle file with the scenario's gait profile, to be written.
    vehicle_override: bool,
    /// The vehicle of `vehicle_text` (the 3D view's), and the simulator's terrain (none for a
    /// real vehicle).
    vehicle: hexapod_vehicle::Vehicle,
    terrain: Option<hexapod_sim::Terrain>,
}

impl Setup {
    fn prepare(opts: &RunOptions) -> anyhow::Result<Setup> {
        let scenario_text = hexapod_vehicle::config_file::read_text(&opts.scenario)
            .with_context(|| format!("reading {}", opts.scenario.display()))?;
        let scenario = hexapod_sim::Scenario::load(&opts.scenario)?;
        let mut timeline = Timeline::parse(&scenario_text, opts.dt_s)
            .with_context(|| format!("scenario {}", opts.scenario.display()))?;
        if let Some(n) = opts.ticks {
            if n == 0 {
                bail!("--ticks 0: a run is at least one tick");
            }
            timeline.end_tick = n;
        }
        if let Some(device) = &opts.device
            && !Path::new(device).exists()
        {
            anyhow::bail!(
                "serial device {device}: no such device (the graph file's [link] device)"
            );
        }
        let base = opts.scenario.parent().unwrap_or(Path::new("."));
        let mut vehicle_path = base.join(&scenario.file.vehicle);
        let mut vehicle_text = hexapod_vehicle::config_file::read_text(&vehicle_path)
            .with_context(|| format!("reading {}", vehicle_path.display()))?;
        let prefix = opts.prefix.clone().unwrap_or_else(|| {
            format!(
                "hexapod_{}_{}_",
                std::process::id(),
                monotonic_ns() % 1_000_000_000
            )
        });
        let work = crate::work_dir::WorkDir::path_for(&prefix)?;
        // The scenario's gait profile: the services get (and the recording keeps) the vehicle
        // file with it set, written into the run's work folder.
        let vehicle_override = match scenario.file.gait_profile.as_deref() {
            Some(name) => {
                let profile = hexapod_vehicle::GaitProfile::from_name(name)
                    .with_context(|| format!("gait_profile {name:?}"))?;
                vehicle_text = hexapod_vehicle::with_gait_profile(&vehicle_text, profile)
                    .map_err(anyhow::Error::msg)
                    .with_context(|| format!("{}", vehicle_path.display()))?;
                vehicle_path = work.join("vehicle.toml");
                true
            }
            None => false,
        };
        let vehicle = hexapod_vehicle::Vehicle::from_toml_str(
            &vehicle_text,
            &vehicle_path.display().to_string(),
        )?;
        if let Some((_, robot, _)) = &opts.bus {
            // A servo map is made for one vehicle's joints and limits.
            let map_vehicle = hexapod_dynamixel::ServoMap::vehicle_path(robot)?;
            let theirs = hexapod_vehicle::VehicleConfig::load(&map_vehicle)?;
            let ours = &vehicle.config().vehicle.name;
            if &theirs.vehicle.name != ours {
                bail!(
                    "servo map {} is for the vehicle {:?} ({}), but the scenario {} drives {ours:?}",
                    robot.display(),
                    theirs.vehicle.name,
                    map_vehicle.display(),
                    opts.scenario.display()
                );
            }
        }
        Ok(Setup {
            scenario_text,
            timeline,
            vehicle_path,
            vehicle_text,
            prefix,
            work,
            vehicle_override,
            vehicle,
            terrain: opts
                .device
                .is_none()
                .then(|| scenario.simulator.terrain().clone()),
        })
    }

    fn pty_file(&self) -> PathBuf {
        self.work.join("pty")
    }

    fn start_file(&self) -> PathBuf {
        self.work.join("start")
    }
}

/// Runs the graph on a scenario until its end: prepare, spawn (up to the start barrier),
/// record (with the lateness watch and supervision), summarise.
pub fn run(opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let started = Instant::now();
    // A closed terminal (SIGHUP) stops the graph in order and finishes the recording, like
    // Ctrl-C, instead of killing the launcher mid-record: SIGHUP is blocked (first, before any
    // thread exists, so no thread takes it) and read from a signal file descriptor each pass.
    // The services inherit the block; they are in process groups of their own and are never
    // sent one, except the console, which unblocks it.
    let hangup = hangup_signal();
    let snapshot_asked = snapshot_signal();
    if opts.snapshot_s.is_some()
        && (opts.split_bytes.is_some() || opts.split_s.is_some() || opts.max_total_bytes.is_some())
    {
        anyhow::bail!(
            "[recording] mode = \"snapshot\" writes snapshots of its last seconds, not a series: split_mb, split_s and max_total_mb are for mode = \"continuous\""
        );
    }
    if opts.max_total_bytes.is_some() && opts.split_bytes.is_none() && opts.split_s.is_none() {
        anyhow::bail!(
            "[recording] max_total_mb needs a series to rotate: set split_s or split_mb too"
        );
    }
    if opts.ipc.idle_poll() && opts.scheduling.control_cpus.is_empty() {
        // Polling every CPU with the services free to move stalled the graph here for seconds
        // (the simulator waited in the kernel on a pseudo-terminal's work item).
        bail!(
            "the idle poller keeps the control path's CPUs awake, and this graph has none: place it ([scheduling] split = true, or control_cpus)"
        );
    }
    if opts.scheduling.realtime {
        if opts.ipc.spin_us() > 0 {
            bail!(
                "real-time mode with a spinning wake-up ([ipc] spin_us = {}, --spin-us) would starve the lower-priority services on the control CPU (SCHED_FIFO yields only to its own priority): set spin_us = 0 (idle_poll = true keeps the CPU awake without that)",
                opts.ipc.spin_us()
            );
        }
        // Before anything starts: the permission for the highest priority, and the memlock limit.
        let top = [
            graph_spec::SIM,
            graph_spec::LINK,
            graph_spec::PLANNER,
            graph_spec::SERVO,
        ]
        .iter()
        .filter_map(|s| s.rt_priority)
        .chain([graph_spec::STALL_PROBE_RT_PRIORITY])
        .max()
        .unwrap_or(1);
        hexapod_runtime::realtime::preflight(top, crate::doctor::MEMLOCK_NEEDED_BYTES)?;
    }
    let setup = Setup::prepare(opts)?;
    // A run killed with SIGKILL left its work folder and shared memory: those its lock
    // proves dead are cleaned first (crate::work_dir), nothing else.
    crate::work_dir::sweep_dead_runs();
    // The run's own folder, locked for its life; a live run's prefix is refused.
    let work = crate::work_dir::WorkDir::create(&setup.prefix)?;
    if opts.prefix.is_some() {
        // A prefix given by name may have an earlier run's dead nodes (iceoryx2 proves them
        // dead); one with live nodes is another application's, and refused.
        clean_stale_prefix(&setup.prefix, opts.ipc.wakeup())?;
    }
    // Whatever happens below, the work folder and the prefix's shared memory go at the end
    // (declared before the services, so dropped after they are stopped).
    let _cleanup = RunCleanup {
        _work: work,
        prefix: setup.prefix.clone(),
    };
    if setup.vehicle_override {
        std::fs::write(&setup.vehicle_path, &setup.vehicle_text)?;
    }

    // The recorder (this thread) stays off the control path's CPUs.
    let _pinned = Scheduling::env(&opts.scheduling.other_cpus)
        .map(|cpus| pin_thread(&cpus))
        .transpose()?;
    // The recorder's node, and its drain's subscriptions, exist before any publisher, so
    // nothing is missed.
    let graph = Graph::join_with("recorder", Some(&setup.prefix), opts.ipc.wakeup())?;
    let mut drain = Drain::start(DrainOptions {
        prefix: setup.prefix.clone(),
        wakeup: opts.ipc.wakeup(),
        recording: opts.record.is_some(),
        dt_s: opts.dt_s,
        cpus: Scheduling::env(&opts.scheduling.other_cpus),
    })?;
    // The recording's path is claimed (never another run's, never an input, an existing file
    // only with overwrite); the recorder writes a partial file beside it until the end.
    let claim = match &opts.record {
        // A flight recorder writes snapshots of their own beside the path, not the path.
        Some(_) if opts.snapshot_s.is_some() => None,
        Some(path) => {
            let mut inputs = vec![opts.scenario.as_path(), setup.vehicle_path.as_path()];
            inputs.extend(opts.operator.as_deref());
            inputs.extend(opts.config.as_deref());
            Some(RecordingFile::claim(path, opts.overwrite, &inputs)?)
        }
        None => None,
    };
    // The vehicle of the 3D view, when recording it.
    let flight = match (&opts.record, opts.snapshot_s) {
        (Some(path), Some(snapshot_s)) => Some(crate::snapshot::FlightRecorder::new(
            path,
            setup.vehicle.clone(),
            opts.dt_s,
            snapshot_s,
        )),
        _ => None,
    };
    if flight.is_some() {
        std::fs::write(setup.work.join(crate::snapshot::FLIGHT_RECORDER_MARK), b"")?;
    }
    let claim_view =
        ((claim.is_some() || flight.is_some()) && opts.view3d).then(|| setup.vehicle.clone());
    let mut sink = Sink {
        rec: match &claim {
            Some(c) => Some(open_recording(c.partial(), opts, &setup, 0)?),
            None => None,
        },
        file: claim,
        split: Split::of(opts).map(|split| (split, opts, &setup)),
        part_first_tick: None,
        part_bytes_seen: (0, 0),
        on_error: opts.on_record_error,
        lost: None,
        written: 0,
        // The recorder is part of the loop when inputs make the ticks (`hexapod_link::pace`).
        progress: if opts.clock().ticks_by_time() {
            None
        } else {
            Some(graph.publisher(topics::RECORDED)?)
        },
        progress_tick: None,
        view: claim_view.map(|vehicle| {
            (
                // However far behind the recorder falls before a subscriber's buffer
                // overflows, every tick it records is drawn too.
                hexapod_foxglove::View3d::for_recording(
                    vehicle,
                    opts.device.is_none(),
                    hexapod_runtime::graph::SUBSCRIBER_BUFFER,
                ),
                ((1.0 / (opts.dt_s * VIEW_HZ)).round() as u64).max(1),
            )
        }),
        view_seq: 0,
        flight: flight.map(|f| (f, opts, &setup)),
    };
    // Declared before the services, so it stops after them.
    let _idle_poll = start_idle_poll(opts)?;
    let service_log = setup.work.join("services.log");
    let mut services = spawn(opts, &setup, &graph, &service_log)?;
    let events = crate::events::Events::new(graph.publisher(topics::EVENT)?);
    if let Some(c) = sink.file.as_mut() {
        c.started();
    }
    events.send(event(
        0,
        EventKind::Started,
        Source::Launcher,
        0,
        "graph started",
    ));

    let mut s = RunSummary {
        min_static_margin_m: f64::INFINITY,
        min_esm_m: f64::INFINITY,
        recording: opts.record.clone(),
        pace: Some(opts.pace),
        ..RunSummary::default()
    };
    let mut timing = hexapod_analysis::profile::Timing::new(opts.dt_s);
    let probe = start_stall_probe(opts, &events, &mut timing)?;
    let mut recorder = Loop {
        opts,
        end_tick: setup.timeline.end_tick,
        graph: &graph,
        drain: &mut drain,
        sink: &mut sink,
        services: &mut services,
        events: &events,
        hangup: hangup.as_ref(),
        snapshot_asked: snapshot_asked.as_ref(),
        summary: &mut s,
        timing: &mut timing,
        probe,
    };
    recorder.record()?;
    drop(recorder);
    services.stop();
    s.restarts = services
        .list
        .iter()
        .filter(|v| v.restarts > 0)
        .map(|v| (v.spec.binary.to_owned(), v.restarts))
        .collect();
    s.snapshots = sink.snapshots();
    s.snapshot_mode = opts.snapshot_s.is_some();
    s.snapshot_held_peak_bytes = sink
        .flight
        .as_ref()
        .map_or(0, |(f, _, _)| f.peak_held_bytes() as u64);
    sink.finish_within_budget(s.ticks);
    if let Some(r) = sink.rec {
        s.messages = sink.written + r.message_count();
        r.finish()?;
    }
    if sink.lost.is_some() {
        s.messages = sink.written;
    }
    s.unsent_events = events.unsent();
    if opts.snapshot_s.is_some() {
        s.recording = s.snapshots.last().map(|w| w.path.clone());
    }
    if let Some(c) = sink.file {
        s.recording_parts = c.parts();
        s.recording_rotated = c.rotated();
        s.recording = Some(c.commit()?);
    }
    // What the services printed while the console owned the terminal, now that the recording
    // is safe: the terminal may be gone (the window closed), and a failed print loses nothing.
    if opts.console
        && let Ok(text) = std::fs::read_to_string(&service_log)
        && !text.is_empty()
    {
        use std::io::Write as _;
        let _ = std::io::stderr().write_all(text.as_bytes());
    }
    drop(drain);
    drop(graph);
    summarise(&mut s, &timing, opts);
    s.wall_s = started.elapsed().as_secs_f64();
    Ok(s)
}

/// Starts the services of the graph spec in order and waits at the start barrier: every sample
/// of a lockstep run is published once, so the vehicle's first feedback waits until every
/// service is subscribed (the recorder included).
fn spawn(
    opts: &RunOptions,
    setup: &Setup,
    graph: &Graph,
    service_log: &Path,
) -> anyhow::Result<Services> {
    let mut services = Services::new(&opts.bin_dir, &setup.prefix, &opts.scheduling, opts.ipc);
    // The console owns the terminal: what the other services print waits in a file, and is
    // shown once the console has closed.
    if opts.console {
        services.log = Some(
            std::fs::File::create(service_log)
                .with_context(|| format!("creating {}", service_log.display()))?,
        );
    }
    // Their logs, collected for the screen (that file while the console is open) and the
    // recording.
    let echo: Box<dyn std::io::Write + Send> = match &services.log {
        Some(f) => Box::new(f.try_clone()?),
        None => Box::new(std::io::stderr()),
    };
    services.logs = Some(crate::service_log::Collector::new(echo));
    services.log_level.clone_from(&opts.log_level);
    let pty_file = setup.pty_file();
    let start_file = setup.start_file();
    let mut launch = Launch {
        scenario: &opts.scenario,
        vehicle: &setup.vehicle_path,
        end_tick: if opts.open_end {
            u64::MAX
        } else {
            setup.timeline.end_tick
        },
        script_end_tick: opts.open_end.then_some(setup.timeline.end_tick),
        clock: opts.clock(),
        pty_file: &pty_file,
        start_file: &start_file,
        device: opts.device.as_deref().unwrap_or_default(),
        baud: opts.baud,
        operator: opts.operator.as_deref(),
        gamepad: opts.gamepad,
        line_noise_every: opts.line_noise_every,
        foxglove: opts.foxglove.as_deref(),
        foxglove_network_teleop: opts.foxglove_network_teleop,
        simulated: opts.device.is_none(),
        bus: opts
            .bus
            .as_ref()
            .map(|(p, r, policy)| (p.name(), r.as_path(), policy.name())),
        missing_servos: &opts.missing_servos,
        stale: opts.stale,
    };
    let specs = graph_spec::services(opts.device.is_none(), opts.console, opts.foxglove.is_some());
    // The simulator first: the link needs the pseudo-terminal it opens.
    let pty = if specs.iter().any(|s| s.binary == graph_spec::SIM.binary) {
        services.spawn(&graph_spec::SIM, (graph_spec::SIM.args)(&launch))?;
        Some(wait_for_pty(&pty_file, &mut services)?)
    } else {
        None
    };
    if let Some(p) = &pty {
        launch.device = p;
    }
    for spec in specs.iter().filter(|s| s.binary != graph_spec::SIM.binary) {
        services.spawn(spec, (spec.args)(&launch))?;
    }
    let barrier = graph_spec::barrier(&specs, &graph_spec::launcher_reads(opts.record.is_some()));
    services.wait_at_barrier(graph, &barrier, Duration::from_secs(20))?;
    std::fs::write(&start_file, "")?;
    Ok(services)
}

/// The simulator's pseudo-terminal, once it has opened it.
fn wait_for_pty(pty_file: &Path, services: &mut Services) -> anyhow::Result<String> {
    let wait_until = Instant::now() + Duration::from_secs(10);
    loop {
        if let Ok(p) = std::fs::read_to_string(pty_file) {
            return Ok(p);
        }
        if let Some(f) = services.exited() {
            bail!("{f} before opening its pseudo-terminal");
        }
        if Instant::now() > wait_until {
            bail!("the simulator did not open its pseudo-terminal within 10 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The end of a run: the control path's latency from its timing profile.
fn summarise(s: &mut RunSummary, timing: &hexapod_analysis::profile::Timing, opts: &RunOptions) {
    let profile = timing.profile(opts.pace.name());
    let e2e = &profile.stages["feedback_to_joints"];
    s.latency_p50_us = e2e.p50;
    s.latency_p99_us = e2e.p99;
    s.deadline_misses = Some(profile.deadline_misses);
    s.profile = Some(profile);
}

/// Real time: the control path is late when the vehicle is more than a limit of ticks ahead of
/// the last Joints (0.2 s, and at least a few ticks); it has recovered when it is within two.
/// Each change is one Event.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LateWatch {
    late_ticks: u64,
    /// The worst lag of the present late episode.
    late: Option<u64>,
}

impl LateWatch {
    pub(crate) fn new(dt_s: f64) -> LateWatch {
        LateWatch {
            late_ticks: ((LATE_S / dt_s).ceil() as u64).max(5),
            late: None,
        }
    }

    /// The Event the latest ticks call for, if any. `vehicle_tick` is the newest the vehicle
    /// is known to be at (its truth, when simulated; else its feedback).
    pub(crate) fn update(
        &mut self,
        tick_now: u64,
        vehicle_tick: u64,
        feedback_tick: u64,
        plan_tick: u64,
        joints_tick: u64,
    ) -> Option<Event> {
        let vehicle_tick = vehicle_tick.max(feedback_tick);
        let behind = vehicle_tick.saturating_sub(joints_tick);
        match self.late {
            None if behind > self.late_ticks => {
                // Which service stopped answering: no feedback, no plans, or only no joints
                // (each judged against the vehicle's tick, as the lateness itself is).
                let (service, name) =
                    if vehicle_tick.saturating_sub(feedback_tick) > self.late_ticks {
                        (Source::Link, "link")
                    } else if vehicle_tick.saturating_sub(plan_tick) > self.late_ticks {
                        (Source::Planner, "planner")
                    } else {
                        (Source::Servo, "servo")
                    };
                self.late = Some(behind);
                Some(event(
                    tick_now,
                    EventKind::ServiceLate,
                    service,
                    behind as i64,
                    &format!("{name} late: no joints for {behind} ticks"),
                ))
            }
            Some(worst) if behind <= 2 => {
                self.late = None;
                Some(event(
                    tick_now,
                    EventKind::ServiceRecovered,
                    Source::Launcher,
                    worst as i64,
                    "control path caught up",
                ))
            }
            Some(worst) => {
                self.late = Some(worst.max(behind));
                None
            }
            None => None,
        }
    }
}

/// SIGHUP, blocked and readable without waiting; `None` if the system refuses (then a hang-up
/// ends the launcher as before, and the next run cleans up after it).
fn hangup_signal() -> Option<nix::sys::signalfd::SignalFd> {
    signal_file(nix::sys::signal::Signal::SIGHUP)
}

/// SIGUSR1, `hexapod snapshot`'s request to a flight recorder, read from a file descriptor
/// like SIGHUP (blocked first, so that it never kills the launcher, and inherited blocked by
/// the services, none of which uses it).
fn snapshot_signal() -> Option<nix::sys::signalfd::SignalFd> {
    signal_file(nix::sys::signal::Signal::SIGUSR1)
}

fn signal_file(signal: nix::sys::signal::Signal) -> Option<nix::sys::signalfd::SignalFd> {
    use nix::sys::signal::SigSet;
    use nix::sys::signalfd::{SfdFlags, SignalFd};
    let mut set = SigSet::empty();
    set.add(signal);
    set.thread_block().ok()?;
    SignalFd::with_flags(&set, SfdFlags::SFD_NONBLOCK | SfdFlags::SFD_CLOEXEC).ok()
}

/// The recorder of a run: every topic of the graph spec, the run metadata, the configs attached.
fn open_recording(
    path: &Path,
    opts: &RunOptions,
    setup: &Setup,
    part: u32,
) -> anyhow::Result<Recorder<std::io::BufWriter<std::fs::File>>> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut rec = Recorder::create(path)?;
    for topic in graph_spec::recorded_topics() {
        rec.add(topic)?;
    }
    // The 3D view and the log beside them, and the robot description once at the start of
    // each file.
    for c in hexapod_foxglove::view3d::channels()
        .into_iter()
        .chain([crate::service_log::log_channel()])
    {
        rec.add_raw(
            c.topic,
            &c.schema_name,
            &c.schema_encoding,
            &c.schema,
            &c.message_encoding,
        )?;
    }
    let mut view = hexapod_foxglove::View3d::new(setup.vehicle.clone(), false);
    if let Some(t) = &setup.terrain {
        view = view.with_terrain(t.clone());
    }
    let now = monotonic_ns();
    if let Some(id) = rec.raw_channel(hexapod_foxglove::view3d::ROBOT_DESCRIPTION) {
        rec.write_raw(id, 0, now, &view.robot_description())?;
    }
    if let (Some(id), Some(terrain)) = (
        rec.raw_channel(hexapod_foxglove::view3d::TERRAIN),
        view.terrain(now),
    ) {
        rec.write_raw(id, 0, now, &terrain)?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    meta.insert("mode".to_owned(), opts.pace.name().to_owned());
    meta.insert("dt_s".to_owned(), opts.dt_s.to_string());
    meta.insert("end_tick".to_owned(), setup.timeline.end_tick.to_string());
    if Split::of(opts).is_some() {
        meta.insert("part".to_owned(), part.to_string());
    }
    rec.metadata("run", meta)?;
    let now = monotonic_ns();
    rec.attach(
        "scenario.toml",
        "application/toml",
        setup.scenario_text.as_bytes(),
        now,
    )?;
    rec.attach(
        "vehicle.toml",
        "application/toml",
        setup.vehicle_text.as_bytes(),
        now,
    )?;
    Ok(rec)
}

/// In real time, the machine-stall probe on the control CPU (its SCHED_FIFO priority above the
/// services' in real-time mode), announced in the recording; none in lockstep, which has no
/// deadlines.
fn start_stall_probe(
    opts: &RunOptions,
    events: &Events,
    timing: &mut hexapod_analysis::profile::Timing,
) -> anyhow::Result<Option<StallProbe>> {
    if !opts.clock().ticks_by_time() || !opts.scheduling.stall_probe {
        return Ok(None);
    }
    let probe = ProbeOptions::for_period(
        Duration::from_secs_f64(opts.dt_s),
        Scheduling::env(&opts.scheduling.control_cpus),
        opts.scheduling
            .realtime
            .then_some(graph_spec::STALL_PROBE_RT_PRIORITY),
    );
    let started = StallProbe::start(&probe)?;
    timing.probe_started();
    events.send(event(
        0,
        EventKind::StallProbe,
        Source::Launcher,
        probe.interval.as_micros() as i64,
        "stall probe started",
    ));
    Ok(Some(started))
}

/// In real time with `[ipc] idle_poll`, the control CPUs kept awake while the services sleep;
/// none in lockstep, which never waits for time.
fn start_idle_poll(opts: &RunOptions) -> anyhow::Result<Option<IdlePoller>> {
    if !opts.clock().ticks_by_time() || !opts.ipc.idle_poll() {
        return Ok(None);
    }
    Ok(Some(IdlePoller::start(&opts.scheduling.control_cpus)?))
}

/// A stall the probe saw: into the live profile, and recorded as an Event stamped with the time
/// the probe woke.
pub(crate) fn send_stall(
    events: &Events,
    timing: &mut hexapod_analysis::profile::Timing,
    tick: u64,
    stall: Stall,
) {
    timing.stall(stall.woke_ns, stall.late_ns);
    let mut e = event(
        tick,
        EventKind::MachineStall,
        Source::Launcher,
        stall.late_ns as i64,
        &format!("machine stall {} us", stall.late_ns / 1000),
    );
    e.stamp.t_pub_ns = stall.woke_ns;
    events.send(e);
}

/// How far, s, the vehicle may run ahead of the last Joints before the control path is late.
const LATE_S: f64 = 0.2;

/// Removes what a run's prefix left in `/dev/shm`, then its work folder, when dropped.
struct RunCleanup {
    _work: crate::work_dir::WorkDir,
    prefix: String,
}

impl Drop for RunCleanup {
    fn drop(&mut self) {
        let _ = remove_prefix_leftovers(&self.prefix);
    }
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
    fn the_late_watch_raises_one_event_per_episode_and_names_the_stalled_service() {
        // 100 Hz: late past 20 ticks behind.
        let mut w = LateWatch::new(0.01);
        assert!(w.update(10, 10, 10, 10, 10).is_none());
        assert!(
            w.update(30, 30, 30, 30, 10).is_none(),
            "20 behind is not late yet"
        );
        // Plans keep coming, joints do not: the servo.
        let e = w.update(31, 31, 31, 31, 10).unwrap();
        assert_eq!(e.kind, EventKind::ServiceLate as u32);
        assert_eq!(e.service, Source::Servo as u32);
        assert_eq!(e.value, 21);
        // Still late, and worse: no second event.
        assert!(w.update(40, 40, 40, 40, 10).is_none());
        // Caught up: recovered, with the worst lag.
        let e = w.update(41, 41, 41, 41, 39).unwrap();
        assert_eq!(e.kind, EventKind::ServiceRecovered as u32);
        assert_eq!(e.value, 30);
        // No plans either: the planner.
        let e = w.update(80, 80, 80, 50, 50).unwrap();
        assert_eq!(e.service, Source::Planner as u32);
        // The vehicle's truth a few ticks ahead of its feedback while the planner stalls: still
        // the planner (each lag is judged against the same tick).
        let mut w = LateWatch::new(0.01);
        let e = w.update(31, 31, 28, 10, 10).unwrap();
        assert_eq!(e.service, Source::Planner as u32);
        // The vehicle goes on but no feedback comes: the link.
        let mut w = LateWatch::new(0.01);
        let e = w.update(90, 120, 90, 90, 90).unwrap();
        assert_eq!(e.service, Source::Link as u32);
    }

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
