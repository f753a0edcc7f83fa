//! The graph's shape, read from the graph file's `[[service]]` entries (the built-in graph,
//! `configs/graph.toml`, when a file has none): each service's task, when it runs, its CPU
//! class, its restart rule and the topics it publishes and listens to. `hexapod run` and
//! `hexapod replay --graph` derive from it the processes they start, where they run, the start
//! barrier (how many subscribers each topic must have before the vehicle's first tick) and the
//! recorder's channel list; each process gets its task's section as a typed configuration
//! ([`ServiceSpec::file_text`]), and its executor checks its wiring against the entry.

use std::path::Path;

use hexapod_clock::Clock;
use hexapod_ipc_types::Source;
use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_link::LineProtocol;
use hexapod_link::bus_line::FaultPolicy;
use hexapod_runtime::graph::{Graph, GraphError};
use hexapod_task::Declared;

/// Where a service runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CpuClass {
    /// The control path's CPUs: the tick's chain (and the simulated vehicle, whose clock must
    /// not wait for the recorder's compression; a real vehicle has its own computer).
    Control,
    /// The other CPUs: the input, the console and the recorder.
    Other,
}

/// The task a service's process runs: its binary (`hexapod-<task>`) and its configuration's
/// type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// The simulated vehicle at the far end of the line (`hexapod_sim::config::SimConfig`).
    Sim,
    /// The link driver (`hexapod_link::config::LinkConfig`).
    Link,
    /// The planner (`hexapod_planner::task::PlannerConfig`).
    Planner,
    /// The servo (`hexapod_servo::task::ServoConfig`).
    Servo,
    /// The operator's input (`hexapod_input::task::InputConfig`).
    Input,
    /// The operator console (`hexapod_display::task::DisplayConfig`).
    Display,
    /// The Foxglove view (`hexapod_foxglove::config::ViewConfig`).
    Foxglove,
    /// The bridge to an operator station on another computer (`hexapod_bridge::BridgeConfig`).
    Bridge,
}

impl TaskKind {
    /// Its name: its section in the service file.
    pub const fn name(self) -> &'static str {
        match self {
            TaskKind::Sim => "sim",
            TaskKind::Link => "link",
            TaskKind::Planner => "planner",
            TaskKind::Servo => "servo",
            TaskKind::Input => "input",
            TaskKind::Display => "display",
            TaskKind::Foxglove => "foxglove",
            TaskKind::Bridge => "bridge",
        }
    }

    /// Its binary, next to `hexapod`.
    pub const fn binary(self) -> &'static str {
        match self {
            TaskKind::Sim => "hexapod-sim",
            TaskKind::Link => "hexapod-link",
            TaskKind::Planner => "hexapod-planner",
            TaskKind::Servo => "hexapod-servo",
            TaskKind::Input => "hexapod-input",
            TaskKind::Display => "hexapod-display",
            TaskKind::Foxglove => "hexapod-foxglove",
            TaskKind::Bridge => "hexapod-bridge",
        }
    }

    /// Its source code in every Stamp and Event.
    pub const fn source(self) -> Source {
        match self {
            TaskKind::Sim => Source::Sim,
            TaskKind::Link => Source::Link,
            TaskKind::Planner => Source::Planner,
            TaskKind::Servo => Source::Servo,
            TaskKind::Input => Source::Input,
            TaskKind::Display => Source::Display,
            TaskKind::Foxglove => Source::Foxglove,
            TaskKind::Bridge => Source::Bridge,
        }
    }

    /// Its task's configuration for the run `l`, as the service file's section.
    fn config(self, l: &Launch<'_>) -> Result<toml::Value, toml::ser::Error> {
        let vehicle = l.vehicle.to_path_buf();
        match self {
            TaskKind::Sim => toml::Value::try_from(sim_config(l)),
            TaskKind::Link => toml::Value::try_from(link_config(l)),
            TaskKind::Planner => {
                toml::Value::try_from(hexapod_planner::task::PlannerConfig::new(vehicle))
            }
            TaskKind::Servo => toml::Value::try_from(hexapod_servo::task::ServoConfig { vehicle }),
            TaskKind::Input => toml::Value::try_from(hexapod_input::task::InputConfig {
                scenario: l.scenario.to_path_buf(),
                vehicle,
                operator: l.operator.map(Path::to_path_buf),
                gamepad: l.gamepad,
                end_tick: Some(l.end_tick),
                remote: l.bridge.is_some(),
            }),
            TaskKind::Display => toml::Value::try_from(hexapod_display::task::DisplayConfig::new(
                vehicle,
                l.script_end_tick,
            )),
            TaskKind::Foxglove => toml::Value::try_from(hexapod_foxglove::config::ViewConfig {
                vehicle,
                bind: l
                    .foxglove
                    .unwrap_or(hexapod_foxglove::config::DEFAULT_BIND)
                    .to_owned(),
                simulated: l.simulated,
                scenario: l.simulated.then(|| l.scenario.to_path_buf()),
                network_teleop: l.foxglove_network_teleop,
            }),
            TaskKind::Bridge => match l.bridge {
                Some(b) => toml::Value::try_from(b),
                None => Err(serde::ser::Error::custom(
                    "the bridge runs only when the robot listens for a station",
                )),
            },
        }
    }
}

