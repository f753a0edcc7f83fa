//! `hexapod run`: the process graph (docs/architecture.md). The launcher spawns the services of
//! the graph spec ([`crate::graph_spec`]): the simulated vehicle (which opens the pseudo-terminal), the link driver on it, the planner, the servo and
//! the input service, each a separate process in this run's own iceoryx2 prefix; records every
//! topic to MCAP; stops the graph at the end of the scenario; and summarizes the run.
//!
//! Supervision: a control service that exits before the end is restarted with a doubling
//! backoff (`[supervision] policy = "restart"`, up to `max_restarts`), or stops the graph
//! (`"stop"`); the simulated vehicle is never restarted. Lockstep runs are exactly
//! deterministic: the simulator answers each drive frame at once, and stops integrating at the
//! scenario's end tick.

mod late_watch;
mod setup;
mod sink;
mod spawning;
mod summary;

pub(crate) use late_watch::LateWatch;
use setup::Setup;
pub(crate) use sink::Sink;
use spawning::spawn;
pub use summary::RunSummary;
use summary::summarise;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::bail;
use hexapod_clock::{Clock, Pace};

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{EventKind, Source};
use hexapod_runtime::graph::{Graph, clean_stale_prefix, pin_thread};
use hexapod_runtime::idle_poll::IdlePoller;
use hexapod_runtime::stall_probe::{ProbeOptions, Stall, StallProbe};

use crate::drain::{Drain, DrainOptions};
use crate::events::Events;
use crate::graph_config::{GraphConfig, Ipc, Scheduling};
use crate::graph_spec::{self};
use crate::record::Loop;
use crate::supervisor::event;

/// How to run: the typed graph configuration (the graph file, the command line's flags applied
/// over it in one place, `hexapod run`'s `RunArgs::options`), and what belongs to this
/// invocation alone.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The graph configuration: the tick, the scenario, the recording, the link, supervision,
    /// scheduling, the operator's inputs, the Foxglove view and the services.
    pub graph: GraphConfig,
    /// The graph's services, checked (`graph`'s `[[service]]`, else the built-in graph's).
    pub services: crate::graph_spec::GraphSpec,
    /// The recording to write; `None` runs unrecorded (to measure what recording costs).
    pub record: Option<PathBuf>,
    /// An existing recording at `record` may be replaced.
    pub overwrite: bool,
    /// The graph file the run was configured from (never recorded over).
    pub config: Option<PathBuf>,
    /// Run this many ticks instead of the scenario's duration.
    pub ticks: Option<u64>,
    /// The console's run: once the operator has taken over from the script (a Command of
    /// another driver), it goes on past the script's end until the console closes; untaken, it
    /// ends with the script. The simulator and the input then run without an end of their own.
    pub open_end: bool,
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// Test aid: the simulator puts line noise on the wire before every Nth feedback frame.
    pub line_noise_every: Option<u64>,
    /// Test aid, on a simulated servo bus: servos on the map but not on the line.
    pub missing_servos: Vec<u8>,
    /// The run's iceoryx2 prefix (default: unique per run).
    pub prefix: Option<String>,
    /// How subscribers are woken (every process of the run uses the same): `graph`'s `[ipc]`
    /// resolved (and, in the bench, its variants).
    pub ipc: Ipc,
    /// Open the operator console in this terminal (`hexapod-display`), as `graph`'s `console`
    /// asks when there is a terminal; closing it ends the run.
    pub console: bool,
    /// The services' log filter (`--log-level`, else `RUST_LOG`, else `info`).
    pub log_level: String,
    /// Record the 3D view (`/scene`, `/tf`, `/joint_states`) beside the graph's topics.
    pub view3d: bool,
}

impl RunOptions {
    /// The run's clock: its period and pace.
    pub fn clock(&self) -> Clock {
        self.graph.clock()
    }

    /// The tick period, s.
    pub fn dt_s(&self) -> f64 {
        self.graph.dt_s()
    }

    /// How the ticks are paced.
    pub fn pace(&self) -> Pace {
        self.graph.pace()
    }

    /// The scenario file.
    pub fn scenario(&self) -> &std::path::Path {
        self.graph
            .scenario
            .as_deref()
            .unwrap_or(std::path::Path::new(""))
    }

