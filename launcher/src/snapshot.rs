//! The flight recorder (`[recording] mode = "snapshot"`): a run keeps its last `snapshot_s`
//! seconds in memory instead of writing everything, and writes them as a recording of their own
//! when something happens — a fault event, a tip, the operator's key, `hexapod snapshot` from
//! another terminal — so that a fault at hour three still has its lead-up on disk, and an
//! uneventful day leaves nothing to delete.
//!
//! * **What is held**: every message the recorder would write (the graph's topics, the 3D
//!   view, the log), encoded, with the tick it belongs to, in blocks of a second of ticks,
//!   each compressed (zstd) once it is complete, as the file's chunks would be: a second of the
//!   3D view is 1.7 MB as encoded and a twentieth of it compressed. A block older than the
//!   newest tick by more than the seconds kept is let go: memory is bounded by `snapshot_s` and
//!   the graph's rate, whatever the run's length ([`FlightRecorder::held_bytes`]).
//! * **What makes it replayable**: the recorder replays the run as it records it (a
//!   [`StreamedCheck`], the code of `replay --check`), and keeps a [`Checkpoint`] every so many
//!   ticks. A snapshot carries the oldest checkpoint inside its window, so `replay --check`
//!   resumes there: its first replayable tick is the checkpoint's next, written in the file's
//!   `snapshot` metadata. Should the recorder's replay diverge (it never does on a run of this
//!   build), the snapshot says it has no checkpoint and why.
//! * **When it is written**: a second of the run after its trigger (the aftermath matters
//!   too), or at the run's end if that comes first. Triggers within that second join it; the
//!   next trigger after it makes another snapshot, `NAME.snap002.mcap` and so on beside the
//!   recording's path.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use hexapod_ipc_types::EventKind;
use hexapod_recording::Sample;
use hexapod_recording::recorder::Recorder;
use hexapod_vehicle::Vehicle;

use crate::checkpoint::{self, Checkpoint};
use crate::replay::StreamedCheck;

/// The file in a run's work folder that says the run is a flight recorder (`hexapod snapshot`
/// looks for it).
pub const FLIGHT_RECORDER_MARK: &str = "flight-recorder";

/// Ticks a trigger may arrive after its own tick (the lockstep recorder's lag behind the
/// graph; beyond it, a snapshot of a late trigger holds a little less before it).
const TRIGGER_LATE_TICKS: u64 = hexapod_ipc_types::topics::RECORDER_LAG_TICKS;

/// Seconds of the run recorded after a trigger before its snapshot is written.
pub const POST_TRIGGER_S: f64 = 1.0;
/// The seconds a snapshot keeps by default.
pub const DEFAULT_SNAPSHOT_S: f64 = 30.0;
/// The key that takes a snapshot (`R` on the console).
pub const SNAPSHOT_KEY: u32 = hexapod_ipc_types::key_codes::SNAPSHOT as u32;

/// The events that are faults and take a snapshot.
pub const FAULTS: [EventKind; 8] = [
    EventKind::ServiceExited,
    EventKind::ServiceLate,
    EventKind::ServoFault,
    EventKind::FeedbackStale,
    EventKind::RecordingGap,
    EventKind::MachineStall,
    EventKind::RunFailed,
    EventKind::VehicleTipped,
];

/// Where a held message goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// A graph topic, by its graph name.
    Graph(&'static str),
    /// One of the 3D view's channels or the log, by its topic.
    Raw(&'static str),
}

/// A message held for the next snapshot: where it goes and its MCAP times; its bytes are in
/// its block's data.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Entry {
    channel: Channel,
    sequence: u32,
    log_time_ns: u64,
    publish_time_ns: u64,
    len: usize,
}

/// The messages of about a second of ticks, in arrival order.
#[derive(Debug, Default)]
struct Block {
    first_tick: u64,
    last_tick: u64,
    entries: Vec<Entry>,
    /// The messages' bytes one after another, zstd-compressed once the block is sealed.
    data: Vec<u8>,
    sealed: bool,
}

/// The zstd level of a sealed block (fast: the recorder's thread does it between samples).
const BLOCK_ZSTD_LEVEL: i32 = 1;

impl Block {
    fn bytes(&self) -> usize {
        self.data.capacity() + self.entries.capacity() * std::mem::size_of::<Entry>()
    }

