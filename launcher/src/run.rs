//! `hexapod run`: the process graph of design.md section 3. The launcher spawns the simulated
//! vehicle (which opens the pseudo-terminal), the link driver on it, the planner, the servo and
//! the input service, each a separate process in this run's own iceoryx2 prefix; records every
//! topic to MCAP; stops the graph at the end of the scenario; and summarizes the run.
//!
//! Supervision today: a service that exits before the end is a fault that stops the graph
//! (restart policies are the reliability issue's). Lockstep runs are exactly deterministic: the
//! simulator answers each drive frame at once, and stops integrating at the scenario's end tick.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use hexapod_input::Timeline;
use std::os::unix::process::CommandExt as _;

use hexapod_ipc_types::graph::{Graph, PREFIX_ENV, Pub, Sub, remove_prefix_leftovers};
use hexapod_ipc_types::{
    Command, Event, Feedback, Joints, Key, Plan, Source, Status, Truth, monotonic_ns,
};

use crate::graph_config::{Policy, Supervision};
use crate::recorder::Recorder;

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Lockstep instead of real time.
    pub lockstep: bool,
    /// The recording to write.
    pub record: PathBuf,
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
    /// Services restarted by the supervision policy: (service, count).
    pub restarts: Vec<(String, u32)>,
    /// Stopped by Ctrl-C (SIGINT) or SIGTERM before the end.
    pub interrupted: bool,
    /// Feedback published to Joints published, per tick: p50 and p99, us.
    pub latency_us: (f64, f64),
    /// Messages recorded.
    pub messages: u64,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The recording.
    pub recording: PathBuf,
}

/// Kinds of the launcher's Event samples.
pub mod event_kind {
    /// The graph started.
    pub const STARTED: u32 = 1;
    /// A service exited before the end (value: exit code, or -signal).
    pub const SERVICE_EXITED: u32 = 2;
    /// A service was restarted (value: its restart count).
    pub const SERVICE_RESTARTED: u32 = 3;
    /// The graph stopped (value: 0 clean, 1 fault, 2 interrupted).
    pub const STOPPED: u32 = 4;
}

struct Service {
    name: &'static str,
    source: Source,
    args: Vec<String>,
    child: Child,
    restarts: u32,
    /// Control services are restarted by the policy; the vehicle (simulator) is not.
    restartable: bool,
}

struct Services {
    list: Vec<Service>,
    bin_dir: PathBuf,
    prefix: String,
}

impl Services {
    fn start(bin_dir: &Path, name: &str, args: &[String], prefix: &str) -> anyhow::Result<Child> {
        let exe = bin_dir.join(name);
        Process::new(&exe)
            .args(args)
            .env(PREFIX_ENV, prefix)
            // Their own process group: a terminal's Ctrl-C reaches the launcher, which stops them
            // in order and finishes the recording.
            .process_group(0)
            .spawn()
            .with_context(|| format!("cannot start {} (build the workspace binaries: cargo build --workspace --bins)", exe.display()))
    }

    fn spawn(
        &mut self,
        name: &'static str,
        source: Source,
        args: Vec<String>,
        restartable: bool,
    ) -> anyhow::Result<()> {
        let child = Services::start(&self.bin_dir, name, &args, &self.prefix)?;
        self.list.push(Service {
            name,
            source,
            args,
            child,
            restarts: 0,
            restartable,
        });
        Ok(())
    }

