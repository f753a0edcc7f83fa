//! `hexapod-input`: the operator's Command of every tick, from the console's keys (the `key`
//! topic), a gamepad (with `--gamepad`) and the scenario's script, merged by
//! `hexapod_input::Operator` and paced by `hexapod_input::pacing` (one period ahead of the
//! vehicle; in real time the input sleeps by the clock instead of waking on Feedback). It reads
//! the Plans for the planner's odometry, which the Vertut assignment closes its loop on.

use clap::Parser;
use hexapod_input::InputTick;
use hexapod_input::gamepad::read_gilrs;
use hexapod_ipc_types::{Feedback, Source, topics};
use hexapod_nodes::clock_args::ClockArgs;
use hexapod_runtime::{Next, Node, Receive, Trigger, monotonic_ns};

#[derive(Parser)]
struct Args {
    /// The scenario file (its `duration_s` and `[[inputs]]`).
    #[arg(long)]
    scenario: std::path::PathBuf,
    /// The vehicle file (its `[joystick]` rates, for the joystick assignments).
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// The operator file (assignment, deadzone, gamepad mapping; see configs/operator.toml).
    #[arg(long)]
    operator: Option<std::path::PathBuf>,
    /// Read the first gamepad (gilrs); without one the keys and the script drive.
    #[arg(long)]
    gamepad: bool,
    /// The run's clock: sleep by it in real time, wake on every Feedback in lockstep.
    #[command(flatten)]
    clock: ClockArgs,
    /// The run's end: no Command for this tick or later (default: the scenario's duration).
    #[arg(long)]
    end_tick: Option<u64>,
}

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-input", run)
}

fn run() -> anyhow::Result<()> {
    let a = Args::parse();
    let clock = a.clock.clock();
    let operator = a.operator.as_deref();
    let mut input = InputTick::load(
        &a.scenario,
        &a.vehicle,
        operator,
        clock.period_s(),
        a.end_tick,
    )?;
    let mut pads = a.gamepad.then(gilrs::Gilrs::new).and_then(|g| {
        g.map_err(|e| tracing::warn!(error = %e, "no gamepad support; keys and script only"))
            .ok()
    });
    let node = Node::join("input", Source::Input)?;
    let keys = node.reader(topics::KEY)?;
    let teleop = node.reader(topics::TELEOP)?;
    let plans = node.reader(topics::PLAN)?;
    let commands = node.publisher(topics::COMMAND)?;
    let (sub, reader);
    let (feedback, trigger): (&dyn Receive<Feedback>, _) = if clock.ticks_by_time() {
        reader = node.reader(topics::FEEDBACK)?;
        (&reader, Trigger::step_blocks())
    } else {
        sub = node.subscriber(topics::FEEDBACK)?;
        (&sub, Trigger::on(&sub, clock.wake_every()))
    };
    let mut sleep = input.first_sleep();
    // Whether a pad was connected last tick: said when it changes, and at the start.
    let mut pad_was: Option<bool> = None;
    node.spin(trigger.refreshing(&[&commands]), |_| {
        while let Some(k) = keys.try_recv()? {
            input.key(k.code);
        }
        while let Some(t) = teleop.try_recv()? {
            input.teleop(&t);
        }
        let pad = pads.as_mut().map(read_gilrs);
        if let Some(p) = &pad
            && pad_was != Some(p.connected)
        {
            if p.connected {
                tracing::info!("gamepad connected: hold the deadman (right shoulder) to drive");
            } else {
                tracing::warn!("no gamepad found: the keys and the script drive");
            }
            pad_was = Some(p.connected);
        }
        while let Some(fb) = feedback.try_recv()? {
            // Every Plan published before this Feedback (the Vertut assignment's pose).
            while let Some(p) = plans.try_recv()? {
                input.plan(&p);
            }
            sleep = input.feedback(&fb, pad.as_ref(), monotonic_ns(), |c| {
                commands.publish(c).map(drop)
            })?;
        }
        Ok::<_, anyhow::Error>(if clock.ticks_by_time() {
            Next::Sleep(sleep)
        } else {
            Next::Wait
        })
    })
}