    /// The options are a run this launcher can make: the recording's mode and its limits go
    /// together, the idle poller has CPUs to keep awake, and real-time mode has its
    /// permissions, checked before anything starts.
    pub fn check(&self) -> anyhow::Result<()> {
        let r = &self.graph.recording;
        if r.snapshot_s().is_some()
            && (r.split_mb.is_some() || r.split_s.is_some() || r.max_total_mb.is_some())
        {
            bail!(
                "[recording] mode = \"snapshot\" writes snapshots of its last seconds, not a series: split_mb, split_s and max_total_mb are for mode = \"continuous\""
            );
        }
        if r.max_total_mb.is_some() && r.split_mb.is_none() && r.split_s.is_none() {
            bail!("[recording] max_total_mb needs a series to rotate: set split_s or split_mb too");
        }
        if self.ipc.idle_poll() && self.graph.scheduling.control_cpus.is_empty() {
            // Polling every CPU with the services free to move stalled the graph here for seconds
            // (the simulator waited in the kernel on a pseudo-terminal's work item).
            bail!(
                "the idle poller keeps the control path's CPUs awake, and this graph has none: place it ([scheduling] split = true, or control_cpus)"
            );
        }
        if self.graph.scheduling.realtime {
            if self.ipc.spin_us() > 0 {
                bail!(
                    "real-time mode with a spinning wake-up ([ipc] spin_us = {}, --spin-us) would starve the lower-priority services on the control CPU (SCHED_FIFO yields only to its own priority): set spin_us = 0 (idle_poll = true keeps the CPU awake without that)",
                    self.ipc.spin_us()
                );
            }
            // Before anything starts: the permission for the highest priority, and the memlock limit.
            let top = self
                .services
                .all()
                .iter()
                .filter_map(|s| s.rt_priority)
                .chain([graph_spec::STALL_PROBE_RT_PRIORITY])
                .max()
                .unwrap_or(1);
            hexapod_runtime::realtime::preflight(top, crate::doctor::MEMLOCK_NEEDED_BYTES)?;
        }
        Ok(())
    }
}

/// Runs the graph on a scenario until its end: prepare, spawn (up to the start barrier),
/// record (with the lateness watch and supervision), summarise.
pub fn run(opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let started = Instant::now();
    // A closed terminal (SIGHUP) stops the graph in order and finishes the recording, like
    // Ctrl-C, instead of killing the launcher mid-record: SIGHUP is blocked (first, before any
    // thread exists, so no thread takes it) and read from a signal file descriptor each pass.
    // The services inherit the block; they are in process groups of their own and are never
    // sent one, except the console, which unblocks it.
    let hangup = hangup_signal();
    let snapshot_asked = snapshot_signal();
    opts.check()?;
    let setup = Setup::prepare(opts)?;
    // A run killed with SIGKILL left its work folder and shared memory: those its lock
    // proves dead are cleaned first (crate::work_dir), nothing else.
    crate::work_dir::sweep_dead_runs();
    // The run's own folder, locked for its life; a live run's prefix is refused.
    // Whatever happens below, the work folder and the prefix's shared memory go at the end
    // (declared before the services, so dropped after they are stopped).
    let _work = crate::work_dir::WorkDir::create(&setup.prefix)?;
    if opts.prefix.is_some() {
        // A prefix given by name may have an earlier run's dead nodes (iceoryx2 proves them
        // dead); one with live nodes is another application's, and refused.
        clean_stale_prefix(&setup.prefix, opts.ipc.wakeup())?;
    }
    if setup.vehicle_override {
        std::fs::write(&setup.vehicle_path, &setup.vehicle_text)?;
    }

    // The recorder (this thread) stays off the control path's CPUs.
    let _pinned = Scheduling::env(&opts.graph.scheduling.other_cpus)
        .map(|cpus| pin_thread(&cpus))
        .transpose()?;
    // The recorder's node, and its drain's subscriptions, exist before any publisher, so
    // nothing is missed.
    let graph = Graph::join_with("recorder", Some(&setup.prefix), opts.ipc.wakeup())?;
    let mut drain = Drain::start(DrainOptions {
        prefix: setup.prefix.clone(),
        wakeup: opts.ipc.wakeup(),
        reads: graph_spec::launcher_reads(opts.record.is_some()),
        clock: opts.clock(),
        cpus: Scheduling::env(&opts.graph.scheduling.other_cpus),
    })?;
    let mut sink = Sink::open(opts, &setup, &graph)?;
    // Declared before the services, so it stops after them.
    let _idle_poll = start_idle_poll(opts)?;
    let service_log = setup.work.join("services.log");
    let mut services = spawn(opts, &setup, &graph, &service_log)?;
    let events = crate::events::Events::new(graph.publisher(topics::EVENT)?);
    if let Some(c) = sink.file.as_mut() {
        c.started();
    }
    events.send(event(
        0,
        EventKind::Started,
        Source::Launcher,
        0,
        "graph started",
    ));

    let mut s = RunSummary::of(opts);
    let mut timing = hexapod_analysis::profile::Timing::new(opts.dt_s());
    let probe = start_stall_probe(opts, &events, &mut timing)?;
    let mut recorder = Loop {
        opts,
        end_tick: setup.timeline.end_tick,
        graph: &graph,
        drain: &mut drain,
        sink: &mut sink,
        services: &mut services,
        events: &events,
        hangup: hangup.as_ref(),
        snapshot_asked: snapshot_asked.as_ref(),
        summary: &mut s,
        timing: &mut timing,
        probe,
    };
    recorder.record()?;
    drop(recorder);
    services.stop();
    s.restarts = services.restarted();
    s.unsent_events = events.unsent();
    sink.close_into(&mut s, opts)?;
    if opts.console {
        print_service_log(&service_log);
    }
    drop(drain);
    drop(graph);
    summarise(&mut s, &timing, opts);
    s.wall_s = started.elapsed().as_secs_f64();
    Ok(s)
}

