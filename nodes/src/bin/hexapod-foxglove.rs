//! `hexapod-foxglove`: the live view in Foxglove. A reader of every graph topic (no wake-ups
//! are sent to it, so it never holds up the control path), serving them on a Foxglove
//! WebSocket server as they are recorded, with the 3D scene, transforms, joint states and the
//! robot description built from them (`hexapod_foxglove::Bridge`). A Foxglove Teleop panel's
//! Twist on `/cmd_vel` is published on the `teleop` topic for the input service. A port it
//! cannot bind is an error before it joins the graph: the run goes on without it.

use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use clap::Parser;
use hexapod_foxglove::task::FoxgloveTask;
use hexapod_foxglove::teleop::{TeleopListener, TeleopSlot};
use hexapod_foxglove::{Bridge, View3d};
use hexapod_ipc_types::topics;

#[derive(Parser)]
struct Args {
    /// The vehicle file.
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// Where to serve, HOST:PORT.
    #[arg(long, default_value = "127.0.0.1:8765")]
    bind: String,
    /// The simulator runs (draw each tick with its truth).
    #[arg(long)]
    simulated: bool,
    /// The simulator's scenario (its terrain is drawn).
    #[arg(long)]
    scenario: Option<std::path::PathBuf>,
    /// Take teleop (`/cmd_vel`) even when served off this machine.
    #[arg(long)]
    network_teleop: bool,
}

/// Messages queued for each viewer.
const CLIENT_BACKLOG: usize = 8192;

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-foxglove", run)
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let (host, port) = args
        .bind
        .rsplit_once(':')
        .and_then(|(h, p)| Some((h.to_owned(), p.parse::<u16>().ok()?)))
        .with_context(|| format!("--bind {:?} is not HOST:PORT", args.bind))?;
    let vehicle = hexapod_vehicle::Vehicle::load(&args.vehicle)?;
    let reach = hexapod_foxglove::teleop::Reach::of_host(&host);
    let teleop_on = reach == hexapod_foxglove::teleop::Reach::ThisMachine || args.network_teleop;
    if reach == hexapod_foxglove::teleop::Reach::Network {
        tracing::warn!(
            "served off this machine ({host}:{port}): anyone who reaches the Foxglove view sees the robot{}",
            if teleop_on {
                ", and may drive it (network teleop is on)"
            } else {
                "; teleop from it is off ([foxglove] network_teleop = true turns it on)"
            }
        );
    }
    let ctx = foxglove::Context::new();
    let slot = std::sync::Arc::new(TeleopSlot::default());
    let capabilities = teleop_on.then_some(foxglove::websocket::Capability::ClientPublish);
    let server = foxglove::WebSocketServer::new()
        .name("hexapod")
        .bind(host.clone(), port)
        .context(&ctx)
        .capabilities(capabilities)
        .supported_encodings(["json", "cdr"])
        // About 7 s of every topic at 100 Hz for a viewer that falls behind (a loaded machine,
        // a slow link) before the oldest are dropped; the SDK's default is under one second.
        .message_backlog_size(CLIENT_BACKLOG)
        .listener(std::sync::Arc::new(TeleopListener::new(slot.clone())))
        .start_blocking()
        .with_context(|| format!("cannot serve Foxglove on {host}:{port} (is the port in use?)"))?;
    tracing::info!(host, port = server.port(), "serving the Foxglove view");
    let bridge = Bridge::new(&ctx, &topics::ALL)?;
    let mut view = View3d::new(vehicle, args.simulated);
    if let Some(path) = &args.scenario {
        view = view.with_terrain(
            hexapod_sim::Scenario::load(path)?
                .simulator
                .terrain()
                .clone(),
        );
    }
    let mut task = FoxgloveTask::new(bridge, view, slot, teleop_on, now_ns);
    // The view passes on each pass of its own period (`task::PERIOD`) and asks the clock
    // nothing: it is not on the run's tick, and real time is what a viewer watches in.
    let clock = hexapod_task::Clock::new(
        hexapod_foxglove::task::PERIOD.as_secs_f64(),
        hexapod_task::Pace::RealTime,
    );
    hexapod_runtime::executor::run(&mut task, clock)?;
    server.stop().wait_blocking();
    Ok(())
}
