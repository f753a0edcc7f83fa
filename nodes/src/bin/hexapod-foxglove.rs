//! `hexapod-foxglove`: the live view in Foxglove. A reader of every graph topic (no wake-ups
//! are sent to it, so it never holds up the control path), serving them on a Foxglove
//! WebSocket server as they are recorded, with the 3D scene, transforms, joint states and the
//! robot description built from them (`hexapod_foxglove::Bridge`). A Foxglove Teleop panel's
//! Twist on `/cmd_vel` is published on the `teleop` topic for the input service. A port it
//! cannot bind is an error before it joins the graph: the run goes on without it.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use clap::Parser;
use hexapod_foxglove::teleop::{TeleopCounts, TeleopListener, TeleopSlot};
use hexapod_foxglove::{Bridge, View3d};
use hexapod_ipc_types::{RosMessage, Source, topics};
use hexapod_runtime::{Next, Node, Receive as _, Trigger};

/// How often the 3D channels are drawn, and the topics passed on.
const PERIOD: Duration = Duration::from_millis(10);
/// How often the robot description is sent again (a viewer that joins later gets it).
const DESCRIPTION_EVERY: Duration = Duration::from_secs(1);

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
    let node = Node::join("foxglove", Source::Foxglove)?;
    let commands = node.reader(topics::COMMAND)?;
    let feedback = node.reader(topics::FEEDBACK)?;
    let plans = node.reader(topics::PLAN)?;
    let joints = node.reader(topics::JOINTS)?;
    let keys = node.reader(topics::KEY)?;
    let events = node.reader(topics::EVENT)?;
    let status = node.reader(topics::STATUS)?;
    let truth = node.reader(topics::TRUTH)?;
    let teleop = node.publisher(topics::TELEOP)?;
    let mut tick = 0u64;
    let mut counts = TeleopCounts::default();
    let mut reported: Option<Instant> = None;
    let mut described: Option<Instant> = None;
    node.spin(Trigger::step_blocks(), |_| {
        commands.drain(|m| bridge.raw(topics::COMMAND.erased(), &m.to_cdr()))?;
        feedback.drain(|m| {
            bridge.raw(topics::FEEDBACK.erased(), &m.to_cdr());
            view.feedback(m);
        })?;
        plans.drain(|m| {
            bridge.raw(topics::PLAN.erased(), &m.to_cdr());
            tick = tick.max(m.stamp.tick);
            view.plan(m);
        })?;
        joints.drain(|m| bridge.raw(topics::JOINTS.erased(), &m.to_cdr()))?;
        keys.drain(|m| bridge.raw(topics::KEY.erased(), &m.to_cdr()))?;
        events.drain(|m| bridge.raw(topics::EVENT.erased(), &m.to_cdr()))?;
        status.drain(|m| bridge.raw(topics::STATUS.erased(), &m.to_cdr()))?;
        truth.drain(|m| {
            bridge.raw(topics::TRUTH.erased(), &m.to_cdr());
            view.truth(m);
        })?;
        // A Teleop panel's newest Twist, stamped with the newest tick seen: the input holds it
        // for its teleop time from that tick. One a pass at most; the rest are counted.
        let taken = slot.take();
        if let Some(mut t) = taken.twist.filter(|_| teleop_on) {
            t.stamp.tick = tick;
            teleop.publish(t)?;
            counts.published += 1;
        }
        counts.add(&taken, teleop_on);
        if let Some(why) = &taken.last_refusal
            && counts.refused.is_power_of_two()
        {
            tracing::warn!(
                refused = counts.refused,
                "a /cmd_vel message was refused: {why}"
            );
        }
        // The counts in the log (and so the recording), once a second while teleop comes.
        if counts.changed && reported.is_none_or(|t| t.elapsed() >= DESCRIPTION_EVERY) {
            tracing::info!(
                published = counts.published,
                dropped = counts.dropped(),
                refused = counts.refused,
                "teleop: /cmd_vel taken at most once a pass, the rest dropped"
            );
            counts.changed = false;
            reported = Some(Instant::now());
        }
        // Drawn only for a viewer (the plans wait, a bounded few, for one to come).
        if bridge.watched()
            && let Some((_, messages)) = view.take(now_ns())
        {
            bridge.tick(&messages);
        }
        if described.is_none_or(|t| t.elapsed() >= DESCRIPTION_EVERY) {
            bridge.robot_description(&view.robot_description());
            if let Some(t) = view.terrain(now_ns()) {
                bridge.terrain(&t);
            }
            described = Some(Instant::now());
        }
        Ok::<_, anyhow::Error>(Next::Sleep(PERIOD))
    })?;
    server.stop().wait_blocking();
    Ok(())
}
