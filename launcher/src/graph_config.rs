//! The graph file (`configs/graph.toml`): tick rate, mode, scenario, recording, link device and
//! the supervision policy of `hexapod run`. Relative paths resolve against the file.

use std::path::{Path, PathBuf};

use hexapod_runtime::graph::Wakeup;
use serde::Deserialize;

/// What a write error of the recorder (a full disk, a device gone) does.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum OnRecordError {
    /// The recorder stops, keeping what it wrote; the vehicle's control goes on, and the
    /// summary says from which tick the recording is lost.
    #[default]
    Continue,
    /// The run stops, with a fault.
    Stop,
}

/// `[recording]` in the graph file (beside the `record` path).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    /// `on_error = "continue" | "stop"`.
    #[serde(default)]
    pub on_error: OnRecordError,
    /// `split_mb = N`: a long run records a series of files of about N MB each (`run.mcap`,
    /// `run.part001.mcap`, ...), read by every tool as one recording. Absent: one file.
    #[serde(default)]
    pub split_mb: Option<u64>,
    /// `split_s = S`: a new part every S seconds of the run (its ticks, so a lockstep run's
    /// parts hold as much driving as a real-time one's), beside or instead of `split_mb`.
    #[serde(default)]
    pub split_s: Option<f64>,
    /// `max_total_mb = N`: the series keeps under N MB: once a part is finished, the oldest
    /// parts this run wrote are deleted until the rest fit, each deletion an Event in the
    /// newest part. Needs `split_mb` or `split_s`.
    #[serde(default)]
    pub max_total_mb: Option<u64>,
    /// `mode = "continuous"` (the default: everything, to a file or a series) or `"snapshot"`:
    /// the flight recorder keeps the last `snapshot_s` in memory and writes them when a fault,
    /// a tip, the operator's `R` key or `hexapod snapshot` asks.
    #[serde(default)]
    pub mode: RecordMode,
    /// `snapshot_s = S`: the seconds a snapshot keeps (default 30).
    #[serde(default)]
    pub snapshot_s: Option<f64>,
}

impl RecordConfig {
    /// The size a part of a series is started at, bytes.
    pub fn split_bytes(&self) -> Option<u64> {
        self.split_mb.map(|mb| mb << 20)
    }

    /// The budget of a series, bytes.
    pub fn max_total_bytes(&self) -> Option<u64> {
        self.max_total_mb.map(|mb| mb << 20)
    }

    /// The seconds a flight recorder keeps, when the recording is one.
    pub fn snapshot_s(&self) -> Option<f64> {
        (self.mode == RecordMode::Snapshot).then(|| {
            self.snapshot_s
                .unwrap_or(crate::snapshot::DEFAULT_SNAPSHOT_S)
        })
    }
}

/// `[recording] mode`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum RecordMode {
    /// Everything, as it comes.
    #[default]
    Continuous,
    /// The last seconds in memory, written when asked.
    Snapshot,
}

/// The fastest tick a run may have, Hz (`tick_hz`, `--dt`, `bench --rate`).
pub const MAX_TICK_HZ: f64 = 10_000.0;

/// The slowest tick a run may have, Hz: a control loop slower than this is not one.
pub const MIN_TICK_HZ: f64 = 1.0;

/// A tick period from the command line: finite, and between the fastest and the slowest tick.
pub fn check_dt(dt_s: f64) -> Result<f64, ValueError> {
    if dt_s.is_finite() && (1.0 / MAX_TICK_HZ..=1.0 / MIN_TICK_HZ).contains(&dt_s) {
        Ok(dt_s)
    } else {
        Err(ValueError::Dt(dt_s))
    }
}

