//! The planner's service tick: which Feedback gets planned, with which Command, and what the
//! planner does when a Command is late (design: docs/architecture.md, "The tick").
//!
//! The process (`hexapod-planner`) and `hexapod replay --check` both drive this one struct; the
//! shell around it only moves samples and reads the clock, which comes in here as a value.
//!
//! * Every Feedback is planned once, in order, even when two arrive together (a late vehicle
//!   catching up): each step integrates one period, as the vehicle did.
//! * A (re)started planner plans only the newest tick: what came before is the iceoryx2 history
//!   of a run already going.
//! * Back from a stall in real time, only the last [`REALTIME_BACKLOG_TICKS`] are planned.
//! * Feedback(n) is planned with Command(n). How long it is waited for is the run's [`Clock`]'s
//!   answer: as long as it takes in lockstep; in real time half a period, then the planner falls
//!   back: the last Command for a grace period, then Halt. Such a Plan is flagged
//!   [`StampFlags::NO_FRESH_COMMAND`].
//! * A stale Feedback (the vehicle silent: the link repeats its last reading) is planned as
//!   Halt, flagged [`StampFlags::STALE`] as well: nothing moves on a reading that is not one.

use std::collections::VecDeque;
use std::time::Duration;

use hexapod_clock::{Clock, InputWait};
use hexapod_ipc_types::{self as msg, StampFlags};

use crate::{Command, Plan, Planner, ipc};

/// Real time: how many ticks behind the newest Feedback are still planned after a stall.
pub const REALTIME_BACKLOG_TICKS: u64 = 2;

/// Commands kept waiting for their Feedback, at most (they come a few ticks ahead).
const QUEUE_LIMIT: usize = 64;

/// How the service ticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickConfig {
    /// The run's clock: whether a late Command is waited for or done without.
    pub clock: Clock,
    /// Without a fresh Command past its wait, keep the last one for this long, then halt.
    pub grace_s: f64,
}

/// What to do with one Feedback.
#[derive(Clone, Debug, PartialEq)]
pub enum Decision {
    /// Its Plan was written, stamped with its tick and flags (seq, source and send time are
    /// the publisher's).
    Planned,
    /// Its Command is not here yet: wait for one this long at most (`None`: as long as it
    /// takes), then decide again.
    WaitForCommand(Option<Duration>),
}

/// The planner and the Commands it has been sent.
#[derive(Clone)]
pub struct PlannerTick {
    planner: Planner,
    config: TickConfig,
    queue: VecDeque<msg::Command>,
    /// The newest Command received and when (ns, the caller's clock).
    last: Option<(msg::Command, u64)>,
    last_planned: Option<u64>,
    /// The last plan made, as the planner made it (before it was written as a Plan message).
    planned: Option<Plan>,
}

impl PlannerTick {
    /// A service tick around `planner`.
    pub fn new(planner: Planner, config: TickConfig) -> PlannerTick {
        PlannerTick {
            planner,
            config,
            queue: VecDeque::new(),
            last: None,
            last_planned: None,
            planned: None,
        }
    }

    /// A tick resumed from a checkpoint's parts ([`crate::checkpoint::restore`]).
    pub(crate) fn resumed(
        planner: Planner,
        config: TickConfig,
        queue: VecDeque<msg::Command>,
        last: Option<(msg::Command, u64)>,
        last_planned: Option<u64>,
    ) -> PlannerTick {
        PlannerTick {
            planner,
            config,
            queue,
            last,
            last_planned,
            planned: None,
        }
    }

    /// The tick between two steps, saved ([`crate::checkpoint`]): resumed by
    /// [`crate::checkpoint::restore`], it plans on exactly as this one would.
    pub fn save(&self) -> Vec<u8> {
        crate::checkpoint::save(crate::checkpoint::Parts {
            state: self.planner.state(),
            queue: &self.queue,
            last: self.last,
            last_planned: self.last_planned,
        })
    }

    /// The planner.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The last plan made, as the planner made it (the closed-loop harness judges it).
    pub fn last_plan(&self) -> Option<&Plan> {
        self.planned.as_ref()
    }

