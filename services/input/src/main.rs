//! `hexapod-input`: the operator's Command of every tick, from the console's keys (the `key`
//! topic), a gamepad (with `--gamepad`) and the scenario's script, merged by
//! [`hexapod_input::Operator`].
//!
//! Command(n + 1) (and at 1 kHz a few more, see [`lead_ticks`]) is published as soon as
//! Feedback(n) arrives, so it is waiting at the planner when Feedback(n + 1) comes: the control
//! path feedback -> planner -> servo -> link then has three hops, not four (the operator's state
//! is sampled a period or a few ms earlier, which a person at a joystick cannot notice). The
//! first Feedback seen also brings its own tick's Command, so a (re)started input never leaves
//! the planner waiting.
//!
//! In real time the input does not even wake on feedback: it reads it, and sleeps until half a
//! period after the latest. A wake-up on Feedback would land on the same core at the same moment
//! as the planner's, and delay it (measured by `hexapod bench`). Lockstep has no clock to sleep
//! by, so there it wakes on every Feedback.

use std::time::Duration;

use anyhow::Context as _;
use clap::Parser;
use hexapod_input::gamepad::{Axis, Button, PadState};
use hexapod_input::{Operator, OperatorConfig, Timeline};
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Command, Feedback, Key, Source, Stamp, monotonic_ns};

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
    /// Tick period, s.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Lockstep: wake on every Feedback instead of sleeping by the clock.
    #[arg(long)]
    lockstep: bool,
    /// The run's end: no Command for this tick or later (default: the scenario's duration).
    #[arg(long)]
    end_tick: Option<u64>,
}

/// How many ticks ahead Commands are published: at least one, and at least [`LEAD_S`], so a
/// burst of Feedback (a vehicle catching up after a stall of its line) finds its Commands
/// waiting instead of waiting for the input's next wake-up.
fn lead_ticks(dt_s: f64) -> u64 {
    ((LEAD_S / dt_s).ceil() as u64).clamp(1, 16)
}

/// The least time ahead a Command is published, s.
const LEAD_S: f64 = 0.003;

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("reading {}", args.scenario.display()))?;
    let timeline = Timeline::parse(&text, args.dt)?;
    let end_tick = args.end_tick.unwrap_or(timeline.end_tick);
    let lead = lead_ticks(args.dt);
    let vehicle = hexapod_vehicle::Vehicle::load(&args.vehicle)?;
    let config = match &args.operator {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str::<OperatorConfig>(&text)
                .with_context(|| format!("operator file {}", path.display()))?
        }
        None => OperatorConfig::default(),
    };
    let j = &vehicle.config().joystick;
    let mut operator = Operator::new(config, j.tripod_linear_m_s, j.tripod_angular_rad_s);
    let mut pads = if args.gamepad {
        match gilrs::Gilrs::new() {
            Ok(g) => Some(g),
            Err(e) => {
                eprintln!("hexapod-input: no gamepad support ({e}); keys and script only");
                None
            }
        }
    } else {
        None
    };
    let graph = Graph::join("input")?;
    let feedback = if args.lockstep {
        graph.subscriber::<Feedback>("feedback")?
    } else {
        graph.reader::<Feedback>("feedback")?
    };
    let key_events = graph.reader::<Key>("key")?;
    let commands = graph.publisher::<Command>("command")?;
    let half_period_ns = (args.dt * 0.5e9) as u64;
    let mut seq = 0;
    // The next tick without a published Command.
    let mut next: Option<u64> = None;
    let mut sleep = Duration::from_nanos(half_period_ns);
    let mut keys: Vec<char> = Vec::new();
    while graph.wait(Duration::ZERO).is_ok() {
        if args.lockstep {
            if !feedback.wait(Duration::from_millis(200))? {
                // Idle: a restarted planner gets the last commands.
                commands.refresh()?;
            }
        } else {
            std::thread::sleep(sleep);
        }
        while let Some(k) = key_events.try_recv()? {
            keys.extend(char::from_u32(k.code));
        }
        let pad = pads.as_mut().map(pad_state);
        while let Some(fb) = feedback.try_recv()? {
            // Real time: wake again half a period after this feedback (mid-way to the next).
            let wake_ns = fb.stamp.t_pub_ns + half_period_ns;
            sleep = Duration::from_nanos(
                wake_ns
                    .saturating_sub(monotonic_ns())
                    .clamp(half_period_ns / 4, 2 * half_period_ns),
            );
            let from = next.map_or(fb.stamp.tick, |t| t.max(fb.stamp.tick));
            for tick in from..(fb.stamp.tick + 1 + lead).min(end_tick) {
                let c = operator.command(&keys, pad.as_ref(), &timeline.at(tick));
                keys.clear();
                seq += 1;
                commands.send(Command {
                    stamp: Stamp {
                        tick,
                        seq,
                        t_pub_ns: monotonic_ns(),
                        source: Source::Input as u32,
                        flags: 0,
                    },
                    mode: c.mode,
                    sub_mode: c.sub_mode,
                    leg: c.leg,
                    deadman: c.deadman,
                    axes: c.axes,
                })?;
            }
            next = Some(fb.stamp.tick + 1 + lead);
        }
    }
    Ok(())
}

/// The first gamepad's state now (after taking every pending event); disconnected if none.
fn pad_state(pads: &mut gilrs::Gilrs) -> PadState {
    while pads.next_event().is_some() {}
    let Some((_, pad)) = pads.gamepads().find(|(_, p)| p.is_connected()) else {
        return PadState::default();
    };
    let axes = [
        (Axis::LeftStickX, gilrs::Axis::LeftStickX),
        (Axis::LeftStickY, gilrs::Axis::LeftStickY),
        (Axis::RightStickX, gilrs::Axis::RightStickX),
        (Axis::RightStickY, gilrs::Axis::RightStickY),
    ]
    .into_iter()
    .map(|(ours, theirs)| (ours, f64::from(pad.value(theirs))))
    .collect();
    let held = [
        (Button::South, gilrs::Button::South),
        (Button::East, gilrs::Button::East),
        (Button::West, gilrs::Button::West),
        (Button::North, gilrs::Button::North),
        (Button::LeftTrigger, gilrs::Button::LeftTrigger),
        (Button::RightTrigger, gilrs::Button::RightTrigger),
        (Button::Select, gilrs::Button::Select),
        (Button::Start, gilrs::Button::Start),
        (Button::DPadUp, gilrs::Button::DPadUp),
        (Button::DPadDown, gilrs::Button::DPadDown),
        (Button::DPadLeft, gilrs::Button::DPadLeft),
        (Button::DPadRight, gilrs::Button::DPadRight),
    ]
    .into_iter()
    .filter(|(_, theirs)| pad.is_pressed(*theirs))
    .map(|(ours, _)| ours)
    .collect();
    PadState {
        connected: true,
        axes,
        held,
    }
}