/// A value of the graph file or of a flag that the run does not take.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValueError {
    /// `--dt` outside the tick rates a run may have.
    #[error(
        "--dt {0:?} must be a period in [{min}, {max}] s (a tick rate of {MIN_TICK_HZ} to {MAX_TICK_HZ} Hz)",
        min = 1.0 / MAX_TICK_HZ,
        max = 1.0 / MIN_TICK_HZ
    )]
    Dt(f64),
    /// A number outside its [`bounds`] (the values as written, `{:?}`).
    #[error("{key} = {value} is out of range: it must be in [{lo}, {hi}]")]
    OutOfRange {
        /// The key or flag.
        key: String,
        /// The value given.
        value: String,
        /// The least allowed.
        lo: String,
        /// The most allowed.
        hi: String,
    },
    /// `tick_hz` is not a number.
    #[error("tick_hz = {0} must be a number")]
    TickHz(f64),
    /// An unknown wake-up.
    #[error(transparent)]
    Wakeup(#[from] hexapod_runtime::graph::UnknownWakeup),
    /// A spin budget with a wake-up that does not spin.
    #[error("a spin budget is for the futex wake-up, not {0}")]
    SpinWithout(Wakeup),
    /// The idle poller and a spin together.
    #[error(
        "the idle poller keeps a CPU awake while the services sleep; with a spin of {0} us they do not sleep (set one of idle_poll and spin_us)"
    )]
    IdlePollWithSpin(u64),
}

/// The practical bounds of the graph file's numbers (and of the flags that override them):
/// a value outside is refused with its range, never wrapped, saturated or waited out.
pub mod bounds {
    /// `[recording] split_mb` / `--split-mb`: 1 MB to 1 TiB.
    pub const SPLIT_MB: (u64, u64) = (1, 1 << 20);
    /// `[recording] split_s` / `--split-s`: a second to a day.
    pub const SPLIT_S: (f64, f64) = (1.0, 86_400.0);
    /// `[recording] max_total_mb` / `--max-total-mb`: 1 MB to 1 PiB.
    pub const MAX_TOTAL_MB: (u64, u64) = (1, 1 << 30);
    /// `[recording] snapshot_s` / `--snapshot-s`: two seconds to an hour (a checkpoint inside
    /// the window needs a few ticks; memory grows with it).
    pub const SNAPSHOT_S: (f64, f64) = (2.0, 3600.0);
    /// `[ipc] spin_us` / `--spin-us`: up to 10 ms.
    pub const SPIN_US: (u64, u64) = (0, 10_000);
    /// `[supervision] backoff_ms`: up to a minute.
    pub const BACKOFF_MS: (u64, u64) = (0, 60_000);
    /// `[supervision] max_restarts`.
    pub const MAX_RESTARTS: (u32, u32) = (0, 100);
    /// `[link] baud`: 1200 baud to 12 Mbaud (the fastest USB serial adapters).
    pub const BAUD: (u32, u32) = (1200, 12_000_000);
    /// `[link] stale_ticks`.
    pub const STALE_TICKS: (u32, u32) = (1, 1000);
    /// `[link] stale_stop_s`.
    pub const STALE_STOP_S: (f64, f64) = (0.05, 60.0);

    /// `value` of `key` if within `(lo, hi)`, else the error with the range.
    pub fn check<T: PartialOrd + std::fmt::Debug + Copy>(
        key: &str,
        value: T,
        (lo, hi): (T, T),
    ) -> Result<T, super::ValueError> {
        if lo <= value && value <= hi {
            Ok(value)
        } else {
            Err(super::ValueError::OutOfRange {
                key: key.to_owned(),
                value: format!("{value:?}"),
                lo: format!("{lo:?}"),
                hi: format!("{hi:?}"),
            })
        }
    }
}

