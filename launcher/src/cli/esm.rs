//! `hexapod esm FILE`: the stability of a foot configuration, and its figure.

use std::path::PathBuf;

use clap::Args;
use hexapod_analysis::esm::Analysis;
use hexapod_analysis::esm_plot::write_plot;

use super::{Format, emit, stem};

#[derive(Args)]
pub struct EsmArgs {
    /// Input JSON (see `analysis/src/esm.rs` or the README).
    file: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Write the figure (level curves, optimal paths, OSP) to this .svg or .png.
    #[arg(long, value_name = "OUT")]
    plot: Option<PathBuf>,
    /// Trace the optimal paths without the blending function: the oscillating search of the
    /// seed's Figure 5.17.
    #[arg(long)]
    no_blend: bool,
}

pub fn execute(a: EsmArgs) -> anyhow::Result<()> {
    let mut analysis = Analysis::load(&a.file)?;
    if a.no_blend {
        analysis = analysis.without_blending();
    }
    let name = stem(&a.file, "");
    emit(&analysis.report(&name), Format::json(a.json, true))?;
    if let Some(out) = a.plot {
        write_plot(&analysis, &name, &out)?;
        if !a.json {
            println!("  figure: {}", out.display());
        }
    }
    Ok(())
}
