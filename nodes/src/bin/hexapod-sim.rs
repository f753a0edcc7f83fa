//! `hexapod-sim`: the simulated vehicle at the far end of the serial link. It creates a
//! pseudo-terminal pair, writes the slave's path to `--pty-path-file` for the link driver, and
//! answers drive frames with feedback frames (`hexapod_sim::serial_vehicle`), publishing the
//! ground truth of every tick.

use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use clap::Parser;
use hexapod_ipc_types::{Source, topics};
use hexapod_runtime::{Next, Node, Trigger};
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

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let (dt_s, lockstep, end_tick, line_noise_every) =
        (a.dt, a.lockstep, a.end_tick, a.line_noise_every);
    let config = SerialVehicleConfig {
        dt_s,
        lockstep,
        end_tick,
        line_noise_every,
    };
    let mut vehicle = SerialVehicle::new(Scenario::load(&a.scenario)?, config);
    let (mut master, slave) = serialport::TTYPort::pair()?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no name"))?;
    let tmp = a.pty_path_file.with_extension("tmp");
    std::fs::write(&tmp, &path)?;
    std::fs::rename(&tmp, &a.pty_path_file)?;
    master.set_timeout(Duration::from_millis(10))?;
    let node = Node::join("sim", Source::Sim)?;
    let truth = node.publisher(topics::TRUTH)?;
    while a.start_file.as_ref().is_some_and(|f| !f.exists()) {
        if !node.running() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (mut wire, mut truths, mut buf) = (Vec::new(), vec![vehicle.truth()], [0u8; 4096]);
    vehicle.send_feedback(&mut wire);
    let period = Duration::from_secs_f64(dt_s);
    let (mut last_sent, mut next_step) = (Instant::now(), Instant::now() + period);
    node.spin(Trigger::step_blocks(), |_| {
        master.write_all(&wire)?;
        truths
            .drain(..)
            .try_for_each(|t| truth.publish(t).map(drop))?;
        wire.clear();
        if !lockstep {
            // Never sleep past the next step; past the end the vehicle just stands by.
            let left = next_step.saturating_duration_since(Instant::now());
            master.set_timeout(if vehicle.ended() {
                Duration::from_millis(10)
            } else {
                left.min(Duration::from_millis(10))
            })?;
        }
        match master.read(&mut buf) {
            Ok(n) => vehicle.received(&buf[..n], &mut wire, &mut truths),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => {}
            Err(e) => return Err(e.into()),
        }
        if !truths.is_empty() {
            last_sent = Instant::now();
        } else if lockstep && !vehicle.ended() && last_sent.elapsed() > Duration::from_millis(100) {
            vehicle.send_feedback(&mut wire); // until the link listens (it drops duplicates)
            last_sent = Instant::now();
        }
        if !lockstep && Instant::now() >= next_step && !vehicle.ended() {
            vehicle.step_period(&mut wire, &mut truths);
            next_step += period;
        }
        Ok::<_, anyhow::Error>(Next::Wait)
    })?;
    drop(slave);
    Ok(())
}