/// The simulator of the run `l`: the line the link drives (a servo bus answers as the robot's
/// servos), its test aids, and the files it meets the launcher by.
fn sim_config(l: &Launch<'_>) -> hexapod_sim::config::SimConfig {
    let bus = l
        .bus
        .and_then(|(protocol, robot, _)| Some((protocol.bus()?, robot)));
    hexapod_sim::config::SimConfig {
        scenario: l.scenario.to_path_buf(),
        pty_path_file: Some(l.pty_file.to_path_buf()),
        start_file: Some(l.start_file.to_path_buf()),
        end_tick: Some(l.end_tick),
        bus: bus.map(|(p, _)| p),
        robot: bus.map(|(_, r)| r.to_path_buf()),
        bus_missing: if bus.is_some() {
            l.missing_servos.to_vec()
        } else {
            Vec::new()
        },
        // Line noise on a servo bus: every Nth servo answer corrupted.
        bus_corrupt_every: l
            .line_noise_every
            .filter(|_| bus.is_some())
            .map(|n| u32::try_from(n).unwrap_or(u32::MAX)),
        bus_late_every: None,
        line_noise_every: l.line_noise_every.filter(|_| bus.is_none()),
    }
}

/// The link of the run `l`: the line, and in lockstep the launcher's pace (it records every
/// topic: `hexapod_link::pace`).
fn link_config(l: &Launch<'_>) -> hexapod_link::config::LinkConfig {
    hexapod_link::config::LinkConfig {
        vehicle: l.vehicle.to_path_buf(),
        paced_by_launcher: !l.clock.ticks_by_time(),
        watchdog_s: hexapod_link::config::DEFAULT_WATCHDOG_S,
        line: hexapod_link::config::LineSettings {
            device: l.device.to_owned(),
            baud: l.baud,
            protocol: l.bus.map_or(LineProtocol::Osu, |(p, _, _)| p),
            robot: l.bus.map(|(_, r, _)| r.to_path_buf()),
            bus_policy: l.bus.map_or(FaultPolicy::Hold, |(_, _, p)| p),
            stale_ticks: l.stale.ticks,
            stale_stop_s: l.stale.stop_s,
        },
    }
}

/// When a service runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum When {
    /// In every run.
    Always,
    /// When the vehicle is the simulator (no `[link] device`).
    Simulated,
    /// When the operator console is open.
    Console,
    /// When the Foxglove view is asked for.
    Foxglove,
    /// When the robot listens for an operator station (`--listen`, `[bridge] listen`).
    Bridge,
}

/// One service of the graph: a `[[service]]` entry of the graph file.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceSpec {
    /// Its task.
    pub task: TaskKind,
    /// When it runs.
    pub when: When,
    /// Where it runs.
    pub cpu: CpuClass,
    /// Its SCHED_FIFO priority in real-time mode (none: normal scheduling).
    #[serde(default)]
    pub rt_priority: Option<u8>,
    /// Whether the supervision policy may restart it (the vehicle is never restarted).
    pub restart: bool,
    /// Whether the run needs it: a service that is not (the Foxglove view) may exit, with an
    /// event, while the run goes on, and the start barrier does not wait for it.
    pub essential: bool,
    /// Topics it publishes.
    pub publishes: Vec<String>,
    /// Topics it has a subscriber on (waits on or reads).
    pub listens: Vec<String>,
}

