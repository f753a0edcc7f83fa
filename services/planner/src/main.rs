//! `hexapod-planner`: for each Command(n), with Feedback(n), one planner step -> Plan(n).

use std::time::{Duration, Instant};

use clap::Parser;
use hexapod_ipc_types::graph::Graph;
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
    /// Lockstep: plan only from commands (a wall-clock fallback would change results).
    #[arg(long)]
    lockstep: bool,
    /// Real time: without a fresh Command, keep the last one for this long, then halt.
    #[arg(long, default_value_t = 0.25)]
    grace_s: f64,
}

/// `Stamp::flags` bit of a Plan made without a fresh Command (design.md section 6).
pub const PLAN_NO_FRESH_COMMAND: u32 = 1;

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut planner = Planner::new(Vehicle::load(&args.vehicle)?);
    let graph = Graph::join("planner")?;
    let commands = graph.subscriber::<Command>("command")?;
    let feedback = graph.subscriber::<Feedback>("feedback")?;
    let plans = graph.publisher::<Plan>("plan")?;
    let mut latest: Option<Feedback> = None;
    let mut last_command: Option<(Command, Instant)> = None;
    let mut last_planned: Option<u64> = None;
    let mut seq = 0;
    let mut publish =
        |plan: &hexapod_planner::Plan, tick: u64, command_seq: u64, fb: &Feedback, flags: u32| {
            seq += 1;
            let stamp = Stamp {
                tick,
                seq,
                t_pub_ns: monotonic_ns(),
                source: Source::Planner as u32,
                flags,
            };
            plans.send(ipc::plan(plan, stamp, command_seq, fb.stamp.seq))
        };
    // Real time wakes every tick to notice a silent input; lockstep only ever needs commands.
    let timeout = if args.lockstep {
        Duration::from_millis(200)
    } else {
        Duration::from_secs_f64(args.dt)
    };
    while graph.node().wait(Duration::ZERO).is_ok() {
        // Command(n) is published after Feedback(n): wake on commands, then read the feedback.
        commands.wait(timeout)?;
        while let Some(cmd) = commands.try_recv()? {
            while let Some(fb) = feedback.try_recv()? {
                latest = Some(fb);
            }
            last_command = Some((cmd, Instant::now()));
            let Some(fb) = latest.filter(|f| f.stamp.tick == cmd.stamp.tick) else {
                continue; // no feedback for this tick: nothing to plan from
            };
            let plan = planner.step(&ipc::measured(&fb), &ipc::command(&cmd), args.dt);
            publish(&plan, cmd.stamp.tick, cmd.stamp.seq, &fb, 0)?;
            last_planned = Some(cmd.stamp.tick);
        }
        if args.lockstep {
            continue;
        }
        // Design.md section 6: without a fresh Command the planner keeps the last one for a short
        // grace period, then commands zero motion. The plan is flagged either way.
        while let Some(fb) = feedback.try_recv()? {
            latest = Some(fb);
        }
        let Some(fb) = latest.filter(|f| last_planned.is_none_or(|t| f.stamp.tick > t)) else {
            continue;
        };
        let silent = last_command.map_or(Duration::MAX, |(_, at)| at.elapsed());
        if silent < Duration::from_secs_f64(2.0 * args.dt) {
            continue; // its Command is on the way
        }
        let (command, command_seq) = match last_command {
            Some((c, _)) if silent < Duration::from_secs_f64(args.grace_s) => {
                (ipc::command(&c), c.stamp.seq)
            }
            Some((c, _)) => (hexapod_planner::Command::HALT, c.stamp.seq),
            None => (hexapod_planner::Command::HALT, 0),
        };
        let plan = planner.step(&ipc::measured(&fb), &command, args.dt);
        publish(
            &plan,
            fb.stamp.tick,
            command_seq,
            &fb,
            PLAN_NO_FRESH_COMMAND,
        )?;
        last_planned = Some(fb.stamp.tick);
    }
    Ok(())
}