    /// A Command arrived at `now_ns`.
    pub fn command(&mut self, command: msg::Command, now_ns: u64) {
        self.last = Some((command, now_ns));
        self.queue.push_back(command);
        if self.queue.len() > QUEUE_LIMIT {
            self.queue.pop_front();
        }
    }

    /// Keeps, of the Feedback that arrived together, those to plan (in order).
    pub fn select(&self, batch: &mut Vec<msg::Feedback>) {
        // A tick is planned once: a restarted link publishes the tick it finds again.
        batch.retain(|f| self.last_planned.is_none_or(|t| f.stamp.tick > t));
        let Some(newest) = batch.last().map(|f| f.stamp.tick) else {
            return;
        };
        if self.last_planned.is_none() {
            batch.retain(|f| f.stamp.tick == newest);
        } else if let Some(backlog) = self.config.clock.backlog(REALTIME_BACKLOG_TICKS) {
            batch.retain(|f| f.stamp.tick + backlog >= newest);
        }
    }

    /// Plans `feedback`, which arrived at `arrived_ns`, into `out` (the publisher's loaned
    /// sample: the Plan is built in place), if its Command is here or its wait is over at
    /// `now_ns`. `out` is left as it was when the decision is to wait.
    pub fn step(
        &mut self,
        feedback: &msg::Feedback,
        arrived_ns: u64,
        now_ns: u64,
        out: &mut msg::Plan,
    ) -> Decision {
        let tick = feedback.stamp.tick;
        if StampFlags(feedback.stamp.flags).contains(StampFlags::STALE) {
            // The vehicle has not answered: this Feedback only repeats its last reading. No
            // new motion is planned on it; the body holds (Halt), whatever the Command.
            let command_seq = self
                .take(tick)
                .or(self.last.map(|(c, _)| c))
                .map_or(0, |c| c.stamp.seq);
            let flags = StampFlags::NO_FRESH_COMMAND
                .with(StampFlags::HALT_FALLBACK)
                .with(StampFlags::STALE);
            self.plan(feedback, &Command::HALT, command_seq, flags, out);
            return Decision::Planned;
        }
        if let Some(cmd) = self.take(tick) {
            // `hexapod replay --graph` remaking a real-time fallback plan: the Command of the
            // tick carries the fallback's flags (the input never flags a Command).
            let flags = StampFlags(cmd.stamp.flags);
            if flags.contains(StampFlags::NO_FRESH_COMMAND) {
                self.fallback_into(feedback, Some(&cmd), cmd.stamp.seq, flags, out);
                return Decision::Planned;
            }
            let command = ipc::command(&cmd);
            self.plan(feedback, &command, cmd.stamp.seq, StampFlags::NONE, out);
            return Decision::Planned;
        }
        let command_wait_ns = (self.config.clock.period_s() * 0.5e9) as u64;
        let waited_ns = now_ns.saturating_sub(arrived_ns);
        if let InputWait::Until(wait) = self.config.clock.input_wait(waited_ns, command_wait_ns) {
            return Decision::WaitForCommand(wait);
        }
        let grace_ns = (self.config.grace_s * 1e9) as u64;
        let halt = StampFlags::NO_FRESH_COMMAND.with(StampFlags::HALT_FALLBACK);
        let (command, command_seq, flags) = match self.last {
            Some((c, at)) if now_ns.saturating_sub(at) < grace_ns => {
                (ipc::command(&c), c.stamp.seq, StampFlags::NO_FRESH_COMMAND)
            }
            Some((c, _)) => (Command::HALT, c.stamp.seq, halt),
            None => (Command::HALT, 0, halt),
        };
        self.plan(feedback, &command, command_seq, flags, out);
        Decision::Planned
    }

    fn fallback_into(
        &mut self,
        feedback: &msg::Feedback,
        command: Option<&msg::Command>,
        command_seq: u64,
        flags: StampFlags,
        out: &mut msg::Plan,
    ) {
        let kept = command
            .filter(|_| !flags.contains(StampFlags::HALT_FALLBACK))
            .map_or(Command::HALT, ipc::command);
        self.plan(feedback, &kept, command_seq, flags, out);
    }

