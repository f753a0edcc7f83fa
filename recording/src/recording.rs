//! Reading a recording of `hexapod run` back: every topic decoded from CDR, the run metadata and
//! the attached configs. Shared by `replay` and `profile`; a truncated or corrupt file is an
//! error that names the file and what is wrong, never a panic.

use std::collections::BTreeMap;
use std::path::Path;

use hexapod_ipc_types::cdr::CdrError;
use hexapod_ipc_types::topics;
use hexapod_ipc_types::{
    Command, Event, Feedback, Joints, Key, Link, Plan, Remote, RosMessage, Status, Teleop, Truth,
};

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

/// The longest record (or decompressed chunk) a reader accepts: a corrupt length field must
/// give an error, not an allocation of exabytes. The recorder's chunks are 128 KiB.
pub const RECORD_LIMIT: usize = 256 * 1024 * 1024;

/// Every record of an MCAP file in file order, read from `source` as it is needed (memory is
/// bounded by a record or a chunk, never by the file), chunks decompressed, every length
/// bounded by [`RECORD_LIMIT`] and every chunk's CRC checked before it is used; `each` may stop
/// the read with an error. Returns whether the data section ended properly (a complete file),
/// or the reason it could not be read further.
pub fn read_records(
    mut source: impl std::io::Read,
    mut each: impl FnMut(mcap::records::Record<'_>) -> Result<(), StopError>,
) -> Result<bool, ReadError> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_record_length_limit(RECORD_LIMIT)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_chunk_crcs(true),
    );
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need);
                let n = loop {
                    match source.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => return Err(ReadError::Io(e)),
                    }
                };
                reader.notify_read(n);
            }
            LinearReadEvent::Record { data, opcode } => {
                let record = mcap::parse_record(opcode, data)?;
                if matches!(record, mcap::records::Record::DataEnd(_)) {
                    return Ok(true);
                }
                each(record).map_err(ReadError::Stopped)?;
            }
        }
    }
    Ok(false)
}

