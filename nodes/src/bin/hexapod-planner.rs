//! `hexapod-planner`: for each Feedback(n), with Command(n), one planner step -> Plan(n)
//! (`hexapod_planner::tick` decides; this shell moves samples and reads the clock).

use clap::Parser;
use hexapod_ipc_types::{Source, topics};
use hexapod_nodes::clock_args::ClockArgs;
use hexapod_planner::tick::{Decision, PlannerTick, TickConfig};
use hexapod_runtime::{Next, Node, Trigger, Wait as _, monotonic_ns};

#[derive(Parser)]
struct Args {
    /// The vehicle file.
    #[arg(long)]
    vehicle: std::path::PathBuf,
    #[command(flatten)]
    clock: ClockArgs,
    /// Real time: without a fresh Command, keep the last one for this long, then halt.
    #[arg(long, default_value_t = 0.25)]
    grace_s: f64,
}

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-planner", run)
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let planner = hexapod_planner::Planner::new(hexapod_vehicle::Vehicle::load(&args.vehicle)?);
    let clock = args.clock.clock();
    let grace_s = args.grace_s;
    let mut tick = PlannerTick::new(planner, TickConfig { clock, grace_s });
    let node = Node::join("planner", Source::Planner)?;
    let feedback = node.subscriber(topics::FEEDBACK)?;
    let commands = node.subscriber(topics::COMMAND)?;
    let plans = node.publisher(topics::PLAN)?;
    // Real time wakes every tick to notice a silent line; lockstep waits as long as it takes.
    let timeout = clock.wake_every();
    let mut batch = Vec::new();
    node.spin(
        Trigger::on(&feedback, timeout).refreshing(&[&plans]),
        |_| {
            batch.clear();
            while let Some(fb) = feedback.try_recv()? {
                batch.push(fb);
            }
            tick.select(&mut batch);
            for fb in &batch {
                let arrived_ns = monotonic_ns();
                loop {
                    while let Some(c) = commands.try_recv()? {
                        tick.command(c, monotonic_ns());
                    }
                    // The Plan is built in the loaned sample; a wait hands it back unsent.
                    let mut wait = None;
                    let sent = plans.publish_with(|plan| {
                        match tick.step(fb, arrived_ns, monotonic_ns(), plan) {
                            Decision::Planned => {
                                plan.t_in_ns = arrived_ns;
                                Some(())
                            }
                            Decision::WaitForCommand(w) => {
                                wait = Some(w);
                                None
                            }
                        }
                    })?;
                    // `wait` is set only when nothing was sent.
                    let Some(w) = wait.filter(|_| sent.is_none()) else {
                        break;
                    };
                    if !node.running() {
                        return Ok(Next::Stop);
                    }
                    commands.wait(w.unwrap_or(timeout))?;
                }
            }
            Ok::<_, anyhow::Error>(Next::Wait)
        },
    )
}
