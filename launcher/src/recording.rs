//! Reading a recording of `hexapod run` back: every topic decoded from CDR, the run metadata and
//! the attached configs. Shared by `replay` and `profile`; a truncated or corrupt file is an
//! error that names the file and what is wrong, never a panic.

use std::collections::BTreeMap;
use std::path::Path;

use hexapod_ipc_types::cdr::CdrError;
use hexapod_ipc_types::{Command, Event, Feedback, Joints, Key, Plan, RosMessage, Status, Truth};

/// Why a recording cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// Unreadable, truncated or corrupt.
    #[error("recording {path}: {detail}")]
    Read {
        /// The file.
        path: String,
        /// What went wrong.
        detail: String,
    },
    /// Readable, but not what the command needs.
    #[error("recording {path}: {detail}")]
    Content {
        /// The file.
        path: String,
        /// What is missing or unsupported.
        detail: String,
    },
}

/// One recorded message in file order, with its MCAP times (for playback).
#[derive(Clone, Copy, Debug)]
pub enum Sample {
    /// `command`.
    Command(Command),
    /// `feedback`.
    Feedback(Feedback),
    /// `plan`.
    Plan(Plan),
    /// `joints`.
    Joints(Joints),
    /// `key`.
    Key(Key),
    /// `event`.
    Event(Event),
    /// `status`.
    Status(Status),
    /// `truth`.
    Truth(Truth),
}

/// A recording, decoded.
pub struct RecordedRun {
    /// The file, for messages.
    pub path: String,
    /// The `run` metadata record (mode, dt_s, end_tick, version).
    pub run: BTreeMap<String, String>,
    /// The attachments by name (`vehicle.toml`, `scenario.toml`).
    pub attachments: BTreeMap<String, Vec<u8>>,
    /// Every message in file order with its publish time, ns.
    pub samples: Vec<(u64, Sample)>,
}

impl RecordedRun {
    /// Reads and decodes a whole recording.
    pub fn load(path: &Path) -> Result<RecordedRun, RecordingError> {
        let shown = path.display().to_string();
        let read = |detail: String| RecordingError::Read {
            path: shown.clone(),
            detail,
        };
        let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
        let summary = mcap::Summary::read(&bytes)
            .map_err(|e| read(e.to_string()))?
            .ok_or_else(|| read("no summary (truncated? try `hexapod recover`)".into()))?;
        let mut attachments = BTreeMap::new();
        for a in &summary.attachment_indexes {
            let a = mcap::read::attachment(&bytes, a).map_err(|e| read(e.to_string()))?;
            attachments.insert(a.name.clone(), a.data.into_owned());
        }
        let mut run = BTreeMap::new();
        for m in summary.metadata_indexes.iter().filter(|m| m.name == "run") {
            let m = mcap::read::metadata(&bytes, m).map_err(|e| read(e.to_string()))?;
            run.extend(m.metadata);
        }
        let mut samples = Vec::new();
        for m in mcap::MessageStream::new(&bytes).map_err(|e| read(e.to_string()))? {
            let m = m.map_err(|e| read(e.to_string()))?;
            let bad = |e: CdrError| read(format!("{} message: {e}", m.channel.topic));
            let sample = match m.channel.topic.as_str() {
                "command" => Sample::Command(Command::from_cdr(&m.data).map_err(bad)?),
                "feedback" => Sample::Feedback(Feedback::from_cdr(&m.data).map_err(bad)?),
                "plan" => Sample::Plan(Plan::from_cdr(&m.data).map_err(bad)?),
                "joints" => Sample::Joints(Joints::from_cdr(&m.data).map_err(bad)?),
                "key" => Sample::Key(Key::from_cdr(&m.data).map_err(bad)?),
                "event" => Sample::Event(Event::from_cdr(&m.data).map_err(bad)?),
                "status" => Sample::Status(Status::from_cdr(&m.data).map_err(bad)?),
                "truth" => Sample::Truth(Truth::from_cdr(&m.data).map_err(bad)?),
                _ => continue,
            };
            samples.push((m.publish_time, sample));
        }
        Ok(RecordedRun {
            path: shown,
            run,
            attachments,
            samples,
        })
    }

    /// An error about this recording's content.
    pub fn content(&self, detail: impl Into<String>) -> RecordingError {
        RecordingError::Content {
            path: self.path.clone(),
            detail: detail.into(),
        }
    }

    /// The tick period the run used.
    pub fn dt_s(&self) -> Result<f64, RecordingError> {
        self.run
            .get("dt_s")
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|dt| dt.is_finite() && *dt > 0.0)
            .ok_or_else(|| self.content("no run metadata with a valid dt_s"))
    }

    /// An attachment as text.
    pub fn attachment_text(&self, name: &str) -> Result<String, RecordingError> {
        self.attachments
            .get(name)
            .map(|d| String::from_utf8_lossy(d).into_owned())
            .ok_or_else(|| self.content(format!("no {name} attachment")))
    }

    /// Every message of one topic, in file order.
    pub fn topic<'a, T: 'a>(
        &'a self,
        pick: impl Fn(&Sample) -> Option<T> + 'a,
    ) -> impl Iterator<Item = T> + 'a {
        self.samples.iter().filter_map(move |(_, s)| pick(s))
    }

    /// The recorded Feedback.
    pub fn feedback(&self) -> impl Iterator<Item = Feedback> + '_ {
        self.topic(|s| match s {
            Sample::Feedback(m) => Some(*m),
            _ => None,
        })
    }

    /// The recorded Command.
    pub fn commands(&self) -> impl Iterator<Item = Command> + '_ {
        self.topic(|s| match s {
            Sample::Command(m) => Some(*m),
            _ => None,
        })
    }

    /// The recorded Plan.
    pub fn plans(&self) -> impl Iterator<Item = Plan> + '_ {
        self.topic(|s| match s {
            Sample::Plan(m) => Some(*m),
            _ => None,
        })
    }

    /// The recorded Joints.
    pub fn joints(&self) -> impl Iterator<Item = Joints> + '_ {
        self.topic(|s| match s {
            Sample::Joints(m) => Some(*m),
            _ => None,
        })
    }

    /// The recorded Events.
    pub fn events(&self) -> impl Iterator<Item = Event> + '_ {
        self.topic(|s| match s {
            Sample::Event(m) => Some(*m),
            _ => None,
        })
    }
}
