//! Where the run's samples go: the recording (split, rotated within a budget), the flight
//! recorder, the 3D view, and the launcher's progress for lockstep's pace.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::fault::Fault;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Event, EventKind, Source, Stamp, Status};
use hexapod_runtime::graph::{GraphError, Pub};
use hexapod_runtime::monotonic_ns;

use super::*;
use crate::graph_config::OnRecordError;
use crate::recording_file::RecordingFile;
use crate::supervisor::event;
use hexapod_recording::recorder::Recorder;

/// The run's recorder until it fails; then the tick from which the recording is lost.
pub(crate) struct Sink<'a> {
    rec: Option<Recorder<std::io::BufWriter<std::fs::File>>>,
    /// The recording's file (its partial file, lock and parts).
    pub(crate) file: Option<RecordingFile>,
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
    /// Messages in the part at the last look. A look comes once [`SPLIT_CHECK_EVERY`] more
    /// have been written, whatever wrote them: the raw channels (log lines, the 3D view) count
    /// too without passing here, and a look due on a multiple of it could be skipped. Then the
    /// growth between looks, and the room the budget keeps, doubled (more log lines under load
    /// rotated away a part the budget had room for).
    looked_at_count: u64,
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
struct Split {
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
            .graph
            .recording
            .split_s
            .map(|s| ((s / opts.dt_s()).round() as u64).max(1));
        (opts.graph.recording.split_mb.is_some() || ticks.is_some()).then_some(Split {
            bytes: opts.graph.recording.split_bytes(),
            ticks,
            budget_bytes: opts.graph.recording.max_total_bytes(),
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
        let count = rec.message_count();
        let look = count >= self.looked_at_count + SPLIT_CHECK_EVERY;
        let part_bytes = if look {
            std::fs::metadata(file.partial()).map_or(0, |m| m.len())
        } else {
            0
        };
        if look {
            self.looked_at_count = count;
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
            self.looked_at_count = 0;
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
    for topic in opts.services.recorded_topics() {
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
    meta.insert("mode".to_owned(), opts.pace().name().to_owned());
    meta.insert("dt_s".to_owned(), opts.dt_s().to_string());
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

impl<'a> Sink<'a> {
    /// The run's sink: the recording's path claimed (never another run's, never an input, an
    /// existing file only with overwrite; a partial file beside it until the end), or the
    /// flight recorder, and the 3D view when it is recorded.
    pub(crate) fn open(
        opts: &'a RunOptions,
        setup: &'a Setup,
        graph: &Graph,
    ) -> anyhow::Result<Sink<'a>> {
        // The recording's path is claimed (never another run's, never an input, an existing file
        // only with overwrite); the recorder writes a partial file beside it until the end.
        let claim = match &opts.record {
            // A flight recorder writes snapshots of their own beside the path, not the path.
            Some(_) if opts.graph.recording.snapshot_s().is_some() => None,
            Some(path) => {
                let mut inputs = vec![opts.scenario(), setup.vehicle_path.as_path()];
                inputs.extend(opts.graph.operator.as_deref());
                inputs.extend(opts.config.as_deref());
                Some(RecordingFile::claim(path, opts.overwrite, &inputs)?)
            }
            None => None,
        };
        // The vehicle of the 3D view, when recording it.
        let flight = match (&opts.record, opts.graph.recording.snapshot_s()) {
            (Some(path), Some(snapshot_s)) => Some(crate::snapshot::FlightRecorder::new(
                path,
                setup.vehicle.clone(),
                opts.dt_s(),
                snapshot_s,
            )),
            _ => None,
        };
        if flight.is_some() {
            std::fs::write(setup.work.join(crate::snapshot::FLIGHT_RECORDER_MARK), b"")?;
        }
        let claim_view =
            ((claim.is_some() || flight.is_some()) && opts.view3d).then(|| setup.vehicle.clone());
        Ok(Sink {
            rec: match &claim {
                Some(c) => Some(open_recording(c.partial(), opts, setup, 0)?),
                None => None,
            },
            file: claim,
            split: Split::of(opts).map(|split| (split, opts, setup)),
            part_first_tick: None,
            part_bytes_seen: (0, 0),
            looked_at_count: 0,
            on_error: opts.graph.recording.on_error,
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
                        opts.graph.device().is_none(),
                        hexapod_runtime::graph::SUBSCRIBER_BUFFER,
                    ),
                    ((1.0 / (opts.dt_s() * VIEW_HZ)).round() as u64).max(1),
                )
            }),
            view_seq: 0,
            flight: flight.map(|f| (f, opts, setup)),
        })
    }

    /// The run is over: the recording finished (its last part within the budget) and put in
    /// place, and what it holds into the summary.
    pub(crate) fn close_into(
        mut self,
        s: &mut RunSummary,
        opts: &RunOptions,
    ) -> anyhow::Result<()> {
        s.snapshots = self.snapshots();
        s.snapshot_mode = opts.graph.recording.snapshot_s().is_some();
        s.snapshot_held_peak_bytes = self
            .flight
            .as_ref()
            .map_or(0, |(f, _, _)| f.peak_held_bytes() as u64);
        self.finish_within_budget(s.ticks);
        if let Some(r) = self.rec {
            s.messages = self.written + r.message_count();
            r.finish()?;
        }
        if self.lost.is_some() {
            s.messages = self.written;
        }
        if opts.graph.recording.snapshot_s().is_some() {
            s.recording = s.snapshots.last().map(|w| w.path.clone());
        }
        if let Some(c) = self.file {
            s.recording_parts = c.parts();
            s.recording_rotated = c.rotated();
            s.recording = Some(c.commit()?);
        }
        Ok(())
    }
}
