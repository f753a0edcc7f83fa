//! `hexapod-input`: publishes Command(n) for every Feedback(n), from the scenario timeline.

use std::time::Duration;

use anyhow::Context as _;
use clap::Parser;
use hexapod_input::Timeline;
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Command, Feedback, Source, Stamp, monotonic_ns};

#[derive(Parser)]
struct Args {
    /// The scenario file (its `duration_s` and `[[inputs]]`).
    #[arg(long)]
    scenario: std::path::PathBuf,
    /// Tick period, s.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("reading {}", args.scenario.display()))?;
    let timeline = Timeline::parse(&text, args.dt)?;
    let graph = Graph::join("input")?;
    let feedback = graph.subscriber::<Feedback>("feedback")?;
    let commands = graph.publisher::<Command>("command")?;
    let mut seq = 0;
    while graph.node().wait(Duration::ZERO).is_ok() {
        feedback.wait(Duration::from_millis(200))?;
        while let Some(fb) = feedback.try_recv()? {
            let input = timeline.at(fb.stamp.tick);
            seq += 1;
            commands.send(Command {
                stamp: Stamp {
                    tick: fb.stamp.tick,
                    seq,
                    t_pub_ns: monotonic_ns(),
                    source: Source::Input as u32,
                    flags: 0,
                },
                mode: input.mode,
                sub_mode: 0,
                leg: 0,
                deadman: 1,
                axes: input.axes,
            })?;
        }
    }
    Ok(())
}
