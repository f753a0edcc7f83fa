//! `hexapod-link` with `protocol = "dynamixel1"` or `"dynamixel2"`: the link over a Dynamixel bus
//! (`hexapod_link::bus_line` holds the rules). One thread: a bus answers only when asked.
//! Lockstep: each Joints' goals go out and the servos are read at once, the next tick's
//! Feedback. Real time: the servos are read once a period, and goals go out as Joints come.

use std::path::Path;
use std::time::{Duration, Instant};

use hexapod_clock::Clock;
use hexapod_dynamixel::{SerialLine, ServoMap};
use hexapod_ipc_types::{self as msg, ServiceState, Source, topics};
use hexapod_link::bus_line::{BusLine, NamedFault, ServoChange};
use hexapod_link::config::LinkConfig;
use hexapod_link::pace;
use hexapod_link::task::BUS_WIRING;
use hexapod_runtime::{Fatal, Next, Node, Publisher, Trigger, Wait as _, monotonic_ns};
use hexapod_task::Declared;
use hexapod_vehicle::{LegKinematics, Vehicle};

/// How long start-up waits for every servo to answer (a simulator serves its bus once the
/// graph is up).
const START_WAIT: Duration = Duration::from_secs(10);
/// How long each servo's answer is waited for in real time (a USB adapter's latency timer
/// can add 16 ms: `hexapod doctor` checks it).
const ANSWER_TIMEOUT: Duration = Duration::from_millis(20);
/// A run whose ticks come from its inputs: what a tick computes may not depend on how fast the
/// machine is, so an answer that is only late is waited for; only a servo that is not there
/// times out.
const DRIVEN_ANSWER_TIMEOUT: Duration = Duration::from_secs(1);
/// How long a starting link waits for the servo stage's last Joints (a restart's).
const RESUME_WAIT: Duration = Duration::from_millis(300);

/// A silent bus: when its Feedback turned stale, and the stop that follows.
struct Silence {
    since: Option<Instant>,
    /// The stop, in reads and by the clock (a run driven by its inputs counts reads only).
    stop_reads: u32,
    stop: Duration,
    clock: Clock,
}

impl Silence {
    /// After a read: the Event of a change (stale, fresh), and whether the stop is due.
    fn after_read(&mut self, bus: &BusLine, tick: u64) -> (Option<msg::Event>, bool) {
        let reads = bus.silent_reads();
        match (self.since, bus.stale()) {
            (None, true) => {
                self.since = Some(Instant::now());
                tracing::warn!(
                    evented = true,
                    "the servo bus is silent: no servo has answered for {reads} reads; Feedback is stale and the planner holds"
                );
                let e = msg::Event::new(
                    tick,
                    msg::EventKind::FeedbackStale,
                    Source::Link,
                    i64::from(reads),
                    "servo bus silent: feedback stale, holding",
                );
                (Some(e), false)
            }
            (Some(since), true) => {
                let due = self.clock.passed(
                    since.elapsed(),
                    self.stop,
                    u64::from(reads),
                    u64::from(self.stop_reads),
                );
                (None, due)
            }
            (Some(_), false) => {
                self.since = None;
                tracing::info!(evented = true, "the servo bus answers again");
                let e = msg::Event::new(
                    tick,
                    msg::EventKind::FeedbackFresh,
                    Source::Link,
                    0,
                    "servo bus answers again",
                );
                (Some(e), false)
            }
            (None, false) => (None, false),
        }
    }
}

fn log(faults: &[NamedFault]) {
    tracing::warn!("{}", in_short(faults));
}

/// Faults in a few words: each servo's, or, when many servos share one fault (a bus that is
/// silent as a whole), the count and the fault once.
fn in_short(faults: &[NamedFault]) -> String {
    match faults {
        [] => "no fault".to_owned(),
        [first, rest @ ..] if rest.len() >= 3 && rest.iter().all(|f| f.fault == first.fault) => {
            format!("{} servos: {}", faults.len(), first.fault)
        }
        _ => faults
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("; "),
    }
}