    fn seal(&mut self) {
        if let Ok(mut z) = zstd::bulk::compress(&self.data, BLOCK_ZSTD_LEVEL) {
            // It comes with the room of the worst case.
            z.shrink_to_fit();
            self.data = z;
            self.sealed = true;
        }
        self.entries.shrink_to_fit();
    }

    /// The messages' bytes, as they were held.
    fn raw(&self) -> anyhow::Result<std::borrow::Cow<'_, [u8]>> {
        if !self.sealed {
            return Ok(std::borrow::Cow::Borrowed(&self.data));
        }
        let len: usize = self.entries.iter().map(|e| e.len).sum();
        zstd::bulk::decompress(&self.data, len)
            .map(std::borrow::Cow::Owned)
            .map_err(|e| anyhow::anyhow!("flight recorder: a held block: {e}"))
    }
}

/// Why a snapshot is taken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Trigger {
    /// The tick it came at.
    pub tick: u64,
    /// What it was, in words (`ServiceExited: planner exited (signal 9)`).
    pub reason: String,
}

/// A snapshot written.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Written {
    /// The file.
    pub path: PathBuf,
    /// Its trigger.
    pub reason: String,
    /// The trigger's tick.
    pub trigger_tick: u64,
    /// The first tick it holds.
    pub first_tick: u64,
    /// The first tick `replay --check` replays (after its checkpoint); none without one.
    pub first_replayable_tick: Option<u64>,
    /// Messages in it.
    pub messages: u64,
}

/// The flight recorder of a run.
pub struct FlightRecorder {
    base: PathBuf,
    keep_ticks: u64,
    post_ticks: u64,
    /// Oldest first; the last is open.
    blocks: VecDeque<Block>,
    block_ticks: u64,
    /// The newest tick of the blocks let go.
    evicted_through: Option<u64>,
    held_bytes: usize,
    /// The bytes of the sealed blocks (all but the open one), kept as they come and go.
    sealed_bytes: usize,
    /// The most held at once.
    peak_held_bytes: usize,
    newest_tick: u64,
    shadow: Option<StreamedCheck>,
    /// Why the shadow replay stopped, if it did.
    shadow_stopped: Option<String>,
    checkpoint_every: u64,
    checkpoints: VecDeque<Checkpoint>,
    pending: Option<Trigger>,
    written: Vec<Written>,
}

impl FlightRecorder {
    /// A flight recorder keeping `snapshot_s` of a run of `vehicle` at `dt_s`, writing its
    /// snapshots beside `base` (the run's recording path).
    pub fn new(base: &Path, vehicle: Vehicle, dt_s: f64, snapshot_s: f64) -> FlightRecorder {
        let keep_ticks = ((snapshot_s / dt_s).round() as u64).max(1);
        // The recorder's replay runs this far behind the newest tick (the samples of a tick
        // come from several processes, in any order), and checkpoints often enough that one
        // is always inside the window.
        let window = (keep_ticks / 4).clamp(16, 512);
        FlightRecorder {
            base: base.to_path_buf(),
            keep_ticks,
            post_ticks: ((POST_TRIGGER_S / dt_s).round() as u64).max(1),
            blocks: VecDeque::new(),
            block_ticks: ((1.0 / dt_s).round() as u64).max(1),
            evicted_through: None,
            held_bytes: 0,
            sealed_bytes: 0,
            peak_held_bytes: 0,
            newest_tick: 0,
            // Commands a minute back: a real-time plan without a fresh one replays with the
            // last before an input's stall, which the graph lets last that long.
            shadow: Some(
                StreamedCheck::new(vehicle, dt_s, window)
                    .keeping(2 * window, ((60.0 / dt_s) as u64).max(keep_ticks)),
            ),
            shadow_stopped: None,
            checkpoint_every: (keep_ticks / 30).clamp(1, 100),
            checkpoints: VecDeque::new(),
            pending: None,
            written: Vec::new(),
        }
    }

    /// The bytes of messages held (their data, and what holding each costs).
    pub fn held_bytes(&self) -> usize {
        self.held_bytes
    }

    /// The most bytes held at once so far.
    pub fn peak_held_bytes(&self) -> usize {
        self.peak_held_bytes
    }

    /// The snapshots written so far.
    pub fn written(&self) -> &[Written] {
        &self.written
    }

