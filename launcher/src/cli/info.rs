//! `hexapod info FILE` and `hexapod recover FILE -o OUT`: what a recording holds, and the
//! salvage of a truncated one.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::recording_file::partial_of;
use std::collections::BTreeMap;

use hexapod_launcher::service_log::LOG_TOPIC;
use hexapod_recording::gaps::{self, Gap};
use hexapod_recording::recording::{each_message, each_message_timed};
use hexapod_recording::recover::{Info, recover as salvage, scan};

use super::{Format, emit};

#[derive(Args)]
pub struct InfoArgs {
    /// The recording.
    file: PathBuf,
    /// Print it as JSON.
    #[arg(long)]
    json: bool,
    /// List the recording's events and log lines, in order, instead of its summary.
    #[arg(long)]
    events: bool,
}

#[derive(Args)]
pub struct RecoverArgs {
    /// The truncated recording.
    file: PathBuf,
    /// The recording to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Print what was kept as JSON.
    #[arg(long)]
    json: bool,
}

/// What `hexapod info` reports: the recording's summary, and its log lines by level.
#[derive(serde::Serialize)]
struct InfoReport {
    #[serde(flatten)]
    info: Info,
    /// `/log` lines per level (DEBUG, INFO, WARN, ERROR).
    log_levels: BTreeMap<&'static str, u64>,
    /// Samples missing from the recording (sequence numbers skipped), up to any damage.
    gaps: Vec<Gap>,
}

impl std::fmt::Display for InfoReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.info)?;
        if !self.log_levels.is_empty() {
            let levels: Vec<String> = self
                .log_levels
                .iter()
                .map(|(l, n)| format!("{n} {l}"))
                .collect();
            writeln!(f, "  log: {}", levels.join(", "))?;
        }
        if self.gaps.is_empty() {
            writeln!(f, "  gaps: none (no sample missing)")?;
        }
        for g in &self.gaps {
            writeln!(f, "  GAP: {g}")?;
        }
        Ok(())
    }
}

pub fn execute(a: InfoArgs) -> anyhow::Result<()> {
    missing_but_partial(&a.file)?;
    if a.events {
        return events(&a.file, a.json);
    }
    let info = Info::new(&a.file, &scan(&a.file)?);
    let mut log_levels = BTreeMap::new();
    if info.messages.contains_key(LOG_TOPIC) {
        // The lines up to any damage (the scan above reports it): a count, not a verdict.
        let _ = each_message(&a.file, LOG_TOPIC, |data| {
            use prost::Message as _;
            let level =
                foxglove::messages::Log::decode(data).map_or("unreadable", |l| match l.level {
                    1 => "DEBUG",
                    2 => "INFO",
                    3 => "WARN",
                    4 => "ERROR",
                    5 => "FATAL",
                    _ => "UNKNOWN",
                });
            *log_levels.entry(level).or_insert(0) += 1;
        });
    }
    let (gaps, _) = gaps::of_recording(&a.file);
    emit(
        &InfoReport {
            info,
            log_levels,
            gaps,
        },
        Format::json(a.json, false),
    )
}

/// One line of `hexapod info --events`: an Event, or a `/log` line.
#[derive(serde::Serialize)]
struct EventLine {
    /// Its publish time, s from the recording's first message.
    t_s: f64,
    /// The tick.
    tick: u64,
    /// The event's kind (`Log` for a log line's level name).
    kind: String,
    /// Who: the service.
    source: String,
    /// The event's value (none for a log line).
    value: Option<i64>,
    /// Its text.
    text: String,
}

/// `hexapod info FILE --events`: every Event and the services' log lines, in the order of
/// their times.
fn events(file: &std::path::Path, json: bool) -> anyhow::Result<()> {
    use hexapod_ipc_types::{EventKind, Source};
    let mut lines: Vec<(u64, EventLine)> = Vec::new();
    let read = hexapod_recording::recording::stream(file, |_, log_time, sample| {
        if let hexapod_recording::Sample::Event(e) = sample {
            let source = Source::ALL
                .iter()
                .find(|s| **s as u32 == e.service)
                .map_or_else(
                    || format!("source {}", e.service),
                    |s| format!("{s:?}").to_lowercase(),
                );
            lines.push((
                log_time,
                EventLine {
                    t_s: 0.0,
                    tick: e.stamp.tick,
                    kind: EventKind::try_from(e.kind)
                        .map_or_else(|_| format!("kind {}", e.kind), |k| format!("{k:?}")),
                    source,
                    value: Some(e.value),
                    text: e.text(),
                },
            ));
        }
        Ok(())
    });
    let _ = each_message_timed(file, LOG_TOPIC, |log_time, data| {
        use prost::Message as _;
        // The launcher's own lines mirror its events, listed already.
        if let Ok(l) = foxglove::messages::Log::decode(data)
            && l.name != "hexapod"
        {
            let (text, tick) = match l.message.rsplit_once(" tick=") {
                Some((t, n)) => (t.to_owned(), n.parse().unwrap_or(0)),
                None => (l.message.clone(), 0),
            };
            lines.push((
                log_time,
                EventLine {
                    t_s: 0.0,
                    tick,
                    kind: ["DEBUG", "DEBUG", "INFO", "WARN", "ERROR", "FATAL"]
                        .get(l.level as usize)
                        .unwrap_or(&"LOG")
                        .to_string(),
                    source: l.name,
                    value: None,
                    text,
                },
            ));
        }
    });
    lines.sort_by_key(|(t, _)| *t);
    let t0 = lines.first().map_or(0, |(t, _)| *t);
    let out: Vec<EventLine> = lines
        .into_iter()
        .map(|(t, mut l)| {
            l.t_s = t.saturating_sub(t0) as f64 / 1e9;
            l
        })
        .collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for l in &out {
            println!(
                "{:>9.3} s  tick {:>7}  {:<17} {:<9} {}{}",
                l.t_s,
                l.tick,
                l.kind,
                l.source,
                l.text,
                l.value
                    .filter(|v| *v != 0)
                    .map_or(String::new(), |v| format!(" ({v})"))
            );
        }
    }
    read.map(drop).map_err(anyhow::Error::from)
}

/// A recording that is not there, when its run's partial file is: the run was killed before
/// it finished (the file is renamed into place only then).
fn missing_but_partial(file: &std::path::Path) -> anyhow::Result<()> {
    let partial = partial_of(file);
    if !file.exists() && partial.exists() {
        anyhow::bail!(
            "{} is not there, but its run's partial recording {} is (the run did not finish): `hexapod recover {} -o OUT` salvages it",
            file.display(),
            partial.display(),
            partial.display()
        );
    }
    Ok(())
}

pub fn recover(a: RecoverArgs) -> anyhow::Result<()> {
    missing_but_partial(&a.file)?;
    let kept = salvage(&a.file, &a.output)?;
    if !a.json {
        println!(
            "{} -> {}: kept {} messages ({})",
            a.file.display(),
            a.output.display(),
            kept.total(),
            kept.stopped.as_deref().unwrap_or("the input was complete")
        );
    }
    // What was kept, and what of the input was damaged and skipped.
    let mut info = Info::new(&a.output, &scan(&a.output)?);
    info.damaged = kept.damaged;
    emit(&info, Format::json(a.json, false))
}
