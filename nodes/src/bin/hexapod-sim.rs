//! `hexapod-sim`: the simulated vehicle at the far end of the serial link. It creates a
//! pseudo-terminal pair, writes the slave's path to `--pty-path-file` for the link driver (or
//! prints it, without one), and answers drive frames with feedback frames (`hexapod_sim::serial_vehicle`)
//! or, with `--bus`, answers as the robot's Dynamixel servos (`hexapod_sim::bus_vehicle`),
//! publishing the ground truth of every tick.

use std::time::Duration;

use clap::Parser;
use hexapod_dynamixel::{BusFaults, Protocol};
use hexapod_nodes::clock_args::ClockArgs;
use hexapod_nodes::serial::{PtyLine, write_whole};
use hexapod_sim::Scenario;
use hexapod_sim::far_end::{self, LineKind};
use hexapod_sim::task::SimTask;
use serialport::SerialPort as _;

#[derive(Parser)]
struct Args {
    /// The scenario file.
    #[arg(long)]
    scenario: std::path::PathBuf,
    #[command(flatten)]
    clock: ClockArgs,
    /// Where to write the pseudo-terminal's path (without it, the path is printed).
    #[arg(long)]
    pty_path_file: Option<std::path::PathBuf>,
    /// Answer as a Dynamixel servo bus instead of the OSU data link.
    #[arg(long, value_enum, requires = "robot")]
    bus: Option<Bus>,
    /// The robot's servo map (`configs/robots/<robot>/servos.toml`), with `--bus`.
    #[arg(long)]
    robot: Option<std::path::PathBuf>,
    /// Test aid, with `--bus`: this servo is on the map but not on the line (repeatable).
    #[arg(long)]
    bus_missing: Vec<u8>,
    /// Test aid, with `--bus`: every Nth status packet goes out corrupted.
    #[arg(long)]
    bus_corrupt_every: Option<u32>,
    /// Test aid, with `--bus`: every Nth status packet (and what follows it) goes out 30 ms late.
    #[arg(long)]
    bus_late_every: Option<u32>,
    /// Test aid: before every Nth feedback frame, put line noise on the wire.
    #[arg(long)]
    line_noise_every: Option<u64>,
    /// Send nothing until this file exists (the launcher creates it once every service listens).
    #[arg(long)]
    start_file: Option<std::path::PathBuf>,
    /// The scenario's end: the run covers ticks 0..end-1; the vehicle then stands idle.
    #[arg(long)]
    end_tick: Option<u64>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Bus {
    Dynamixel1,
    Dynamixel2,
}

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-sim", run)
}

fn run() -> anyhow::Result<()> {
    let a = Args::parse();
    let line = match (a.bus, a.robot) {
        (Some(bus), Some(robot)) => LineKind::Dynamixel {
            protocol: match bus {
                Bus::Dynamixel1 => Protocol::V1,
                Bus::Dynamixel2 => Protocol::V2,
            },
            robot,
            faults: BusFaults {
                missing: a.bus_missing,
                corrupt_every: a.bus_corrupt_every,
                late_every: a.bus_late_every,
            },
        },
        _ => LineKind::Osu {
            line_noise_every: a.line_noise_every,
        },
    };
    let scenario = Scenario::load(&a.scenario)?;
    let clock = a.clock.clock();
    let vehicle = far_end::open(scenario, line, clock, a.end_tick)?;
    let (master, slave) = serialport::TTYPort::pair()?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no name"))?;
    // In the graph (its truth publisher open) before the start barrier, which waits for it.
    let joined = hexapod_runtime::executor::join(&hexapod_sim::task::WIRING)?;
    // The line is handed over once the vehicle is about to serve it: to the launcher through
    // the file, to a person (or an outside tool) on stdout when there is no file.
    match &a.pty_path_file {
        Some(file) => write_whole(file, &path)?,
        None => println!("{path}"),
    }
    while a.start_file.as_ref().is_some_and(|f| !f.exists()) {
        if !joined.running() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    joined.run(&mut SimTask::new(vehicle, PtyLine(master)), clock)?;
    drop(slave);
    Ok(())
}
