//! `hexapod replay FILE --graph`: the recording as a test of the real processes. The launcher
//! starts `hexapod-planner` (lockstep) and `hexapod-servo` in a fresh iceoryx2 prefix, publishes
//! each recorded tick's Feedback and Command on the graph exactly as recorded, waits for the
//! Plan and Joints the processes make of them, records inputs and outputs, and compares every
//! output field with the recording (the publication time and the seq, the publisher's counters,
//! are the fields allowed to differ, as in `--check`). A service restart of the recording (a seq
//! that does not grow) restarts the replay's process at that tick; a real-time fallback plan is
//! remade by a Command of its tick that carries the fallback's flags, which the planner obeys.

use hexapod_clock::{Clock, Pace};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::bail;
use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Joints, Plan};
use hexapod_runtime::graph::{Graph, Sub};
use hexapod_runtime::monotonic_ns;

use crate::graph_config::{Ipc, Scheduling};
use crate::graph_spec::{self, GraphSpec, Launch, ServiceSpec, TaskKind};
use crate::replay::{CheckReport, Recording, first_difference};
use crate::supervisor::Services;
use hexapod_recording::recorder::Recorder;
use hexapod_recording::recording::RecordedRun;

/// How long one tick may take the processes before the replay gives up.
const TICK_TIMEOUT: Duration = Duration::from_secs(5);

/// What to replay.
#[derive(Clone, Debug)]
pub struct GraphReplayOptions {
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// Where the replayed run (inputs and outputs) is recorded.
    pub record: PathBuf,
}

/// Replays a recording through the planner and servo processes and compares.
pub fn replay_on_graph(
    run: &RecordedRun,
    opts: &GraphReplayOptions,
) -> anyhow::Result<CheckReport> {
    if run
        .header
        .attachments
        .contains_key(crate::checkpoint::ATTACHMENT)
    {
        anyhow::bail!(
            "{} begins mid-run (a snapshot): --graph replays a run from its start on fresh processes; `replay --check` resumes it from its checkpoint",
            run.header.path
        );
    }
    let recording = Recording::from_run(run)?;
    let prefix = format!(
        "hexapod_replay_{}_{}_",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    );
    crate::work_dir::sweep_dead_runs();
    let work = crate::work_dir::WorkDir::create(&prefix)?;
    replay_in(run, &recording, opts, &prefix, work.path())
}

fn replay_in(
    run: &RecordedRun,
    recording: &Recording,
    opts: &GraphReplayOptions,
    prefix: &str,
    work: &Path,
) -> anyhow::Result<CheckReport> {
    let vehicle_path = work.join("vehicle.toml");
    std::fs::write(&vehicle_path, run.attachment_text("vehicle.toml")?)?;
    let graph = Graph::join_with_prefix("replay", Some(prefix))?;
    let plans: Sub<Plan> = graph.subscriber(topics::PLAN)?;
    let joints: Sub<Joints> = graph.subscriber(topics::JOINTS)?;
    let feedback_pub = graph.publisher(topics::FEEDBACK)?;
    let command_pub = graph.publisher(topics::COMMAND)?;
    let spec = GraphSpec::built_in();
    let replayed = replayed(&spec)?;
    let mut services = start(&graph, recording, opts, prefix, work, replayed)?;

    let mut rec = open_replay_recording(run, opts)?;

    let mut report = CheckReport {
        ticks: 0,
        joints: 0,
        divergence: None,
        gap: None,
        resumed_after: None,
    };
    let barrier = graph_spec::barrier(&replayed, &OWN);
    let (mut last_plan_seq, mut last_joints_seq) = (0u64, 0u64);
    for recorded in recording.plans() {
        let tick = recorded.stamp.tick;
        // Ctrl-C is a termination request of the node (caught from the moment it joined).
        if graph.wait(Duration::ZERO).is_err() {
            bail!("stopped at tick {tick} by a termination request (Ctrl-C or SIGTERM)");
        }
        // A seq that does not grow is a restarted planner (or servo): so is the replay's, the
        // new process connected before this tick's inputs go out.
        let joints_seq = recording
            .inputs()
            .joints_of_plan(recorded.stamp.seq, tick)
            .map(|j| j.stamp.seq);
        let mut restarted = false;
        if recorded.stamp.seq <= last_plan_seq {
            services.restart(TaskKind::Planner.binary())?;
            restarted = true;
        }
        if joints_seq.is_some_and(|s| s <= last_joints_seq) {
            services.restart(TaskKind::Servo.binary())?;
            restarted = true;
        }
        if restarted {
            services.wait_at_barrier(&graph, &barrier, Duration::from_secs(20))?;
        }
        last_plan_seq = recorded.stamp.seq;
        last_joints_seq = joints_seq.unwrap_or(last_joints_seq);
        let (fb, cmd) = crate::replay::inputs_of(recorded, recording.inputs())?;
        rec.write(topics::FEEDBACK, &fb, monotonic_ns())?;
        feedback_pub.send(fb)?;
        rec.write(topics::COMMAND, &cmd, monotonic_ns())?;
        command_pub.send(cmd)?;
        let mut plan = next_of_tick(&plans, tick, &mut services, topics::PLAN.name())?;
        rec.write(topics::PLAN, &plan, monotonic_ns())?;
        // Seq and send time are the publisher's counters, not behaviour (a restarted process
        // counts the history it was handed), as `--check` has it.
        plan.stamp.t_pub_ns = recorded.stamp.t_pub_ns;
        plan.t_in_ns = recorded.t_in_ns;
        plan.stamp.seq = recorded.stamp.seq;
        report.ticks += 1;
        if let Some(d) = first_difference(tick, topics::PLAN.name(), recorded, &plan) {
            report.divergence = Some(d);
            break;
        }
        if let Some(want) = recording.inputs().joints_of_plan(recorded.stamp.seq, tick) {
            let mut got = next_of_tick(&joints, tick, &mut services, topics::JOINTS.name())?;
            rec.write(topics::JOINTS, &got, monotonic_ns())?;
            got.stamp.t_pub_ns = want.stamp.t_pub_ns;
            got.t_in_ns = want.t_in_ns;
            got.stamp.seq = want.stamp.seq;
            crate::replay::keep_absent_fields(want, &mut got);
            report.joints += 1;
            if let Some(d) = first_difference(tick, topics::JOINTS.name(), want, &got) {
                report.divergence = Some(d);
                break;
            }
        }
    }
    services.stop();
    rec.finish()?;
    Ok(report)
}

