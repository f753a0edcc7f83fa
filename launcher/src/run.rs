//! `hexapod run`: the process graph of design.md section 3. The launcher spawns the simulated
//! vehicle (which opens the pseudo-terminal), the link driver on it, the planner, the servo and
//! the input service, each a separate process in this run's own iceoryx2 prefix; records every
//! topic to MCAP; stops the graph at the end of the scenario; and summarizes the run.
//!
//! Supervision: a control service that exits before the end is restarted with a doubling
//! backoff (`[supervision] policy = "restart"`, up to `max_restarts`), or stops the graph
//! (`"stop"`); the simulated vehicle is never restarted. Lockstep runs are exactly
//! deterministic: the simulator answers each drive frame at once, and stops integrating at the
//! scenario's end tick.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use hexapod_input::Timeline;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{
    Command, Event, EventKind, Feedback, Joints, Key, Plan, Source, Status, StopReason, Truth,
};
use hexapod_runtime::graph::{
    Graph, Sub, Wakeup, clean_stale_prefix, pin_thread, remove_prefix_leftovers,
};
use hexapod_runtime::monotonic_ns;

use crate::graph_config::{Ipc, Scheduling, Supervision};
use crate::recorder::Recorder;
use crate::supervisor::{Services, event};

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Lockstep instead of real time.
    pub lockstep: bool,
    /// The recording to write; `None` runs unrecorded (to measure what recording costs).
    pub record: Option<PathBuf>,
    /// Run this many ticks instead of the scenario's duration.
    pub ticks: Option<u64>,
    /// Tick period, s.
    pub dt_s: f64,
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// Test aid: the simulator puts line noise on the wire before every Nth feedback frame.
    pub line_noise_every: Option<u64>,
    /// The serial device of a real vehicle; `None` runs the simulator on a pseudo-terminal.
    pub device: Option<String>,
    /// Baud rate of a real device.
    pub baud: u32,
    /// What to do when a control service exits early.
    pub supervision: Supervision,
    /// The run's iceoryx2 prefix (default: unique per run).
    pub prefix: Option<String>,
    /// CPU placement of the processes.
    pub scheduling: Scheduling,
    /// How subscribers are woken (every process of the run uses the same).
    pub ipc: Ipc,
    /// The operator file for the input service (assignment, deadzone, gamepad mapping).
    pub operator: Option<PathBuf>,
    /// Let the input service read a gamepad.
    pub gamepad: bool,
    /// Open the operator console in this terminal (`hexapod-display`); closing it ends the run.
    pub console: bool,
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    /// Ticks run.
    pub ticks: u64,
    /// Horizontal distance the body travelled (truth), m.
    pub distance_m: f64,
    /// Smallest static margin the plans reported, m.
    pub min_static_margin_m: f64,
    /// Smallest ESM the plans reported, m.
    pub min_esm_m: f64,
    /// Every warning bit seen.
    pub warnings: u32,
    /// SpecialSections.
    pub special_sections: u64,
    /// Whether the vehicle tipped over.
    pub tipped_over: bool,
    /// Faults (services that died, stalls).
    pub faults: Vec<String>,
    /// Times the control path fell behind the vehicle by more than the late limit (a hung or
    /// starved service), each an Event in the recording.
    pub late_episodes: u32,
    /// Services restarted by the supervision policy: (service, count).
    pub restarts: Vec<(String, u32)>,
    /// Stopped by Ctrl-C (SIGINT) or SIGTERM before the end, or by closing the console.
    pub interrupted: bool,
    /// The operator closed the console before the end.
    pub console_closed: bool,
    /// The control path per tick, Feedback published to Joints at the link: p50 and p99, us.
    pub latency_us: (f64, f64),
    /// The run's timing profile (stages, jitter, deadline misses).
    pub profile: Option<crate::profile::Profile>,
    /// Messages recorded.
    pub messages: u64,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The recording, if any.
    pub recording: Option<PathBuf>,
}

/// The launcher's subscriptions: feedback, plan, joints, status and truth for the summary
/// always; the others only for the recorder.
struct Topics {
    command: Option<Sub<Command>>,
    feedback: Sub<Feedback>,
    plan: Sub<Plan>,
    joints: Sub<Joints>,
    key: Option<Sub<Key>>,
    event: Option<Sub<Event>>,
    status: Sub<Status>,
    truth: Sub<Truth>,
}

