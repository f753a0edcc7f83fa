//! `hexapod run`: the graph file read into its typed configuration, the flags applied over it
//! ([`RunArgs::apply`]), the run, its summary.

use hexapod_clock::Pace;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

use clap::Args;
use hexapod_launcher::graph_config::{
    FoxgloveConfig, GraphConfig, RecordConfig, RecordMode, bounds, check_dt,
};
use hexapod_launcher::recording_file::default_path;
use hexapod_launcher::run::{RunOptions, run};
use hexapod_runtime::graph::Wakeup;

use super::{Format, bin_dir, emit, stem};

/// The scenario a run without one drives: the repository's demo, from the current directory.
const DEFAULT_SCENARIO: &str = "configs/scenarios/demo.toml";

#[derive(Args)]
pub struct RunArgs {
    /// The graph file (tick rate, link device, supervision; see configs/graph.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The run's iceoryx2 prefix (default: unique per run).
    #[arg(long)]
    prefix: Option<String>,
    /// The scenario (default: configs/scenarios/demo.toml, from the current directory).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Lockstep: as fast as the machine allows, exactly deterministic.
    #[arg(long)]
    lockstep: bool,
    /// The recording (default: recordings/runs/<scenario>-<mode>-<UTC time>-<pid>.mcap;
    /// recordings/runs/latest.mcap links to the newest).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Replace an existing recording at --record (without it such a path is refused).
    #[arg(long, requires = "record")]
    overwrite: bool,
    /// Do not record (to measure what recording costs; the summary is still printed).
    #[arg(long, conflicts_with = "record")]
    no_record: bool,
    /// Run this many ticks instead of the scenario's duration.
    #[arg(long, conflicts_with = "duration")]
    ticks: Option<u64>,
    /// Run this many seconds instead of the scenario's duration (with the console: even after
    /// the operator has taken over).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// The operator file (joystick assignment, deadzone, gamepad mapping).
    #[arg(long)]
    operator: Option<PathBuf>,
    /// Read a gamepad: hold its deadman to take over from the script.
    #[arg(long)]
    gamepad: bool,
    /// Open the operator console in this terminal (needs one); closing it (q) ends the run.
    #[arg(long, conflicts_with_all = ["headless", "json"])]
    console: bool,
    /// No console, even when the graph file asks for one.
    #[arg(long)]
    headless: bool,
    /// Serve the live view to Foxglove (a WebSocket server; default 127.0.0.1:8765, localhost
    /// only unless an address is given).
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = hexapod_foxglove::config::DEFAULT_BIND)]
    foxglove: Option<String>,
    /// Let the Foxglove view take teleop (`/cmd_vel`) even when it serves off this machine
    /// (`[foxglove] network_teleop`): anyone who reaches the port may drive the robot.
    #[arg(long)]
    foxglove_network_teleop: bool,
    /// Listen for an operator station on another computer (`hexapod station --connect`), at
    /// tcp/HOST:PORT (also `[bridge] listen`). Off this machine it needs --credentials (or
    /// --insecure).
    #[arg(long, value_name = "tcp/HOST:PORT")]
    listen: Option<String>,
    /// The credentials file for --listen: `user:password` lines, the stations it accepts.
    #[arg(long, value_name = "FILE")]
    credentials: Option<PathBuf>,
    /// Listen off this machine without credentials: anyone who reaches the port may drive the
    /// robot (said in the recording).
    #[arg(long)]
    insecure: bool,
    /// The robot's name, which a station picks it by (`hexapod station --robot`; default
    /// hexapod).
    #[arg(long, value_name = "NAME")]
    robot_name: Option<String>,
    /// The services' log filter (`info`, `warn`, `hexapod_planner=debug,info`, ...; default:
    /// `RUST_LOG`, else info).
    #[arg(long, value_name = "FILTER")]
    log_level: Option<String>,
    /// Record only the graph's topics, without the 3D view (/scene, /tf, /joint_states).
    #[arg(long)]
    no_3d: bool,
    /// Tick period, s (default: from the graph file, else 0.01).
    #[arg(long)]
    dt: Option<f64>,
    /// How subscribers are woken: socket, futex or semaphore (default: the graph file's
    /// `[ipc] wakeup`, else socket, iceoryx2's own).
    #[arg(long)]
    wakeup: Option<Wakeup>,
    /// With the futex wake-up: how long a waiting service yields its core before it
    /// sleeps, us (default: the graph file's `[ipc] spin_us`, else 0).
    #[arg(long)]
    spin_us: Option<u64>,
    /// Keep the control CPUs awake while the services sleep: a thread per CPU polling at
    /// SCHED_IDLE, so no wake-up pays for a halted CPU (also `[ipc] idle_poll = true`; not with
    /// a spin).
    #[arg(long)]
    idle_poll: bool,
    /// Real-time mode: the control services on SCHED_FIFO with their memory locked (also
    /// `[scheduling] realtime = true`); without the permission the run stops and says which.
    #[arg(long)]
    rt: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Split the recording into files of about this many MB (default: the graph file's
    /// `[recording] split_mb`, else one file).
    #[arg(long, value_name = "MB")]
    split_mb: Option<u64>,
    /// Start a new file of the recording every this many seconds of the run (default: the
    /// graph file's `[recording] split_s`).
    #[arg(long, value_name = "S")]
    split_s: Option<f64>,
    /// Keep the recording's series under this many MB, deleting its oldest parts as the run
    /// goes (default: the graph file's `[recording] max_total_mb`; needs a split).
    #[arg(long, value_name = "MB")]
    max_total_mb: Option<u64>,
    /// Record as a flight recorder: keep the last seconds in memory, and write them when a
    /// fault, a tip, the console's R key or `hexapod snapshot` asks (default: the graph
    /// file's `[recording] mode`).
    #[arg(long)]
    snapshot: bool,
    /// The seconds a snapshot keeps (implies --snapshot; default: the graph file's
    /// `[recording] snapshot_s`, else 30).
    #[arg(long, value_name = "S")]
    snapshot_s: Option<f64>,
    /// Test aid: line noise on the serial wire before every Nth feedback frame (on a
    /// simulated servo bus: every Nth servo answer corrupted).
    #[arg(long, value_name = "N")]
    inject_line_noise: Option<u64>,
    /// Test aid, on a simulated servo bus: this servo is on the map but not on the line
    /// (repeatable).
    #[arg(long, value_name = "ID")]
    inject_missing_servo: Vec<u8>,
}