/// Opens a recording for a streaming read; a file that does not begin as MCAP is refused.
pub fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, RecordingError> {
    use std::io::{BufRead, BufReader};
    let read = |detail: String| RecordingError::Read {
        path: path.display().to_string(),
        detail,
    };
    // Looked at before it is opened: a pipe would wait for a writer, a device never end.
    let meta = std::fs::metadata(path).map_err(|e| read(e.to_string()))?;
    if !meta.is_file() {
        return Err(read(
            "not a regular file (a directory, a device or a pipe): a recording is a file".into(),
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| read(e.to_string()))?;
    let mut r = BufReader::with_capacity(READ_BUFFER, file);
    let head = r.fill_buf().map_err(|e| read(e.to_string()))?;
    if !head.starts_with(mcap::MAGIC) {
        return Err(read(NOT_MCAP.into()));
    }
    Ok(r)
}

/// The read buffer of a streaming read.
const READ_BUFFER: usize = 1 << 16;

/// What a file that does not begin as an MCAP file is called.
pub const NOT_MCAP: &str = "not an MCAP recording (it does not begin with the MCAP magic)";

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
    /// `teleop`.
    Teleop(Teleop),
    /// `remote`.
    Remote(Remote),
    /// `link`.
    Link(Link),
}

impl Sample {
    /// Its topic's name and its stamp.
    pub fn topic_and_stamp(&self) -> (&'static str, &hexapod_ipc_types::Stamp) {
        use hexapod_ipc_types::topics;
        match self {
            Sample::Command(m) => (topics::COMMAND.name(), &m.stamp),
            Sample::Feedback(m) => (topics::FEEDBACK.name(), &m.stamp),
            Sample::Plan(m) => (topics::PLAN.name(), &m.stamp),
            Sample::Joints(m) => (topics::JOINTS.name(), &m.stamp),
            Sample::Key(m) => (topics::KEY.name(), &m.stamp),
            Sample::Event(m) => (topics::EVENT.name(), &m.stamp),
            Sample::Status(m) => (topics::STATUS.name(), &m.stamp),
            Sample::Truth(m) => (topics::TRUTH.name(), &m.stamp),
            Sample::Teleop(m) => (topics::TELEOP.name(), &m.stamp),
            Sample::Remote(m) => (topics::REMOTE.name(), &m.stamp),
            Sample::Link(m) => (topics::LINK.name(), &m.stamp),
        }
    }
}

/// What a recording says about its run: the `run` metadata and the attached configs, which the
/// recorder writes before the first message.
#[derive(Clone, Debug, Default)]
pub struct RunHeader {
    /// The file, for messages.
    pub path: String,
    /// The `run` metadata record (mode, dt_s, end_tick, version).
    pub run: BTreeMap<String, String>,
    /// The attachments by name (`vehicle.toml`, `scenario.toml`).
    pub attachments: BTreeMap<String, Vec<u8>>,
}

impl RunHeader {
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
}

/// What a streamed reader is handed each message with: the header, the publish time, the
/// sample; an error stops the read.
pub type Each<'a> = dyn FnMut(&RunHeader, u64, Sample) -> Result<(), StopError> + 'a;

/// Why a reader's callback stopped a read: its own error, whatever it is.
pub type StopError = Box<dyn std::error::Error + Send + Sync>;

/// Why the records of a file could not be read on.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Not MCAP as the reader takes it (a bad record, a bad CRC, a record too long).
    #[error(transparent)]
    Mcap(#[from] mcap::McapError),
    /// The file could not be read.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The callback stopped the read.
    #[error(transparent)]
    Stopped(StopError),
}

/// A recorded message that does not decode as its topic's type.
#[derive(Debug, thiserror::Error)]
#[error("{topic} message: {source}")]
pub struct DecodeError {
    /// The topic.
    pub topic: String,
    /// Why.
    #[source]
    pub source: CdrError,
}

/// Streams a recording: each message, decoded, in file order with its publish time (ns), and
/// the header as read so far (complete from the first message on). Memory is bounded by a
/// chunk, not by the file. `each` may stop the read with an error (reported as a content
/// error of the file). Returns the header.
///
/// A recording split into parts (`crate::series`) is read as one: its parts in order.
pub fn stream(
    path: &Path,
    mut each: impl FnMut(&RunHeader, u64, Sample) -> Result<(), StopError>,
) -> Result<RunHeader, RecordingError> {
    let mut first: Option<RunHeader> = None;
    for part in crate::series::series(path) {
        let shown = part.display().to_string();
        match open(&part).and_then(|source| stream_from(source, &shown, &mut each)) {
            Ok(header) => {
                first.get_or_insert(header);
            }
            // A killed series' last part ends where its run did: read up to the cut.
            Err(RecordingError::Read { .. }) if crate::series::is_partial(&part) => {}
            Err(e) => return Err(e),
        }
    }
    first.ok_or_else(|| RecordingError::Read {
        path: path.display().to_string(),
        detail: "no file".into(),
    })
}

/// [`stream`] from any source; `shown` names it in errors.
pub fn stream_from(
    source: impl std::io::Read,
    shown: &str,
    mut each: impl FnMut(&RunHeader, u64, Sample) -> Result<(), StopError>,
) -> Result<RunHeader, RecordingError> {
    let mut header = RunHeader {
        path: shown.to_owned(),
        ..RunHeader::default()
    };
    // Each channel's topic, and whether its schema is an older version of today's type
    // (then the fields it lacks at the end read as zero).
    let mut topics: BTreeMap<u16, (String, bool)> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut stopped = None;
    let complete = read_records(source, |record| {
        use mcap::records::Record;
        match record {
            Record::Schema { header, data } => {
                schemas.insert(header.id, String::from_utf8_lossy(&data).into_owned());
            }
            Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).map_or("", String::as_str);
                let topic = topics::graph_name(&c.topic).to_owned();
                let older = older_schema(&topic, schema);
                topics.insert(c.id, (topic, older));
            }
            Record::Attachment {
                header: a, data, ..
            } => {
                header.attachments.insert(a.name, data.into_owned());
            }
            Record::Metadata(m) if m.name == "run" => header.run.extend(m.metadata),
            Record::Message { header: m, data } => {
                let (topic, older) = topics
                    .get(&m.channel_id)
                    .map_or(("", false), |(t, o)| (t.as_str(), *o));
                if let Some(sample) = decode_sample(topic, &data, older)? {
                    each(&header, m.publish_time, sample)
                        .inspect_err(|e| stopped = Some(e.to_string()))?;
                }
            }
            _ => {}
        }
        Ok(())
    });
    match (complete, stopped) {
        (_, Some(detail)) => Err(header.content(detail)),
        (Err(e), None) => Err(RecordingError::Read {
            path: shown.to_owned(),
            detail: e.to_string(),
        }),
        (Ok(false), None) => Err(RecordingError::Read {
            path: shown.to_owned(),
            detail: "the file ends early (truncated? `hexapod recover` salvages it)".into(),
        }),
        (Ok(true), None) => Ok(header),
    }
}

/// A message of a recorded topic, decoded (`None`: a topic this reader does not know).
pub(crate) fn decode_sample(
    topic: &str,
    data: &[u8],
    older: bool,
) -> Result<Option<Sample>, DecodeError> {
    let bad = |source: CdrError| DecodeError {
        topic: topic.to_owned(),
        source,
    };
    Ok(Some(match topic {
        t if t == topics::COMMAND.name() => {
            Sample::Command(decode::<Command>(data, older).map_err(bad)?)
        }
        t if t == topics::FEEDBACK.name() => {
            Sample::Feedback(decode::<Feedback>(data, older).map_err(bad)?)
        }
        t if t == topics::PLAN.name() => Sample::Plan(decode::<Plan>(data, older).map_err(bad)?),
        t if t == topics::JOINTS.name() => {
            Sample::Joints(decode::<Joints>(data, older).map_err(bad)?)
        }
        t if t == topics::KEY.name() => Sample::Key(decode::<Key>(data, older).map_err(bad)?),
        t if t == topics::EVENT.name() => Sample::Event(decode::<Event>(data, older).map_err(bad)?),
        t if t == topics::STATUS.name() => {
            Sample::Status(decode::<Status>(data, older).map_err(bad)?)
        }
        t if t == topics::TRUTH.name() => Sample::Truth(decode::<Truth>(data, older).map_err(bad)?),
        t if t == topics::TELEOP.name() => {
            Sample::Teleop(decode::<Teleop>(data, older).map_err(bad)?)
        }
        t if t == topics::REMOTE.name() => {
            Sample::Remote(decode::<Remote>(data, older).map_err(bad)?)
        }
        t if t == topics::LINK.name() => Sample::Link(decode::<Link>(data, older).map_err(bad)?),
        _ => return Ok(None),
    }))
}