impl GraphConfig {
    /// Every number of the file within its bounds ([`bounds`]).
    fn check_bounds(&self) -> Result<(), ValueError> {
        use bounds::check;
        if let Some(hz) = self.tick_hz {
            check("tick_hz", hz, (MIN_TICK_HZ, MAX_TICK_HZ))?;
            if !hz.is_finite() {
                return Err(ValueError::TickHz(hz));
            }
        }
        if let Some(dt) = self.dt_s {
            check_dt(dt)?;
        }
        if let Some(mb) = self.recording.split_mb {
            check("[recording] split_mb", mb, bounds::SPLIT_MB)?;
        }
        if let Some(s) = self.recording.split_s {
            check("[recording] split_s", s, bounds::SPLIT_S)?;
        }
        if let Some(mb) = self.recording.max_total_mb {
            check("[recording] max_total_mb", mb, bounds::MAX_TOTAL_MB)?;
        }
        if let Some(s) = self.recording.snapshot_s {
            check("[recording] snapshot_s", s, bounds::SNAPSHOT_S)?;
        }
        check("[ipc] spin_us", self.ipc.spin_us, bounds::SPIN_US)?;
        check(
            "[supervision] backoff_ms",
            self.supervision.backoff_ms,
            bounds::BACKOFF_MS,
        )?;
        check(
            "[supervision] max_restarts",
            self.supervision.max_restarts,
            bounds::MAX_RESTARTS,
        )?;
        check("[link] baud", self.link.baud, bounds::BAUD)?;
        check(
            "[link] stale_ticks",
            self.link.stale_ticks,
            bounds::STALE_TICKS,
        )?;
        check(
            "[link] stale_stop_s",
            self.link.stale_stop_s,
            bounds::STALE_STOP_S,
        )?;
        Ok(())
    }
}

/// `[link]`: the link's own settings type.
pub use hexapod_link::config::{LineSettings, StaleLimits};

/// What to do when a control service exits before the end.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// Restart it with backoff, up to `max_restarts` times.
    #[default]
    Restart,
    /// Stop the whole graph.
    Stop,
}

/// `[supervision]`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Supervision {
    /// The policy.
    #[serde(default)]
    pub policy: Policy,
    /// Restarts allowed per service.
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// First restart delay; doubles each time.
    #[serde(default = "default_backoff_ms")]
    pub backoff_ms: u64,
}

fn default_max_restarts() -> u32 {
    3
}
fn default_backoff_ms() -> u64 {
    100
}

impl Default for Supervision {
    fn default() -> Supervision {
        Supervision {
            policy: Policy::Restart,
            max_restarts: default_max_restarts(),
            backoff_ms: default_backoff_ms(),
        }
    }
}

/// `[ipc]`: how the graph's processes talk.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct IpcConfig {
    /// How a subscriber is woken: `"socket"` (iceoryx2's default, and ours), `"futex"` or
    /// `"semaphore"` (`hexapod bench` measures all three).
    #[serde(default)]
    pub wakeup: Option<String>,
    /// With the futex wake-up: how long a waiting service yields its core in a loop before it
    /// sleeps, us (0, the default: it sleeps at once). Longer than the tick period, the control
    /// path never sleeps and its core is always busy; in exchange no hop pays for a wake-up
    /// (half the p50 here: README).
    #[serde(default)]
    pub spin_us: u64,
    /// Keep the control CPUs awake while the services sleep: a thread per CPU that polls at
    /// `SCHED_IDLE`, so no wake-up pays for a halted CPU and nothing on those CPUs loses time
    /// to it (`hexapod_runtime::idle_poll`; real time only, and only for a placed graph,
    /// `[scheduling]`). Instead of a spin, not with one.
    #[serde(default)]
    pub idle_poll: bool,
}

impl IpcConfig {
    /// The wake-up named, the default if none.
    pub fn wakeup(&self) -> Result<Wakeup, ValueError> {
        Ok(self
            .wakeup
            .as_deref()
            .map_or(Ok(Wakeup::default()), Wakeup::parse)?)
    }

    /// The wake-up, spin budget and idle poller it sets, checked.
    pub fn ipc(&self) -> Result<Ipc, ValueError> {
        Ipc::new(self.wakeup()?, self.spin_us)?.idle_polled(self.idle_poll)
    }
}

/// A wake-up with its spin budget: what `[ipc]` sets, for every process of a run. Only the
/// futex spins, so a spin budget with another wake-up cannot be made; and a service that spins
/// never sleeps, so the idle poller (which keeps a CPU awake while they sleep) goes with none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ipc {
    wakeup: Wakeup,
    spin_us: u64,
    idle_poll: bool,
    copy: bool,
}

