//! `hexapod`: the command-line front end of the hexapod control stack.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hexapod_launcher::esm::Analysis;
use hexapod_launcher::esm_plot::{write_figure, write_plot};
use hexapod_launcher::graph_config::{GraphConfig, Ipc};
use hexapod_launcher::run::{RunOptions, run};
use hexapod_runtime::graph::Wakeup;

/// `println!` that ends the program quietly when stdout is gone (`hexapod info FILE | head`)
/// instead of panicking, with the status a shell gives a process killed by SIGPIPE.
macro_rules! println {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(141);
        }
    }};
}

/// `print!`, likewise.
macro_rules! print {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(141);
        }
    }};
}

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
    /// Replay a recording: check today's code against it, or play it back on a graph.
    Replay {
        /// The recording.
        file: PathBuf,
        /// Replay the inputs through the planner and servo libraries in this process and compare
        /// every Plan and Joints field bit for bit (the default).
        #[arg(long, group = "how")]
        check: bool,
        /// The same through the real planner and servo processes on a fresh graph.
        #[arg(long, group = "how")]
        graph: bool,
        /// Play every recorded topic back on a graph at this multiple of the recorded pace.
        #[arg(long, group = "how", value_name = "X", allow_negative_numbers = true)]
        speed: Option<f64>,
        /// The graph's iceoryx2 prefix for --speed (default: unique, printed).
        #[arg(long, requires = "speed")]
        prefix: Option<String>,
        /// Where --graph records the replayed run (default: recordings/runs/<name>-replay.mcap).
        #[arg(long, requires = "graph")]
        record: Option<PathBuf>,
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
        /// Do not record (to measure what recording costs; the summary is still printed).
        #[arg(long, conflicts_with = "record")]
        no_record: bool,
        /// Run this many ticks instead of the scenario's duration.
        #[arg(long)]
        ticks: Option<u64>,
        /// The operator file (joystick assignment, deadzone, gamepad mapping).
        #[arg(long)]
        operator: Option<PathBuf>,
        /// Read a gamepad: hold its deadman to take over from the script.
        #[arg(long)]
        gamepad: bool,
        /// Open the operator console in this terminal (needs one); closing it (q) ends the run.
        #[arg(long, conflicts_with_all = ["headless", "json"])]
        console: bool,
        /// No console, even when the graph file asks for one.
        #[arg(long)]
        headless: bool,
        /// Tick period, s (default: from the graph file, else 0.01).
        #[arg(long)]
        dt: Option<f64>,
        /// How subscribers are woken: socket, futex or semaphore (default: the graph file's
        /// `[ipc] wakeup`, else socket, iceoryx2's own).
        #[arg(long)]
        wakeup: Option<Wakeup>,
        /// With the futex wake-up: how long a waiting service yields its core before it
        /// sleeps, us (default: the graph file's `[ipc] spin_us`, else 0).
        #[arg(long)]
        spin_us: Option<u64>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
        /// Test aid: line noise on the serial wire before every Nth feedback frame.
        #[arg(long, value_name = "N")]
        inject_line_noise: Option<u64>,
    },
    /// The graph's latency against the raw iceoryx2 hop of the same machine, in one run.
    Bench {
        /// Tick rate, Hz.
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// Ticks per measurement.
        #[arg(long, default_value_t = 10_000)]
        ticks: u64,
        /// The scenario the graph runs.
        #[arg(long, default_value = "configs/scenarios/demo.toml")]
        scenario: PathBuf,
        /// The recording of the recorded run.
        #[arg(long, default_value = "recordings/runs/bench.mcap")]
        record: PathBuf,
        /// The wake-up measured in full (the others are measured side by side). Default: the
        /// fastest measured at 1 kHz, the futex with a spin.
        #[arg(long, default_value_t = Wakeup::Futex)]
        wakeup: Wakeup,
        /// Its spin budget, us (futex only; default: two tick periods with the futex, else 0).
        #[arg(long)]
        spin_us: Option<u64>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// The far end of `hexapod bench`'s ping-pong (started by it).
    #[command(hide = true)]
    BenchPong,
    /// The operator's top view (Figure 5.3) of one recorded tick, as SVG or PNG.
    Render {
        /// The recording.
        file: PathBuf,
        /// The tick.
        #[arg(long)]
        tick: u64,
        /// The figure to write (.svg or .png).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// What a recording holds: topics and counts, span, metadata, attachments, whether complete.
    Info {
        /// The recording.
        file: PathBuf,
        /// Print it as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Salvage a truncated recording: every complete record up to the cut, into a new file.
    Recover {
        /// The truncated recording.
        file: PathBuf,
        /// The recording to write.
        #[arg(short, long)]
        output: PathBuf,
        /// Print what was kept as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Per-stage latency, tick jitter and deadline misses of a recording.
    Profile {
        /// The recording.
        file: PathBuf,
        /// Print the profile as JSON.
        #[arg(long)]
        json: bool,
        /// Write the latency histograms to this .svg or .png.
        #[arg(long, value_name = "OUT")]
        plot: Option<PathBuf>,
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
            graph,
            speed,
            prefix,
            record,
            json,
        } => {
            let started = std::time::Instant::now();
            let run = hexapod_launcher::recording::RecordedRun::load(&file)?;
            if let Some(speed) = speed {
                let prefix =
                    prefix.unwrap_or_else(|| format!("hexapod_playback_{}_", std::process::id()));
                if !json {
                    println!(
                        "{}: playing back at {speed}x on iceoryx2 prefix {prefix}",
                        file.display()
                    );
                }
                let s = hexapod_launcher::playback::play(&run, &prefix, speed)?;
                let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
                if json {
                    println!(
                        "{}",
                        serde_json::json!({"published": s.published, "recorded_s": s.recorded_ns as f64 / 1e9, "wall_s": s.wall_ns as f64 / 1e9, "prefix": prefix})
                    );
                } else {
                    println!(
                        "  {} samples, {:.2} s recorded in {:.2} s",
                        s.published,
                        s.recorded_ns as f64 / 1e9,
                        s.wall_ns as f64 / 1e9
                    );
                }
                return Ok(());
            }
            let report = if graph {
                let name = file
                    .file_stem()
                    .map_or_else(|| "run".to_owned(), |s| s.to_string_lossy().into_owned());
                let record = record.unwrap_or_else(|| {
                    PathBuf::from(format!("recordings/runs/{name}-replay.mcap"))
                });
                hexapod_launcher::replay_graph::replay_on_graph(
                    &run,
                    &hexapod_launcher::replay_graph::GraphReplayOptions {
                        bin_dir: bin_dir()?,
                        record,
                    },
                )?
            } else {
                hexapod_launcher::replay::Recording::from_run(&run)?
                    .check()
                    .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?
            };
            let wall_s = started.elapsed().as_secs_f64();
            let how = if graph { "graph" } else { "check" };
            if json {
                let d = report.divergence.as_ref().map(|d| {
                    serde_json::json!({"tick": d.tick, "topic": d.topic, "field": d.field, "recorded": d.recorded, "replayed": d.replayed})
                });
                println!(
                    "{}",
                    serde_json::json!({"identical": d.is_none(), "how": how, "ticks": report.ticks, "joints": report.joints, "wall_s": wall_s, "divergence": d})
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
                    "{}: {} plans and {} joints replayed ({how}), identical ({:.0} ticks/s)",
                    file.display(),
                    report.ticks,
                    report.joints,
                    report.ticks as f64 / wall_s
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
            no_record,
            ticks,
            operator,
            gamepad,
            console,
            headless,
            dt,
            wakeup,
            spin_us,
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
            let bin_dir = bin_dir()?;
            let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
            if console && !terminal {
                anyhow::bail!("--console needs a terminal: stdin and stdout are not one");
            }
            // The graph file's `console = true` opens it when there is a terminal to open it in.
            let console =
                console || (!headless && !json && terminal && graph.console.unwrap_or(false));
            let device = (graph.link.device != "sim").then(|| graph.link.device.clone());
            let s = run(&RunOptions {
                scenario,
                lockstep,
                record: (!no_record).then_some(record),
                ticks,
                dt_s: dt,
                bin_dir,
                line_noise_every: inject_line_noise,
                device,
                baud: graph.link.baud,
                supervision: graph.supervision,
                prefix,
                scheduling: graph.scheduling,
                ipc: Ipc::new(
                    match wakeup {
                        Some(w) => w,
                        None => graph.ipc.wakeup().map_err(anyhow::Error::msg)?,
                    },
                    spin_us.unwrap_or(graph.ipc.spin_us),
                )
                .map_err(anyhow::Error::msg)?,
                operator: operator.or(graph.operator),
                gamepad: gamepad || graph.gamepad.unwrap_or(false),
                console,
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
                    "recording": s.recording.as_ref().map(|r| r.display().to_string()),
                    "deadline_misses": s.profile.as_ref().map(|p| p.deadline_misses),
                    "restarts": s.restarts,
                    "late_episodes": s.late_episodes,
                    "interrupted": s.interrupted,
                    "console_closed": s.console_closed,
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
                    if s.console_closed {
                        ", console closed"
                    } else if s.interrupted {
                        ", interrupted"
                    } else {
                        ""
                    }
                );
                println!(
                    "  control path feedback -> joints at the link: p50 {:.0} us, p99 {:.0} us, deadline misses {}",
                    s.latency_us.0,
                    s.latency_us.1,
                    s.profile.as_ref().map_or(0, |p| p.deadline_misses)
                );
                match &s.recording {
                    Some(r) => println!("  recording {} ({} messages)", r.display(), s.messages),
                    None => println!("  not recorded"),
                }
            }
            if s.faults.is_empty() {
                Ok(())
            } else {
                anyhow::bail!("the run had faults: {:?}", s.faults)
            }
        }
        Command::Bench {
            rate,
            ticks,
            scenario,
            record,
            wakeup,
            spin_us,
            json,
        } => {
            let two_periods = if rate.is_finite() && rate > 0.0 {
                (2e6 / rate).round() as u64
            } else {
                0 // bench() refuses the rate with a clear error
            };
            let spin_us = spin_us.unwrap_or(if wakeup == Wakeup::Futex {
                two_periods
            } else {
                0
            });
            let r = hexapod_launcher::bench::bench(&hexapod_launcher::bench::BenchOptions {
                rate_hz: rate,
                ticks,
                scenario,
                bin_dir: bin_dir()?,
                record,
                ipc: Ipc::new(wakeup, spin_us).map_err(anyhow::Error::msg)?,
            })?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print!("{}", r.text());
            }
            Ok(())
        }
        Command::BenchPong => hexapod_launcher::bench::pong(),
        Command::Render { file, tick, output } => {
            let run = hexapod_launcher::recording::RecordedRun::load(&file)?;
            let title = format!(
                "{} tick {tick}",
                file.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            );
            write_figure(
                &hexapod_launcher::render::render(&run, tick, &title)?,
                &output,
            )?;
            println!("{}", output.display());
            Ok(())
        }
        Command::Info { file, json } => {
            let scan = hexapod_launcher::recover::scan(&file)?;
            print_scan(&file, &scan, json)
        }
        Command::Recover { file, output, json } => {
            let kept = hexapod_launcher::recover::recover(&file, &output)?;
            if !json {
                println!(
                    "{} -> {}: kept {} messages ({})",
                    file.display(),
                    output.display(),
                    kept.total(),
                    kept.stopped.as_deref().unwrap_or("the input was complete")
                );
            }
            print_scan(&output, &hexapod_launcher::recover::scan(&output)?, json)
        }
        Command::Profile { file, json, plot } => {
            let p = hexapod_launcher::profile::profile_file(&file)?;
            let name = file.display().to_string();
            if json {
                println!("{}", serde_json::to_string_pretty(&p)?);
            } else {
                print!("{}", p.text(&name));
            }
            if let Some(out) = plot {
                write_figure(&p.svg(&name), &out)?;
                if !json {
                    println!("  figure: {}", out.display());
                }
            }
            Ok(())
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

/// Where this binary and the service binaries are.
fn bin_dir() -> anyhow::Result<PathBuf> {
    Ok(std::env::current_exe()?
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default())
}

/// Prints a recording scan (`info`, `recover`).
fn print_scan(
    file: &std::path::Path,
    scan: &hexapod_launcher::recover::Scan,
    json: bool,
) -> anyhow::Result<()> {
    let span_s = scan.span_ns.map_or(0.0, |(a, b)| (b - a) as f64 / 1e9);
    if json {
        println!(
            "{}",
            serde_json::json!({
                "file": file.display().to_string(),
                "complete": scan.complete,
                "stopped": scan.stopped,
                "messages": scan.messages,
                "total": scan.total(),
                "span_s": span_s,
                "attachments": scan.attachments,
                "metadata": scan.metadata,
            })
        );
        return Ok(());
    }
    println!(
        "{}: {} messages over {span_s:.2} s, {}",
        file.display(),
        scan.total(),
        if scan.complete {
            "complete".to_owned()
        } else {
            format!(
                "truncated ({}; `hexapod recover` salvages it)",
                scan.stopped.as_deref().unwrap_or("no data end")
            )
        }
    );
    for (topic, n) in &scan.messages {
        println!("  {topic:<10} {n:>8}");
    }
    for (name, entries) in &scan.metadata {
        let kv: Vec<String> = entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!("  metadata {name}: {}", kv.join(", "));
    }
    if !scan.attachments.is_empty() {
        println!("  attachments: {}", scan.attachments.join(", "));
    }
    Ok(())
}
