//! `hexapod render FILE --tick N -o OUT`: the top view of one recorded tick.

use std::path::PathBuf;

use clap::Args;
use hexapod_analysis::esm_plot::write_figure;
use hexapod_recording::RecordedRun;

#[derive(Args)]
pub struct RenderArgs {
    /// The recording.
    file: PathBuf,
    /// The tick.
    #[arg(long)]
    tick: u64,
    /// The figure to write (.svg or .png).
    #[arg(short, long)]
    output: PathBuf,
}

pub fn execute(a: RenderArgs) -> anyhow::Result<()> {
    let run = RecordedRun::load(&a.file)?;
    let title = format!(
        "{} tick {}",
        a.file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        a.tick
    );
    write_figure(
        &hexapod_analysis::render::render(&run, a.tick, &title)?,
        &a.output,
    )?;
    println!("{}", a.output.display());
    Ok(())
}