impl Ipc {
    /// `wakeup` with `spin_us`; an error for a spin budget with another wake-up than the futex.
    pub fn new(wakeup: Wakeup, spin_us: u64) -> Result<Ipc, ValueError> {
        if spin_us > 0 && wakeup != Wakeup::Futex {
            return Err(ValueError::SpinWithout(wakeup));
        }
        Ok(Ipc {
            wakeup,
            spin_us,
            idle_poll: false,
            copy: false,
        })
    }

    /// `wakeup` without a spin.
    pub fn plain(wakeup: Wakeup) -> Ipc {
        Ipc {
            wakeup,
            spin_us: 0,
            idle_poll: false,
            copy: false,
        }
    }

    /// The futex with a spin budget, us.
    pub fn futex(spin_us: u64) -> Ipc {
        Ipc {
            wakeup: Wakeup::Futex,
            spin_us,
            idle_poll: false,
            copy: false,
        }
    }

    /// The same with (`on`) the control CPUs kept awake by the idle poller while the services
    /// sleep (`hexapod_runtime::idle_poll`), or without; an error with a spin budget (a
    /// spinning service never sleeps).
    pub fn idle_polled(self, on: bool) -> Result<Ipc, ValueError> {
        if !on {
            return Ok(self.not_idle_polling());
        }
        if self.spin_us > 0 {
            return Err(ValueError::IdlePollWithSpin(self.spin_us));
        }
        Ok(Ipc {
            idle_poll: true,
            ..self
        })
    }

    /// The same without the idle poller (a graph that is not placed has no control CPUs).
    pub fn not_idle_polling(self) -> Ipc {
        Ipc {
            idle_poll: false,
            ..self
        }
    }

    /// Whether the control CPUs are kept awake by the idle poller.
    pub fn idle_poll(self) -> bool {
        self.idle_poll
    }

    /// The same, with every sample copied instead of loaned and read in place (the old way,
    /// for `hexapod bench --copy`; `hexapod_runtime::graph::transfer`).
    pub fn copying(self) -> Ipc {
        Ipc { copy: true, ..self }
    }

    /// Whether samples are copied.
    pub fn copy(self) -> bool {
        self.copy
    }

    /// The wake-up.
    pub fn wakeup(self) -> Wakeup {
        self.wakeup
    }

    /// The futex listeners' spin budget, us (0 for the others).
    pub fn spin_us(self) -> u64 {
        self.spin_us
    }

    /// `futex`, `futex+spin 2000 us`, `futex+idle poll`, `socket`; `, copied` when copying.
    pub fn label(self) -> String {
        let wakeup = if self.spin_us > 0 {
            format!("{}+spin {} us", self.wakeup, self.spin_us)
        } else if self.idle_poll {
            format!("{}+idle poll", self.wakeup)
        } else {
            self.wakeup.to_string()
        };
        if self.copy {
            format!("{wakeup}, copied")
        } else {
            wakeup
        }
    }
}

/// `[scheduling]`: which CPUs the processes run on. Empty lists leave it to the kernel.
///
/// Why pin: on a small machine, a wake-up of a process on the other, idle core costs the waker
/// an inter-processor interrupt (tens of us in a VM), and the control path has three of them per
/// tick. With link, planner and servo on one core every hop is a local wake-up, and the sim,
/// the input and the recorder keep the other core (measured by `hexapod bench --pinned`).
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Scheduling {
    /// Split the machine: the control path on the last CPU, the rest on the others (see
    /// [`Scheduling::split`]); explicit lists win. No effect on a one-CPU machine.
    #[serde(default)]
    pub split: bool,
    /// The CPUs of the control path (link, planner, servo) and the simulated vehicle, whose
    /// clock must not wait for the recorder.
    #[serde(default)]
    pub control_cpus: Vec<usize>,
    /// The CPUs of everything else (input, console, Foxglove view, the launcher and its
    /// recorder).
    #[serde(default)]
    pub other_cpus: Vec<usize>,
    /// Real-time mode: the control services on SCHED_FIFO (link above planner above servo,
    /// the simulated vehicle below them), their memory locked and stacks prefaulted
    /// (`hexapod_runtime::realtime`); `hexapod run --rt`.
    #[serde(default)]
    pub realtime: bool,
    /// In real time, probe the control CPU for machine stalls beside the graph, so that
    /// `hexapod profile` tells the machine's deadline misses from the stack's
    /// (`hexapod_runtime::stall_probe`; on by default, off only to measure what it costs).
    #[serde(default = "stall_probe_default")]
    pub stall_probe: bool,
}

