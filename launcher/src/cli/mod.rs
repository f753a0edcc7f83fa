//! The `hexapod` command line: one file per subcommand, each an argument struct and an
//! `execute` that calls the library and prints its report (as text, or as JSON with `--json`).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use serde::Serialize;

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

mod bench;
mod course;
mod deploy;
mod doctor;
mod esm;
mod export;
mod gait_bench;
mod info;
mod profile;
mod render;
mod replay;
mod run;
mod servos;
mod snapshot;
mod station;
mod urdf;

#[derive(Parser)]
#[command(
    name = "hexapod",
    version,
    about = "Hexapod control stack (Messuri 1985, rebuilt)"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Replay a recording: check today's code against it, or play it back on a graph.
    Replay(replay::ReplayArgs),
    /// Run the process graph on a scenario with the simulated vehicle, recorded to MCAP.
    Run(run::RunArgs),
    /// The graph's latency against the raw iceoryx2 hop of the same machine, in one run.
    Bench(bench::BenchArgs),
    /// The far end of `hexapod bench`'s ping-pong (started by it).
    #[command(hide = true)]
    BenchPong,
    /// The operator's top view (Figure 5.3) of one recorded tick, as SVG or PNG.
    Render(render::RenderArgs),
    /// What a recording holds: topics and counts, span, metadata, attachments, whether complete.
    Info(info::InfoArgs),
    /// Salvage a truncated recording: every complete record up to the cut, into a new file.
    Recover(info::RecoverArgs),
    /// Per-stage latency, tick jitter and deadline misses of a recording.
    Profile(profile::ProfileArgs),
    /// Stability of a foot configuration: edges, static margin, ESM, OSP; optional figure.
    Esm(esm::EsmArgs),
    /// Locomotion quality: driving scenarios in the closed loop, the walk against the stick.
    GaitBench(gait_bench::GaitBenchArgs),
    /// Chapter 3's courses (obstacle field, road) driven through each joystick assignment.
    Course(course::CourseArgs),
    /// Check this machine for what ruins the control loop's latency, each with its fix.
    Doctor(doctor::DoctorArgs),
    /// A systemd unit, an iceoryx2 configuration and a udev rule to run the graph on a robot.
    Deploy(deploy::DeployArgs),
    /// The vehicle's URDF robot description, generated from its vehicle file.
    Urdf(urdf::UrdfArgs),
    /// A copy of a recording with the 3D view added (scene, transforms, joint states, URDF).
    Export(export::ExportArgs),
    /// Bring-up of a robot's servo bus: scan for servos, move one joint.
    #[command(subcommand_required = true)]
    Servos(servos::ServosArgs),
    /// Ask a running flight recorder (`hexapod run --snapshot`) for a snapshot of its last seconds.
    Snapshot(snapshot::SnapshotArgs),
    /// Drive a robot from another computer: the console and a gamepad here, its graph there
    /// (`hexapod run --listen`).
    Station(station::StationArgs),
}

impl Cli {
    /// Runs the subcommand.
    pub fn execute(self) -> anyhow::Result<()> {
        match self.command {
            Command::Replay(a) => replay::execute(a),
            Command::Run(a) => run::execute(a),
            Command::Bench(a) => bench::execute(a),
            Command::BenchPong => hexapod_launcher::bench::pong(),
            Command::Render(a) => render::execute(a),
            Command::Info(a) => info::execute(a),
            Command::Recover(a) => info::recover(a),
            Command::Profile(a) => profile::execute(a),
            Command::Esm(a) => esm::execute(a),
            Command::GaitBench(a) => gait_bench::execute(a),
            Command::Course(a) => course::execute(a),
            Command::Doctor(a) => doctor::execute(a),
            Command::Deploy(a) => deploy::execute(a),
            Command::Urdf(a) => urdf::execute(a),
            Command::Export(a) => export::execute(a),
            Command::Snapshot(a) => snapshot::execute(a),
            Command::Servos(a) => servos::execute(a),
            Command::Station(a) => station::execute(a),
        }
    }
}

/// How a report is printed.
#[derive(Clone, Copy)]
enum Format {
    /// Its text.
    Text,
    /// JSON on one line (the last line of the output, for scripts).
    Line,
    /// Indented JSON.
    Pretty,
}

impl Format {
    fn json(json: bool, pretty: bool) -> Format {
        match (json, pretty) {
            (false, _) => Format::Text,
            (true, false) => Format::Line,
            (true, true) => Format::Pretty,
        }
    }
}

/// Prints a report as text or JSON.
fn emit<R: Serialize + std::fmt::Display>(report: &R, format: Format) -> anyhow::Result<()> {
    match format {
        Format::Text => print!("{report}"),
        Format::Line => println!("{}", serde_json::to_string(report)?),
        Format::Pretty => println!("{}", serde_json::to_string_pretty(report)?),
    }
    Ok(())
}

/// Where this binary and the service binaries are.
fn bin_dir() -> anyhow::Result<PathBuf> {
    Ok(std::env::current_exe()?
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default())
}

/// A file's stem, or `default`.
fn stem(file: &std::path::Path, default: &str) -> String {
    file.file_stem()
        .map_or_else(|| default.to_owned(), |s| s.to_string_lossy().into_owned())
}
