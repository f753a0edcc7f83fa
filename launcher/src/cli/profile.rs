//! `hexapod profile FILE`: per-stage latency, tick jitter and deadline misses of a recording.

use std::path::PathBuf;

use clap::Args;
use hexapod_analysis::esm_plot::write_figure;
use hexapod_analysis::profile::profile_file;

use super::{Format, emit};

#[derive(Args)]
pub struct ProfileArgs {
    /// The recording.
    file: PathBuf,
    /// Print the profile as JSON.
    #[arg(long)]
    json: bool,
    /// Write the latency histograms to this .svg or .png.
    #[arg(long, value_name = "OUT")]
    plot: Option<PathBuf>,
}

pub fn execute(a: ProfileArgs) -> anyhow::Result<()> {
    let p = profile_file(&a.file)?;
    emit(&p, Format::json(a.json, true))?;
    if let Some(out) = a.plot {
        write_figure(&p.svg(&p.name), &out)?;
        if !a.json {
            println!("  figure: {}", out.display());
        }
    }
    Ok(())
}