    /// A message for the next snapshot.
    pub fn hold(
        &mut self,
        channel: Channel,
        tick: u64,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: Vec<u8>,
    ) {
        self.newest_tick = self.newest_tick.max(tick);
        let open = match self.blocks.back_mut() {
            Some(b) if !b.sealed => b,
            _ => {
                self.blocks.push_back(Block {
                    first_tick: tick,
                    last_tick: tick,
                    ..Block::default()
                });
                self.blocks.back_mut().unwrap_or_else(|| unreachable!())
            }
        };
        open.first_tick = open.first_tick.min(tick);
        open.last_tick = open.last_tick.max(tick);
        open.data.extend_from_slice(&data);
        open.entries.push(Entry {
            channel,
            sequence,
            log_time_ns,
            publish_time_ns,
            len: data.len(),
        });
        if open.last_tick >= open.first_tick + self.block_ticks {
            open.seal();
            if open.sealed {
                self.sealed_bytes += open.bytes();
            }
        }
        let open_bytes = if open.sealed { 0 } else { open.bytes() };
        // The seconds kept before a trigger, and the second after it, and the time a trigger
        // may take to arrive (a service's exit is noticed, evented and drained back late under
        // load): a snapshot holds its `snapshot_s` before its trigger's tick however late.
        let oldest = self
            .newest_tick
            .saturating_sub(self.keep_ticks + 2 * self.post_ticks + TRIGGER_LATE_TICKS);
        // A block goes whole once its newest tick is older than the seconds kept.
        while self.blocks.len() > 1 && self.blocks.front().is_some_and(|b| b.last_tick < oldest) {
            // Not the last: a sealed block.
            if let Some(b) = self.blocks.pop_front() {
                self.sealed_bytes -= b.bytes();
                self.evicted_through = Some(
                    self.evicted_through
                        .map_or(b.last_tick, |t| t.max(b.last_tick)),
                );
            }
        }
        self.held_bytes = self.sealed_bytes + open_bytes;
        self.peak_held_bytes = self.peak_held_bytes.max(self.held_bytes);
        // The checkpoints a snapshot of what is held could begin with: the oldest at or after
        // the tick before the oldest held.
        while self
            .checkpoints
            .front()
            .is_some_and(|c| c.tick + 1 < self.oldest_held_tick())
        {
            self.checkpoints.pop_front();
        }
    }

    /// The first tick of which every sample is held: after the newest tick of the blocks let
    /// go (a late sample of an older tick may be held too, but not all of its tick's).
    fn oldest_held_tick(&self) -> u64 {
        match self.evicted_through {
            Some(t) => t + 1,
            None => self.blocks.front().map_or(0, |b| b.first_tick),
        }
    }

    /// A sample the recorder took: the recorder's replay goes on with it, and a fault event or
    /// the operator's snapshot key is a trigger.
    pub fn take(&mut self, sample: &Sample) {
        if let Some(shadow) = &mut self.shadow {
            let every = self.checkpoint_every;
            let checkpoints = &mut self.checkpoints;
            // Saved only at the ticks kept: a save serializes the planner's whole state.
            let result = shadow.take(sample, |checker| {
                if checker.last_tick().is_multiple_of(every) {
                    checkpoints.push_back(checker.checkpoint());
                }
            });
            let stopped = match result {
                Err(e) => Some(e.to_string()),
                Ok(()) => shadow.stopped().map(|r| match (&r.divergence, r.gap) {
                    (Some(d), _) => format!(
                        "the recorder's replay diverged at tick {} ({} {})",
                        d.tick, d.topic, d.field
                    ),
                    (None, Some((a, b))) => format!("samples lost at ticks {a}-{b}"),
                    (None, None) => "the recorder's replay stopped".to_owned(),
                }),
            };
            if let Some(why) = stopped {
                tracing::warn!(why, "flight recorder: no more checkpoints");
                self.shadow = None;
                self.checkpoints.clear();
                self.shadow_stopped = Some(why);
            }
        }
        match sample {
            Sample::Event(e) => {
                if let Some(kind) = FAULTS.iter().find(|k| **k as u32 == e.kind) {
                    self.trigger(Trigger {
                        tick: e.stamp.tick,
                        reason: format!("{kind:?}: {}", e.text()),
                    });
                }
            }
            Sample::Key(k) if k.code == SNAPSHOT_KEY => self.trigger(Trigger {
                tick: k.stamp.tick,
                reason: "the operator's key".to_owned(),
            }),
            _ => {}
        }
    }