    fn plan(
        &mut self,
        feedback: &msg::Feedback,
        command: &Command,
        command_seq: u64,
        flags: StampFlags,
        out: &mut msg::Plan,
    ) {
        let plan = self.planner.step(
            &ipc::measured(feedback),
            command,
            self.config.clock.period_s(),
        );
        let stamp = msg::Stamp {
            tick: feedback.stamp.tick,
            flags: flags.0,
            ..msg::Stamp::default()
        };
        self.last_planned = Some(feedback.stamp.tick);
        ipc::write_plan(out, &plan, stamp, command_seq, feedback.stamp.seq);
        self.planned = Some(plan);
    }

    /// Takes Command(`tick`), dropping older ones.
    fn take(&mut self, tick: u64) -> Option<msg::Command> {
        while self.queue.front().is_some_and(|c| c.stamp.tick < tick) {
            self.queue.pop_front();
        }
        if self.queue.front().is_some_and(|c| c.stamp.tick == tick) {
            self.queue.pop_front()
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};

    const MS: u64 = 1_000_000;

    fn tick(lockstep: bool) -> PlannerTick {
        let vehicle = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
        PlannerTick::new(
            Planner::new(vehicle),
            TickConfig {
                clock: Clock::new(
                    0.01,
                    if lockstep {
                        hexapod_clock::Pace::Lockstep
                    } else {
                        hexapod_clock::Pace::RealTime
                    },
                ),
                grace_s: 0.25,
            },
        )
    }

    fn feedback(tick: u64, seq: u64) -> msg::Feedback {
        msg::Feedback {
            stamp: msg::Stamp {
                tick,
                seq,
                ..msg::Stamp::default()
            },
            ..msg::Feedback::default()
        }
    }

    fn command(tick: u64, seq: u64, mode: u8) -> msg::Command {
        msg::Command {
            stamp: msg::Stamp {
                tick,
                seq,
                ..msg::Stamp::default()
            },
            mode,
            ..msg::Command::default()
        }
    }

    /// Steps `t` and returns the plan it made.
    fn planned(t: &mut PlannerTick, fb: &msg::Feedback, arrived_ns: u64, now_ns: u64) -> msg::Plan {
        let mut out = msg::Plan::default();
        match t.step(fb, arrived_ns, now_ns, &mut out) {
            Decision::Planned => out,
            other => panic!("expected a plan, got {other:?}"),
        }
    }

    #[test]
    fn a_feedback_is_planned_with_the_command_of_its_own_tick() {
        let mut t = tick(true);
        t.command(command(4, 40, b'N'), 0);
        t.command(command(5, 41, b'H'), 0);
        let p = planned(&mut t, &feedback(5, 7), 0, 0);
        assert_eq!((p.stamp.tick, p.command_seq, p.feedback_seq), (5, 41, 7));
        assert_eq!(p.stamp.flags, 0);
        assert_eq!(p.mode, b'H');
    }

    #[test]
    fn a_stale_feedback_is_planned_as_halt_whatever_the_command() {
        for lockstep in [true, false] {
            let mut t = tick(lockstep);
            t.command(command(5, 41, b'D'), 0);
            let mut fb = feedback(5, 7);
            fb.stamp.flags = StampFlags::STALE.0;
            let p = planned(&mut t, &fb, 0, 0);
            assert_eq!(p.mode, b'H', "lockstep {lockstep}");
            let flags = StampFlags(p.stamp.flags);
            assert!(flags.contains(StampFlags::STALE.with(StampFlags::HALT_FALLBACK)));
            assert_eq!(p.command_seq, 41);
            // Fresh again: the operator's Command is planned as before.
            t.command(command(6, 42, b'D'), 0);
            let p = planned(&mut t, &feedback(6, 8), 0, 0);
            assert_eq!((p.mode, p.stamp.flags), (b'D', 0));
        }
    }

    #[test]
    fn lockstep_waits_for_a_late_command_however_long_it_takes() {
        let mut t = tick(true);
        assert_eq!(
            t.step(&feedback(3, 1), 0, 10_000 * MS, &mut msg::Plan::default()),
            Decision::WaitForCommand(None)
        );
        t.command(command(3, 9, b'H'), 10_000 * MS);
        assert_eq!(
            planned(&mut t, &feedback(3, 1), 0, 10_000 * MS).command_seq,
            9
        );
    }

    #[test]
    fn real_time_waits_half_a_period_then_keeps_the_last_command_then_halts() {
        // Command(5) came at 0 ms; Feedback(0) has no Command of its own.
        let late = |arrived_ms: u64, now_ms: u64| {
            let mut t = tick(false);
            t.command(command(5, 1, b'N'), 0);
            let mut out = msg::Plan::default();
            let d = t.step(&feedback(0, 1), arrived_ms * MS, now_ms * MS, &mut out);
            (d, out)
        };
        // Within half a period, wait out the rest of it, the plan untouched.
        assert_eq!(
            late(10, 12),
            (
                Decision::WaitForCommand(Some(Duration::from_millis(3))),
                msg::Plan::default()
            )
        );
        let planned = |(d, out): (Decision, msg::Plan)| {
            assert_eq!(d, Decision::Planned);
            out
        };
        // Then the last Command is kept, flagged, within the grace period...
        let p = planned(late(10, 15));
        assert!(StampFlags(p.stamp.flags).contains(StampFlags::NO_FRESH_COMMAND));
        assert_eq!((p.command_seq, p.mode), (1, b'N'));
        // ... and after it the planner halts (the plan names the last Command it had).
        let p = planned(late(300, 306));
        assert!(StampFlags(p.stamp.flags).contains(StampFlags::NO_FRESH_COMMAND));
        assert_eq!((p.command_seq, p.mode), (1, b'H'));
    }

    #[test]
    fn no_command_ever_halts() {
        let mut t = tick(false);
        let p = planned(&mut t, &feedback(0, 1), 0, 6 * MS);
        assert_eq!((p.command_seq, p.mode), (0, b'H'));
    }

    #[test]
    fn a_restarted_planner_plans_the_newest_tick_only_and_every_tick_once() {
        let mut t = tick(true);
        let mut batch = vec![feedback(7, 1), feedback(8, 2), feedback(9, 3)];
        t.select(&mut batch);
        assert_eq!(batch.iter().map(|f| f.stamp.tick).collect::<Vec<_>>(), [9]);
        t.command(command(9, 1, b'H'), 0);
        planned(&mut t, &batch[0], 0, 0);
        // A restarted link publishes tick 9 again, then 10 and 11 together: 10 and 11 only.
        let mut batch = vec![feedback(9, 1), feedback(10, 2), feedback(11, 3)];
        t.select(&mut batch);
        assert_eq!(
            batch.iter().map(|f| f.stamp.tick).collect::<Vec<_>>(),
            [10, 11]
        );
    }

    #[test]
    fn after_a_stall_real_time_skips_the_backlog_and_lockstep_does_not() {
        for (lockstep, kept) in [(false, 3), (true, 10)] {
            let mut t = tick(lockstep);
            t.command(command(0, 1, b'H'), 0);
            planned(&mut t, &feedback(0, 1), 0, 0);
            let mut batch: Vec<_> = (1..=10).map(|k| feedback(k, k)).collect();
            t.select(&mut batch);
            assert_eq!(batch.len(), kept, "lockstep {lockstep}");
            assert_eq!(batch.last().unwrap().stamp.tick, 10);
        }
    }

    #[test]
    fn commands_older_than_the_feedback_are_dropped_and_the_queue_is_bounded() {
        let mut t = tick(true);
        for k in 0..200 {
            t.command(command(k, k + 1, b'H'), 0);
        }
        assert_eq!(t.queue.len(), QUEUE_LIMIT);
        assert_eq!(planned(&mut t, &feedback(150, 1), 0, 0).command_seq, 151);
        assert_eq!(t.queue.len(), 49);
    }
}