impl ServiceSpec {
    /// Its binary, next to `hexapod`.
    pub fn binary(&self) -> &'static str {
        self.task.binary()
    }

    /// Its source code in every Stamp and Event.
    pub fn source(&self) -> Source {
        self.task.source()
    }

    /// Whether it has a port on `topic` that counts as a subscriber.
    pub fn listens_to(&self, topic: AnyTopic) -> bool {
        self.listens.iter().any(|t| t == topic.name)
    }

    /// Whether it publishes `topic`.
    pub fn publishes(&self, topic: AnyTopic) -> bool {
        self.publishes.iter().any(|t| t == topic.name)
    }

    /// The ports its entry declares, for its process to be checked against.
    pub fn declared(&self) -> Declared {
        Declared {
            publishes: self.publishes.clone(),
            listens: self.listens.clone(),
        }
    }

    /// Its service file for the run `l`: the run's clock, its declared ports and its task's
    /// section.
    pub fn file_text(&self, l: &Launch<'_>) -> Result<String, toml::ser::Error> {
        hexapod_runtime::service_file::write_text(
            &l.clock,
            &self.declared(),
            self.task.name(),
            &self.task.config(l)?,
        )
    }
}

/// A graph file's `[[service]]` entries that are not a graph the launcher can run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum GraphSpecError {
    /// Two entries run the same task.
    #[error("[[service]] task = {0:?} is listed twice")]
    Twice(&'static str),
    /// The control path is missing a part.
    #[error(
        "the graph has no [[service]] task = {0:?}: a run needs the link, the planner, the servo and the input"
    )]
    Missing(&'static str),
    /// A topic that is not one of the graph's.
    #[error("[[service]] task = {task:?}: {topic:?} is no topic of the graph")]
    UnknownTopic {
        /// The entry's task.
        task: &'static str,
        /// The name.
        topic: String,
    },
    /// A service that must run first or last is out of its place.
    #[error("[[service]] task = {0:?} is out of its place (the simulator first, the console last)")]
    Order(&'static str),
    /// A `when` that is not the task's.
    #[error("[[service]] task = {task:?} with when = {when:?}: it runs {needs:?}")]
    When {
        /// The entry's task.
        task: &'static str,
        /// Its `when`.
        when: When,
        /// What it needs.
        needs: When,
    },
}

/// The topics a graph file may name: the graph's, and the launcher's progress.
fn known_topic(name: &str) -> bool {
    topics::ALL.iter().any(|t| t.name == name) || name == topics::RECORDED.name()
}

/// The graph's services, in start order.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphSpec {
    services: Vec<ServiceSpec>,
}

/// The built-in graph's file: its `[[service]]` entries are the graph of a file without them.
const BUILT_IN: &str = include_str!("../../configs/graph.toml");

impl GraphSpec {
    /// The graph of `services`, checked.
    pub fn new(services: Vec<ServiceSpec>) -> Result<GraphSpec, GraphSpecError> {
        for (i, s) in services.iter().enumerate() {
            let name = s.task.name();
            if services[..i].iter().any(|o| o.task == s.task) {
                return Err(GraphSpecError::Twice(name));
            }
            if let Some(t) = s
                .publishes
                .iter()
                .chain(&s.listens)
                .find(|t| !known_topic(t))
            {
                return Err(GraphSpecError::UnknownTopic {
                    task: name,
                    topic: t.clone(),
                });
            }
            let needs = match s.task {
                TaskKind::Sim => When::Simulated,
                TaskKind::Display => When::Console,
                TaskKind::Foxglove => When::Foxglove,
                TaskKind::Bridge => When::Bridge,
                _ => When::Always,
            };
            if s.when != needs {
                return Err(GraphSpecError::When {
                    task: name,
                    when: s.when,
                    needs,
                });
            }
            let place_ok = match s.task {
                TaskKind::Sim => i == 0,
                TaskKind::Display => i + 1 == services.len(),
                _ => true,
            };
            if !place_ok {
                return Err(GraphSpecError::Order(name));
            }
        }
        for needed in [
            TaskKind::Link,
            TaskKind::Planner,
            TaskKind::Servo,
            TaskKind::Input,
        ] {
            if !services.iter().any(|s| s.task == needed) {
                return Err(GraphSpecError::Missing(needed.name()));
            }
        }
        Ok(GraphSpec { services })
    }