/// A recording, decoded and held in memory (for the tools that need all of it at once:
/// playback, render, the tests); the others [`stream`] it.
pub struct RecordedRun {
    /// Its run metadata and attachments.
    pub header: RunHeader,
    /// Every message in file order with its publish time, ns.
    pub samples: Vec<(u64, Sample)>,
}

impl RecordedRun {
    /// Reads and decodes a whole recording.
    pub fn load(path: &Path) -> Result<RecordedRun, RecordingError> {
        let mut samples = Vec::new();
        let header = stream(path, |_, t, s| {
            samples.push((t, s));
            Ok(())
        })?;
        Ok(RecordedRun { header, samples })
    }

    /// Decodes a recording held in memory; `shown` names it in errors.
    pub fn from_bytes(bytes: &[u8], shown: &str) -> Result<RecordedRun, RecordingError> {
        let mut samples = Vec::new();
        let header = stream_from(bytes, shown, |_, t, s| {
            samples.push((t, s));
            Ok(())
        })?;
        Ok(RecordedRun { header, samples })
    }

    /// An error about this recording's content.
    pub fn content(&self, detail: impl Into<String>) -> RecordingError {
        self.header.content(detail)
    }

    /// The tick period the run used.
    pub fn dt_s(&self) -> Result<f64, RecordingError> {
        self.header.dt_s()
    }

    /// An attachment as text.
    pub fn attachment_text(&self, name: &str) -> Result<String, RecordingError> {
        self.header.attachment_text(name)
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

/// Every message of `topic` in a recording (its parts in order), as its bytes, streamed:
/// what a reader of a channel that is not the graph's own needs (`hexapod info` counting the
/// `/log` lines by level).
pub fn each_message(
    path: &Path,
    topic: &str,
    mut each: impl FnMut(&[u8]),
) -> Result<(), RecordingError> {
    each_message_timed(path, topic, |_, data| each(data))
}

/// [`each_message`], with each message's log time, ns.
pub fn each_message_timed(
    path: &Path,
    topic: &str,
    mut each: impl FnMut(u64, &[u8]),
) -> Result<(), RecordingError> {
    for part in crate::series::series(path) {
        let mut wanted: Option<std::collections::BTreeSet<u16>> = Some(Default::default());
        let shown = part.display().to_string();
        read_records(open(&part)?, |record| {
            use mcap::records::Record;
            match record {
                Record::Channel(c) if topics::graph_name(&c.topic) == topic => {
                    wanted.get_or_insert_default().insert(c.id);
                }
                Record::Message { header, data }
                    if wanted
                        .as_ref()
                        .is_some_and(|w| w.contains(&header.channel_id)) =>
                {
                    each(header.log_time, &data);
                }
                _ => {}
            }
            Ok(())
        })
        .map_err(|e| RecordingError::Read {
            path: shown.clone(),
            detail: e.to_string(),
        })?;
    }
    Ok(())
}

/// A message of today's type `T`, from a recording of its version (`older`: an earlier one).
fn decode<T: RosMessage>(data: &[u8], older: bool) -> Result<T, CdrError> {
    if older {
        T::from_cdr_evolved(data)
    } else {
        T::from_cdr(data)
    }
}

/// Whether the schema a recording gives `topic` is an older version of today's type.
pub(crate) fn older_schema(topic: &str, schema: &str) -> bool {
    match topic {
        t if t == topics::COMMAND.name() => Command::is_older_definition(schema),
        t if t == topics::FEEDBACK.name() => Feedback::is_older_definition(schema),
        t if t == topics::PLAN.name() => Plan::is_older_definition(schema),
        t if t == topics::JOINTS.name() => Joints::is_older_definition(schema),
        t if t == topics::KEY.name() => Key::is_older_definition(schema),
        t if t == topics::EVENT.name() => Event::is_older_definition(schema),
        t if t == topics::STATUS.name() => Status::is_older_definition(schema),
        t if t == topics::TRUTH.name() => Truth::is_older_definition(schema),
        t if t == topics::TELEOP.name() => Teleop::is_older_definition(schema),
        t if t == topics::REMOTE.name() => Remote::is_older_definition(schema),
        t if t == topics::LINK.name() => Link::is_older_definition(schema),
        _ => false,
    }
}
