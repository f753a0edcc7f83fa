//! The link over a Dynamixel bus as a task ([`hexapod_task`]): one task on one thread, since a
//! bus answers only when asked ([`crate::bus_line`] holds the bus's rules). It starts the
//! servos (waiting for every one to answer), takes the servo stage's last Joints when it is a
//! restart, and then, for each Joints, writes its goals and answers with a Status. Lockstep:
//! the servos are read at once after each write, the next tick's Feedback, and a tick's goals
//! wait while the launcher is behind ([`crate::pace`]). Real time: the servos are read once a
//! period, goals go out as Joints come, and without Joints for the watchdog's time the torque
//! goes off. A bus silent past its stale stop turns the torque off and ends the link
//! ([`Fatal`]: it would only come back).

use core::time::Duration;

use hexapod_clock::Clock;
use hexapod_dynamixel::Line;
use hexapod_ipc_types::{self as msg, ServiceState, Source, topics};
use hexapod_task::{Context, Fatal, Next, Task, TaskError, Wiring};

use crate::bus_line::{BusLine, NamedFault, ServoChange};
use crate::pace;
use crate::task::BUS_WIRING;

/// How long start-up waits for every servo to answer (a simulator serves its bus once the
/// graph is up).
pub const START_WAIT: Duration = Duration::from_secs(10);
/// How often start-up asks the servos again.
const START_RETRY: Duration = Duration::from_millis(50);
/// How long a starting link waits for the servo stage's last Joints (a restart's).
pub const RESUME_WAIT: Duration = Duration::from_millis(300);

/// What the bus task is told.
#[derive(Clone, Copy, Debug)]
pub struct BusTimes {
    /// Real time: without Joints for this long, torque off.
    pub watchdog: Duration,
    /// Stale this long: torque off, and the link stops.
    pub stale_stop: Duration,
}

/// Where the task is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Asking every servo to answer, since this time, ns; whether the wait was reported.
    Starting { since_ns: Option<u64>, warned: bool },
    /// Torque on; waiting for the servo stage's last Joints since this time, ns.
    Resuming { since_ns: u64 },
    /// Driving.
    Running,
}

/// A silent bus: when its Feedback turned stale, and the stop that follows.
struct Silence {
    since_ns: Option<u64>,
    /// The stop, in reads and by the clock (a run driven by its inputs counts reads only).
    stop_reads: u32,
    stop: Duration,
}

/// The link over a servo bus, as a task.
pub struct BusTask<L: Line> {
    bus: BusLine,
    line: L,
    clock: Clock,
    /// Lockstep: hold a tick's goals while the launcher is behind.
    paced: bool,
    watchdog: Duration,
    silence: Silence,
    phase: Phase,
    /// Joints taken but not yet written (a restart's resumed tick, or a tick held for the
    /// launcher).
    held: Option<msg::Joints>,
    /// The newest tick the launcher has drained.
    recorded: Option<u64>,
    next_read_ns: u64,
    last_joints_ns: u64,
    last_tick: u64,
    /// How long the last read of the servos took, ns: a tick's bus time is its goals' write
    /// and the read of the state they answer.
    read_ns: u64,
    fb: msg::Feedback,
}

impl<L: Line> BusTask<L> {
    /// The link driving `bus` over `line` on the run's `clock`; `paced`: kept to the
    /// launcher's progress (lockstep only).
    pub fn new(bus: BusLine, line: L, clock: Clock, paced: bool, times: BusTimes) -> BusTask<L> {
        let period_s = clock.period_s();
        BusTask {
            bus,
            line,
            clock,
            paced,
            watchdog: times.watchdog,
            silence: Silence {
                since_ns: None,
                stop_reads: (times.stale_stop.as_secs_f64() / period_s).ceil() as u32,
                stop: times.stale_stop,
            },
            phase: Phase::Starting {
                since_ns: None,
                warned: false,
            },
            held: None,
            recorded: None,
            next_read_ns: 0,
            last_joints_ns: 0,
            last_tick: 0,
            read_ns: 0,
            fb: msg::Feedback::default(),
        }
    }