impl RunArgs {
    /// The run's options: the graph file's typed configuration with each flag applied over it
    /// ([`RunArgs::apply`], the one place a flag meets the file), and this invocation's own.
    fn options(self) -> anyhow::Result<RunOptions> {
        let mut graph = match &self.config {
            Some(path) => GraphConfig::load(path)?,
            None => GraphConfig::default(),
        };
        self.apply(&mut graph)?;
        let services = graph.graph_spec()?;
        let ipc = graph.ipc.ipc()?;
        let log_level = self.log_level()?;
        let pace = graph.pace();
        let record = self
            .record
            .clone()
            .or(graph.record.clone())
            .unwrap_or_else(|| {
                default_path(
                    &stem(graph.scenario.as_deref().unwrap_or(Path::new("run")), "run"),
                    match pace {
                        Pace::Lockstep => "lockstep",
                        Pace::RealTime => "realtime",
                    },
                    std::time::SystemTime::now(),
                )
            });
        let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
        if self.console && !terminal {
            anyhow::bail!("--console needs a terminal: stdin and stdout are not one");
        }
        // The graph file's `console = true` opens it when there is a terminal to open it in.
        let console = self.console
            || (!self.headless && !self.json && terminal && graph.console.unwrap_or(false));
        let dt_s = graph.dt_s();
        Ok(RunOptions {
            record: (!self.no_record).then_some(record),
            overwrite: self.overwrite,
            config: self.config.clone(),
            ticks: match self.duration {
                Some(d) if d.is_finite() && d > 0.0 => Some(((d / dt_s).round() as u64).max(1)),
                Some(d) => {
                    anyhow::bail!("--duration {d}: a run lasts a positive number of seconds")
                }
                None => self.ticks,
            },
            // The console's run waits for its driver: taken over, it goes on past the script's
            // end until q. A length the user gave, and every run without a console, end there.
            open_end: console
                && pace == Pace::RealTime
                && self.ticks.is_none()
                && self.duration.is_none(),
            bin_dir: bin_dir()?,
            line_noise_every: self.inject_line_noise,
            missing_servos: self.inject_missing_servo.clone(),
            prefix: self.prefix.clone(),
            ipc,
            console,
            log_level,
            view3d: !self.no_3d,
            services,
            graph,
        })
    }