fn stall_probe_default() -> bool {
    true
}

impl Default for Scheduling {
    fn default() -> Scheduling {
        Scheduling {
            split: false,
            control_cpus: Vec::new(),
            other_cpus: Vec::new(),
            realtime: false,
            stall_probe: stall_probe_default(),
        }
    }
}

impl Scheduling {
    /// The control path on the last CPU, the rest on the others (one CPU: no pinning).
    pub fn split() -> Scheduling {
        let n = hexapod_runtime::graph::online_cpus();
        if n < 2 {
            return Scheduling::default();
        }
        Scheduling {
            split: true,
            control_cpus: vec![n - 1],
            other_cpus: (0..n - 1).collect(),
            ..Scheduling::default()
        }
    }

    /// A list as the services' environment variable wants it (`"0,1"`).
    pub fn env(cpus: &[usize]) -> Option<String> {
        (!cpus.is_empty()).then(|| {
            cpus.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(",")
        })
    }
}

/// The graph file.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GraphConfig {
    /// The tick period, s, instead of `tick_hz` (what `--dt` sets).
    #[serde(default)]
    pub dt_s: Option<f64>,
    /// Control ticks per second.
    #[serde(default)]
    pub tick_hz: Option<f64>,
    /// Lockstep instead of real time.
    #[serde(default)]
    pub lockstep: Option<bool>,
    /// The scenario.
    #[serde(default)]
    pub scenario: Option<PathBuf>,
    /// The recording.
    #[serde(default)]
    pub record: Option<PathBuf>,
    /// `[recording]`: what recording trouble does.
    #[serde(default)]
    pub recording: RecordConfig,
    /// The serial link.
    #[serde(default)]
    pub link: LineSettings,
    /// The supervision policy.
    #[serde(default)]
    pub supervision: Supervision,
    /// CPU placement.
    #[serde(default)]
    pub scheduling: Scheduling,
    /// How the processes talk.
    #[serde(default)]
    pub ipc: IpcConfig,
    /// The operator file (joystick assignment, deadzone, gamepad mapping).
    #[serde(default)]
    pub operator: Option<PathBuf>,
    /// Read a gamepad (the operator takes over from the script with the deadman).
    #[serde(default)]
    pub gamepad: Option<bool>,
    /// Open the operator console when `hexapod run` is started in a terminal.
    #[serde(default)]
    pub console: Option<bool>,
    /// `[foxglove]`: serve the live view to Foxglove.
    #[serde(default)]
    pub foxglove: Option<FoxgloveConfig>,
    /// `[bridge]`: listen for an operator station on another computer.
    #[serde(default)]
    pub bridge: Option<BridgeSection>,
    /// `[[service]]`: the graph's services, in start order (none: the built-in graph's).
    #[serde(default)]
    pub service: Vec<crate::graph_spec::ServiceSpec>,
}

/// `[foxglove]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FoxgloveConfig {
    /// Where to serve, HOST:PORT (`"127.0.0.1:8765"`: this machine only).
    #[serde(default = "default_foxglove_bind")]
    pub bind: String,
    /// Take teleop (a Teleop panel's `/cmd_vel`) even when `bind` is off this machine: anyone
    /// who reaches the port may then drive the robot. Off by default.
    #[serde(default)]
    pub network_teleop: bool,
}

