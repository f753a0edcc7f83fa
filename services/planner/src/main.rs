//! `hexapod-planner`: for each Command(n), with Feedback(n), one planner step -> Plan(n).

use std::time::Duration;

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
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut planner = Planner::new(Vehicle::load(&args.vehicle)?);
    let graph = Graph::join("planner")?;
    let commands = graph.subscriber::<Command>("command")?;
    let feedback = graph.subscriber::<Feedback>("feedback")?;
    let plans = graph.publisher::<Plan>("plan")?;
    let mut latest: Option<Feedback> = None;
    let mut seq = 0;
    while graph.node().wait(Duration::ZERO).is_ok() {
        // Command(n) is published after Feedback(n): wake on commands, then read the feedback.
        commands.wait(Duration::from_millis(200))?;
        while let Some(cmd) = commands.try_recv()? {
            while let Some(fb) = feedback.try_recv()? {
                latest = Some(fb);
            }
            let Some(fb) = latest.filter(|f| f.stamp.tick == cmd.stamp.tick) else {
                continue; // no feedback for this tick: nothing to plan from
            };
            let plan = planner.step(&ipc::measured(&fb), &ipc::command(&cmd), args.dt);
            seq += 1;
            let stamp = Stamp {
                tick: cmd.stamp.tick,
                seq,
                t_pub_ns: monotonic_ns(),
                source: Source::Planner as u32,
                flags: 0,
            };
            plans.send(ipc::plan(&plan, stamp, cmd.stamp.seq, fb.stamp.seq))?;
        }
    }
    Ok(())
}
