//! The Foxglove view's process: a reader of every graph topic (no wake-ups are sent to it, so
//! it never holds up the control path), serving them on a Foxglove WebSocket server as they
//! are recorded, with the 3D scene, transforms, joint states and the robot description built
//! from them ([`hexapod_foxglove::Bridge`]). A Foxglove Teleop panel's Twist on `/cmd_vel` is
//! published on the `teleop` topic for the input service. A port it cannot bind is an error
//! before it joins the graph: the run goes on without it.

use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use hexapod_foxglove::config::ViewConfig;
use hexapod_foxglove::task::FoxgloveTask;
use hexapod_foxglove::teleop::{Reach, TeleopListener, TeleopSlot};
use hexapod_foxglove::{Bridge, View3d};
use hexapod_ipc_types::topics;

use hexapod_runtime::service_file::Service;

/// Messages queued for each viewer: about 7 s of every topic at 100 Hz for a viewer that
/// falls behind (a loaded machine, a slow link) before the oldest are dropped; the SDK's
/// default is under one second.
const CLIENT_BACKLOG: usize = 8192;

/// The wall clock, ns: what a viewer's timestamps are in.
fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Serves the view of `service` until the graph stops.
pub fn run(service: &Service<ViewConfig>) -> anyhow::Result<()> {
    let config = &service.config;
    let (host, port) = config.host_port()?;
    let vehicle = hexapod_vehicle::Vehicle::load(&config.vehicle)?;
    let reach = Reach::of_host(&host);
    let teleop_on = reach == Reach::ThisMachine || config.network_teleop;
    if reach == Reach::Network {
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
    let slot = Arc::new(TeleopSlot::default());
    let capabilities = teleop_on.then_some(foxglove::websocket::Capability::ClientPublish);
    let server = foxglove::WebSocketServer::new()
        .name("hexapod")
        .bind(host.clone(), port)
        .context(&ctx)
        .capabilities(capabilities)
        .supported_encodings(["json", "cdr"])
        .message_backlog_size(CLIENT_BACKLOG)
        .listener(Arc::new(TeleopListener::new(slot.clone())))
        .start_blocking()
        .with_context(|| format!("cannot serve Foxglove on {host}:{port} (is the port in use?)"))?;
    tracing::info!(host, port = server.port(), "serving the Foxglove view");
    let bridge = Bridge::new(&ctx, &topics::ALL)?;
    let mut view = View3d::new(vehicle, config.simulated);
    if let Some(path) = &config.scenario {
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
    hexapod_runtime::executor::run_declared(&mut task, clock, service.ports.as_ref())?;
    server.stop().wait_blocking();
    Ok(())
}