/// Each servo that began to fail or recovered since the last call: an Event (ServoFault or
/// ServoRecovered, the servo's ID as its value) at `tick`, and a log line that says it was
/// sent as one. A servo that stays silent is counted in the Status every tick, not repeated.
fn send_changes(
    bus: &mut BusLine,
    events: &Publisher<msg::Event>,
    tick: u64,
) -> anyhow::Result<()> {
    let changes = bus.take_changes();
    // Many servos changing at once (a bus silent as a whole, or back): one line says it.
    let many = changes.len() > 3;
    if many {
        let failed: Vec<NamedFault> = changes
            .iter()
            .filter_map(|c| match c {
                ServoChange::Failed(f) => Some(f.clone()),
                ServoChange::Recovered { .. } => None,
            })
            .collect();
        let recovered = changes.len() - failed.len();
        if !failed.is_empty() {
            tracing::warn!(evented = true, "{}", in_short(&failed));
        }
        if recovered > 0 {
            tracing::info!(evented = true, "{recovered} servos answer again");
        }
    }
    for c in changes {
        let kind = match &c {
            ServoChange::Failed(_) => {
                if !many {
                    tracing::warn!(evented = true, servo = c.id(), "{c}");
                }
                msg::EventKind::ServoFault
            }
            ServoChange::Recovered { .. } => {
                if !many {
                    tracing::info!(evented = true, servo = c.id(), "{c}");
                }
                msg::EventKind::ServoRecovered
            }
        };
        let text = c.to_string();
        events.publish(msg::Event::new(
            tick,
            kind,
            Source::Link,
            i64::from(c.id()),
            &text,
        ))?;
    }
    Ok(())
}

