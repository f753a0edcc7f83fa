//! `hexapod-link`: the serial link driver. Feedback frames from the vehicle become Feedback(n);
//! Joints(n) become drive frames, each answered by a Status(n) stamped with the time the Joints
//! arrived (the control path's last hop). The same driver serves the simulator's pseudo-terminal
//! and a real `/dev/tty*` device; `hexapod_link::task` steps both directions (`hexapod_link::line`
//! holds the rules).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use hexapod_link::task::{DriveTask, FeedbackTask};
use hexapod_link::{DriveLine, FeedbackLine};
use hexapod_nodes::clock_args::ClockArgs;
use hexapod_nodes::serial::{PortIn, PortOut};
use hexapod_runtime::executor;
use hexapod_vehicle::data_link::FeedbackScales;

#[derive(Parser)]
struct Args {
    /// The serial device (the simulator's pseudo-terminal or a real port).
    #[arg(long)]
    device: String,
    /// Baud rate (ignored by a pseudo-terminal).
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// The vehicle file (for the feedback scales).
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// The run's clock (lockstep never sends anything unasked: a zero-drive frame would be an
    /// extra tick).
    #[command(flatten)]
    clock: ClockArgs,
    /// Lockstep: hold a tick's drives while the launcher (which records every topic) is
    /// behind (`hexapod_link::pace`).
    #[arg(long, requires = "lockstep")]
    paced_by_launcher: bool,
    /// Without fresh Joints for this long, send zero drive (real time only; on a servo bus,
    /// torque off).
    #[arg(long, default_value_t = 0.1)]
    watchdog_s: f64,
    /// The line's protocol: the OSU data link, or a Dynamixel servo bus.
    #[arg(long, value_enum, default_value = "osu")]
    protocol: Protocol,
    /// On a servo bus: the robot's servo map.
    #[arg(long, required_if_eq_any = [("protocol", "dynamixel1"), ("protocol", "dynamixel2")])]
    robot: Option<std::path::PathBuf>,
    /// On a servo bus: what a servo that does not answer (or answers badly) does to the run.
    #[arg(long, value_enum, default_value = "hold")]
    bus_policy: BusPolicy,
    /// On a servo bus: reads in a row with no servo answering before Feedback is stale.
    #[arg(long, default_value_t = hexapod_link::bus_line::DEFAULT_STALE_AFTER_READS)]
    stale_ticks: u32,
    /// On a servo bus: stale this long, s, and the torque goes off and the link stops.
    #[arg(long, default_value_t = 0.5)]
    stale_stop_s: f64,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Protocol {
    Osu,
    Dynamixel1,
    Dynamixel2,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BusPolicy {
    /// Count it, name it, hold the joint's last goal, go on.
    Hold,
    /// Stop the link, naming the servo.
    Stop,
}

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-link", run)
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if let (Protocol::Dynamixel1 | Protocol::Dynamixel2, Some(robot)) = (args.protocol, &args.robot)
    {
        return hexapod_nodes::bus_link::run(&hexapod_nodes::bus_link::BusArgs {
            device: &args.device,
            baud: args.baud,
            vehicle: &args.vehicle,
            robot,
            clock: args.clock.clock(),
            paced_by_launcher: args.paced_by_launcher,
            watchdog: Duration::from_secs_f64(args.watchdog_s),
            policy: match args.bus_policy {
                BusPolicy::Hold => hexapod_link::bus_line::FaultPolicy::Hold,
                BusPolicy::Stop => hexapod_link::bus_line::FaultPolicy::Stop,
            },
            stale_after: args.stale_ticks,
            stale_stop: Duration::from_secs_f64(args.stale_stop_s),
        });
    }
    let scales = FeedbackScales::for_vehicle(&hexapod_vehicle::Vehicle::load(&args.vehicle)?);
    let port = serialport::new(&args.device, args.baud)
        .timeout(Duration::from_millis(20))
        .open_native()
        .with_context(|| format!("serial device {}", args.device))?;
    let writer = port.try_clone_native()?;
    let clock = args.clock.clock();
    // A termination request reaches one node of the process: the reader is told explicitly,
    // and tells the drive side when its line fails.
    let (stop, dropped, rx_done) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicU64::new(0)),
        Arc::new(AtomicBool::new(false)),
    );
    let reader = std::thread::spawn({
        let (stop, dropped, rx_done) = (stop.clone(), dropped.clone(), rx_done.clone());
        move || {
            let line = FeedbackLine::new(scales);
            let mut task = FeedbackTask::new(PortIn(port), line, stop, dropped);
            let result = executor::run(&mut task, clock);
            rx_done.store(true, Relaxed);
            result
        }
    });
    let mut task = DriveTask::new(
        DriveLine::new(clock),
        PortOut(writer),
        args.paced_by_launcher,
        Duration::from_secs_f64(args.watchdog_s),
        dropped,
        rx_done,
    );
    let result = executor::run(&mut task, clock);
    stop.store(true, Relaxed);
    drop(task);
    let received = reader
        .join()
        .map_err(|_| anyhow::anyhow!("link reader panicked"))?;
    // The line's own failure first: it is why the drive side stopped.
    received?;
    Ok(result?)
}
