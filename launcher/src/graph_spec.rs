//! The graph's shape, written once: each service's binary, source, restart rule, CPU class, the
//! topics it publishes, waits on and reads, and how its command line is built. `hexapod run` and
//! `hexapod replay --graph` derive from this table the processes they start, where they run, the
//! start barrier (how many subscribers each topic must have before the vehicle's first tick) and
//! the recorder's channel list.

use hexapod_clock::{Clock, Pace};
use std::path::Path;

use hexapod_ipc_types::Source;
use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_runtime::graph::{Graph, GraphError};

/// Where a service runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CpuClass {
    /// The control path's CPUs: the tick's chain (and the simulated vehicle, whose clock must
    /// not wait for the recorder's compression; a real vehicle has its own computer).
    Control,
    /// The other CPUs: the input, the console and the recorder.
    Other,
}

/// What the services' command lines are built from: one run's settings.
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
    /// A servo bus: its protocol's name (`dynamixel1`, `dynamixel2`), the robot's servo map,
    /// and the fault policy's name (`hold`, `stop`).
    pub bus: Option<(&'static str, &'a Path, &'static str)>,
    /// Test aid, on a simulated servo bus: servos on the map but not on the line.
    pub missing_servos: &'a [u8],
    /// On a servo bus: when its Feedback is stale, and when its drives go off.
    pub stale: crate::graph_config::StaleLimits,
}