/// `[bridge]`: the robot's side of the link to an operator station on another computer
/// (`hexapod station`); the bridge runs when `listen` is given.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BridgeSection {
    /// Where to listen, `tcp/HOST:PORT` (what `--listen` sets).
    #[serde(default)]
    pub listen: Option<String>,
    /// The robot's name, which a station picks it by (default: the vehicle's file name).
    #[serde(default)]
    pub name: Option<String>,
    /// The credentials file: `user:password` lines, the peers the robot accepts.
    #[serde(default)]
    pub credentials: Option<PathBuf>,
    /// Listen off this machine without credentials (said in the recording).
    #[serde(default)]
    pub insecure: bool,
    /// The network's lease, ms (a silent peer is gone after it).
    #[serde(default)]
    pub lease_ms: Option<u64>,
    /// `[[bridge.topic]]`: what crosses, which way, how often (default: the console's topics
    /// to the station, the operator's input to the robot).
    #[serde(default)]
    pub topic: Vec<hexapod_bridge::config::CrossingRow>,
}

fn default_foxglove_bind() -> String {
    hexapod_foxglove::config::DEFAULT_BIND.to_owned()
}

impl GraphConfig {
    /// Reads and validates a graph file; its relative paths are made relative to its folder.
    pub fn load(path: &Path) -> anyhow::Result<GraphConfig> {
        let text = hexapod_vehicle::config_file::read_text(path)
            .map_err(|e| anyhow::anyhow!("cannot read graph file {}: {e}", path.display()))?;
        let mut c: GraphConfig = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("graph file {}: {e}", path.display()))?;
        if let Err(e) = c.check_bounds() {
            anyhow::bail!("graph file {}: {e}", path.display());
        }
        if let Err(e) = c.ipc.ipc() {
            anyhow::bail!("graph file {}: [ipc]: {e}", path.display());
        }
        if let Err(e) = c.graph_spec() {
            anyhow::bail!("graph file {}: {e}", path.display());
        }
        if c.dt_s.is_some() && c.tick_hz.is_some() {
            anyhow::bail!(
                "graph file {}: give tick_hz or dt_s, not both",
                path.display()
            );
        }
        let online = hexapod_runtime::graph::online_cpus();
        for (key, cpus) in [
            ("control_cpus", &c.scheduling.control_cpus),
            ("other_cpus", &c.scheduling.other_cpus),
        ] {
            if let Some(cpu) = cpus.iter().find(|&&cpu| cpu >= online) {
                anyhow::bail!(
                    "graph file {}: [scheduling] {key} names CPU {cpu}, but this machine has {online}",
                    path.display()
                );
            }
        }
        if c.scheduling.split
            && c.scheduling.control_cpus.is_empty()
            && c.scheduling.other_cpus.is_empty()
        {
            c.scheduling = Scheduling::split();
        }
        let base = path.parent().unwrap_or(Path::new("."));
        c.scenario = c.scenario.map(|p| tidy(&base.join(p)));
        c.record = c.record.map(|p| tidy(&base.join(p)));
        c.operator = c.operator.map(|p| tidy(&base.join(p)));
        c.link.robot = c.link.robot.map(|p| tidy(&base.join(p)));
        if let Some(b) = c.bridge.as_mut() {
            b.credentials = b.credentials.take().map(|p| tidy(&base.join(p)));
        }
        if let Err(e) = c.bridge_config() {
            anyhow::bail!("graph file {}: [bridge]: {e}", path.display());
        }
        Ok(c)
    }
}

