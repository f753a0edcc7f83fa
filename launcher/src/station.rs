//! `hexapod station`: the operator's side on another computer. It runs the bridge (the
//! station's side: what the robot sends into a graph of its own, the operator's input out) and
//! the console on it, in their own iceoryx2 prefix, and nothing of the control path: the
//! robot's graph walks on its own computer, and halts by itself when the station goes.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use hexapod_bridge::task::STATION_WIRING;
use hexapod_bridge::{BridgeConfig, Side};
use hexapod_ipc_types::topics;
use hexapod_runtime::graph::{Graph, Sub};
use hexapod_runtime::monotonic_ns;
use hexapod_task::Declared;

use crate::graph_config::{Ipc, Scheduling};
use crate::graph_spec::{CpuClass, ServiceSpec, TaskKind, When};
use crate::supervisor::Services;
use crate::work_dir::WorkDir;

/// What a station runs with.
#[derive(Clone, Debug)]
pub struct StationOptions {
    /// The bridge's configuration (the station's side).
    pub bridge: BridgeConfig,
    /// Open the console (else the bridge alone, as with a scripted operator).
    pub console: bool,
    /// The vehicle file the console draws (the robot's).
    pub vehicle: PathBuf,
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// The station's iceoryx2 prefix (default: unique).
    pub prefix: Option<String>,
    /// The services' log filter.
    pub log_level: String,
    /// Record the station's side here (a new file).
    pub record: Option<PathBuf>,
}

/// The station's recording: every topic of its graph as it arrived (what the robot sent, the
/// keys, the station's own link state), read by the same tools as a run's.
struct StationRecorder {
    rec: hexapod_recording::Recorder<std::io::BufWriter<std::fs::File>>,
    plan: Sub<hexapod_ipc_types::Plan>,
    feedback: Sub<hexapod_ipc_types::Feedback>,
    command: Sub<hexapod_ipc_types::Command>,
    status: Sub<hexapod_ipc_types::Status>,
    event: Sub<hexapod_ipc_types::Event>,
    link: Sub<hexapod_ipc_types::Link>,
    key: Sub<hexapod_ipc_types::Key>,
}

/// The topics a station records.
const RECORDED: [hexapod_ipc_types::topics::AnyTopic; 7] = [
    topics::COMMAND.erased(),
    topics::FEEDBACK.erased(),
    topics::PLAN.erased(),
    topics::KEY.erased(),
    topics::EVENT.erased(),
    topics::STATUS.erased(),
    topics::LINK.erased(),
];