/// The services a graph replay runs (the planner and the servo of the built-in graph).
fn replayed(spec: &GraphSpec) -> anyhow::Result<[&ServiceSpec; 2]> {
    let of = |task: TaskKind| {
        spec.service(task)
            .ok_or_else(|| anyhow::anyhow!("the graph has no {}", task.name()))
    };
    Ok([of(TaskKind::Planner)?, of(TaskKind::Servo)?])
}

/// The topics a graph replay publishes itself.
const OWN: [hexapod_ipc_types::topics::AnyTopic; 2] =
    [topics::PLAN.erased(), topics::JOINTS.erased()];

/// The planner and the servo started on `graph`, as in a lockstep run, and connected.
fn start(
    graph: &Graph,
    recording: &Recording,
    opts: &GraphReplayOptions,
    prefix: &str,
    work: &Path,
    replayed: [&ServiceSpec; 2],
) -> anyhow::Result<Services> {
    let vehicle_path = work.join("vehicle.toml");
    let mut services = Services::new(
        &opts.bin_dir,
        prefix,
        &Scheduling::default(),
        Ipc::plain(graph.wakeup()),
    );
    // The planner and the servo as in a lockstep run (their configurations need nothing else).
    let none = Path::new("");
    let launch = Launch {
        scenario: none,
        vehicle: &vehicle_path,
        clock: Clock::new(recording.dt_s(), Pace::Lockstep),
        end_tick: 0,
        script_end_tick: None,
        pty_file: none,
        start_file: none,
        device: "",
        baud: 0,
        operator: None,
        gamepad: false,
        line_noise_every: None,
        foxglove: None,
        foxglove_network_teleop: false,
        simulated: false,
        bus: None,
        missing_servos: &[],
        stale: Default::default(),
        bridge: None,
    };
    for s in replayed {
        services.spawn_configured(s, &launch, work)?;
    }
    services.wait_at_barrier(
        graph,
        &graph_spec::barrier(&replayed, &OWN),
        Duration::from_secs(20),
    )?;
    Ok(services)
}

/// The replay's own recording: what it sent and what the processes made.
fn open_replay_recording(
    run: &RecordedRun,
    opts: &GraphReplayOptions,
) -> anyhow::Result<Recorder<std::io::BufWriter<std::fs::File>>> {
    if let Some(dir) = opts.record.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut rec = Recorder::create(&opts.record)?;
    rec.add_topic(topics::COMMAND)?;
    rec.add_topic(topics::FEEDBACK)?;
    rec.add_topic(topics::PLAN)?;
    rec.add_topic(topics::JOINTS)?;
    let mut meta: BTreeMap<String, String> = run.header.run.clone();
    meta.insert("mode".into(), "replay-graph".into());
    meta.insert("replayed".into(), run.header.path.clone());
    rec.metadata("run", meta)?;
    for (name, data) in &run.header.attachments {
        rec.attach(name, "application/toml", data, monotonic_ns())?;
    }
    Ok(rec)
}

/// Something with a stamp.
trait Ticked {
    fn tick(&self) -> u64;
}

impl Ticked for Plan {
    fn tick(&self) -> u64 {
        self.stamp.tick
    }
}

impl Ticked for Joints {
    fn tick(&self) -> u64 {
        self.stamp.tick
    }
}

/// The next sample of `tick` (earlier ones are skipped), or why none came.
fn next_of_tick<T: Ticked + Copy + core::fmt::Debug + hexapod_ipc_types::ZeroCopySend>(
    sub: &Sub<T>,
    tick: u64,
    services: &mut Services,
    topic: &str,
) -> anyhow::Result<T> {
    let until = Instant::now() + TICK_TIMEOUT;
    loop {
        while let Some(m) = sub.try_recv()? {
            if m.tick() == tick {
                return Ok(m);
            }
        }
        if let Some(f) = services.exited() {
            bail!("{f} during the replay (tick {tick})");
        }
        if Instant::now() > until {
            bail!(
                "no {topic} for tick {tick} within {} s",
                TICK_TIMEOUT.as_secs()
            );
        }
        sub.wait(Duration::from_millis(50))?;
    }
}