    /// The bus (its counts, its servos' state).
    pub fn bus(&self) -> &BusLine {
        &self.bus
    }

    /// Torque off, whatever ended the task: the last thing its process does.
    pub fn release(&mut self) -> std::io::Result<()> {
        self.bus.release(&mut self.line)
    }

    /// Start-up: every servo asked until all answer well, or the start wait is over.
    fn start(
        &mut self,
        ctx: &Context<'_>,
        since: Option<u64>,
        warned: bool,
    ) -> Result<Next, TaskError> {
        let now = ctx.now_ns();
        let since_ns = since.unwrap_or(now);
        match self.bus.start(&mut self.line)? {
            Ok(()) => {
                tracing::info!(evented = true, "torque on: 18 servos hold their goals");
                // As an Event too: the console says it while it owns the terminal.
                ctx.publish(
                    topics::EVENT,
                    msg::Event::new(
                        0,
                        msg::EventKind::Torque,
                        Source::Link,
                        1,
                        "torque on: 18 servos hold their goals",
                    ),
                )?;
                self.phase = Phase::Resuming { since_ns: now };
                Ok(Next::Sleep(Duration::ZERO))
            }
            Err(faults) if elapsed(now, since_ns) < START_WAIT && ctx.running() => {
                // Half-way through the wait, once: who is keeping the start waiting.
                let warn = !warned && elapsed(now, since_ns) > START_WAIT / 2;
                if warn {
                    tracing::warn!("{}", in_short(&faults));
                }
                self.phase = Phase::Starting {
                    since_ns: Some(since_ns),
                    warned: warned || warn,
                };
                Ok(Next::Sleep(START_RETRY))
            }
            Err(faults) => {
                self.send_changes(ctx, 0)?;
                Err(Box::new(Fatal(format!(
                    "{} servo(s) did not answer well at start: {}",
                    faults.len(),
                    in_short(&faults)
                ))))
            }
        }
    }

    /// A restarted link is handed the servo stage's last Joints: the run goes on from its tick.
    /// A new run has none, and starts with Feedback(0).
    fn resume(&mut self, ctx: &Context<'_>, since_ns: u64) -> Result<Next, TaskError> {
        let now = ctx.now_ns();
        if let Some(j) = ctx.try_recv(topics::JOINTS)? {
            self.held = Some(j);
        } else if elapsed(now, since_ns) < RESUME_WAIT {
            return Ok(Next::Wait);
        } else {
            self.read_ns = self.publish_feedback(ctx)?;
        }
        self.phase = Phase::Running;
        self.next_read_ns = now + self.clock.period_ns();
        self.last_joints_ns = now;
        Ok(Next::Wait)
    }

    /// A pass of the running link: the Joints that came, each written and answered; then, in
    /// real time, the watchdog and the read of the period.
    fn drive(&mut self, ctx: &Context<'_>) -> Result<Next, TaskError> {
        if self.paced {
            while let Some(p) = ctx.try_recv(topics::RECORDED)? {
                self.recorded = self.recorded.max(Some(p.stamp.tick));
            }
        }
        loop {
            let joints = match self.held.take() {
                Some(j) => j,
                None => match ctx.try_recv(topics::JOINTS)? {
                    Some(j) => j,
                    None => break,
                },
            };
            if self.paced && !pace::may_send(joints.stamp.tick, self.recorded) {
                self.held = Some(joints);
                return Ok(Next::Sleep(pace::POLL));
            }
            let received_ns = ctx.now_ns();
            self.last_joints_ns = received_ns;
            self.last_tick = joints.stamp.tick;
            self.bus.goals(&mut self.line, &joints)?;
            let write_ns = ctx.now_ns().saturating_sub(received_ns);
            if !self.clock.ticks_by_time() {
                self.read_ns = self.publish_feedback(ctx)?;
            }
            let status = status_of(&self.bus, joints.stamp.tick, write_ns + self.read_ns);
            ctx.publish_at(topics::STATUS, status, received_ns)?;
        }
        if self.clock.ticks_by_time() {
            let now = ctx.now_ns();
            if elapsed(now, self.last_joints_ns) > self.watchdog && self.bus.torque_on() {
                tracing::warn!(
                    evented = true,
                    "no Joints for {:?}: torque off",
                    self.watchdog
                );
                self.bus.watchdog(&mut self.line)?;
                ctx.publish(
                    topics::EVENT,
                    msg::Event::new(
                        self.last_tick,
                        msg::EventKind::Torque,
                        Source::Link,
                        0,
                        "no Joints: torque off (the watchdog)",
                    ),
                )?;
            }
            if now >= self.next_read_ns {
                self.next_read_ns += self.clock.period_ns();
                self.read_ns = self.publish_feedback(ctx)?;
            }
        }
        Ok(Next::Wait)
    }

