//! `hexapod recover FILE -o OUT`: a recording cut short (the launcher killed, the disk full)
//! has no summary and may end inside a chunk. The recorder closes a chunk at least once a second,
//! so every complete record before the cut is readable: they are read in file order until the
//! first one that is not, and written to a new, complete recording (same schema and channel
//! ids, attachments and metadata kept, a fresh summary and index).

use hexapod_ipc_types::topics::graph_name;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use std::io::{Read, Seek, SeekFrom};

use mcap::records::{Record, op};

use crate::recording::{
    RECORD_LIMIT, RecordingError, Sample, StopError, decode_sample, older_schema, open,
};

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
    /// The records that could not be read and were skipped (the walk went on after each).
    pub damaged: Vec<String>,
    /// Files of the recording (more than one when it was split).
    pub parts: usize,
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
    /// The records that could not be read and were skipped.
    pub damaged: Vec<String>,
    /// Files of the recording (more than one when it was split into parts).
    pub parts: usize,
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
            damaged: scan.damaged.clone(),
            parts: scan.parts.max(1),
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
            "{}{}: {} messages over {:.2} s, {}",
            self.file,
            if self.parts > 1 {
                format!(" (and {} more parts)", self.parts - 1)
            } else {
                String::new()
            },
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
        for d in &self.damaged {
            writeln!(f, "  damaged: {d}")?;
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

/// Opcodes a record of an MCAP data section may have.
const DATA_OPCODES: [u8; 9] = [
    op::HEADER,
    op::SCHEMA,
    op::CHANNEL,
    op::MESSAGE,
    op::CHUNK,
    op::MESSAGE_INDEX,
    op::ATTACHMENT,
    op::METADATA,
    op::DATA_END,
];

/// How far past a damaged record header the walk looks for the next good one, bytes (more than
/// a chunk of the recorder's, compressed or not).
const RESYNC_WINDOW: usize = 4 << 20;

/// The length of an MCAP record header: opcode and length.
const HEADER: u64 = 9;

/// Whether `bytes` (at least a header) begin like a record of the data section that fits in
/// `room` bytes.
fn plausible(bytes: &[u8], room: u64) -> Option<u64> {
    let opcode = *bytes.first()?;
    let len = u64::from_le_bytes(bytes.get(1..9)?.try_into().ok()?);
    (DATA_OPCODES.contains(&opcode) && len <= RECORD_LIMIT as u64 && HEADER + len <= room)
        .then_some(len)
}

/// Reads every readable record of `source` in file order, handing each to `each`. Each
/// top-level record (a chunk with everything in it, an attachment, ...) is read and checked on
/// its own, so a damaged one (a CRC that does not match, a record that does not parse) is
/// skipped, named in the scan, and the walk goes on at the next; past a damaged record header it
/// resynchronises at the next plausible one. It stops at the data end record or where the file
/// ends. A record `each` refuses (a message of a channel lost with a damaged chunk) is counted,
/// not fatal.
fn records<S: Read + Seek>(
    mut source: S,
    mut each: impl FnMut(Record<'_>) -> mcap::McapResult<()>,
) -> Scan {
    let mut scan = Scan::default();
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let len = match source.seek(SeekFrom::End(0)) {
        Ok(len) => len,
        Err(e) => {
            scan.stopped = Some(e.to_string());
            return scan;
        }
    };
    let mut refused = 0u64;
    // A complete file's summary repeats its schemas and channels: known first, the chunks after
    // a damaged first one (which holds them in the data) still name their topics.
    summary_records(&mut source, |r| {
        if let Record::Channel(c) = &r {
            channels.insert(c.id, graph_name(&c.topic).to_owned());
        }
        if each(r).is_err() {
            refused += 1;
        }
    });
    let mut pos = mcap::MAGIC.len() as u64;
    let mut record = Vec::new();
    while pos < len {
        let mut header = [0u8; HEADER as usize];
        let got = read_at(&mut source, pos, &mut header);
        let Some(rlen) = plausible(&header[..got], len - pos) else {
            if got < HEADER as usize || pos + HEADER > len {
                scan.stopped = Some("the file ends inside a record header".into());
                break;
            }
            match resync(&mut source, pos + 1, len) {
                Some(next) => {
                    scan.damaged.push(format!(
                        "bytes {pos}-{next}: not a record (a damaged header); skipped"
                    ));
                    pos = next;
                    continue;
                }
                None => {
                    scan.stopped = Some(format!(
                        "byte {pos}: not a record, and no good one follows (truncated or damaged)"
                    ));
                    break;
                }
            }
        };
        // One record on its own, as a file of its own: magic, then the record.
        record.clear();
        record.extend_from_slice(mcap::MAGIC);
        record.extend_from_slice(&header);
        record.resize(record.len() + rlen as usize, 0);
        let body = &mut record[mcap::MAGIC.len() + HEADER as usize..];
        if read_at(&mut source, pos + HEADER, body) < body.len() {
            scan.stopped = Some(format!("the file ends inside a record (at byte {pos})"));
            break;
        }
        let result = crate::recording::read_records(&record[..], |r| {
            match &r {
                Record::Channel(c) => {
                    channels.insert(c.id, graph_name(&c.topic).to_owned());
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
            if each(r).is_err() {
                refused += 1;
            }
            Ok(())
        });
        match result {
            Ok(true) => {
                scan.complete = true;
                break;
            }
            Ok(false) => {}
            Err(e) => scan.damaged.push(format!(
                "{} at byte {pos}: {e}; skipped",
                opcode_name(header[0])
            )),
        }
        pos += HEADER + rlen;
    }
    if !scan.complete && scan.stopped.is_none() {
        scan.stopped = Some("the file ends without its data end record".into());
    }
    if refused > 0 {
        scan.damaged.push(format!(
            "{refused} records that name a schema or channel lost with a damaged record; skipped"
        ));
    }
    scan
}

/// Reads up to `buf.len()` bytes at `pos`; how many it read.
fn read_at<S: Read + Seek>(source: &mut S, pos: u64, buf: &mut [u8]) -> usize {
    if source.seek(SeekFrom::Start(pos)).is_err() {
        return 0;
    }
    let mut n = 0;
    while n < buf.len() {
        match source.read(&mut buf[n..]) {
            Ok(0) | Err(_) => break,
            Ok(k) => n += k,
        }
    }
    n
}

/// The offset of the first plausible record after `from` (within [`RESYNC_WINDOW`]) whose
/// successor is plausible too (or the end of the file).
fn resync<S: Read + Seek>(source: &mut S, from: u64, len: u64) -> Option<u64> {
    let mut window = vec![0u8; RESYNC_WINDOW.min((len - from) as usize)];
    let n = read_at(source, from, &mut window);
    window.truncate(n);
    (0..window.len()).find_map(|k| {
        let at = from + k as u64;
        let rlen = plausible(&window[k..], len - at)?;
        let next = at + HEADER + rlen;
        let mut h = [0u8; HEADER as usize];
        let got = read_at(source, next, &mut h);
        (next == len || plausible(&h[..got], len - next).is_some()).then_some(at)
    })
}

/// A record kind as the report names it.
fn opcode_name(opcode: u8) -> &'static str {
    match opcode {
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::ATTACHMENT => "attachment",
        op::METADATA => "metadata",
        _ => "record",
    }
}

/// The schemas and channels of a complete file's summary (which repeats them), for the chunks
/// after a damaged first one; nothing when the file has no summary (it was cut short).
fn summary_records<S: Read + Seek>(source: &mut S, mut each: impl FnMut(Record<'_>)) {
    let Ok(len) = source.seek(SeekFrom::End(0)) else {
        return;
    };
    // The footer: opcode, length 20, summary start, summary offset start, CRC; then the magic.
    let footer_len = HEADER + 20 + mcap::MAGIC.len() as u64;
    if len < footer_len + mcap::MAGIC.len() as u64 {
        return;
    }
    let mut footer = [0u8; 37];
    if read_at(source, len - footer_len, &mut footer) < footer.len()
        || footer[0] != op::FOOTER
        || &footer[29..] != mcap::MAGIC
    {
        return;
    }
    let start = u64::from_le_bytes(footer[9..17].try_into().unwrap_or_default());
    if start == 0 || start >= len - footer_len {
        return;
    }
    let mut pos = start;
    while pos + HEADER <= len - footer_len {
        let mut header = [0u8; HEADER as usize];
        let got = read_at(source, pos, &mut header);
        let opcode = header[0];
        let rlen = u64::from_le_bytes(header[1..9].try_into().unwrap_or_default());
        if got < header.len() || rlen > RECORD_LIMIT as u64 || pos + HEADER + rlen > len {
            return;
        }
        if opcode == op::SCHEMA || opcode == op::CHANNEL {
            let mut body = vec![0u8; rlen as usize];
            if read_at(source, pos + HEADER, &mut body) == body.len()
                && let Ok(r) = mcap::parse_record(opcode, &body)
            {
                each(r);
            }
        }
        pos += HEADER + rlen;
    }
}

/// What a recording holds, read record by record as a stream (works on a truncated file too).
///
/// A recording split into parts is scanned as one: counts and span over every part, complete
/// when every part is.
pub fn scan(path: &Path) -> Result<Scan, RecordingError> {
    let mut all = Scan::default();
    for (n, part) in crate::series::series(path).iter().enumerate() {
        let s = match open(part) {
            Ok(source) => records(source, |_| Ok(())),
            // A killed series' last part, cut before it had a record: nothing in it.
            Err(e) if n > 0 && crate::series::is_partial(part) => Scan {
                stopped: Some(e.to_string()),
                ..Scan::default()
            },
            Err(e) => return Err(e),
        };
        if n == 0 {
            all = s;
            all.parts = 1;
            continue;
        }
        all.parts += 1;
        for (topic, k) in s.messages {
            *all.messages.entry(topic).or_default() += k;
        }
        all.span_ns = match (all.span_ns, s.span_ns) {
            (Some((a, b)), Some((c, d))) => Some((a.min(c), b.max(d))),
            (x, y) => x.or(y),
        };
        let shown = part.display();
        all.damaged
            .extend(s.damaged.into_iter().map(|d| format!("{shown}: {d}")));
        if all.stopped.is_none() {
            all.stopped = s.stopped.map(|why| format!("{shown}: {why}"));
        }
        all.complete &= s.complete;
    }
    Ok(all)
}

/// [`scan`] of a recording held in memory.
pub fn scan_bytes(bytes: &[u8]) -> Scan {
    records(std::io::Cursor::new(bytes), |_| Ok(()))
}

/// Salvages `input` into `output`; returns what was kept.
pub fn recover(input: &Path, output: &Path) -> Result<Scan, RecordingError> {
    copy_adding(input, output, &[], &[], |_| Ok(Vec::new()))
}

/// A channel [`copy_adding`] adds to the copy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AddedChannel {
    /// Its topic.
    pub topic: String,
    /// Its schema's name, encoding and data.
    pub schema_name: String,
    /// See `schema_name`.
    pub schema_encoding: String,
    /// See `schema_name`.
    pub schema: Vec<u8>,
    /// Its message encoding.
    pub message_encoding: String,
}

/// What [`copy_adding`] hands its caller on the way.
#[derive(Debug)]
pub enum Copied<'a> {
    /// An attachment (the run's configs come before its messages) with its log time, ns.
    Attachment(&'a str, &'a [u8], u64),
    /// A sample of a graph topic with its log time, ns.
    Sample(u64, &'a Sample),
    /// A message of a dropped topic (its topic, log time and data), for a copy that writes it
    /// anew (`hexapod export` writes an older recording's protobuf log as a ROS 2 one).
    Dropped(&'a str, u64, &'a [u8]),
}

/// A message to add: the index of its channel in the added ones, its log time (ns) and data.
pub type Added = (usize, u64, Vec<u8>);

/// The first schema and channel id of the added channels (above any the recorder gives).
const ADDED_ID0: u16 = 0xF000;

/// Copies `input` into `output` record by record, as [`recover`] does (a damaged record is
/// skipped), leaving out the messages and channels of `drop_topics` and adding the `added`
/// channels; `each` is handed every attachment and every decoded sample in file order and
/// returns the messages to add after it (`hexapod export` adds the 3D view to an older
/// recording). Memory is bounded by a record.
pub fn copy_adding(
    input: &Path,
    output: &Path,
    added: &[AddedChannel],
    drop_topics: &[&str],
    mut each: impl FnMut(Copied) -> Result<Vec<Added>, StopError>,
) -> Result<Scan, RecordingError> {
    let shown = input.display().to_string();
    let read = |detail: String| RecordingError::Read {
        path: shown.clone(),
        detail,
    };
    let source = open(input)?;
    if input.canonicalize().ok() == output.canonicalize().ok() {
        return Err(read("the output must be another file".into()));
    }
    let file = crate::recorder::new_file(output).map_err(|e| RecordingError::Read {
        path: output.display().to_string(),
        detail: e.to_string(),
    })?;
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .create(BufWriter::new(file))
        .map_err(|e| read(e.to_string()))?;
    for (k, c) in added.iter().enumerate() {
        let id = ADDED_ID0 + k as u16;
        w.add_schema_with_id(id, &c.schema_name, &c.schema_encoding, &c.schema)
            .and_then(|_| {
                w.add_channel_with_id(id, id, &c.topic, &c.message_encoding, &BTreeMap::new())
            })
            .map_err(|e| read(e.to_string()))?;
    }
    // Each channel's topic and whether its schema is an older version of today's type.
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut topics: BTreeMap<u16, (String, bool)> = BTreeMap::new();
    // Channels of `drop_topics`.
    let mut dropped: BTreeMap<u16, bool> = BTreeMap::new();
    let mut sequence = 0u32;
    let mut failed: Option<String> = None;
    let scan = records(source, |record| {
        let mut add = |w: &mut mcap::Writer<_>, messages: Result<Vec<Added>, StopError>| {
            let messages = messages.unwrap_or_else(|e| {
                failed.get_or_insert(e.to_string());
                Vec::new()
            });
            for (k, log_time, data) in messages {
                sequence = sequence.wrapping_add(1);
                let header = mcap::records::MessageHeader {
                    channel_id: ADDED_ID0 + k as u16,
                    sequence,
                    log_time,
                    publish_time: log_time,
                };
                w.write_to_known_channel(&header, &data)?;
            }
            Ok(())
        };
        match record {
            Record::Schema { header, data } => {
                schemas.insert(header.id, String::from_utf8_lossy(&data).into_owned());
                // A recording before the ROS 2 names gives its types as `package/Type`.
                let name = if header.encoding == "ros2msg" {
                    hexapod_ipc_types::ros::ros2_type_name(&header.name)
                } else {
                    header.name.clone()
                };
                w.add_schema_with_id(header.id, &name, &header.encoding, &data)
                    .map(|_| ())
            }
            Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).map_or("", String::as_str);
                let graph = graph_name(&c.topic).to_owned();
                let older = older_schema(&graph, schema);
                topics.insert(c.id, (graph.clone(), older));
                dropped.insert(c.id, drop_topics.contains(&c.topic.as_str()));
                if drop_topics.contains(&c.topic.as_str()) {
                    return Ok(());
                }
                // ... and its graph topics by their names in the graph (`plan`).
                let channel = hexapod_ipc_types::topics::ALL
                    .iter()
                    .find(|t| t.name == graph)
                    .map_or(c.topic.as_str(), |t| t.channel);
                w.add_channel_with_id(c.id, c.schema_id, channel, &c.message_encoding, &c.metadata)
                    .map(|_| ())
            }
            Record::Message { header, data } => {
                let (topic, older) = topics
                    .get(&header.channel_id)
                    .map_or(("", false), |(t, o)| (t.as_str(), *o));
                if dropped.get(&header.channel_id).copied().unwrap_or(false) {
                    let topic = topic.to_owned();
                    return add(
                        &mut w,
                        each(Copied::Dropped(&topic, header.log_time, &data)),
                    );
                }
                w.write_to_known_channel(&header, &data)?;
                match decode_sample(topic, &data, older) {
                    Ok(Some(sample)) => add(&mut w, each(Copied::Sample(header.log_time, &sample))),
                    Ok(None) => Ok(()),
                    Err(e) => {
                        failed.get_or_insert(e.to_string());
                        Ok(())
                    }
                }
            }
            Record::Attachment { header, data, .. } => {
                w.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name.clone(),
                    media_type: header.media_type,
                    data: Cow::Borrowed(&data),
                })?;
                add(
                    &mut w,
                    each(Copied::Attachment(&header.name, &data, header.log_time)),
                )
            }
            Record::Metadata(m) => w.write_metadata(&m),
            _ => Ok(()),
        }
    });
    w.finish().map_err(|e| read(e.to_string()))?;
    if let Some(e) = failed {
        let _ = std::fs::remove_file(output);
        return Err(read(e));
    }
    if scan.total() == 0 {
        let _ = std::fs::remove_file(output);
        return Err(read(format!(
            "no complete message to salvage ({})",
            scan.stopped.as_deref().unwrap_or("empty")
        )));
    }
    Ok(scan)
}
