//! `hexapod info FILE` and `hexapod recover FILE -o OUT`: what a recording holds, and the
//! salvage of a truncated one.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::recording_file::partial_of;
use std::collections::BTreeMap;

use hexapod_foxglove::ros_std::read_log;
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
    /// The files of the series that are kept, oldest first.
    kept: Vec<String>,
    /// The parts the run deleted to stay within `[recording] max_total_mb` (every part before
    /// the oldest kept one), with their sizes in bytes where a kept part's rotation event
    /// says (an event went with the part it was recorded in).
    rotated_away: Vec<(String, Option<u64>)>,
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
        if self.kept.len() > 1 || !self.rotated_away.is_empty() {
            writeln!(f, "  series: kept {}", self.kept.join(", "))?;
        }
        if !self.rotated_away.is_empty() {
            let (first, last) = (
                &self.rotated_away[0].0,
                &self.rotated_away[self.rotated_away.len() - 1].0,
            );
            let known: Vec<u64> = self.rotated_away.iter().filter_map(|(_, b)| *b).collect();
            writeln!(
                f,
                "  rotated away (max_total_mb): {} parts, {first} to {last}; the last {} of them {:.1} MB",
                self.rotated_away.len(),
                known.len(),
                known.iter().sum::<u64>() as f64 / f64::from(1u32 << 20)
            )?;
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

/// A log level's name (`rcl_interfaces` numbers).
fn level_name(level: u8) -> &'static str {
    match level {
        10 => "DEBUG",
        20 => "INFO",
        30 => "WARN",
        40 => "ERROR",
        50 => "FATAL",
        _ => "UNKNOWN",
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
            let level = read_log(data).map_or("unreadable", |l| level_name(l.level));
            *log_levels.entry(level).or_insert(0) += 1;
        });
    }
    let (gaps, _) = gaps::of_recording(&a.file);
    let name = |p: &std::path::Path| {
        p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    };
    let files = hexapod_recording::series::series(&a.file);
    let kept: Vec<String> = files.iter().map(|p| name(p)).collect();
    let mut sizes = BTreeMap::new();
    // Up to any damage, as the gaps.
    let _ = hexapod_recording::recording::stream(&a.file, |_, _, sample| {
        if let hexapod_recording::Sample::Event(e) = sample
            && e.kind == hexapod_ipc_types::EventKind::RecordingRotated as u32
        {
            let text = e.text();
            let name = text
                .strip_prefix("rotated away ")
                .and_then(|t| t.split_whitespace().next())
                .unwrap_or(&text)
                .to_owned();
            sizes.insert(name, e.value.max(0) as u64);
        }
        Ok(())
    });
    // A series kept from part N (or given as part N) lost parts 0 to N-1 to its budget only
    // if a kept part says so; else it is a series read from a later part.
    let (base, first) = hexapod_recording::series::base_of(&files[0]);
    let rotated_away = if sizes.is_empty() {
        Vec::new()
    } else {
        (0..first)
            .map(|n| {
                let n = name(&hexapod_recording::series::part_path(&base, n));
                let b = sizes.get(&n).copied();
                (n, b)
            })
            .collect()
    };
    emit(
        &InfoReport {
            info,
            log_levels,
            gaps,
            kept,
            rotated_away,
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
        // The launcher's own lines mirror its events, listed already.
        if let Some(l) = read_log(data)
            && l.name != "hexapod"
        {
            let (text, tick) = match l.msg.rsplit_once(" tick=") {
                Some((t, n)) => (t.to_owned(), n.parse().unwrap_or(0)),
                None => (l.msg.clone(), 0),
            };
            lines.push((
                log_time,
                EventLine {
                    t_s: 0.0,
                    tick,
                    kind: level_name(l.level).to_owned(),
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
