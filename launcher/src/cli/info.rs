//! `hexapod info FILE` and `hexapod recover FILE -o OUT`: what a recording holds, and the
//! salvage of a truncated one.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::recording_file::partial_of;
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

pub fn execute(a: InfoArgs) -> anyhow::Result<()> {
    missing_but_partial(&a.file)?;
    emit(
        &Info::new(&a.file, &scan(&a.file)?),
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
