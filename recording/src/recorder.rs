//! The MCAP recorder (docs/architecture.md): one channel per topic, named as a ROS 2 topic
//! (`/plan`), schema encoding `ros2msg` named as a ROS 2 type (`hexapod_msgs/msg/Plan`) with the
//! definition generated from the Rust type, message encoding `cdr`, so Foxglove, the official
//! `mcap` readers and ROS 2 tools (`rosbags`) decode the recording. The profile is `ros2`, and
//! every channel of it is one: the 3D view and the log are ROS 2 types too.
//!
//! `log_time` is the receive time, `publish_time` the stamp's `t_pub_ns`, `sequence` the stamp's
//! seq (modulo 2^32, the MCAP field's width). Chunks are zstd-compressed and closed at least
//! once a second of log time, so a crash loses at most the last second; [`Recorder::finish`]
//! writes the summary and indexes. Metadata records and attachments carry the configuration.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use hexapod_ipc_types::topics::{AnyTopic, Topic};
use hexapod_ipc_types::{RosMessage, Stamped};

/// The recorder's library name in the MCAP header.
pub const LIBRARY: &str = concat!("hexapod-launcher ", env!("CARGO_PKG_VERSION"));
/// Uncompressed bytes per chunk.
pub const CHUNK_BYTES: u64 = 128 * 1024;

/// Longest time between chunk flushes, in ns of log time.
pub const FLUSH_INTERVAL_NS: u64 = 1_000_000_000;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The file could not be created.
    #[error("cannot create recording {path}: {source}")]
    Create {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("recording: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message for a topic that was never added.
    #[error("recording: topic {0:?} was not added")]
    UnknownTopic(String),
}

/// Writes one recording.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: BTreeMap<String, (u16, &'static str)>,
    /// Channels of other message types (the 3D view's), by topic.
    raw_channels: BTreeMap<String, u16>,
    last_flush_ns: Option<u64>,
    messages: u64,
}

impl Recorder<BufWriter<File>> {
    /// A new recording at `path` (a file that does not exist yet: [`new_file`]).
    pub fn create(path: &Path) -> Result<Recorder<BufWriter<File>>, RecorderError> {
        let file = new_file(path).map_err(|source| RecorderError::Create {
            path: path.display().to_string(),
            source,
        })?;
        Recorder::new(BufWriter::new(file))
    }
}

/// A new file at `path`, mode 0644: never an existing one, never through a symbolic link
/// (`O_EXCL | O_NOFOLLOW`), so a recording cannot clobber or write through what it did not
/// create.
pub fn new_file(path: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt as _;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o644)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                std::io::Error::new(
                    e.kind(),
                    "exists (a recording is always a new file: choose another path, or remove it)",
                )
            } else {
                e
            }
        })
}

impl<W: Write + Seek> Recorder<W> {
    /// A recording written to `w`.
    pub fn new(w: W) -> Result<Recorder<W>, RecorderError> {
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Small chunks: each compression is a short burst of the recorder's CPU (about
            // 50 ms of a 1 kHz run), never milliseconds that would delay the vehicle's clock.
            .chunk_size(Some(CHUNK_BYTES))
            .profile("ros2")
            .library(LIBRARY)
            .create(w)?;
        Ok(Recorder {
            writer,
            channels: BTreeMap::new(),
            raw_channels: BTreeMap::new(),
            last_flush_ns: None,
            messages: 0,
        })
    }

    /// Adds a channel for `topic` carrying `T`.
    pub fn add_topic<T: RosMessage>(&mut self, topic: Topic<T>) -> Result<(), RecorderError> {
        self.add(topic.erased())
    }

    /// Adds a channel for a topic of a table (the graph's recorded topics).
    pub fn add(&mut self, topic: AnyTopic) -> Result<(), RecorderError> {
        let schema = self.writer.add_schema(
            &hexapod_ipc_types::ros::ros2_type_name(topic.schema_name),
            "ros2msg",
            (topic.schema)().as_bytes(),
        )?;
        let channel = self
            .writer
            .add_channel(schema, topic.channel, "cdr", &BTreeMap::new())?;
        self.channels
            .insert(topic.name.to_owned(), (channel, topic.schema_name));
        Ok(())
    }

    /// Records a message received at `log_time_ns`.
    pub fn write<T: Stamped>(
        &mut self,
        topic: Topic<T>,
        msg: &T,
        log_time_ns: u64,
    ) -> Result<(), RecorderError> {
        let topic = topic.name();
        let &(channel_id, schema) = self
            .channels
            .get(topic)
            .ok_or_else(|| RecorderError::UnknownTopic(topic.to_owned()))?;
        if schema != T::NAME {
            return Err(RecorderError::UnknownTopic(format!(
                "{topic} as {}",
                T::NAME
            )));
        }
        let stamp = msg.stamp();
        self.write_message(
            channel_id,
            stamp.seq as u32,
            log_time_ns,
            stamp.t_pub_ns,
            &msg.to_cdr(),
        )
    }

    /// Records a graph topic's message already encoded (a flight recorder's held one), by the
    /// topic's graph name.
    pub fn write_encoded(
        &mut self,
        topic: &str,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), RecorderError> {
        let &(channel_id, _) = self
            .channels
            .get(topic)
            .ok_or_else(|| RecorderError::UnknownTopic(topic.to_owned()))?;
        self.write_message(channel_id, sequence, log_time_ns, publish_time_ns, cdr)
    }

    /// Adds a channel of a message type that is not one of the graph's (the 3D view's
    /// `foxglove.SceneUpdate`, a ROS standard message): its schema as given. Returns its id.
    pub fn add_raw(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<u16, RecorderError> {
        let schema = self
            .writer
            .add_schema(schema_name, schema_encoding, schema)?;
        let id = self
            .writer
            .add_channel(schema, topic, message_encoding, &BTreeMap::new())?;
        self.raw_channels.insert(topic.to_owned(), id);
        Ok(id)
    }

    /// The id of a channel of [`Recorder::add_raw`], by its topic.
    pub fn raw_channel(&self, topic: &str) -> Option<u16> {
        self.raw_channels.get(topic).copied()
    }

    /// Records an encoded message on a channel of [`Recorder::add_raw`].
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecorderError> {
        self.write_message(channel_id, sequence, log_time_ns, log_time_ns, data)
    }

    fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecorderError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.writer.write_to_known_channel(&header, data)?;
        self.messages += 1;
        match self.last_flush_ns {
            None => self.last_flush_ns = Some(log_time_ns),
            Some(t) if log_time_ns.saturating_sub(t) >= FLUSH_INTERVAL_NS => {
                self.writer.flush()?;
                self.last_flush_ns = Some(log_time_ns);
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Writes a metadata record (graph config, vehicle, scenario, software version).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecorderError> {
        self.writer.write_metadata(&mcap::records::Metadata {
            name: name.to_owned(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Attaches a file's content (a configuration file).
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        data: &[u8],
        time_ns: u64,
    ) -> Result<(), RecorderError> {
        self.writer.attach(&mcap::Attachment {
            log_time: time_ns,
            create_time: time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: std::borrow::Cow::Borrowed(data),
        })?;
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// Closes the current chunk: everything so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecorderError> {
        self.writer.flush()?;
        Ok(())
    }

    /// Writes the summary and indexes (a clean stop).
    pub fn finish(mut self) -> Result<(), RecorderError> {
        self.writer.finish()?;
        Ok(())
    }
}