    /// Reads the servos and publishes their Feedback, and the servos whose answers changed as
    /// Events; a fault under the Stop policy, or a bus silent past its stop, ends the link.
    /// Returns how long the read took, ns.
    fn publish_feedback(&mut self, ctx: &Context<'_>) -> Result<u64, TaskError> {
        let start = ctx.now_ns();
        let read = self.bus.feedback(&mut self.line, &mut self.fb)?;
        let took = ctx.now_ns().saturating_sub(start);
        let tick = self.fb.stamp.tick;
        self.send_changes(ctx, tick)?;
        if let Err(faults) = read {
            return Err(Box::new(Fatal(format!(
                "a servo fault stops the link: {}",
                faults[0]
            ))));
        }
        let (change, stop) = self.after_read(ctx.now_ns(), tick);
        if let Some(e) = change {
            ctx.publish(topics::EVENT, e)?;
        }
        if stop {
            self.bus.release(&mut self.line)?;
            return Err(Box::new(Fatal(format!(
                "the servo bus has been silent for {} reads ({:.1} s or more): torque off",
                self.bus.silent_reads(),
                self.silence.stop.as_secs_f64()
            ))));
        }
        ctx.publish(topics::FEEDBACK, self.fb)?;
        Ok(took)
    }

    /// After a read: the Event of a change (stale, fresh), and whether the stop is due.
    fn after_read(&mut self, now_ns: u64, tick: u64) -> (Option<msg::Event>, bool) {
        let reads = self.bus.silent_reads();
        match (self.silence.since_ns, self.bus.stale()) {
            (None, true) => {
                self.silence.since_ns = Some(now_ns);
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
                    elapsed(now_ns, since),
                    self.silence.stop,
                    u64::from(reads),
                    u64::from(self.silence.stop_reads),
                );
                (None, due)
            }
            (Some(_), false) => {
                self.silence.since_ns = None;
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

    /// Each servo that began to fail or recovered since the last call: an Event (ServoFault
    /// or ServoRecovered, the servo's ID as its value) at `tick`, and a log line that says it
    /// was sent as one. A servo that stays silent is counted in the Status every tick, not
    /// repeated.
    fn send_changes(&mut self, ctx: &Context<'_>, tick: u64) -> Result<(), TaskError> {
        let changes = self.bus.take_changes();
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
            ctx.publish(
                topics::EVENT,
                msg::Event::new(tick, kind, Source::Link, i64::from(c.id()), &text),
            )?;
        }
        Ok(())
    }
}

impl<L: Line> Task for BusTask<L> {
    fn wiring(&self) -> Wiring {
        Wiring {
            idle: hexapod_task::Idle::After(if self.clock.ticks_by_time() {
                self.clock.wake_every().min(self.watchdog)
            } else {
                self.watchdog
            }),
            ..BUS_WIRING
        }
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        match self.phase {
            Phase::Starting { since_ns, warned } => self.start(ctx, since_ns, warned),
            Phase::Resuming { since_ns } => self.resume(ctx, since_ns),
            Phase::Running => self.drive(ctx),
        }
    }
}

/// The time from `since_ns` to `now_ns`.
fn elapsed(now_ns: u64, since_ns: u64) -> Duration {
    Duration::from_nanos(now_ns.saturating_sub(since_ns))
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