    /// Reaps exited services: restarts them as the policy says (with an Event for the exit and
    /// for the restart), or returns the fault that stops the graph.
    fn supervise(
        &mut self,
        policy: &Supervision,
        events: &Pub<Event>,
        tick: u64,
    ) -> Result<(), String> {
        for svc in &mut self.list {
            let Ok(Some(status)) = svc.child.try_wait() else {
                continue;
            };
            let code = status.code().map_or_else(
                || -i64::from(std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0)),
                i64::from,
            );
            let _ = events.send(event(
                tick,
                event_kind::SERVICE_EXITED,
                svc.source,
                code,
                &format!("{} exited ({status})", svc.name),
            ));
            let can = svc.restartable
                && policy.policy == Policy::Restart
                && svc.restarts < policy.max_restarts;
            if !can {
                return Err(format!("{} exited ({status})", svc.name));
            }
            std::thread::sleep(Duration::from_millis(
                policy.backoff_ms << svc.restarts.min(10),
            ));
            match Services::start(&self.bin_dir, svc.name, &svc.args, &self.prefix) {
                Ok(child) => {
                    svc.child = child;
                    svc.restarts += 1;
                    let _ = events.send(event(
                        tick,
                        event_kind::SERVICE_RESTARTED,
                        svc.source,
                        i64::from(svc.restarts),
                        &format!("{} restarted", svc.name),
                    ));
                }
                Err(e) => return Err(format!("{} could not be restarted: {e}", svc.name)),
            }
        }
        Ok(())
    }

    fn exited(&mut self) -> Option<String> {
        for svc in &mut self.list {
            if let Ok(Some(status)) = svc.child.try_wait() {
                return Some(format!("{} exited ({status})", svc.name));
            }
        }
        None
    }

    /// Stops the services in reverse start order, each before the next: the link is gone
    /// before the simulator closes the far end of its line.
    fn stop(&mut self) {
        for svc in self.list.iter_mut().rev() {
            let c = &mut svc.child;
            if c.try_wait().ok().flatten().is_some() {
                continue;
            }
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(c.id() as i32),
                nix::sys::signal::Signal::SIGTERM,
            );
            let deadline = Instant::now() + Duration::from_secs(2);
            while c.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(2));
            }
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

/// An Event sample from the launcher.
fn event(tick: u64, kind: u32, service: Source, value: i64, text: &str) -> Event {
    let mut t = [0u8; 64];
    let n = text.len().min(64);
    t[..n].copy_from_slice(&text.as_bytes()[..n]);
    Event {
        stamp: hexapod_ipc_types::Stamp {
            tick,
            seq: 0,
            t_pub_ns: monotonic_ns(),
            source: Source::Launcher as u32,
            flags: 0,
        },
        kind,
        service: service as u32,
        value,
        text: t,
    }
}

impl Drop for Services {
    fn drop(&mut self) {
        self.stop();
    }
}

struct Topics {
    command: Sub<Command>,
    feedback: Sub<Feedback>,
    plan: Sub<Plan>,
    joints: Sub<Joints>,
    key: Sub<Key>,
    event: Sub<Event>,
    status: Sub<Status>,
    truth: Sub<Truth>,
}

