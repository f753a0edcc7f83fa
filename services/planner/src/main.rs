//! `hexapod-planner`: for each Feedback(n), with Command(n), one planner step -> Plan(n).
//!
//! The planner wakes on feedback: the input publishes Command(n) one period ahead, so it is
//! normally here already and the step starts at once (design.md section 3, tick steps 1-3).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use clap::Parser;
use hexapod_ipc_types::graph::{Graph, Sub};
use hexapod_ipc_types::{Command, Feedback, Plan, Source, Stamp, monotonic_ns};
use hexapod_planner::{Planner, ipc};
use hexapod_vehicle::Vehicle;

#[derive(Parser)]
struct Args {
    /// The vehicle file.
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// Tick period, s.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Lockstep: wait for every tick's Command (a wall-clock fallback would change results).
    #[arg(long)]
    lockstep: bool,
    /// Real time: without a fresh Command, keep the last one for this long, then halt.
    #[arg(long, default_value_t = 0.25)]
    grace_s: f64,
}

/// Real time: how many ticks behind the newest Feedback are still planned after a stall.
const REALTIME_BACKLOG_TICKS: u64 = 2;

/// `Stamp::flags` bit of a Plan made without a fresh Command (design.md section 6).
pub const PLAN_NO_FRESH_COMMAND: u32 = 1;

/// Commands received and not yet used, oldest first (at most a few ticks ahead).
struct Commands {
    sub: Sub<Command>,
    queue: VecDeque<Command>,
    last: Option<(Command, Instant)>,
}

impl Commands {
    fn drain(&mut self) -> anyhow::Result<()> {
        while let Some(c) = self.sub.try_recv()? {
            self.last = Some((c, Instant::now()));
            self.queue.push_back(c);
            if self.queue.len() > 64 {
                self.queue.pop_front();
            }
        }
        Ok(())
    }

    /// Takes Command(`tick`), dropping older ones.
    fn take(&mut self, tick: u64) -> Option<Command> {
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

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut planner = Planner::new(Vehicle::load(&args.vehicle)?);
    let graph = Graph::join("planner")?;
    let feedback = graph.subscriber::<Feedback>("feedback")?;
    let mut commands = Commands {
        sub: graph.subscriber::<Command>("command")?,
        queue: VecDeque::new(),
        last: None,
    };
    let plans = graph.publisher::<Plan>("plan")?;
    let mut seq = 0;
    let mut publish =
        |plan: &hexapod_planner::Plan, tick: u64, command_seq: u64, fb: &Feedback, flags: u32| {
            seq += 1;
            let stamp = Stamp {
                tick,
                seq,
                t_pub_ns: 0,
                source: Source::Planner as u32,
                flags,
            };
            let mut sample = ipc::plan(plan, stamp, command_seq, fb.stamp.seq);
            // Stamped as it is published (hexapod profile's stage boundary).
            sample.stamp.t_pub_ns = monotonic_ns();
            plans.send(sample)
        };
    // Real time wakes every tick to notice a silent line; lockstep waits as long as it takes.
    let timeout = if args.lockstep {
        Duration::from_millis(200)
    } else {
        Duration::from_secs_f64(args.dt)
    };
    // Real time: how long a feedback waits for its late Command before the fallback.
    let command_wait = Duration::from_secs_f64(args.dt / 2.0);
    // Every Feedback is planned, in order, even when two arrive together (a late vehicle
    // catching up): each planner step integrates one period, as the vehicle did. Only a real
    // backlog (the planner itself was stalled) is skipped.
    let mut batch: Vec<Feedback> = Vec::new();
    let mut last_planned: Option<u64> = None;
    while graph.wait(Duration::ZERO).is_ok() {
        if !feedback.wait(timeout)? {
            // Idle: a restarted servo gets the last plans.
            plans.refresh()?;
        }
        batch.clear();
        while let Some(fb) = feedback.try_recv()? {
            batch.push(fb);
        }
        // A tick is planned once: a restarted link publishes the tick it finds again.
        batch.retain(|f| last_planned.is_none_or(|t| f.stamp.tick > t));
        if let Some(newest) = batch.last().map(|f| f.stamp.tick) {
            if last_planned.is_none() {
                // Just (re)started: what came before is the iceoryx2 history of a run already
                // going; the vehicle waits for the newest tick only.
                batch.retain(|f| f.stamp.tick == newest);
            } else if !args.lockstep {
                // Back from a stall (the planner stopped, starved of CPU): the backlog is
                // history, only the last few ticks are worth planning.
                batch.retain(|f| f.stamp.tick + REALTIME_BACKLOG_TICKS >= newest);
            }
        }
        for fb in &batch {
            let tick = fb.stamp.tick;
            commands.drain()?;
            let arrived = Instant::now();
            let cmd = loop {
                if let Some(c) = commands.take(tick) {
                    break Some(c);
                }
                if args.lockstep {
                    if graph.wait(Duration::ZERO).is_err() {
                        return Ok(());
                    }
                    commands.sub.wait(timeout)?;
                } else {
                    let waited = arrived.elapsed();
                    if waited >= command_wait {
                        break None;
                    }
                    commands.sub.wait(command_wait - waited)?;
                }
                commands.drain()?;
            };
            if let Some(cmd) = cmd {
                let plan = planner.step(&ipc::measured(fb), &ipc::command(&cmd), args.dt);
                publish(&plan, tick, cmd.stamp.seq, fb, 0)?;
                last_planned = Some(tick);
                continue;
            }
            // Design.md section 6: without a fresh Command the planner keeps the last one for
            // a short grace period, then commands zero motion. The plan is flagged either way.
            let (command, command_seq) = match commands.last {
                Some((c, at)) if at.elapsed() < Duration::from_secs_f64(args.grace_s) => {
                    (ipc::command(&c), c.stamp.seq)
                }
                Some((c, _)) => (hexapod_planner::Command::HALT, c.stamp.seq),
                None => (hexapod_planner::Command::HALT, 0),
            };
            let plan = planner.step(&ipc::measured(fb), &command, args.dt);
            publish(&plan, tick, command_seq, fb, PLAN_NO_FRESH_COMMAND)?;
            last_planned = Some(tick);
        }
    }
    Ok(())
}
