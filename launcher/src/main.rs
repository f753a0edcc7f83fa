//! `hexapod`: the command-line front end of the hexapod control stack.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hexapod_launcher::esm::Analysis;
use hexapod_launcher::esm_plot::write_plot;

#[derive(Parser)]
#[command(
    name = "hexapod",
    version,
    about = "Hexapod control stack (Messuri 1985, rebuilt)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Stability of a foot configuration: edges, static margin, ESM, OSP; optional figure.
    Esm {
        /// Input JSON (see `launcher/src/esm.rs` or the README).
        file: PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Write the figure (level curves, optimal paths, OSP) to this .svg or .png.
        #[arg(long, value_name = "OUT")]
        plot: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hexapod: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Esm { file, json, plot } => {
            let analysis = Analysis::load(&file)?;
            let name = file
                .file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
            let report = analysis.report(&name);
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!("{}", report.name);
                println!("  edge    static margin   energy level");
                for e in &report.edges {
                    println!(
                        "  {}-{}    {:>10.1} mm   {:>9.1} mm",
                        e.legs[0],
                        e.legs[1],
                        e.static_margin * 1e3,
                        e.energy_level * 1e3
                    );
                }
                println!("  static margin {:.1} mm", report.static_margin * 1e3);
                println!(
                    "  ESM {:.1} mm = {:.1} J (mass {} kg)",
                    report.esm * 1e3,
                    report.energy_j,
                    report.mass_kg
                );
                println!(
                    "  OSP a {:.1} mm, b {:.1} mm: ESM {:.1} mm = {:.1} J ({} steps, {})",
                    report.osp.a * 1e3,
                    report.osp.b * 1e3,
                    report.osp.esm * 1e3,
                    report.osp.energy_j,
                    report.osp.iterations,
                    report.osp.stop
                );
            }
            if let Some(out) = plot {
                write_plot(&analysis, &name, &out)?;
                if !json {
                    println!("  figure: {}", out.display());
                }
            }
            Ok(())
        }
    }
}