/// Runs the graph on a scenario until its end.
pub fn run(opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let started = Instant::now();
    // A closed terminal (SIGHUP) stops the graph in order and finishes the recording, like
    // Ctrl-C, instead of killing the launcher mid-record: SIGHUP is blocked (first, before any
    // thread exists, so no thread takes it) and read from a signal file descriptor each pass.
    // The services inherit the block; they are in process groups of their own and are never
    // sent one, except the console, which unblocks it.
    let hangup = hangup_signal();
    let text = std::fs::read_to_string(&opts.scenario)
        .with_context(|| format!("reading {}", opts.scenario.display()))?;
    let scenario = hexapod_sim::Scenario::load(&opts.scenario)?;
    let mut timeline = Timeline::parse(&text, opts.dt_s)?;
    if let Some(n) = opts.ticks {
        timeline.end_tick = n;
    }
    let base = opts.scenario.parent().unwrap_or(Path::new("."));
    let vehicle_path = base.join(&scenario.file.vehicle);
    let vehicle_text = std::fs::read_to_string(&vehicle_path)?;
    let prefix = opts.prefix.clone().unwrap_or_else(|| {
        format!(
            "hexapod_{}_{}_",
            std::process::id(),
            monotonic_ns() % 1_000_000_000
        )
    });
    // A run killed with SIGKILL left its work folder and shared memory: clean them first.
    sweep_stale_runs();
    if opts.prefix.is_some() {
        clean_stale_prefix(&prefix, opts.ipc.wakeup())?;
    }
    let work = std::env::temp_dir().join(&prefix);
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work)?;
    // Whatever happens below, the work folder and the prefix's shared memory go at the end
    // (declared before the services, so dropped after they are stopped).
    let _cleanup = RunCleanup {
        work: work.clone(),
        prefix: prefix.clone(),
    };
    std::fs::write(work.join(OWNER_FILE), std::process::id().to_string())?;
    let pty_file = work.join("pty");
    let start_file = work.join("start");
    let dt = opts.dt_s.to_string();
    let scenario_arg = opts.scenario.display().to_string();
    let vehicle_arg = vehicle_path.display().to_string();

    // The recorder (this thread) stays off the control path's CPUs.
    let _pinned = Scheduling::env(&opts.scheduling.other_cpus)
        .map(|cpus| pin_thread(&cpus))
        .transpose()?;
    // The recorder's node and subscriptions exist before any publisher, so nothing is missed.
    let graph = Graph::join_with("recorder", Some(&prefix), opts.ipc.wakeup())?;
    let recording = opts.record.is_some();
    let subs = Topics {
        command: recording
            .then(|| graph.reader(topics::COMMAND))
            .transpose()?,
        feedback: graph.reader(topics::FEEDBACK)?,
        plan: graph.reader(topics::PLAN)?,
        joints: graph.reader(topics::JOINTS)?,
        key: recording.then(|| graph.reader(topics::KEY)).transpose()?,
        event: recording.then(|| graph.reader(topics::EVENT)).transpose()?,
        status: graph.reader(topics::STATUS)?,
        truth: graph.reader(topics::TRUTH)?,
    };
    let mut rec = match &opts.record {
        Some(path) => Some(open_recording(path, opts, &timeline, &text, &vehicle_text)?),
        None => None,
    };
    let mut services = Services::new(&opts.bin_dir, &prefix, &opts.scheduling, opts.ipc);
    // The console owns the terminal: what the other services print waits in a file, and is
    // shown once the console has closed.
    let service_log = work.join("services.log");
    if opts.console {
        services.log = Some(
            std::fs::File::create(&service_log)
                .with_context(|| format!("creating {}", service_log.display()))?,
        );
    }
    let simulated = opts.device.is_none();
    let device = match &opts.device {
        Some(d) => d.clone(),
        None => {
            let mut sim_args = vec![
                "--scenario".into(),
                scenario_arg.clone(),
                "--dt".into(),
                dt.clone(),
                "--pty-path-file".into(),
                pty_file.display().to_string(),
                "--start-file".into(),
                start_file.display().to_string(),
                "--end-tick".into(),
                timeline.end_tick.to_string(),
            ];
            if opts.lockstep {
                sim_args.push("--lockstep".into());
            }
            if let Some(n) = opts.line_noise_every {
                sim_args.extend(["--line-noise-every".into(), n.to_string()]);
            }
            services.spawn("hexapod-sim", Source::Sim, sim_args, false)?;
            let wait_until = Instant::now() + Duration::from_secs(10);
            loop {
                if let Ok(p) = std::fs::read_to_string(&pty_file) {
                    break p;
                }
                if let Some(f) = services.exited() {
                    bail!("{f} before opening its pseudo-terminal");
                }
                if Instant::now() > wait_until {
                    bail!("the simulator did not open its pseudo-terminal within 10 s");
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    };
    let mut link_args = vec![
        "--device".into(),
        device,
        "--baud".into(),
        opts.baud.to_string(),
        "--vehicle".into(),
        vehicle_arg.clone(),
    ];
    if opts.lockstep {
        link_args.push("--lockstep".into());
    }
    services.spawn("hexapod-link", Source::Link, link_args, true)?;
    let mut planner_args = vec![
        "--vehicle".into(),
        vehicle_arg.clone(),
        "--dt".into(),
        dt.clone(),
    ];
    if opts.lockstep {
        planner_args.push("--lockstep".into());
    }
    services.spawn("hexapod-planner", Source::Planner, planner_args, true)?;
    services.spawn(
        "hexapod-servo",
        Source::Servo,
        vec!["--vehicle".into(), vehicle_arg.clone()],
        true,
    )?;
    let mut input_args = vec![
        "--scenario".into(),
        scenario_arg,
        "--vehicle".into(),
        vehicle_arg.clone(),
        "--dt".into(),
        dt,
        "--end-tick".into(),
        timeline.end_tick.to_string(),
    ];
    if let Some(path) = &opts.operator {
        input_args.extend(["--operator".into(), path.display().to_string()]);
    }
    if opts.gamepad {
        input_args.push("--gamepad".into());
    }
    if opts.lockstep {
        input_args.push("--lockstep".into());
    }
    services.spawn("hexapod-input", Source::Input, input_args, true)?;
    if opts.console {
        services.spawn(
            crate::supervisor::CONSOLE,
            Source::Display,
            vec!["--vehicle".into(), vehicle_arg.clone()],
            true,
        )?;
    }
    let events = graph.publisher(topics::EVENT)?;

    // Start barrier: every sample of a lockstep run is published once, so the vehicle's first
    // feedback waits until every service is subscribed (recorder included).
    let wait_until = Instant::now() + Duration::from_secs(20);
    loop {
        let ready = graph.subscriber_count(topics::FEEDBACK)? >= 4
            && graph.subscriber_count(topics::COMMAND)? > usize::from(recording)
            && graph.subscriber_count(topics::PLAN)? >= 2
            && graph.subscriber_count(topics::JOINTS)? >= 2;
        if ready {
            break;
        }
        if let Some(f) = services.exited() {
            bail!("{f} while the graph was starting");
        }
        if Instant::now() > wait_until {
            bail!("the services did not all subscribe within 20 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::fs::write(&start_file, "")?;
    let _ = events.send(event(
        0,
        EventKind::Started,
        Source::Launcher,
        0,
        "graph started",
    ));

    let mut s = RunSummary {
        min_static_margin_m: f64::INFINITY,
        min_esm_m: f64::INFINITY,
        recording: opts.record.clone(),
        ..RunSummary::default()
    };
    let mut timing = crate::profile::Timing::default();
    let mut start_xy: Option<(f64, f64)> = None;
    let mut last_progress = Instant::now();
    // The run is complete when the last tick's Joints and the vehicle's truth for it are in:
    // they come from different processes, so either may be recorded last.
    let last_tick = timeline.end_tick.saturating_sub(1);
    // (The link's Status of the last tick, too: it comes after the Joints, from the link.)
    let (mut joints_done, mut truth_done, mut link_done) = (false, !simulated, false);
    let mut tick_now = 0;
    // Real time: the control path is late when the vehicle is this many ticks ahead of the last
    // Joints (0.2 s, and at least a few ticks).
    let late_ticks = ((LATE_S / opts.dt_s).ceil() as u64).max(5);
    let (mut feedback_tick, mut plan_tick) = (0u64, 0u64);
    let mut late: Option<u64> = None;
    loop {
        let mut any = false;
        macro_rules! drain {
            ($sub:expr, $topic:expr, |$m:ident| $body:block) => {
                while let Some($m) = $sub.try_recv()? {
                    any = true;
                    if let Some(r) = rec.as_mut() {
                        r.write($topic, &$m, monotonic_ns())?;
                    }
                    $body
                }
            };
            (optional $sub:expr, $topic:expr) => {
                if let Some(sub) = &$sub {
                    drain!(sub, $topic, |_m| {});
                }
            };
        }
        drain!(optional subs.command, topics::COMMAND);
        drain!(subs.feedback, topics::FEEDBACK, |m| {
            timing.feedback(&m);
            feedback_tick = feedback_tick.max(m.stamp.tick);
        });
        drain!(subs.plan, topics::PLAN, |m| {
            if m.has_stability == 1 {
                s.min_static_margin_m = s.min_static_margin_m.min(m.static_margin_m);
                s.min_esm_m = s.min_esm_m.min(m.esm_m);
            }
            s.warnings |= m.warnings;
            s.special_sections = s.special_sections.max(m.special_count);
            timing.plan(&m);
            plan_tick = plan_tick.max(m.stamp.tick);
        });
        drain!(subs.joints, topics::JOINTS, |m| {
            timing.joints(&m);
            s.ticks = s.ticks.max(m.stamp.tick + 1);
            joints_done |= m.stamp.tick >= last_tick;
            tick_now = m.stamp.tick;
        });
        drain!(optional subs.key, topics::KEY);
        drain!(optional subs.event, topics::EVENT);
        drain!(subs.status, topics::STATUS, |m| {
            timing.status(&m);
            link_done |= m.stamp.source == Source::Link as u32 && m.stamp.tick >= last_tick;
        });
        drain!(subs.truth, topics::TRUTH, |m| {
            let p = (m.position_world_m.x, m.position_world_m.y);
            let start = *start_xy.get_or_insert(p);
            s.distance_m = s
                .distance_m
                .max(((p.0 - start.0).powi(2) + (p.1 - start.1).powi(2)).sqrt());
            s.tipped_over |= m.tipped_over != 0;
            truth_done |= m.stamp.tick >= last_tick;
        });
        if !opts.lockstep && s.ticks > 0 {
            let behind = feedback_tick.saturating_sub(s.ticks - 1);
            match late {
                None if behind > late_ticks => {
                    // Which service stopped answering: no plans either, or only no joints.
                    let (service, name) = if feedback_tick.saturating_sub(plan_tick) > late_ticks {
                        (Source::Planner, "planner")
                    } else {
                        (Source::Servo, "servo")
                    };
                    let _ = events.send(event(
                        tick_now,
                        EventKind::ServiceLate,
                        service,
                        behind as i64,
                        &format!("{name} late: no joints for {behind} ticks"),
                    ));
                    s.late_episodes += 1;
                    late = Some(behind);
                }
                Some(worst) if behind <= 2 => {
                    let _ = events.send(event(
                        tick_now,
                        EventKind::ServiceRecovered,
                        Source::Launcher,
                        worst as i64,
                        "control path caught up",
                    ));
                    late = None;
                }
                Some(worst) => late = Some(worst.max(behind)),
                None => {}
            }
        }
        if hangup
            .as_ref()
            .is_some_and(|h| matches!(h.read_signal(), Ok(Some(_))))
        {
            // The terminal went away (its window closed): stop as on Ctrl-C, before the
            // console's failing restarts.
            s.interrupted = true;
            break;
        }
        if opts.console && services.console_closed() {
            s.interrupted = true;
            s.console_closed = true;
            break;
        }
        // Reap and restart, and look for Ctrl-C, every pass: at 1 kHz there is always
        // something to drain.
        if let Err(f) = services.supervise(&opts.supervision, &events, tick_now) {
            s.faults.push(f);
            break;
        }
        if graph.wait(Duration::ZERO).is_err() {
            s.interrupted = true;
            break;
        }

        if any {
            last_progress = Instant::now();
        } else if joints_done && truth_done && link_done {
            // Complete, and one more pass found nothing: the samples published between this
            // pass's drain of one topic and the next (Feedback of the last ticks while their
            // Joints came in) are all recorded.
            break;
        } else {
            if last_progress.elapsed() > Duration::from_secs(5) {
                s.faults.push("the graph stalled for 5 s".into());
                break;
            }
            // Sleep a little (the recorder's subscriptions only read: waking on every sample
            // would put the recorder on the control path's heels).
            subs.joints
                .wait(Duration::from_secs_f64(opts.dt_s.min(0.005)))?;
        }
    }
    let outcome = if s.interrupted {
        StopReason::Interrupted
    } else if s.faults.is_empty() {
        StopReason::Clean
    } else {
        StopReason::Fault
    };
    let _ = events.send(event(
        tick_now,
        EventKind::Stopped,
        Source::Launcher,
        i64::from(outcome as u32),
        "graph stopped",
    ));
    // The stop event is recorded before the recording closes.
    std::thread::sleep(Duration::from_millis(5));
    if let (Some(sub), Some(r)) = (&subs.event, rec.as_mut()) {
        while let Some(m) = sub.try_recv()? {
            r.write(topics::EVENT, &m, monotonic_ns())?;
        }
    }
    services.stop();
    if opts.console
        && let Ok(text) = std::fs::read_to_string(&service_log)
        && !text.is_empty()
    {
        eprint!("{text}");
    }
    s.restarts = services
        .list
        .iter()
        .filter(|v| v.restarts > 0)
        .map(|v| (v.name.to_owned(), v.restarts))
        .collect();
    if let Some(r) = rec {
        s.messages = r.message_count();
        r.finish()?;
    }
    drop(subs);
    drop(graph);
    let profile = timing.profile(
        opts.dt_s,
        if opts.lockstep {
            "lockstep"
        } else {
            "real-time"
        },
    );
    let e2e = &profile.stages["feedback_to_joints"];
    s.latency_us = (e2e.p50, e2e.p99);
    s.profile = Some(profile);
    s.wall_s = started.elapsed().as_secs_f64();
    Ok(s)
}

/// SIGHUP, blocked and readable without waiting; `None` if the system refuses (then a hang-up
/// ends the launcher as before, and the next run cleans up after it).
fn hangup_signal() -> Option<nix::sys::signalfd::SignalFd> {
    use nix::sys::signal::{SigSet, Signal};
    use nix::sys::signalfd::{SfdFlags, SignalFd};
    let mut set = SigSet::empty();
    set.add(Signal::SIGHUP);
    set.thread_block().ok()?;
    SignalFd::with_flags(&set, SfdFlags::SFD_NONBLOCK | SfdFlags::SFD_CLOEXEC).ok()
}

/// The recorder of a run: every topic, the run metadata, the configs attached.
fn open_recording(
    path: &Path,
    opts: &RunOptions,
    timeline: &Timeline,
    scenario_text: &str,
    vehicle_text: &str,
) -> anyhow::Result<Recorder<std::io::BufWriter<std::fs::File>>> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut rec = Recorder::create(path)?;
    let dt = opts.dt_s.to_string();
    let text = scenario_text;
    rec.add_topic(topics::COMMAND)?;
    rec.add_topic(topics::FEEDBACK)?;
    rec.add_topic(topics::PLAN)?;
    rec.add_topic(topics::JOINTS)?;
    rec.add_topic(topics::KEY)?;
    rec.add_topic(topics::EVENT)?;
    rec.add_topic(topics::STATUS)?;
    rec.add_topic(topics::TRUTH)?;
    let mut meta = BTreeMap::new();
    meta.insert("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    meta.insert(
        "mode".to_owned(),
        if opts.lockstep {
            "lockstep"
        } else {
            "real-time"
        }
        .to_owned(),
    );
    meta.insert("dt_s".to_owned(), dt.clone());
    meta.insert("end_tick".to_owned(), timeline.end_tick.to_string());
    rec.metadata("run", meta)?;
    let now = monotonic_ns();
    rec.attach("scenario.toml", "application/toml", text.as_bytes(), now)?;
    rec.attach(
        "vehicle.toml",
        "application/toml",
        vehicle_text.as_bytes(),
        now,
    )?;

    Ok(rec)
}

/// How far, s, the vehicle may run ahead of the last Joints before the control path is late.
const LATE_S: f64 = 0.2;

/// Removes a run's work folder and what its prefix left in `/dev/shm` when dropped.
struct RunCleanup {
    work: PathBuf,
    prefix: String,
}

impl Drop for RunCleanup {
    fn drop(&mut self) {
        let _ = remove_prefix_leftovers(&self.prefix);
        let _ = std::fs::remove_dir_all(&self.work);
    }
}

/// The file in a run's work folder naming the launcher that owns it.
const OWNER_FILE: &str = "launcher.pid";

/// Removes what runs whose launcher died left behind: each work folder
/// (`$TMPDIR/<prefix>/`, named after the run's iceoryx2 prefix) whose owner is gone, with the
/// prefix's stale iceoryx2 nodes and shared memory. A prefix still in use is left alone.
fn sweep_stale_runs() {
    let Ok(dir) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for entry in dir.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let owner = entry.path().join(OWNER_FILE);
        let Some(pid) = std::fs::read_to_string(&owner)
            .ok()
            .and_then(|p| p.trim().parse::<i32>().ok())
        else {
            continue;
        };
        let alive = nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), None).is_ok();
        // The dead run's wake-up is not known: the one whose cleanup succeeds was it.
        if name.starts_with("hexapod_")
            && !alive
            && Wakeup::ALL
                .into_iter()
                .any(|w| clean_stale_prefix(&name, w).is_ok())
        {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}
