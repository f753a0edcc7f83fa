//! `hexapod info FILE` and `hexapod recover FILE -o OUT`: what a recording holds, and the
//! salvage of a truncated one.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::recording_file::partial_of;
use std::collections::BTreeMap;

use hexapod_launcher::service_log::LOG_TOPIC;
use hexapod_recording::recording::each_message;
use hexapod_recording::recover::{Info, recover as salvage, scan};

use super::{Format, emit};

#[derive(Args)]
pub struct InfoArgs {
    /// The recording.
    file: PathBuf,
    /// Print it as JSON.
    #[arg(long)]
    json: bool,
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
        Ok(())
    }
}

pub fn execute(a: InfoArgs) -> anyhow::Result<()> {
    missing_but_partial(&a.file)?;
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
    emit(
        &InfoReport { info, log_levels },
        Format::json(a.json, false),
    )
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
