//! `hexapod`: the command-line front end of the hexapod control stack.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hexapod_launcher::esm::Analysis;
use hexapod_launcher::esm_plot::write_plot;
use hexapod_launcher::graph_config::GraphConfig;
use hexapod_launcher::run::{RunOptions, run};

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
    /// Replay a recording's inputs through today's planner and servo and compare every output.
    Replay {
        /// The recording.
        file: PathBuf,
        /// Compare every Plan and Joints field bit for bit (the only mode so far).
        #[arg(long)]
        check: bool,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run the process graph on a scenario with the simulated vehicle, recorded to MCAP.
    Run {
        /// The graph file (tick rate, link device, supervision; see configs/graph.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The run's iceoryx2 prefix (default: unique per run).
        #[arg(long)]
        prefix: Option<String>,
        /// The scenario (default: configs/scenarios/demo.toml).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Lockstep: as fast as the machine allows, exactly deterministic.
        #[arg(long)]
        lockstep: bool,
        /// The recording (default: recordings/runs/<scenario>-<mode>.mcap).
        #[arg(long)]
        record: Option<PathBuf>,
        /// No console (the console is not built yet; runs are headless either way).
        #[arg(long)]
        headless: bool,
        /// Tick period, s (default: from the graph file, else 0.01).
        #[arg(long)]
        dt: Option<f64>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
        /// Test aid: line noise on the serial wire before every Nth feedback frame.
        #[arg(long, value_name = "N")]
        inject_line_noise: Option<u64>,
    },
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
    match run_cli(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hexapod: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run_cli(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Replay {
            file,
            check: _,
            json,
        } => {
            let recording = hexapod_launcher::replay::Recording::load(&file)?;
            let report = recording
                .check()
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
            if json {
                let d = report.divergence.as_ref().map(|d| {
                    serde_json::json!({"tick": d.tick, "topic": d.topic, "field": d.field, "recorded": d.recorded, "replayed": d.replayed})
                });
                println!(
                    "{}",
                    serde_json::json!({"identical": d.is_none(), "ticks": report.ticks, "joints": report.joints, "divergence": d})
                );
            } else if let Some(d) = &report.divergence {
                println!(
                    "{}: diverged at tick {}, topic {}, field {}: recorded {}, replayed {}",
                    file.display(),
                    d.tick,
                    d.topic,
                    d.field,
                    d.recorded,
                    d.replayed
                );
            } else {
                println!(
                    "{}: {} plans and {} joints replayed, identical",
                    file.display(),
                    report.ticks,
                    report.joints
                );
            }
            if report.divergence.is_some() {
                std::process::exit(1);
            }
            Ok(())
        }
        Command::Run {
            config,
            prefix,
            scenario,
            lockstep,
            record,
            headless: _,
            dt,
            json,
            inject_line_noise,
        } => {
            let graph = match &config {
                Some(path) => GraphConfig::load(path)?,
                None => GraphConfig::default(),
            };
            let scenario = scenario
                .or(graph.scenario)
                .unwrap_or_else(|| PathBuf::from("configs/scenarios/demo.toml"));
            let lockstep = lockstep || graph.lockstep.unwrap_or(false);
            let name = scenario
                .file_stem()
                .map_or_else(|| "run".to_owned(), |s| s.to_string_lossy().into_owned());
            let record = record.or(graph.record).unwrap_or_else(|| {
                PathBuf::from(format!(
                    "recordings/runs/{name}-{}.mcap",
                    if lockstep { "lockstep" } else { "realtime" }
                ))
            });
            let dt = dt.or(graph.tick_hz.map(|hz| 1.0 / hz)).unwrap_or(0.01);
            let bin_dir = std::env::current_exe()?
                .parent()
                .map(PathBuf::from)
                .unwrap_or_default();
            let device = (graph.link.device != "sim").then(|| graph.link.device.clone());
            let s = run(&RunOptions {
                scenario,
                lockstep,
                record,
                dt_s: dt,
                bin_dir,
                line_noise_every: inject_line_noise,
                device,
                baud: graph.link.baud,
                supervision: graph.supervision,
                prefix,
            })?;
            if json {
                let summary = serde_json::json!({
                    "ticks": s.ticks,
                    "distance_m": s.distance_m,
                    "min_static_margin_m": s.min_static_margin_m,
                    "min_esm_m": s.min_esm_m,
                    "warnings": s.warnings,
                    "special_sections": s.special_sections,
                    "tipped_over": s.tipped_over,
                    "faults": s.faults,
                    "latency_p50_us": s.latency_us.0,
                    "latency_p99_us": s.latency_us.1,
                    "messages": s.messages,
                    "wall_s": s.wall_s,
                    "recording": s.recording.display().to_string(),
                    "restarts": s.restarts,
                    "interrupted": s.interrupted,
                });
                println!("{summary}");
            } else {
                println!(
                    "hexapod run: {} ticks in {:.1} s ({})",
                    s.ticks,
                    s.wall_s,
                    if lockstep { "lockstep" } else { "real time" }
                );
                println!(
                    "  distance walked {:.3} m, tipped over: {}",
                    s.distance_m, s.tipped_over
                );
                println!(
                    "  min static margin {:.1} mm, min ESM {:.1} mm",
                    s.min_static_margin_m * 1e3,
                    s.min_esm_m * 1e3
                );
                println!(
                    "  warnings 0x{:x}, SpecialSections {}, faults {:?}, restarts {:?}{}",
                    s.warnings,
                    s.special_sections,
                    s.faults,
                    s.restarts,
                    if s.interrupted { ", interrupted" } else { "" }
                );
                println!(
                    "  latency feedback -> joints p50 {:.0} us, p99 {:.0} us",
                    s.latency_us.0, s.latency_us.1
                );
                println!(
                    "  recording {} ({} messages)",
                    s.recording.display(),
                    s.messages
                );
            }
            if s.faults.is_empty() {
                Ok(())
            } else {
                anyhow::bail!("the run had faults: {:?}", s.faults)
            }
        }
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
