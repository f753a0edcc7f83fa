//! `hexapod render FILE --tick N -o OUT`: the top view of one recorded tick; with `--console`,
//! the whole operator console as it stood at that tick.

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
    /// The whole console (a terminal frame) instead of the top view.
    #[arg(long)]
    console: bool,
    /// The console's terminal size in cells, WIDTHxHEIGHT.
    #[arg(long, default_value = "120x40", requires = "console", value_parser = cells)]
    size: (u16, u16),
}

/// A WIDTHxHEIGHT size.
fn cells(s: &str) -> Result<(u16, u16), BadSize> {
    let bad = || BadSize(s.to_owned());
    let (w, h) = s.split_once('x').ok_or_else(bad)?;
    Ok((w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?))
}

/// A `--size` that is not WIDTHxHEIGHT.
#[derive(Debug, thiserror::Error)]
#[error("{0:?} is not a size WIDTHxHEIGHT in cells, such as 120x40")]
struct BadSize(String);

pub fn execute(a: RenderArgs) -> anyhow::Result<()> {
    let run = RecordedRun::load(&a.file)?;
    let title = format!(
        "{} tick {}",
        a.file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        a.tick
    );
    let svg = if a.console {
        hexapod_analysis::render::render_console(&run, a.tick, a.size.0, a.size.1)?
    } else {
        hexapod_analysis::render::render(&run, a.tick, &title)?
    };
    write_figure(&svg, &a.output)?;
    println!("{}", a.output.display());
    Ok(())
}