impl GraphConfig {
    /// The tick period, s: `dt_s`, else `1 / tick_hz`, else 100 Hz's.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
            .or(self.tick_hz.map(|hz| 1.0 / hz))
            .unwrap_or(hexapod_clock::DEFAULT_PERIOD_S)
    }

    /// How the ticks are paced.
    pub fn pace(&self) -> hexapod_clock::Pace {
        if self.lockstep.unwrap_or(false) {
            hexapod_clock::Pace::Lockstep
        } else {
            hexapod_clock::Pace::RealTime
        }
    }

    /// The run's clock.
    pub fn clock(&self) -> hexapod_clock::Clock {
        hexapod_clock::Clock::new(self.dt_s(), self.pace())
    }

    /// The serial device of a real vehicle; `None` runs the simulator on a pseudo-terminal.
    pub fn device(&self) -> Option<&str> {
        (!self.link.simulated()).then_some(self.link.device.as_str())
    }

    /// A servo bus instead of the OSU data link: its protocol, the robot's servo map, and what
    /// a servo fault does (a bus without its map is refused when the file is read).
    pub fn bus(
        &self,
    ) -> Option<(
        hexapod_link::LineProtocol,
        &Path,
        hexapod_link::bus_line::FaultPolicy,
    )> {
        self.link.protocol.bus()?;
        let robot = self.link.robot.as_deref()?;
        Some((self.link.protocol, robot, self.link.bus_policy))
    }

    /// Where the Foxglove view serves, when it runs.
    pub fn foxglove_bind(&self) -> Option<&str> {
        self.foxglove.as_ref().map(|f| f.bind.as_str())
    }

    /// The Foxglove view takes teleop even when it serves off this machine.
    pub fn foxglove_network_teleop(&self) -> bool {
        self.foxglove.as_ref().is_some_and(|f| f.network_teleop)
    }

    /// The robot's bridge, when it listens for a station: checked (a table row that may not
    /// cross, listening off this machine without credentials, a lockstep run).
    pub fn bridge_config(&self) -> anyhow::Result<Option<hexapod_bridge::BridgeConfig>> {
        let Some(b) = &self.bridge else {
            return Ok(None);
        };
        let Some(listen) = &b.listen else {
            return Ok(None);
        };
        anyhow::ensure!(
            self.pace() == hexapod_clock::Pace::RealTime,
            "a robot that listens for a station (--listen, [bridge] listen) runs in real time: the remote input's deadline is a time"
        );
        let name = b.name.clone().unwrap_or_else(|| "hexapod".to_owned());
        let mut c = hexapod_bridge::BridgeConfig::new(
            hexapod_bridge::Side::Robot,
            &name,
            &name,
            vec![listen.clone()],
        );
        c.credentials.clone_from(&b.credentials);
        c.insecure = b.insecure;
        if !b.topic.is_empty() {
            c.table.clone_from(&b.topic);
        }
        if let Some(ms) = b.lease_ms {
            c.lease_ms = ms;
        }
        c.check()?;
        Ok(Some(c))
    }

    /// The graph its `[[service]]` entries make (none: the built-in graph).
    pub fn graph_spec(
        &self,
    ) -> Result<crate::graph_spec::GraphSpec, crate::graph_spec::GraphSpecError> {
        if self.service.is_empty() {
            Ok(crate::graph_spec::GraphSpec::built_in())
        } else {
            crate::graph_spec::GraphSpec::new(self.service.clone())
        }
    }
}