    /// The flags over the graph file's settings: a flag given wins, each within its bounds.
    fn apply(&self, graph: &mut GraphConfig) -> anyhow::Result<()> {
        graph.scenario = Some(scenario_or_demo(
            self.scenario.clone().or(graph.scenario.clone()),
        )?);
        if self.lockstep {
            graph.lockstep = Some(true);
        }
        if let Some(dt) = self.dt {
            graph.dt_s = Some(dt);
            graph.tick_hz = None;
        }
        check_dt(graph.dt_s()).map_err(anyhow::Error::msg)?;
        self.apply_recording(&mut graph.recording)?;
        if let Some(w) = self.wakeup {
            graph.ipc.wakeup = Some(w.name().to_owned());
        }
        if let Some(us) = self.spin_us {
            graph.ipc.spin_us = bounds::check("--spin-us", us, bounds::SPIN_US)?;
        }
        graph.ipc.idle_poll |= self.idle_poll;
        graph.scheduling.realtime |= self.rt;
        if self.operator.is_some() {
            graph.operator.clone_from(&self.operator);
        }
        if self.gamepad {
            graph.gamepad = Some(true);
        }
        if let Some(bind) = &self.foxglove {
            let network_teleop = graph.foxglove.as_ref().is_some_and(|f| f.network_teleop);
            graph.foxglove = Some(FoxgloveConfig {
                bind: bind.clone(),
                network_teleop,
            });
        }
        if self.foxglove_network_teleop
            && let Some(f) = graph.foxglove.as_mut()
        {
            f.network_teleop = true;
        }
        if self.listen.is_some()
            || self.credentials.is_some()
            || self.insecure
            || self.robot_name.is_some()
        {
            let b = graph.bridge.get_or_insert_with(Default::default);
            if self.listen.is_some() {
                b.listen.clone_from(&self.listen);
            }
            if self.credentials.is_some() {
                b.credentials.clone_from(&self.credentials);
            }
            if self.robot_name.is_some() {
                b.name.clone_from(&self.robot_name);
            }
            b.insecure |= self.insecure;
        }
        graph.bridge_config()?;
        if graph.link.protocol.bus().is_some() && graph.link.robot.is_none() {
            anyhow::bail!(
                "[link] protocol = {:?} needs [link] robot, the robot's servo map",
                graph.link.protocol.name()
            );
        }
        Ok(())
    }

    /// The recording's split, budget and flight recorder: a flag overrides the graph file's
    /// `[recording]`, each within its bounds; `--snapshot-s` implies `--snapshot`.
    fn apply_recording(&self, r: &mut RecordConfig) -> anyhow::Result<()> {
        if let Some(mb) = self.split_mb {
            r.split_mb = Some(bounds::check("--split-mb", mb, bounds::SPLIT_MB)?);
        }
        if let Some(s) = self.split_s {
            r.split_s = Some(bounds::check("--split-s", s, bounds::SPLIT_S)?);
        }
        if let Some(mb) = self.max_total_mb {
            r.max_total_mb = Some(bounds::check("--max-total-mb", mb, bounds::MAX_TOTAL_MB)?);
        }
        if let Some(s) = self.snapshot_s {
            r.snapshot_s = Some(bounds::check("--snapshot-s", s, bounds::SNAPSHOT_S)?);
        }
        if self.snapshot || self.snapshot_s.is_some() {
            r.mode = RecordMode::Snapshot;
        }
        Ok(())
    }

    fn log_level(&self) -> anyhow::Result<String> {
        let level = self
            .log_level
            .clone()
            .or_else(|| std::env::var("RUST_LOG").ok())
            .unwrap_or_else(|| "info".to_owned());
        hexapod_runtime::log::check_filter(&level)?;
        Ok(level)
    }
}

/// The scenario given, or the repository's demo, found from the current directory.
fn scenario_or_demo(given: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    if let Some(path) = given {
        return Ok(path);
    }
    let demo = PathBuf::from(DEFAULT_SCENARIO);
    if !demo.is_file() {
        let here =
            std::env::current_dir().map_or_else(|_| "?".to_owned(), |d| d.display().to_string());
        anyhow::bail!(
            "no scenario given, and the default {DEFAULT_SCENARIO} is not under the \
             current directory ({here}): run from the repository, or give \
             --scenario FILE or --config FILE"
        );
    }
    Ok(demo)
}

pub fn execute(a: RunArgs) -> anyhow::Result<()> {
    let format = Format::json(a.json, false);
    let s = run(&a.options()?)?;
    emit(&s, format)?;
    match s.failure() {
        None => Ok(()),
        Some(why) => anyhow::bail!(why),
    }
}
