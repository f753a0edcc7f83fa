//! `hexapod-link`: the serial link driver. Feedback frames from the vehicle become Feedback(n);
//! Joints(n) become drive frames, each answered by a Status(n) stamped with the time the Joints
//! arrived (the control path's last hop). The same driver serves the simulator's pseudo-terminal
//! and a real `/dev/tty*` device; `hexapod_link::line` holds the rules.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use hexapod_ipc_types::{Source, topics};
use hexapod_link::{DriveLine, FeedbackLine, pace};
use hexapod_nodes::clock_args::ClockArgs;
use hexapod_nodes::link_rx::receive;
use hexapod_nodes::serial::write_or_drop;
use hexapod_runtime::{Next, Node, Trigger, monotonic_ns};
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
    let mut writer = port.try_clone_native()?;
    // A termination request reaches one node of the process: the reader is told explicitly.
    let (stop, dropped) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicU64::new(0)),
    );
    let reader = std::thread::spawn({
        let (stop, dropped) = (stop.clone(), dropped.clone());
        move || receive(port, FeedbackLine::new(scales), &stop, &dropped)
    });
    let node = Node::join("link", Source::Link)?;
    let joints = node.subscriber(topics::JOINTS)?;
    let status = node.publisher(topics::STATUS)?;
    let mut line = DriveLine::new(args.clock.clock());
    let watchdog = Duration::from_secs_f64(args.watchdog_s);
    let launcher = args
        .paced_by_launcher
        .then(|| node.reader(topics::RECORDED))
        .transpose()?;
    let mut recorded: Option<u64> = None;
    // Lockstep's drives of a tick the launcher is too far behind for, and their tick.
    let mut held: Option<(u64, Vec<u8>)> = None;
    node.spin(Trigger::on(&joints, watchdog), |woken| {
        if reader.is_finished() {
            return Ok(Next::Stop); // the line failed: the reader's error ends the link
        }
        if let Some(l) = &launcher {
            while let Some(p) = l.try_recv()? {
                recorded = recorded.max(Some(p.stamp.tick));
            }
        }
        if let Some((tick, frame)) = held.take() {
            if !pace::may_send(tick, recorded) {
                held = Some((tick, frame));
                return Ok(Next::Sleep(pace::POLL));
            }
            write_or_drop(&mut writer, &frame)?;
        }
        let mut sent = false;
        // Each Joints is read where it lies: its drive frame is what the link keeps.
        while let Some((received_ns, tick, drives)) =
            joints.recv_with(|j| (monotonic_ns(), j.stamp.tick, line.joints(j)))?
        {
            if let Some(frame) = drives {
                status.publish_at(line.status(dropped.load(Relaxed)), received_ns)?;
                sent = true;
                if launcher.is_some() && !pace::may_send(tick, recorded) {
                    held = Some((tick, frame));
                    return Ok(Next::Sleep(pace::POLL));
                }
                // A stopped vehicle end fills the line: the frame is lost, the link goes on.
                write_or_drop(&mut writer, &frame)?;
            }
        }
        if let Some(zero_drive) = (!woken && !sent).then(|| line.silent()).flatten() {
            write_or_drop(&mut writer, &zero_drive)?; // the servo is silent
        }
        Ok::<_, anyhow::Error>(Next::Wait)
    })?;
    stop.store(true, Relaxed);
    drop(writer);
    reader
        .join()
        .map_err(|_| anyhow::anyhow!("link reader panicked"))?
}