impl StationRecorder {
    /// Its readers, before the services start (none of their samples is missed), and a new
    /// file at `path` (never an existing one).
    fn new(graph: &Graph, path: &std::path::Path) -> anyhow::Result<StationRecorder> {
        let mut rec = hexapod_recording::Recorder::create(path)?;
        for t in RECORDED {
            rec.add(t)?;
        }
        let mut meta = std::collections::BTreeMap::new();
        meta.insert("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
        meta.insert("mode".to_owned(), "station".to_owned());
        meta.insert(
            "dt_s".to_owned(),
            hexapod_clock::DEFAULT_PERIOD_S.to_string(),
        );
        rec.metadata("run", meta)?;
        Ok(StationRecorder {
            rec,
            plan: graph.reader(topics::PLAN)?,
            feedback: graph.reader(topics::FEEDBACK)?,
            command: graph.reader(topics::COMMAND)?,
            status: graph.reader(topics::STATUS)?,
            event: graph.reader(topics::EVENT)?,
            link: graph.reader(topics::LINK)?,
            key: graph.reader(topics::KEY)?,
        })
    }

    /// Writes what came since the last pass.
    fn pass(&mut self) -> anyhow::Result<()> {
        macro_rules! drain {
            ($sub:ident, $topic:expr) => {
                while let Some(m) = self.$sub.try_recv()? {
                    self.rec.write($topic, &m, monotonic_ns())?;
                }
            };
        }
        drain!(plan, topics::PLAN);
        drain!(feedback, topics::FEEDBACK);
        drain!(command, topics::COMMAND);
        drain!(status, topics::STATUS);
        drain!(event, topics::EVENT);
        drain!(link, topics::LINK);
        drain!(key, topics::KEY);
        Ok(())
    }
}

fn spec(task: TaskKind, when: When, declared: Declared) -> ServiceSpec {
    ServiceSpec {
        task,
        when,
        cpu: CpuClass::Other,
        rt_priority: None,
        restart: false,
        essential: true,
        publishes: declared.publishes,
        listens: declared.listens,
    }
}

/// Writes `spec`'s service file (`clock`, its ports, `config` as its task's section) into the
/// station's work folder `work`, and starts its process.
fn spawn(
    services: &mut Services,
    work: &std::path::Path,
    spec: &ServiceSpec,
    clock: &hexapod_clock::Clock,
    config: &impl serde::Serialize,
) -> anyhow::Result<()> {
    let name = spec.task.name();
    let file = work.join(format!("{name}.toml"));
    let text = hexapod_runtime::service_file::write_text(
        clock,
        &spec.declared(),
        name,
        &toml::Value::try_from(config)?,
    )?;
    std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    services.spawn(spec, vec![file.display().to_string()])
}

/// Runs a station until its console closes (or, without one, until its scripted operator is
/// done); fails with the reason its bridge ended otherwise.
pub fn run(opts: &StationOptions) -> anyhow::Result<()> {
    anyhow::ensure!(
        opts.bridge.side == Side::Station,
        "a station's bridge is the station's side"
    );
    opts.bridge.check()?;
    let prefix = opts.prefix.clone().unwrap_or_else(|| {
        format!(
            "hexapod_station_{}_{}_",
            std::process::id(),
            monotonic_ns() % 1_000_000_000
        )
    });
    let work = WorkDir::create(&prefix)?;
    let clock = hexapod_clock::Clock::new(
        hexapod_bridge::task::STEP.as_secs_f64(),
        hexapod_clock::Pace::RealTime,
    );
    let graph = Graph::join_with_prefix("station", Some(&prefix))?;
    let mut recorder = match &opts.record {
        Some(path) => Some(
            StationRecorder::new(&graph, path)
                .with_context(|| format!("recording the station to {}", path.display()))?,
        ),
        None => None,
    };
    let mut services = Services::new(
        &opts.bin_dir,
        &prefix,
        &Scheduling::default(),
        Ipc::default(),
    );
    services.log_level.clone_from(&opts.log_level);
    let bridge = spec(TaskKind::Bridge, When::Bridge, STATION_WIRING.declared());
    spawn(&mut services, work.path(), &bridge, &clock, &opts.bridge)?;
    if opts.console {
        let display = spec(
            TaskKind::Display,
            When::Console,
            hexapod_display::task::WIRING.declared(),
        );
        let config = hexapod_display::task::DisplayConfig::new(opts.vehicle.clone(), None);
        let console_clock = hexapod_clock::Clock::new(
            hexapod_clock::DEFAULT_PERIOD_S,
            hexapod_clock::Pace::RealTime,
        );
        spawn(
            &mut services,
            work.path(),
            &display,
            &console_clock,
            &config,
        )?;
    }
    let result = loop {
        if let Some(r) = recorder.as_mut()
            && let Err(e) = r.pass()
        {
            break Err(e.context("recording the station"));
        }
        if opts.console && services.console_closed() {
            break Ok(());
        }
        if let Some(exited) = services.exited() {
            let bridge_ok = services.list.first_mut().is_some_and(|s| {
                s.child
                    .try_wait()
                    .ok()
                    .flatten()
                    .is_some_and(|st| st.success())
            });
            break if bridge_ok && !opts.console {
                Ok(())
            } else {
                Err(anyhow::anyhow!("{exited}"))
            };
        }
        // Ctrl-C or SIGTERM (the node's termination request) ends the station in order.
        if graph.wait(Duration::from_millis(20)).is_err() {
            break Ok(());
        }
    };
    services.stop();
    if let Some(mut r) = recorder {
        r.pass()?;
        r.rec.finish()?;
    }
    // `work` goes last, with the prefix's shared memory, once the graph's node is gone.
    result
}

/// Lists the robots that answer at `endpoints` (their liveliness tokens), within `timeout`.
pub fn list(bridge: &BridgeConfig, timeout: Duration) -> anyhow::Result<Vec<String>> {
    let session = hexapod_bridge::session::open(bridge)?;
    // The session connects in the background: wait for the robot's side to be there.
    let until = Instant::now() + timeout;
    let mut names = Vec::new();
    while Instant::now() < until && names.is_empty() {
        names = hexapod_bridge::session::list_robots(&session, Duration::from_millis(300))?;
    }
    Ok(names)
}