/// Runs the link until the graph stops.
pub fn run(
    a: &LinkConfig,
    robot: &Path,
    clock: Clock,
    declared: Option<&Declared>,
) -> anyhow::Result<()> {
    if let Some(d) = declared {
        hexapod_task::conforms(&[BUS_WIRING], d)?;
    }
    let vehicle = Vehicle::load(&a.vehicle)?;
    let limits = *vehicle.legs()[0].limits();
    let map = ServoMap::load(robot, limits.names)?;
    let problems = map.check_limits(limits.min, limits.max, limits.names);
    anyhow::ensure!(
        problems.is_empty(),
        "servo map {}:\n  {}",
        robot.display(),
        problems.join("\n  ")
    );
    let mut line = SerialLine::open(&a.device, a.baud)
        .map_err(|e| anyhow::anyhow!("serial device {}: {e}", a.device))?;
    let watchdog = Duration::from_secs_f64(a.watchdog_s);
    let stale_stop = Duration::from_secs_f64(a.stale_stop_s);
    let node = Node::join("link", Source::Link)?;
    let joints = node.subscriber(topics::JOINTS)?;
    let feedback = node.publisher(topics::FEEDBACK)?;
    let status = node.publisher(topics::STATUS)?;
    let events = node.publisher(topics::EVENT)?;
    let recorded_by_launcher = node.reader(topics::RECORDED)?;
    let launcher = a.paced_by_launcher.then_some(&recorded_by_launcher);
    let period = Duration::from_secs_f64(clock.period_s());
    let timeout = if clock.ticks_by_time() {
        ANSWER_TIMEOUT
    } else {
        DRIVEN_ANSWER_TIMEOUT
    };
    let mut bus = BusLine::new(map, vehicle, a.bus_policy, timeout).stale_after(a.stale_ticks);
    let mut silence = Silence {
        since: None,
        stop_reads: (stale_stop.as_secs_f64() / period.as_secs_f64()).ceil() as u32,
        stop: stale_stop,
        clock,
    };
    let started = Instant::now();
    let mut warned = false;
    loop {
        match bus.start(&mut line)? {
            Ok(()) => break,
            Err(faults) if started.elapsed() < START_WAIT && node.running() => {
                // Half-way through the wait, once: who is keeping the start waiting.
                if !warned && started.elapsed() > START_WAIT / 2 {
                    warned = true;
                    log(&faults);
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(faults) => {
                send_changes(&mut bus, &events, 0)?;
                return Err(Fatal(format!(
                    "{} servo(s) did not answer well at start: {}",
                    faults.len(),
                    in_short(&faults)
                ))
                .into());
            }
        }
    }
    tracing::info!(evented = true, "torque on: 18 servos hold their goals");
    // As an Event too: the console says it while it owns the terminal.
    events.publish(msg::Event::new(
        0,
        msg::EventKind::Torque,
        Source::Link,
        1,
        "torque on: 18 servos hold their goals",
    ))?;
    let mut fb = msg::Feedback::default();
    // A restarted link is handed the servo stage's last Joints: the run goes on from its
    // tick. A new run has none, and starts with Feedback(0).
    let mut held: Option<msg::Joints> = None;
    if joints.wait(RESUME_WAIT)? {
        held = joints.try_recv()?;
    }
    // How long the last read of the servos took: a tick's bus time is its goals' write and
    // the read of the state they answer.
    let mut read_ns = 0;
    if held.is_none() {
        read_ns = publish(
            &mut bus,
            &mut line,
            &feedback,
            &events,
            &mut fb,
            &mut silence,
        )?;
    }
    let mut recorded: Option<u64> = None;
    let mut next_read = Instant::now() + period;
    let mut last_joints = Instant::now();
    let mut last_tick = 0;
    let wait = if clock.ticks_by_time() {
        period.min(watchdog)
    } else {
        watchdog
    };
    let result = node.spin(Trigger::on(&joints, wait), |_| {
        if let Some(l) = &launcher {
            while let Some(p) = l.try_recv()? {
                recorded = recorded.max(Some(p.stamp.tick));
            }
        }
        while let Some(j) = held
            .take()
            .map_or_else(|| joints.try_recv(), |j| Ok(Some(j)))?
        {
            if launcher.is_some() && !pace::may_send(j.stamp.tick, recorded) {
                held = Some(j);
                return Ok(Next::Sleep(pace::POLL));
            }
            let received_ns = monotonic_ns();
            last_joints = Instant::now();
            last_tick = j.stamp.tick;
            bus.goals(&mut line, &j)?;
            let write_ns = monotonic_ns() - received_ns;
            if !clock.ticks_by_time() {
                read_ns = publish(
                    &mut bus,
                    &mut line,
                    &feedback,
                    &events,
                    &mut fb,
                    &mut silence,
                )?;
            }
            status.publish_at(
                status_of(&bus, j.stamp.tick, write_ns + read_ns),
                received_ns,
            )?;
        }
        if clock.ticks_by_time() {
            if last_joints.elapsed() > watchdog && bus.torque_on() {
                tracing::warn!(evented = true, "no Joints for {:?}: torque off", watchdog);
                bus.watchdog(&mut line)?;
                events.publish(msg::Event::new(
                    last_tick,
                    msg::EventKind::Torque,
                    Source::Link,
                    0,
                    "no Joints: torque off (the watchdog)",
                ))?;
            }
            if Instant::now() >= next_read {
                next_read += period;
                read_ns = publish(
                    &mut bus,
                    &mut line,
                    &feedback,
                    &events,
                    &mut fb,
                    &mut silence,
                )?;
            }
        }
        Ok::<_, anyhow::Error>(Next::Wait)
    });
    // Torque off whatever ended the loop.
    bus.release(&mut line)?;
    result
}

/// Reads the servos and publishes their Feedback, and the servos whose answers changed as
/// Events; a fault under the Stop policy ends the link. Returns how long the read took, ns.
fn publish(
    bus: &mut BusLine,
    line: &mut SerialLine,
    feedback: &Publisher<msg::Feedback>,
    events: &Publisher<msg::Event>,
    fb: &mut msg::Feedback,
    silence: &mut Silence,
) -> anyhow::Result<u64> {
    let start = monotonic_ns();
    let read = bus.feedback(line, fb)?;
    let took = monotonic_ns() - start;
    send_changes(bus, events, fb.stamp.tick)?;
    if let Err(faults) = read {
        return Err(Fatal(format!("a servo fault stops the link: {}", faults[0])).into());
    }
    let (change, stop) = silence.after_read(bus, fb.stamp.tick);
    if let Some(e) = change {
        events.publish(e)?;
    }
    if stop {
        bus.release(line)?;
        return Err(Fatal(format!(
            "the servo bus has been silent for {} reads ({:.1} s or more): torque off",
            bus.silent_reads(),
            silence.stop.as_secs_f64()
        ))
        .into());
    }
    feedback.publish(*fb)?;
    Ok(took)
}

/// The Status of a tick: the bus's faults so far; `deadline_misses` counts watchdog stops.
fn status_of(bus: &BusLine, tick: u64, round_trip_ns: u64) -> msg::Status {
    let c = bus.counts();
    msg::Status {
        stamp: msg::Stamp {
            tick,
            ..msg::Stamp::default()
        },
        service: Source::Link as u32,
        state: ServiceState::Running as u32,
        restarts: 0,
        deadline_misses: c.watchdog_stops,
        dropped: c.timeouts + c.bad_checksums + c.servo_errors,
        bus_round_trip_ns: round_trip_ns,
        bus_timeouts: c.timeouts,
        bus_bad_checksums: c.bad_checksums,
        bus_servo_errors: c.servo_errors,
    }
}