/// Runs the graph on a scenario until its end.
pub fn run(opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let started = Instant::now();
    let text = std::fs::read_to_string(&opts.scenario)
        .with_context(|| format!("reading {}", opts.scenario.display()))?;
    let scenario = hexapod_sim::Scenario::load(&opts.scenario)?;
    let timeline = Timeline::parse(&text, opts.dt_s)?;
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
    let work = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&work)?;
    let pty_file = work.join("pty");
    let start_file = work.join("start");
    let dt = opts.dt_s.to_string();
    let scenario_arg = opts.scenario.display().to_string();
    let vehicle_arg = vehicle_path.display().to_string();

    // The recorder's node and subscriptions exist before any publisher, so nothing is missed.
    let graph = Graph::join_with_prefix("recorder", Some(&prefix))?;
    let topics = Topics {
        command: graph.subscriber("command")?,
        feedback: graph.subscriber("feedback")?,
        plan: graph.subscriber("plan")?,
        joints: graph.subscriber("joints")?,
        key: graph.subscriber("key")?,
        event: graph.subscriber("event")?,
        status: graph.subscriber("status")?,
        truth: graph.subscriber("truth")?,
    };
    if let Some(dir) = opts.record.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut rec = Recorder::create(&opts.record)?;
    rec.add_topic::<Command>("command")?;
    rec.add_topic::<Feedback>("feedback")?;
    rec.add_topic::<Plan>("plan")?;
    rec.add_topic::<Joints>("joints")?;
    rec.add_topic::<Key>("key")?;
    rec.add_topic::<Event>("event")?;
    rec.add_topic::<Status>("status")?;
    rec.add_topic::<Truth>("truth")?;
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

    let mut services = Services {
        list: Vec::new(),
        bin_dir: opts.bin_dir.clone(),
        prefix: prefix.clone(),
    };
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
        vec!["--vehicle".into(), vehicle_arg],
        true,
    )?;
    services.spawn(
        "hexapod-input",
        Source::Input,
        vec!["--scenario".into(), scenario_arg, "--dt".into(), dt],
        true,
    )?;
    let events = graph.publisher::<Event>("event")?;

    // Start barrier: every sample of a lockstep run is published once, so the vehicle's first
    // feedback waits until every service is subscribed (recorder included).
    let wait_until = Instant::now() + Duration::from_secs(20);
    loop {
        let ready = graph.subscriber_count::<Feedback>("feedback")? >= 4
            && graph.subscriber_count::<Command>("command")? >= 2
            && graph.subscriber_count::<Plan>("plan")? >= 2
            && graph.subscriber_count::<Joints>("joints")? >= 2;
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
        event_kind::STARTED,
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
    let mut feedback_t: BTreeMap<u64, u64> = BTreeMap::new();
    let mut latencies = Vec::new();
    let mut start_xy: Option<(f64, f64)> = None;
    let mut last_progress = Instant::now();
    // The run is complete when the last tick's Joints and the vehicle's truth for it are in:
    // they come from different processes, so either may be recorded last.
    let last_tick = timeline.end_tick.saturating_sub(1);
    let (mut joints_done, mut truth_done) = (false, !simulated);
    let mut tick_now = 0;
    while !(joints_done && truth_done) {
        let mut any = false;
        macro_rules! drain {
            ($sub:expr, $topic:literal, |$m:ident| $body:block) => {
                while let Some($m) = $sub.try_recv()? {
                    any = true;
                    rec.write($topic, &$m, monotonic_ns())?;
                    $body
                }
            };
        }
        drain!(topics.command, "command", |_m| {});
        drain!(topics.feedback, "feedback", |m| {
            feedback_t.insert(m.stamp.tick, m.stamp.t_pub_ns);
        });
        drain!(topics.plan, "plan", |m| {
            if m.has_stability == 1 {
                s.min_static_margin_m = s.min_static_margin_m.min(m.static_margin_m);
                s.min_esm_m = s.min_esm_m.min(m.esm_m);
            }
            s.warnings |= m.warnings;
            s.special_sections = s.special_sections.max(m.special_count);
        });
        drain!(topics.joints, "joints", |m| {
            if let Some(t) = feedback_t.remove(&m.stamp.tick) {
                latencies.push(m.stamp.t_pub_ns.saturating_sub(t) as f64 / 1000.0);
            }
            s.ticks = s.ticks.max(m.stamp.tick + 1);
            joints_done |= m.stamp.tick >= last_tick;
            tick_now = m.stamp.tick;
        });
        drain!(topics.key, "key", |_m| {});
        drain!(topics.event, "event", |_m| {});
        drain!(topics.status, "status", |_m| {});
        drain!(topics.truth, "truth", |m| {
            let p = (m.position_world_m.x, m.position_world_m.y);
            let start = *start_xy.get_or_insert(p);
            s.distance_m = s
                .distance_m
                .max(((p.0 - start.0).powi(2) + (p.1 - start.1).powi(2)).sqrt());
            s.tipped_over |= m.tipped_over != 0;
            truth_done |= m.stamp.tick >= last_tick;
        });
        if any {
            last_progress = Instant::now();
        } else {
            if let Err(f) = services.supervise(&opts.supervision, &events, tick_now) {
                s.faults.push(f);
                break;
            }
            if graph.node().wait(Duration::ZERO).is_err() {
                s.interrupted = true;
                break;
            }
            if last_progress.elapsed() > Duration::from_secs(5) {
                s.faults.push("the graph stalled for 5 s".into());
                break;
            }
            std::thread::sleep(Duration::from_micros(100));
        }
    }
    let outcome = if s.interrupted {
        2
    } else {
        i64::from(!s.faults.is_empty())
    };
    let _ = events.send(event(
        tick_now,
        event_kind::STOPPED,
        Source::Launcher,
        outcome,
        "graph stopped",
    ));
    // The stop event is recorded before the recording closes.
    std::thread::sleep(Duration::from_millis(5));
    while let Some(m) = topics.event.try_recv()? {
        rec.write("event", &m, monotonic_ns())?;
    }
    services.stop();
    s.restarts = services
        .list
        .iter()
        .filter(|v| v.restarts > 0)
        .map(|v| (v.name.to_owned(), v.restarts))
        .collect();
    s.messages = rec.message_count();
    rec.finish()?;
    drop(topics);
    drop(graph);
    let _ = remove_prefix_leftovers(&prefix);
    let _ = std::fs::remove_dir_all(&work);
    latencies.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        latencies
            .get(((latencies.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    s.latency_us = (pct(0.5), pct(0.99));
    s.wall_s = started.elapsed().as_secs_f64();
    Ok(s)
}