/// One service of the graph.
#[derive(Clone, Copy, Debug)]
pub struct ServiceSpec {
    /// Its binary, next to `hexapod`.
    pub binary: &'static str,
    /// Its source code in every Stamp and Event.
    pub source: Source,
    /// Whether the supervision policy may restart it (the vehicle is never restarted).
    pub restartable: bool,
    /// Whether the run needs it: a service that is not (the Foxglove view) may exit, with an
    /// event, while the run goes on, and the start barrier does not wait for it.
    pub essential: bool,
    /// Where it runs.
    pub cpu: CpuClass,
    /// Its SCHED_FIFO priority in real-time mode (none: normal scheduling).
    pub rt_priority: Option<u8>,
    /// Topics it publishes.
    pub publishes: &'static [AnyTopic],
    /// Topics it waits on (a subscriber that wakes it).
    pub subscribes: &'static [AnyTopic],
    /// Topics it reads without waiting.
    pub reads: &'static [AnyTopic],
    /// Its command line for a run.
    pub args: fn(&Launch<'_>) -> Vec<String>,
}

impl ServiceSpec {
    /// Whether it has a port on `topic` that counts as a subscriber.
    pub fn listens_to(&self, topic: AnyTopic) -> bool {
        self.subscribes.contains(&topic) || self.reads.contains(&topic)
    }
}

fn flag(on: bool, name: &str) -> Option<String> {
    on.then(|| name.to_owned())
}

/// The run's pace on a service's command line (its period goes as `--dt`).
fn pace_flag(clock: &Clock) -> Option<String> {
    flag(clock.pace() == Pace::Lockstep, "--lockstep")
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The simulated vehicle, at the far end of the pseudo-terminal (only when there is no real
/// vehicle).
pub const SIM: ServiceSpec = ServiceSpec {
    binary: "hexapod-sim",
    source: Source::Sim,
    restartable: false,
    essential: true,
    cpu: CpuClass::Control,
    rt_priority: Some(50),
    publishes: hexapod_sim::task::WIRING.publishes,
    subscribes: hexapod_sim::task::WIRING.subscribes,
    reads: hexapod_sim::task::WIRING.reads,
    args: |l| {
        let mut a = vec![
            "--scenario".into(),
            path(l.scenario),
            "--dt".into(),
            l.clock.period_s().to_string(),
            "--pty-path-file".into(),
            path(l.pty_file),
            "--start-file".into(),
            path(l.start_file),
            "--end-tick".into(),
            l.end_tick.to_string(),
        ];
        a.extend(pace_flag(&l.clock));
        if let Some((protocol, robot, _)) = l.bus {
            a.extend([
                "--bus".into(),
                protocol.into(),
                "--robot".into(),
                path(robot),
            ]);
            for id in l.missing_servos {
                a.extend(["--bus-missing".into(), id.to_string()]);
            }
            // Line noise on a servo bus: every Nth servo answer corrupted.
            if let Some(n) = l.line_noise_every {
                a.extend(["--bus-corrupt-every".into(), n.to_string()]);
            }
        } else if let Some(n) = l.line_noise_every {
            a.extend(["--line-noise-every".into(), n.to_string()]);
        }
        a
    },
};

/// The SCHED_FIFO priority of the launcher's machine-stall probe in real-time mode: above every
/// service, so that a late probe is never the stack's doing.
pub const STALL_PROBE_RT_PRIORITY: u8 = 90;

/// The link driver: the serial line to the vehicle.
pub const LINK: ServiceSpec = ServiceSpec {
    binary: "hexapod-link",
    source: Source::Link,
    restartable: true,
    essential: true,
    cpu: CpuClass::Control,
    rt_priority: Some(80),
    // Events: a servo bus's servos that fail or recover.
    publishes: &[
        topics::FEEDBACK.erased(),
        topics::STATUS.erased(),
        topics::EVENT.erased(),
    ],
    subscribes: &[topics::JOINTS.erased()],
    reads: &[],
    args: |l| {
        let mut a = vec![
            "--device".into(),
            l.device.to_owned(),
            "--baud".into(),
            l.baud.to_string(),
            "--vehicle".into(),
            path(l.vehicle),
        ];
        a.extend(pace_flag(&l.clock));
        // The launcher is part of lockstep's loop (it records every topic): hexapod_link::pace.
        a.extend(flag(!l.clock.ticks_by_time(), "--paced-by-launcher"));
        if let Some((protocol, robot, policy)) = l.bus {
            a.extend([
                "--protocol".into(),
                protocol.into(),
                "--robot".into(),
                path(robot),
                "--dt".into(),
                l.clock.period_s().to_string(),
                "--bus-policy".into(),
                policy.into(),
                "--stale-ticks".into(),
                l.stale.ticks.to_string(),
                "--stale-stop-s".into(),
                l.stale.stop_s.to_string(),
            ]);
        }
        a
    },
};

/// The planner: Feedback and Command to Plan.
pub const PLANNER: ServiceSpec = ServiceSpec {
    binary: "hexapod-planner",
    source: Source::Planner,
    restartable: true,
    essential: true,
    cpu: CpuClass::Control,
    rt_priority: Some(70),
    // The task's own wiring, declared once (hexapod_planner::task).
    publishes: hexapod_planner::task::WIRING.publishes,
    subscribes: hexapod_planner::task::WIRING.subscribes,
    reads: hexapod_planner::task::WIRING.reads,
    args: |l| {
        let mut a = vec![
            "--vehicle".into(),
            path(l.vehicle),
            "--dt".into(),
            l.clock.period_s().to_string(),
        ];
        a.extend(pace_flag(&l.clock));
        a
    },
};

/// The servo: Plan and Feedback to Joints.
pub const SERVO: ServiceSpec = ServiceSpec {
    binary: "hexapod-servo",
    source: Source::Servo,
    restartable: true,
    essential: true,
    cpu: CpuClass::Control,
    rt_priority: Some(60),
    publishes: hexapod_servo::task::WIRING.publishes,
    subscribes: hexapod_servo::task::WIRING.subscribes,
    reads: hexapod_servo::task::WIRING.reads,
    args: |l| vec!["--vehicle".into(), path(l.vehicle)],
};

/// The input service: the scenario's timeline, the gamepad and the console's keys to Command.
/// (It waits on Feedback in lockstep and only reads it in real time; either is one port.)
pub const INPUT: ServiceSpec = ServiceSpec {
    binary: "hexapod-input",
    source: Source::Input,
    restartable: true,
    essential: true,
    cpu: CpuClass::Other,
    rt_priority: None,
    // Its wiring when inputs make the ticks (on a real-time clock it only reads the Feedback:
    // either is one port).
    publishes: hexapod_input::task::WIRING.publishes,
    subscribes: hexapod_input::task::WIRING.subscribes,
    reads: hexapod_input::task::WIRING.reads,
    args: |l| {
        let mut a = vec![
            "--scenario".into(),
            path(l.scenario),
            "--vehicle".into(),
            path(l.vehicle),
            "--dt".into(),
            l.clock.period_s().to_string(),
            "--end-tick".into(),
            l.end_tick.to_string(),
        ];
        if let Some(p) = l.operator {
            a.extend(["--operator".into(), path(p)]);
        }
        a.extend(flag(l.gamepad, "--gamepad"));
        a.extend(pace_flag(&l.clock));
        a
    },
};

/// The operator console: the one service that keeps the terminal.
pub const DISPLAY: ServiceSpec = ServiceSpec {
    binary: "hexapod-display",
    source: Source::Display,
    restartable: true,
    essential: true,
    cpu: CpuClass::Other,
    rt_priority: None,
    publishes: hexapod_display::task::WIRING.publishes,
    subscribes: hexapod_display::task::WIRING.subscribes,
    reads: hexapod_display::task::WIRING.reads,
    args: |l| {
        let mut a = vec![
            "--vehicle".into(),
            path(l.vehicle),
            "--dt".into(),
            l.clock.period_s().to_string(),
        ];
        if let Some(end) = l.script_end_tick {
            a.extend(["--script-end-tick".into(), end.to_string()]);
        }
        a
    },
};

/// The Foxglove live view: a reader of every topic, like the console; not essential (a port it
/// cannot bind ends it, not the run).
pub const FOXGLOVE: ServiceSpec = ServiceSpec {
    binary: "hexapod-foxglove",
    source: Source::Foxglove,
    restartable: false,
    essential: false,
    cpu: CpuClass::Other,
    rt_priority: None,
    publishes: hexapod_foxglove::task::WIRING.publishes,
    subscribes: hexapod_foxglove::task::WIRING.subscribes,
    reads: hexapod_foxglove::task::WIRING.reads,
    args: |l| {
        let mut a = vec![
            "--vehicle".into(),
            path(l.vehicle),
            "--bind".into(),
            l.foxglove.unwrap_or(DEFAULT_FOXGLOVE_BIND).to_owned(),
        ];
        a.extend(flag(l.foxglove_network_teleop, "--network-teleop"));
        if l.simulated {
            a.extend(["--simulated".into(), "--scenario".into(), path(l.scenario)]);
        }
        a
    },
};

/// Where the Foxglove view serves unless told: localhost only, so no port is open to the
/// network without the user asking.
pub const DEFAULT_FOXGLOVE_BIND: &str = "127.0.0.1:8765";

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

/// The services of a run, in start order (the simulator first: it opens the line the link
/// needs; the console last). Stopped in reverse.
pub fn services(simulated: bool, console: bool, foxglove: bool) -> Vec<&'static ServiceSpec> {
    let mut list = Vec::new();
    if simulated {
        list.push(&SIM);
    }
    list.extend([&LINK, &PLANNER, &SERVO, &INPUT]);
    if foxglove {
        list.push(&FOXGLOVE);
    }
    if console {
        list.push(&DISPLAY);
    }
    list
}

/// Every topic someone in the graph (any service of the table, or the launcher) publishes, in
/// recording order: the recorder's channels. A run without the console or the simulator still
/// has their channels, empty, so every recording has the same layout.
pub fn recorded_topics() -> Vec<AnyTopic> {
    let table = services(true, true, true);
    topics::ALL
        .into_iter()
        .filter(|t| LAUNCHER_PUBLISHES.contains(t) || table.iter().any(|s| s.publishes.contains(t)))
        .collect()
}

/// What the launcher reads: the summary's topics, and every recorded one when it records.
pub fn launcher_reads(recording: bool) -> Vec<AnyTopic> {
    if recording {
        recorded_topics()
    } else {
        topics::ALL
            .into_iter()
            .filter(|t| SUMMARY_READS.contains(t))
            .collect()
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
        COMMAND, FEEDBACK, PLAN, JOINTS, KEY, EVENT, STATUS, TRUTH, TELEOP
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(b: &[(AnyTopic, usize)], t: AnyTopic) -> usize {
        b.iter().find(|(x, _)| *x == t).map_or(0, |(_, n)| *n)
    }

    #[test]
    fn every_topic_a_service_listens_to_is_published_by_one() {
        let all = services(true, true, true);
        for s in &all {
            for t in s.subscribes.iter().chain(s.reads) {
                assert!(
                    LAUNCHER_PUBLISHES.contains(t) || all.iter().any(|p| p.publishes.contains(t)),
                    "{} listens to {} that nobody publishes",
                    s.binary,
                    t.name
                );
            }
        }
    }

    #[test]
    fn the_barrier_counts_every_listener_of_the_control_path() {
        // Recorded run without the console: Feedback has the planner, the servo, the input and
        // the recorder; Command the planner and the recorder; Plan the servo, the input (its
        // odometry, for the Vertut assignment) and the recorder.
        let b = barrier(&services(true, false, false), &launcher_reads(true));
        assert_eq!(count(&b, topics::FEEDBACK.erased()), 4);
        assert_eq!(count(&b, topics::COMMAND.erased()), 2);
        assert_eq!(count(&b, topics::PLAN.erased()), 3);
        assert_eq!(count(&b, topics::JOINTS.erased()), 2);
        // Unrecorded, Command has only the planner.
        let b = barrier(&services(true, false, false), SUMMARY_READS);
        assert_eq!(count(&b, topics::COMMAND.erased()), 1);
        // The console reads five topics more; the Foxglove view is not waited for.
        let b = barrier(&services(true, true, true), SUMMARY_READS);
        assert_eq!(count(&b, topics::FEEDBACK.erased()), 5);
        assert_eq!(b, barrier(&services(true, true, false), SUMMARY_READS));
    }

    #[test]
    fn the_recorder_records_every_topic() {
        assert_eq!(recorded_topics(), topics::ALL.to_vec());
        assert_eq!(launcher_reads(false).len(), SUMMARY_READS.len());
    }

    #[test]
    fn the_command_lines_carry_the_run_settings() {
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
        };
        assert_eq!(
            (FOXGLOVE.args)(&l).join(" "),
            "--vehicle v.toml --bind 127.0.0.1:9000 --simulated --scenario s.toml"
        );
        assert_eq!(
            (SIM.args)(&l).join(" "),
            "--scenario s.toml --dt 0.001 --pty-path-file pty --start-file start --end-tick 42 --lockstep --line-noise-every 7"
        );
        assert_eq!(
            (LINK.args)(&l).join(" "),
            "--device /dev/pts/9 --baud 115200 --vehicle v.toml --lockstep --paced-by-launcher"
        );
        let on_bus = Launch {
            bus: Some(("dynamixel2", Path::new("servos.toml"), "stop")),
            missing_servos: &[7],
            line_noise_every: None,
            ..l
        };
        assert_eq!(
            (SIM.args)(&Launch {
                line_noise_every: Some(500),
                ..on_bus
            })
            .join(" "),
            "--scenario s.toml --dt 0.001 --pty-path-file pty --start-file start --end-tick 42 --lockstep --bus dynamixel2 --robot servos.toml --bus-missing 7 --bus-corrupt-every 500",
            "line noise on a bus corrupts servo answers"
        );
        assert_eq!(
            (SIM.args)(&on_bus).join(" "),
            "--scenario s.toml --dt 0.001 --pty-path-file pty --start-file start --end-tick 42 --lockstep --bus dynamixel2 --robot servos.toml --bus-missing 7"
        );
        assert_eq!(
            (LINK.args)(&on_bus).join(" "),
            "--device /dev/pts/9 --baud 115200 --vehicle v.toml --lockstep --paced-by-launcher --protocol dynamixel2 --robot servos.toml --dt 0.001 --bus-policy stop --stale-ticks 3 --stale-stop-s 0.5"
        );
        assert_eq!(
            (INPUT.args)(&l).join(" "),
            "--scenario s.toml --vehicle v.toml --dt 0.001 --end-tick 42 --lockstep"
        );
        assert!(
            services(false, false, false)
                .iter()
                .all(|s| s.binary != "hexapod-sim")
        );
    }
}
