//! `hexapod-display`: the operator console. Reads the newest Plan, Feedback, Command, Status and
//! Event samples (readers only: no wake-ups are ever sent to it, and a slow terminal cannot hold
//! up a publisher), draws them about 20 times a second (`hexapod_display::Console`), and
//! publishes the operator's keys on the `key` topic. q, Esc or Ctrl-C closes it, which ends the
//! run (the launcher stops the graph).

use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use hexapod_display::Console;
use hexapod_display::keys::keys_until;
use hexapod_ipc_types::{Key, Source, Stamp, topics};
use hexapod_runtime::{Next, Node, Receive as _, Trigger};

/// Feedback older than this (wall time) is shown as a fault.
const STALE_AFTER: Duration = Duration::from_secs(1);

#[derive(Parser)]
struct Args {
    /// The vehicle file (its reach circles).
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// Frames per second.
    #[arg(long, default_value_t = 20.0)]
    fps: f64,
    /// The run's tick period, s (the head shows the run's time).
    #[arg(long)]
    dt: Option<f64>,
    /// The script's end, when the run goes on past it once the operator takes over (the
    /// input line counts it down).
    #[arg(long)]
    script_end_tick: Option<u64>,
}

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-display", run)
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    hexapod_nodes::terminal::unblock_hangup()?;
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 200.0) {
        anyhow::bail!("--fps must be in (0, 200], not {}", args.fps);
    }
    let mut console = Console::new(hexapod_vehicle::Vehicle::load(&args.vehicle)?);
    if let Some(dt_s) = args.dt.filter(|d| d.is_finite() && *d > 0.0) {
        console = console.with_clock(hexapod_display::RunClock {
            dt_s,
            script_end_tick: args.script_end_tick,
        });
    }
    let node = Node::join("display", Source::Display)?;
    let mut terminal =
        ratatui::try_init().context("the console needs a terminal (stdin and stdout)")?;
    // SIGTERM from the launcher (or its death) ends the loop, and the terminal is restored.
    let result = frames(
        &node,
        &mut terminal,
        console,
        Duration::from_secs_f64(1.0 / args.fps),
    );
    ratatui::restore();
    result
}

fn frames(
    node: &Node,
    term: &mut ratatui::DefaultTerminal,
    mut console: Console,
    period: Duration,
) -> anyhow::Result<()> {
    let plans = node.reader(topics::PLAN)?;
    let feedback = node.reader(topics::FEEDBACK)?;
    let commands = node.reader(topics::COMMAND)?;
    let status = node.reader(topics::STATUS)?;
    let events = node.reader(topics::EVENT)?;
    let keys = node.publisher(topics::KEY)?;
    let mut last_feedback: Option<Instant> = None;
    node.spin(Trigger::step_blocks(), |_| {
        let frame_end = Instant::now() + period;
        // The newest of each; events all, in order.
        plans.drain(|p| console.plan(p))?;
        if feedback.drain(|f| console.feedback(f))? > 0 {
            last_feedback = Some(Instant::now());
        }
        commands.drain(|c| console.command(c))?;
        status.drain(|s| console.status(s))?;
        events.drain(|e| console.event(e))?;
        console.set_stale(last_feedback.is_some_and(|t| t.elapsed() > STALE_AFTER));
        term.draw(|f| console.draw(f))?;
        let mut ignored = Vec::new();
        let quit = keys_until(
            frame_end,
            |c| {
                let stamp = Stamp {
                    tick: console.tick(),
                    ..Stamp::default()
                };
                keys.publish(Key {
                    stamp,
                    code: u32::from(c),
                })?;
                console.key_sent(c);
                Ok::<_, anyhow::Error>(())
            },
            |c| ignored.push(c),
        )?;
        ignored.into_iter().for_each(|c| console.key_ignored(c));
        if quit {
            return Ok(Next::Stop);
        }
        Ok::<_, anyhow::Error>(Next::Wait)
    })
}
