//! `hexapod info FILE` and `hexapod recover FILE -o OUT`: what a recording holds, and the
//! salvage of a truncated one.

use std::path::PathBuf;

use clap::Args;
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
    emit(
        &Info::new(&a.file, &scan(&a.file)?),
        Format::json(a.json, false),
    )
}

pub fn recover(a: RecoverArgs) -> anyhow::Result<()> {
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
    emit(
        &Info::new(&a.output, &scan(&a.output)?),
        Format::json(a.json, false),
    )
}