    /// The built-in graph (`configs/graph.toml`), read once.
    pub fn built_in() -> GraphSpec {
        #[derive(serde::Deserialize)]
        struct Entries {
            service: Vec<ServiceSpec>,
        }
        static BUILT_IN_SPEC: std::sync::OnceLock<GraphSpec> = std::sync::OnceLock::new();
        BUILT_IN_SPEC
            .get_or_init(|| {
                let entries: Result<Entries, _> = toml::from_str(BUILT_IN);
                // The file is part of the build, and a unit test reads it: never a user's input.
                #[allow(clippy::expect_used)]
                GraphSpec::new(
                    entries
                        .expect("configs/graph.toml's [[service]] entries")
                        .service,
                )
                .expect("configs/graph.toml's [[service]] entries are a graph")
            })
            .clone()
    }

    /// The service running `task`, if the graph has one.
    pub fn service(&self, task: TaskKind) -> Option<&ServiceSpec> {
        self.services.iter().find(|s| s.task == task)
    }

    /// Every service of the graph, in start order.
    pub fn all(&self) -> &[ServiceSpec] {
        &self.services
    }

    /// The services of a run, in start order (the simulator first: it opens the line the link
    /// needs; the console last). Stopped in reverse.
    pub fn running(
        &self,
        simulated: bool,
        console: bool,
        foxglove: bool,
        bridge: bool,
    ) -> Vec<&ServiceSpec> {
        self.services
            .iter()
            .filter(|s| match s.when {
                When::Always => true,
                When::Simulated => simulated,
                When::Console => console,
                When::Foxglove => foxglove,
                When::Bridge => bridge,
            })
            .collect()
    }

    /// Every topic someone in the graph (any of its services, or the launcher) publishes, in
    /// recording order: the recorder's channels. A run without the console or the simulator
    /// still has their channels, empty, so every recording has the same layout.
    pub fn recorded_topics(&self) -> Vec<AnyTopic> {
        topics::ALL
            .into_iter()
            .filter(|t| {
                LAUNCHER_PUBLISHES.contains(t) || self.services.iter().any(|s| s.publishes(*t))
            })
            .collect()
    }
}

/// What the services' configurations are built from: one run's settings.
#[derive(Clone, Copy, Debug)]
pub struct Launch<'a> {
    /// The scenario file.
    pub scenario: &'a Path,
    /// The vehicle file.
    pub vehicle: &'a Path,
    /// The run's clock: its period and pace.
    pub clock: Clock,
    /// The tick after the last (`u64::MAX`: no end of their own, the launcher ends the run).
    pub end_tick: u64,
    /// The script's end, for the console's countdown, when the run waits for its driver.
    pub script_end_tick: Option<u64>,
    /// Where the simulator writes its pseudo-terminal's path.
    pub pty_file: &'a Path,
    /// The file whose creation starts the simulator's clock (the start barrier passed).
    pub start_file: &'a Path,
    /// The link's serial device (the simulator's pseudo-terminal, or a real vehicle's).
    pub device: &'a str,
    /// Baud rate of a real device.
    pub baud: u32,
    /// The operator file for the input service.
    pub operator: Option<&'a Path>,
    /// Let the input service read a gamepad.
    pub gamepad: bool,
    /// Test aid: line noise before every Nth feedback frame.
    pub line_noise_every: Option<u64>,
    /// Where the Foxglove view serves (HOST:PORT), when it runs.
    pub foxglove: Option<&'a str>,
    /// The Foxglove view takes teleop even when served off this machine.
    pub foxglove_network_teleop: bool,
    /// The vehicle is the simulator (the Foxglove view waits for its truth).
    pub simulated: bool,
    /// A servo bus: its protocol, the robot's servo map, and what a servo fault does.
    pub bus: Option<(LineProtocol, &'a Path, FaultPolicy)>,
    /// Test aid, on a simulated servo bus: servos on the map but not on the line.
    pub missing_servos: &'a [u8],
    /// On a servo bus: when its Feedback is stale, and when its drives go off.
    pub stale: crate::graph_config::StaleLimits,
    /// The robot's bridge to an operator station, when it listens for one.
    pub bridge: Option<&'a hexapod_bridge::BridgeConfig>,
}

