//! `hexapod recover FILE -o OUT`: a recording cut short (the launcher killed, the disk full)
//! has no summary and may end inside a chunk. The recorder closes a chunk at least once a second,
//! so every complete record before the cut is readable: they are read in file order until the
//! first one that is not, and written to a new, complete recording (same schema and channel
//! ids, attachments and metadata kept, a fresh summary and index).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::Record;

use crate::recording::{RecordingError, open};

/// What a scan of a recording found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Scan {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// First and last publish time of any message, ns.
    pub span_ns: Option<(u64, u64)>,
    /// Attachment names.
    pub attachments: Vec<String>,
    /// Metadata records: name -> entries.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The file ended cleanly (data end record reached).
    pub complete: bool,
    /// Why reading stopped early, if it did.
    pub stopped: Option<String>,
}

/// What `hexapod info` (and `recover`) report about a file: its scan, flattened.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Info {
    /// The file.
    pub file: String,
    /// The file ended cleanly.
    pub complete: bool,
    /// Why reading stopped early, if it did.
    pub stopped: Option<String>,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Messages in all.
    pub total: u64,
    /// From the first message's publish time to the last's, s.
    pub span_s: f64,
    /// Attachment names.
    pub attachments: Vec<String>,
    /// Metadata records: name -> entries.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Info {
    /// The report of a scan of `file`.
    pub fn new(file: &Path, scan: &Scan) -> Info {
        Info {
            file: file.display().to_string(),
            complete: scan.complete,
            stopped: scan.stopped.clone(),
            messages: scan.messages.clone(),
            total: scan.total(),
            span_s: scan.span_ns.map_or(0.0, |(a, b)| (b - a) as f64 / 1e9),
            attachments: scan.attachments.clone(),
            metadata: scan.metadata.clone(),
        }
    }
}

impl std::fmt::Display for Info {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}: {} messages over {:.2} s, {}",
            self.file,
            self.total,
            self.span_s,
            if self.complete {
                "complete".to_owned()
            } else {
                format!(
                    "truncated ({}; `hexapod recover` salvages it)",
                    self.stopped.as_deref().unwrap_or("no data end")
                )
            }
        )?;
        for (topic, n) in &self.messages {
            writeln!(f, "  {topic:<10} {n:>8}")?;
        }
        for (name, entries) in &self.metadata {
            let kv: Vec<String> = entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
            writeln!(f, "  metadata {name}: {}", kv.join(", "))?;
        }
        if !self.attachments.is_empty() {
            writeln!(f, "  attachments: {}", self.attachments.join(", "))?;
        }
        Ok(())
    }
}

impl Scan {
    /// Messages of every topic.
    pub fn total(&self) -> u64 {
        self.messages.values().sum()
    }
}

/// Reads every complete record of `source` in order (streaming: a chunk at a time), handing
/// each to `each`; stops at the end of the data or at the first record that cannot be read.
fn records(
    source: impl std::io::Read,
    mut each: impl FnMut(Record<'_>) -> mcap::McapResult<()>,
) -> Scan {
    let mut scan = Scan::default();
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let result = crate::recording::read_records(source, |record| {
        match &record {
            Record::Channel(c) => {
                channels.insert(c.id, c.topic.clone());
            }
            Record::Message { header, .. } => {
                let topic = channels
                    .get(&header.channel_id)
                    .cloned()
                    .unwrap_or_else(|| format!("channel {}", header.channel_id));
                *scan.messages.entry(topic).or_default() += 1;
                let t = header.publish_time;
                scan.span_ns = Some(scan.span_ns.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
            }
            Record::Attachment { header, .. } => scan.attachments.push(header.name.clone()),
            Record::Metadata(m) => {
                scan.metadata.insert(m.name.clone(), m.metadata.clone());
            }
            _ => {}
        }
        each(record).map_err(|e| e.to_string())
    });
    match result {
        Ok(complete) => {
            scan.complete = complete;
            if !complete {
                scan.stopped = Some("the file ends without its data end record".into());
            }
        }
        Err(e) => scan.stopped = Some(e),
    }
    scan
}

/// What a recording holds, read record by record as a stream (works on a truncated file too).
pub fn scan(path: &Path) -> Result<Scan, RecordingError> {
    Ok(records(open(path)?, |_| Ok(())))
}

/// [`scan`] of a recording held in memory.
pub fn scan_bytes(bytes: &[u8]) -> Scan {
    records(bytes, |_| Ok(()))
}

/// Salvages `input` into `output`; returns what was kept.
pub fn recover(input: &Path, output: &Path) -> Result<Scan, RecordingError> {
    let shown = input.display().to_string();
    let read = |detail: String| RecordingError::Read {
        path: shown.clone(),
        detail,
    };
    let source = open(input)?;
    if input.canonicalize().ok() == output.canonicalize().ok() {
        return Err(read("the output must be another file".into()));
    }
    let file = std::fs::File::create(output).map_err(|e| RecordingError::Read {
        path: output.display().to_string(),
        detail: e.to_string(),
    })?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .create(BufWriter::new(file))
        .map_err(|e| read(e.to_string()))?;
    let scan = records(source, |record| match record {
        Record::Schema { header, data } => w
            .add_schema_with_id(header.id, &header.name, &header.encoding, &data)
            .map(|_| ()),
        Record::Channel(c) => w
            .add_channel_with_id(
                c.id,
                c.schema_id,
                &c.topic,
                &c.message_encoding,
                &c.metadata,
            )
            .map(|_| ()),
        Record::Message { header, data } => w.write_to_known_channel(&header, &data),
        Record::Attachment { header, data, .. } => w.attach(&mcap::Attachment {
            log_time: header.log_time,
            create_time: header.create_time,
            name: header.name,
            media_type: header.media_type,
            data: Cow::Borrowed(&data),
        }),
        Record::Metadata(m) => w.write_metadata(&m),
        _ => Ok(()),
    });
    w.finish().map_err(|e| read(e.to_string()))?;
    if scan.total() == 0 {
        let _ = std::fs::remove_file(output);
        return Err(read(format!(
            "no complete message to salvage ({})",
            scan.stopped.as_deref().unwrap_or("empty")
        )));
    }
    Ok(scan)
}
