//! `hexapod-sim`: the simulated vehicle at the far end of the serial link. It creates a
//! pseudo-terminal pair, writes the slave's path to `--pty-path-file` for the link driver, and
//! answers drive frames with feedback frames (`hexapod_sim::serial_vehicle`), publishing the
//! ground truth of every tick.

use std::time::Duration;

use clap::Parser;
use hexapod_ipc_types::{Source, topics};
use hexapod_nodes::serial::{read_some, write_or_drop, write_whole};
use hexapod_runtime::{Next, Node, Trigger, monotonic_ns};
use hexapod_sim::{Scenario, SerialVehicle, SerialVehicleConfig};
use serialport::SerialPort as _;

#[derive(Parser)]
struct Args {
    /// The scenario file.
    #[arg(long)]
    scenario: std::path::PathBuf,
    /// Tick period, s.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Answer each drive frame at once instead of pacing by the clock.
    #[arg(long)]
    lockstep: bool,
    /// Where to write the pseudo-terminal's path.
    #[arg(long)]
    pty_path_file: std::path::PathBuf,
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

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-sim", run)
}

fn run() -> anyhow::Result<()> {
    let a = Args::parse();
    let config = SerialVehicleConfig {
        dt_s: a.dt,
        lockstep: a.lockstep,
        end_tick: a.end_tick,
        line_noise_every: a.line_noise_every,
    };
    let mut vehicle = SerialVehicle::new(Scenario::load(&a.scenario)?, config);
    let (mut master, slave) = serialport::TTYPort::pair()?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no name"))?;
    write_whole(&a.pty_path_file, &path)?;
    let node = Node::join("sim", Source::Sim)?;
    let truth = node.publisher(topics::TRUTH)?;
    while a.start_file.as_ref().is_some_and(|f| !f.exists()) {
        if !node.running() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (mut wire, mut truths, mut buf) = (Vec::new(), vec![vehicle.truth()], [0u8; 4096]);
    vehicle.start(monotonic_ns(), &mut wire);
    node.spin(Trigger::step_blocks(), |_| {
        // The line is full (the link stopped reading): the frame is lost, as on a serial line.
        if !write_or_drop(&mut master, &wire)? {
            vehicle.frame_dropped();
        }
        wire.clear();
        truths
            .drain(..)
            .try_for_each(|t| truth.publish(t).map(drop))?;
        master.set_timeout(vehicle.read_timeout(monotonic_ns()))?;
        let n = read_some(&mut master, &mut buf)?.unwrap_or(0);
        vehicle.poll(&buf[..n], monotonic_ns(), &mut wire, &mut truths);
        Ok::<_, anyhow::Error>(Next::Wait)
    })?;
    drop(slave);
    Ok(())
}