/// `configs/../recordings/x` as `recordings/x`: a folder followed by `..` cancels out (no file
/// system access; a leading `..` stays).
fn tidy(path: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            _ => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_graph_file_loads_and_bad_ones_are_named() {
        let c =
            GraphConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/graph.toml"))
                .unwrap();
        assert_eq!(c.tick_hz, Some(100.0));
        assert_eq!(c.link.device, "sim");
        assert_eq!(c.supervision.policy, Policy::Restart);
        assert!(
            c.scenario
                .as_ref()
                .unwrap()
                .ends_with("scenarios/demo.toml")
        );
        assert!(c.record.is_none(), "each run records to a name of its own");
        assert_eq!(c.recording.on_error, OnRecordError::Continue);
        assert!(!c.ipc.idle_poll, "the demo leaves the CPU to idle");
        assert_eq!(
            tidy(Path::new("configs/../recordings/runs/a.mcap")),
            Path::new("recordings/runs/a.mcap")
        );
        assert_eq!(tidy(Path::new("../x/./y")), Path::new("../x/y"));
        let dir = std::env::temp_dir().join(format!("hexapod-graph-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = |text: &str| {
            let p = dir.join("g.toml");
            std::fs::write(&p, text).unwrap();
            GraphConfig::load(&p).unwrap_err().to_string()
        };
        assert!(bad("tick_hz = 0\n").contains("tick_hz = 0"));
        for dt in [0.0, 1e-9, -0.01, f64::NAN, f64::INFINITY] {
            assert!(check_dt(dt).is_err(), "{dt}");
        }
        assert_eq!(check_dt(0.001), Ok(0.001));
        assert_eq!(check_dt(1e-4), Ok(1e-4));
        assert!(bad("[supervision]\npolicy = \"retry\"\n").contains("retry"));
        assert!(bad("[link]\nport = \"x\"\n").contains("unknown field `port`"));
        assert_eq!(
            c.graph_spec().unwrap(),
            crate::graph_spec::GraphSpec::built_in()
        );
        let one = "[[service]]\ntask = \"planner\"\nwhen = \"always\"\ncpu = \"control\"\nrestart = true\nessential = true\npublishes = [\"plan\"]\nlisten = []\n";
        assert!(bad(one).contains("unknown field `listen`"), "{}", bad(one));
        let planner_only = one.replace("listen =", "listens =");
        assert!(
            bad(&planner_only).contains("the graph has no [[service]] task = \"link\""),
            "{}",
            bad(&planner_only)
        );
        assert!(bad("[scheduling]\ncontrol_cpus = [4096]\n").contains("CPU 4096"));
        assert!(bad("[ipc]\nwakeup = \"spin\"\n").contains("futex, semaphore, socket"));
        assert!(bad("[ipc]\nwakeup = \"socket\"\nspin_us = 10\n").contains("not socket"));
        assert!(
            bad("[ipc]\nwakeup = \"futex\"\nspin_us = 10\nidle_poll = true\n")
                .contains("idle poller")
        );
        assert!(bad("[link]\nprotocol = \"can\"\n").contains("`osu`, `dynamixel1`, `dynamixel2`"));
        assert!(bad("[link]\nbus_policy = \"retry\"\n").contains("expected `hold` or `stop`"));
        assert!(bad("[recording]\nmode = \"snaps\"\n").contains("`continuous` or `snapshot`"));
        assert!(bad("[recording]\nsnapshot_s = 0.5\n").contains("[2.0, 3600.0]"));
        assert!(bad("[recording]\nsplit_s = nan\n").contains("split_s = NaN"));
        assert!(bad("[recording]\nmax_total_mb = 0\n").contains("max_total_mb = 0"));
        let p = dir.join("g.toml");
        std::fs::write(
            &p,
            "[recording]\nmode = \"snapshot\"\nsnapshot_s = 12.5\nsplit_s = 60\nmax_total_mb = 9\n",
        )
        .unwrap();
        let r = GraphConfig::load(&p).unwrap().recording;
        assert_eq!(
            (r.mode, r.snapshot_s, r.split_s, r.max_total_mb),
            (RecordMode::Snapshot, Some(12.5), Some(60.0), Some(9))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_phantomx_graph_file_runs_it_on_a_servo_bus() {
        let c = GraphConfig::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/graph-phantomx.toml"),
        )
        .unwrap();
        assert_eq!(c.link.protocol, hexapod_link::LineProtocol::Dynamixel2);
        assert_eq!(c.link.bus_policy, hexapod_link::bus_line::FaultPolicy::Hold);
        let robot = c.link.robot.unwrap();
        assert!(
            robot.ends_with("configs/robots/phantomx-xl430/servos.toml"),
            "{robot:?}"
        );
        assert!(robot.exists(), "{robot:?}");
        assert!(
            c.scenario
                .unwrap()
                .ends_with("scenarios/phantomx-demo.toml")
        );
    }
}
