//! `hexapod-display`: the operator console. Reads the newest Plan, Feedback, Command, Status and
//! Event samples (readers only: no wake-ups are ever sent to it, and a slow terminal cannot hold
//! up a publisher), draws them about 20 times a second, and publishes the operator's keys on the
//! `key` topic. q, Esc or Ctrl-C closes it, which ends the run (the launcher stops the graph).

use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use hexapod_display::Console;
use hexapod_display::keys::{KeyInput, key_input};
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Command, Event, Feedback, Key, Plan, Source, Stamp, Status, monotonic_ns};
use hexapod_vehicle::Vehicle;
use ratatui::crossterm::event::{self, Event as TermEvent};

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
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    // The launcher blocks SIGHUP (it stops the graph itself when the terminal goes); the
    // console must die with its terminal, whose reads only return end-of-file from then on.
    let mut hangup = nix::sys::signal::SigSet::empty();
    hangup.add(nix::sys::signal::Signal::SIGHUP);
    hangup.thread_unblock()?;
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 200.0) {
        anyhow::bail!("--fps must be in (0, 200], not {}", args.fps);
    }
    let vehicle = Vehicle::load(&args.vehicle)?;
    let graph = Graph::join("display")?;
    let mut terminal =
        ratatui::try_init().context("the console needs a terminal (stdin and stdout)")?;
    let result = run(&graph, &mut terminal, Console::new(vehicle), args.fps);
    ratatui::restore();
    result
}

fn run(
    graph: &Graph,
    terminal: &mut ratatui::DefaultTerminal,
    mut console: Console,
    fps: f64,
) -> anyhow::Result<()> {
    let plans = graph.reader::<Plan>("plan")?;
    let feedback = graph.reader::<Feedback>("feedback")?;
    let commands = graph.reader::<Command>("command")?;
    let status = graph.reader::<Status>("status")?;
    let events = graph.reader::<Event>("event")?;
    let keys = graph.publisher::<Key>("key")?;
    let period = Duration::from_secs_f64(1.0 / fps);
    let mut last_feedback: Option<Instant> = None;
    let mut seq = 0;
    // SIGTERM from the launcher (or its death) ends the loop, and the terminal is restored.
    while graph.wait(Duration::ZERO).is_ok() {
        let frame_end = Instant::now() + period;
        // The newest of each; events all, in order.
        while let Some(p) = plans.try_recv()? {
            console.plan(p);
        }
        while let Some(f) = feedback.try_recv()? {
            console.feedback(f);
            last_feedback = Some(Instant::now());
        }
        while let Some(c) = commands.try_recv()? {
            console.command(c);
        }
        while let Some(s) = status.try_recv()? {
            console.status(s);
        }
        while let Some(e) = events.try_recv()? {
            console.event(e);
        }
        console.set_stale(last_feedback.is_some_and(|t| t.elapsed() > STALE_AFTER));
        terminal.draw(|f| console.draw(f))?;
        // Keys until the next frame.
        while let Some(left) = frame_end.checked_duration_since(Instant::now()) {
            if !event::poll(left)? {
                break;
            }
            let TermEvent::Key(k) = event::read()? else {
                continue;
            };
            match key_input(&k) {
                Some(KeyInput::Quit) => return Ok(()),
                Some(KeyInput::Publish(c)) => {
                    seq += 1;
                    keys.send(Key {
                        stamp: Stamp {
                            tick: console.tick(),
                            seq,
                            t_pub_ns: monotonic_ns(),
                            source: Source::Display as u32,
                            flags: 0,
                        },
                        code: u32::from(c),
                    })?;
                    console.key_sent(c);
                }
                None => {}
            }
        }
    }
    Ok(())
}