/// The SCHED_FIFO priority of the launcher's machine-stall probe in real-time mode: above every
/// service, so that a late probe is never the stack's doing.
pub const STALL_PROBE_RT_PRIORITY: u8 = 90;

/// What the launcher itself publishes (supervision events).
pub const LAUNCHER_PUBLISHES: &[AnyTopic] = &[topics::EVENT.erased()];

/// What the launcher reads for the run's summary, recorded or not.
pub const SUMMARY_READS: &[AnyTopic] = &[
    topics::FEEDBACK.erased(),
    topics::PLAN.erased(),
    topics::JOINTS.erased(),
    topics::STATUS.erased(),
    topics::TRUTH.erased(),
];

/// What the launcher reads (its recorder's drain opens a reader on each): every graph topic
/// when it records (a topic nobody publishes stays empty), else the summary's alone.
pub fn launcher_reads(recording: bool) -> &'static [AnyTopic] {
    if recording {
        &topics::ALL
    } else {
        SUMMARY_READS
    }
}

/// The start barrier: for each topic, how many subscriber ports it must have before the first
/// sample of a lockstep run is published (each is published once): the services' and the
/// launcher's own (`launcher_reads`).
pub fn barrier(services: &[&ServiceSpec], launcher_reads: &[AnyTopic]) -> Vec<(AnyTopic, usize)> {
    topics::ALL
        .into_iter()
        .map(|t| {
            let n = services
                .iter()
                .filter(|s| s.essential && s.listens_to(t))
                .count()
                + usize::from(launcher_reads.contains(&t));
            (t, n)
        })
        .filter(|&(_, n)| n > 0)
        .collect()
}