    /// Something happened: a snapshot is written a second of the run later (a trigger that
    /// comes meanwhile joins it).
    pub fn trigger(&mut self, t: Trigger) {
        if self.pending.is_none() {
            tracing::debug!(
                tick = t.tick,
                reason = t.reason,
                "flight recorder: snapshot"
            );
            self.pending = Some(t);
        }
    }

    /// Whether the pending snapshot's second after its trigger has been recorded.
    pub fn due(&self) -> bool {
        self.pending
            .as_ref()
            .is_some_and(|t| self.newest_tick >= t.tick + self.post_ticks)
    }

    /// A snapshot is waiting to be written.
    pub fn pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Writes the pending snapshot (if any): `open` makes a new recording at a path with the
    /// run's channels, metadata and attachments. What was held stays held (a trigger soon
    /// after shares the lead-up).
    pub fn write(
        &mut self,
        open: impl FnOnce(&Path) -> anyhow::Result<Recorder<std::io::BufWriter<std::fs::File>>>,
    ) -> anyhow::Result<Option<Written>> {
        let Some(trigger) = self.pending.take() else {
            return Ok(None);
        };
        let path = self.next_path();
        let partial = hexapod_recording::series::partial_of(&path);
        let mut rec = open(&partial)?;
        let first_tick = self.oldest_held_tick();
        let checkpoint = self
            .checkpoints
            .iter()
            .find(|c| c.tick + 1 >= first_tick)
            .cloned();
        let mut meta = std::collections::BTreeMap::new();
        meta.insert("trigger".to_owned(), trigger.reason.clone());
        meta.insert("trigger_tick".to_owned(), trigger.tick.to_string());
        meta.insert("first_tick".to_owned(), first_tick.to_string());
        match &checkpoint {
            Some(c) => {
                meta.insert("first_replayable_tick".to_owned(), (c.tick + 1).to_string());
                rec.attach(
                    checkpoint::ATTACHMENT,
                    checkpoint::MEDIA_TYPE,
                    &c.encode(),
                    self.blocks
                        .front()
                        .and_then(|b| b.entries.first())
                        .map_or(0, |e| e.log_time_ns),
                )?;
            }
            None => {
                meta.insert(
                    "first_replayable_tick".to_owned(),
                    format!(
                        "none: {}",
                        self.shadow_stopped
                            .as_deref()
                            .unwrap_or("no checkpoint inside the window yet")
                    ),
                );
            }
        }
        rec.metadata("snapshot", meta)?;
        // Beside the run's metadata: the recording begins mid-run (a reader's gap watch
        // starts at each stream's first sample).
        rec.metadata(
            "run",
            std::iter::once(("first_tick".to_owned(), first_tick.to_string())).collect(),
        )?;
        for b in &self.blocks {
            let raw = b.raw()?;
            let mut at = 0;
            for e in &b.entries {
                let data = &raw[at..at + e.len];
                at += e.len;
                let r = match e.channel {
                    Channel::Graph(name) => {
                        rec.write_encoded(name, e.sequence, e.log_time_ns, e.publish_time_ns, data)
                    }
                    Channel::Raw(topic) => match rec.raw_channel(topic) {
                        Some(id) => rec.write_raw(id, e.sequence, e.log_time_ns, data),
                        None => Ok(()),
                    },
                };
                r?;
            }
        }
        let messages = rec.message_count();
        rec.finish()?;
        std::fs::rename(&partial, &path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let w = Written {
            path,
            reason: trigger.reason,
            trigger_tick: trigger.tick,
            first_tick,
            first_replayable_tick: checkpoint.map(|c| c.tick + 1),
            messages,
        };
        tracing::debug!(path = %w.path.display(), "flight recorder: snapshot written");
        self.written.push(w.clone());
        Ok(Some(w))
    }

    /// `NAME.snapNNN.mcap` beside the run's path, the first number no file has.
    fn next_path(&self) -> PathBuf {
        let stem = self
            .base
            .file_stem()
            .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        (self.written.len() + 1..)
            .map(|n| self.base.with_file_name(format!("{stem}.snap{n:03}.mcap")))
            .find(|p| std::fs::symlink_metadata(p).is_err())
            .unwrap_or_else(|| self.base.with_file_name(format!("{stem}.snap.mcap")))
    }
}