/// What the services printed while the console owned the terminal, now that the recording is
/// safe: the terminal may be gone (the window closed), and a failed print loses nothing.
fn print_service_log(service_log: &std::path::Path) {
    if let Ok(text) = std::fs::read_to_string(service_log)
        && !text.is_empty()
    {
        use std::io::Write as _;
        let _ = std::io::stderr().write_all(text.as_bytes());
    }
}

/// SIGHUP, blocked and readable without waiting; `None` if the system refuses (then a hang-up
/// ends the launcher as before, and the next run cleans up after it).
fn hangup_signal() -> Option<nix::sys::signalfd::SignalFd> {
    signal_file(nix::sys::signal::Signal::SIGHUP)
}

/// SIGUSR1, `hexapod snapshot`'s request to a flight recorder, read from a file descriptor
/// like SIGHUP (blocked first, so that it never kills the launcher, and inherited blocked by
/// the services, none of which uses it).
fn snapshot_signal() -> Option<nix::sys::signalfd::SignalFd> {
    signal_file(nix::sys::signal::Signal::SIGUSR1)
}

fn signal_file(signal: nix::sys::signal::Signal) -> Option<nix::sys::signalfd::SignalFd> {
    use nix::sys::signal::SigSet;
    use nix::sys::signalfd::{SfdFlags, SignalFd};
    let mut set = SigSet::empty();
    set.add(signal);
    set.thread_block().ok()?;
    SignalFd::with_flags(&set, SfdFlags::SFD_NONBLOCK | SfdFlags::SFD_CLOEXEC).ok()
}

/// In real time, the machine-stall probe on the control CPU (its SCHED_FIFO priority above the
/// services' in real-time mode), announced in the recording; none in lockstep, which has no
/// deadlines.
pub(crate) fn start_stall_probe(
    opts: &RunOptions,
    events: &Events,
    timing: &mut hexapod_analysis::profile::Timing,
) -> anyhow::Result<Option<StallProbe>> {
    if !opts.clock().ticks_by_time() || !opts.graph.scheduling.stall_probe {
        return Ok(None);
    }
    let probe = ProbeOptions::for_period(
        Duration::from_secs_f64(opts.dt_s()),
        Scheduling::env(&opts.graph.scheduling.control_cpus),
        opts.graph
            .scheduling
            .realtime
            .then_some(graph_spec::STALL_PROBE_RT_PRIORITY),
    );
    let started = StallProbe::start(&probe)?;
    timing.probe_started();
    events.send(event(
        0,
        EventKind::StallProbe,
        Source::Launcher,
        probe.interval.as_micros() as i64,
        "stall probe started",
    ));
    Ok(Some(started))
}

/// In real time with `[ipc] idle_poll`, the control CPUs kept awake while the services sleep;
/// none in lockstep, which never waits for time.
pub(crate) fn start_idle_poll(opts: &RunOptions) -> anyhow::Result<Option<IdlePoller>> {
    if !opts.clock().ticks_by_time() || !opts.ipc.idle_poll() {
        return Ok(None);
    }
    Ok(Some(IdlePoller::start(
        &opts.graph.scheduling.control_cpus,
    )?))
}

/// A stall the probe saw: into the live profile, and recorded as an Event stamped with the time
/// the probe woke.
pub(crate) fn send_stall(
    events: &Events,
    timing: &mut hexapod_analysis::profile::Timing,
    tick: u64,
    stall: Stall,
) {
    timing.stall(stall.woke_ns, stall.late_ns);
    let mut e = event(
        tick,
        EventKind::MachineStall,
        Source::Launcher,
        stall.late_ns as i64,
        &format!("machine stall {} us", stall.late_ns / 1000),
    );
    e.stamp.t_pub_ns = stall.woke_ns;
    events.send(e);
}