/// How many subscriber ports `topic` has now, by its message type.
pub fn subscriber_count(graph: &Graph, topic: AnyTopic) -> Result<usize, GraphError> {
    macro_rules! typed {
        ($($t:ident),*) => {
            $(if topic == topics::$t.erased() {
                return graph.subscriber_count(topics::$t);
            })*
        };
    }
    typed!(
        COMMAND, FEEDBACK, PLAN, JOINTS, KEY, EVENT, STATUS, TRUTH, TELEOP, REMOTE, LINK
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_clock::Pace;
    use hexapod_runtime::service_file::{Service, read};

    fn count(b: &[(AnyTopic, usize)], t: AnyTopic) -> usize {
        b.iter().find(|(x, _)| *x == t).map_or(0, |(_, n)| *n)
    }

    #[test]
    fn every_topic_a_service_listens_to_is_published_by_one() {
        let g = GraphSpec::built_in();
        for s in g.all() {
            for t in &s.listens {
                assert!(
                    t == topics::RECORDED.name()
                        || LAUNCHER_PUBLISHES.iter().any(|l| l.name == t)
                        || g.all().iter().any(|p| p.publishes.contains(t)),
                    "{} listens to {t} that nobody publishes",
                    s.binary()
                );
            }
        }
    }

    #[test]
    fn the_built_in_graph_declares_each_task_as_it_is_wired() {
        use hexapod_task::{Wiring, conforms};
        let g = GraphSpec::built_in();
        let processes: [(TaskKind, &[&[Wiring]]); 8] = [
            (TaskKind::Sim, &[&[hexapod_sim::task::WIRING]]),
            (
                TaskKind::Link,
                &[
                    &[hexapod_link::task::RX_WIRING, hexapod_link::task::WIRING],
                    &[hexapod_link::task::BUS_WIRING],
                ],
            ),
            (TaskKind::Planner, &[&[hexapod_planner::task::WIRING]]),
            (TaskKind::Servo, &[&[hexapod_servo::task::WIRING]]),
            (
                TaskKind::Input,
                &[
                    &[hexapod_input::task::WIRING],
                    &[hexapod_input::task::WIRING_BY_TIME],
                ],
            ),
            (TaskKind::Display, &[&[hexapod_display::task::WIRING]]),
            (TaskKind::Foxglove, &[&[hexapod_foxglove::task::WIRING]]),
            (TaskKind::Bridge, &[&[hexapod_bridge::task::ROBOT_WIRING]]),
        ];
        for (task, ways) in processes {
            let s = g.service(task).unwrap();
            let declared = Declared {
                publishes: s.publishes.clone(),
                listens: s.listens.clone(),
            };
            for wirings in ways {
                assert_eq!(conforms(wirings, &declared), Ok(()), "{}", task.name());
            }
        }
        assert_eq!(g.all().len(), 8);
    }

    #[test]
    fn the_barrier_counts_every_listener_of_the_control_path() {
        let g = GraphSpec::built_in();
        // Recorded run without the console: Feedback has the planner, the servo, the input and
        // the recorder; Command the planner and the recorder; Plan the servo, the input (its
        // odometry, for the Vertut assignment) and the recorder.
        // Without a station to listen for, no bridge runs (and no port is open).
        assert!(
            g.running(true, true, true, false)
                .iter()
                .all(|s| s.task != TaskKind::Bridge)
        );
        assert!(
            g.running(false, false, false, true)
                .iter()
                .any(|s| s.task == TaskKind::Bridge)
        );
        let b = barrier(&g.running(true, false, false, false), launcher_reads(true));
        assert_eq!(count(&b, topics::FEEDBACK.erased()), 4);
        assert_eq!(count(&b, topics::COMMAND.erased()), 2);
        assert_eq!(count(&b, topics::PLAN.erased()), 3);
        assert_eq!(count(&b, topics::JOINTS.erased()), 2);
        // Unrecorded, Command has only the planner.
        let b = barrier(&g.running(true, false, false, false), SUMMARY_READS);
        assert_eq!(count(&b, topics::COMMAND.erased()), 1);
        // The console reads five topics more; the Foxglove view is not waited for.
        let b = barrier(&g.running(true, true, true, false), SUMMARY_READS);
        assert_eq!(count(&b, topics::FEEDBACK.erased()), 5);
        assert_eq!(
            b,
            barrier(&g.running(true, true, false, false), SUMMARY_READS)
        );
        assert!(
            g.running(false, false, false, false)
                .iter()
                .all(|s| s.task != TaskKind::Sim)
        );
    }

    #[test]
    fn the_recorder_records_every_topic() {
        let g = GraphSpec::built_in();
        assert_eq!(g.recorded_topics(), topics::ALL.to_vec());
        assert_eq!(launcher_reads(false), SUMMARY_READS);
        assert_eq!(launcher_reads(true), topics::ALL);
    }

    #[test]
    fn a_graph_the_launcher_cannot_run_is_refused_naming_why() {
        let all = GraphSpec::built_in().all().to_vec();
        let without = |task| {
            all.iter()
                .filter(|s| s.task != task)
                .cloned()
                .collect::<Vec<_>>()
        };
        assert_eq!(
            GraphSpec::new(without(TaskKind::Servo)),
            Err(GraphSpecError::Missing("servo"))
        );
        let mut twice = all.clone();
        twice.insert(2, all[2].clone());
        assert_eq!(GraphSpec::new(twice), Err(GraphSpecError::Twice("planner")));
        let mut typo = all.clone();
        typo[2].publishes = vec!["plans".into()];
        assert_eq!(
            GraphSpec::new(typo).unwrap_err().to_string(),
            "[[service]] task = \"planner\": \"plans\" is no topic of the graph"
        );
        let mut late_sim = all.clone();
        late_sim.swap(0, 1);
        assert_eq!(GraphSpec::new(late_sim), Err(GraphSpecError::Order("sim")));
        let mut when = all.clone();
        when[0].when = When::Always;
        assert!(matches!(
            GraphSpec::new(when),
            Err(GraphSpecError::When { task: "sim", .. })
        ));
    }

    fn read_back<C: serde::de::DeserializeOwned>(s: &ServiceSpec, l: &Launch<'_>) -> Service<C> {
        let path = std::env::temp_dir().join(format!(
            "hexapod-graph-spec-{}-{}.toml",
            std::process::id(),
            s.task.name()
        ));
        std::fs::write(&path, s.file_text(l).unwrap()).unwrap();
        let read = read(&path, s.task.name()).unwrap();
        std::fs::remove_file(&path).unwrap();
        read
    }

    #[test]
    fn the_service_files_carry_the_run_settings() {
        use hexapod_sim::config::SimConfig;
        let g = GraphSpec::built_in();
        let spec = |t| g.service(t).unwrap();
        let l = Launch {
            scenario: Path::new("s.toml"),
            vehicle: Path::new("v.toml"),
            clock: Clock::new(0.001, Pace::Lockstep),
            end_tick: 42,
            script_end_tick: None,
            pty_file: Path::new("pty"),
            start_file: Path::new("start"),
            device: "/dev/pts/9",
            baud: 115_200,
            operator: None,
            gamepad: false,
            line_noise_every: Some(7),
            foxglove: Some("127.0.0.1:9000"),
            foxglove_network_teleop: false,
            simulated: true,
            bus: None,
            missing_servos: &[],
            stale: Default::default(),
            bridge: None,
        };
        let view: Service<hexapod_foxglove::config::ViewConfig> =
            read_back(spec(TaskKind::Foxglove), &l);
        assert_eq!(view.config.bind, "127.0.0.1:9000");
        assert_eq!(view.config.scenario.as_deref(), Some(Path::new("s.toml")));
        assert!(view.config.simulated);
        let sim: Service<SimConfig> = read_back(spec(TaskKind::Sim), &l);
        assert_eq!(sim.clock, l.clock);
        assert_eq!(
            sim.ports.as_ref().map(|p| p.publishes.clone()),
            Some(vec!["truth".to_owned()])
        );
        assert_eq!(
            sim.config,
            SimConfig {
                scenario: "s.toml".into(),
                pty_path_file: Some("pty".into()),
                start_file: Some("start".into()),
                end_tick: Some(42),
                line_noise_every: Some(7),
                ..SimConfig::default()
            }
        );
        let link: Service<hexapod_link::config::LinkConfig> = read_back(spec(TaskKind::Link), &l);
        assert_eq!(
            (link.config.line.device.as_str(), link.config.line.baud),
            ("/dev/pts/9", 115_200)
        );
        assert!(
            link.config.paced_by_launcher,
            "lockstep keeps the launcher's pace"
        );
        assert_eq!(link.config.line.protocol, LineProtocol::Osu);
        let on_bus = Launch {
            bus: Some((
                LineProtocol::Dynamixel2,
                Path::new("servos.toml"),
                FaultPolicy::Stop,
            )),
            missing_servos: &[7],
            line_noise_every: Some(500),
            end_tick: u64::MAX,
            clock: Clock::new(0.01, Pace::RealTime),
            ..l
        };
        let sim: Service<SimConfig> = read_back(spec(TaskKind::Sim), &on_bus);
        assert_eq!(
            (
                sim.config.bus,
                sim.config.bus_missing,
                sim.config.bus_corrupt_every,
                sim.config.line_noise_every,
                sim.config.end_tick
            ),
            (
                Some(hexapod_dynamixel::Protocol::V2),
                vec![7],
                Some(500),
                None,
                Some(u64::MAX)
            ),
            "line noise on a bus corrupts servo answers"
        );
        let link: Service<hexapod_link::config::LinkConfig> =
            read_back(spec(TaskKind::Link), &on_bus);
        assert_eq!(link.config.line.bus_policy, FaultPolicy::Stop);
        assert_eq!(
            link.config.line.robot.as_deref(),
            Some(Path::new("servos.toml"))
        );
        assert!(!link.config.paced_by_launcher);
        let input: Service<hexapod_input::task::InputConfig> =
            read_back(spec(TaskKind::Input), &on_bus);
        assert_eq!(input.config.end_tick, Some(u64::MAX));
        assert_eq!(input.clock, Clock::new(0.01, Pace::RealTime));
    }
}
