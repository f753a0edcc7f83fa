//! The input as a task ([`hexapod_task`]): each Feedback brings the Commands of the ticks now
//! due ([`InputTick::feedback`]), from the console's keys, the Foxglove view's teleop, a
//! gamepad and the script. Driven by its inputs (lockstep) it wakes on every Feedback; on a
//! real-time clock it reads the Feedback and sleeps by the clock instead (a wake-up on Feedback
//! would land on the planner's core at the planner's moment, and delay it).

use core::time::Duration;

use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_ipc_types::{Event, EventKind, Source};
use hexapod_task::{Clock, Context, Idle, Next, Task, TaskError, Wiring};

use crate::InputTick;
use crate::gamepad::read_gilrs;

const PUBLISHES: [AnyTopic; 2] = [topics::COMMAND.erased(), topics::EVENT.erased()];
const FEEDBACK: [AnyTopic; 1] = [topics::FEEDBACK.erased()];
const READS: [AnyTopic; 4] = [
    topics::KEY.erased(),
    topics::TELEOP.erased(),
    topics::PLAN.erased(),
    topics::REMOTE.erased(),
];
const READS_WITH_FEEDBACK: [AnyTopic; 5] = [
    topics::FEEDBACK.erased(),
    topics::KEY.erased(),
    topics::TELEOP.erased(),
    topics::PLAN.erased(),
    topics::REMOTE.erased(),
];

/// The input's wiring when its inputs make the ticks: each Feedback wakes it.
pub const WIRING: Wiring = Wiring {
    name: "input",
    source: Source::Input,
    subscribes: &FEEDBACK,
    triggered: true,
    idle: Idle::Clock,
    reads: &READS,
    publishes: &PUBLISHES,
};

/// The input's wiring on a real-time clock: it reads the Feedback, and sleeps by the clock.
pub const WIRING_BY_TIME: Wiring = Wiring {
    subscribes: &[],
    triggered: false,
    reads: &READS_WITH_FEEDBACK,
    ..WIRING
};

/// The input's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    /// The scenario file (its `duration_s` and `[[inputs]]`).
    pub scenario: std::path::PathBuf,
    /// The vehicle file (its `[joystick]` rates, for the joystick assignments).
    pub vehicle: std::path::PathBuf,
    /// The operator file (assignment, deadzone, gamepad mapping; see configs/operator.toml).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<std::path::PathBuf>,
    /// Read the first gamepad (gilrs); without one the keys and the script drive.
    #[serde(default)]
    pub gamepad: bool,
    /// The run's end: no Command for this tick or later (default: the scenario's duration).
    #[serde(
        default,
        with = "hexapod_clock::tick_field",
        skip_serializing_if = "Option::is_none"
    )]
    pub end_tick: Option<u64>,
    /// A station on another computer drives through the bridge (`hexapod run --listen`): Halt
    /// until it arms the vehicle, and whenever its input is older than its deadline.
    #[serde(default)]
    pub remote: bool,
}

/// The input's service tick, with the gamepad it reads, as a task.
pub struct InputTask {
    input: InputTick,
    pads: Option<gilrs::Gilrs>,
    /// Whether a pad was connected last step: said when it changes, and at the start.
    pad_was: Option<bool>,
    /// The sleep before the next step, on a real-time clock.
    sleep: Duration,
    ticks_by_time: bool,
}

impl InputTask {
    /// The task of `config` on the run's `clock`.
    pub fn from_config(config: &InputConfig, clock: &Clock) -> anyhow::Result<InputTask> {
        let mut input = InputTick::load(
            &config.scenario,
            &config.vehicle,
            config.operator.as_deref(),
            clock.period_s(),
            config.end_tick,
        )?;
        if config.remote {
            input = input.with_remote();
        }
        let pads = config.gamepad.then(gilrs::Gilrs::new).and_then(|g| {
            g.map_err(|e| tracing::warn!(error = %e, "no gamepad support; keys and script only"))
                .ok()
        });
        Ok(InputTask {
            sleep: input.first_sleep(),
            input,
            pads,
            pad_was: None,
            ticks_by_time: clock.ticks_by_time(),
        })
    }
}

impl Task for InputTask {
    fn wiring(&self) -> Wiring {
        if self.ticks_by_time {
            WIRING_BY_TIME
        } else {
            WIRING
        }
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        while let Some(k) = ctx.try_recv(topics::KEY)? {
            self.input.key(k.code);
        }
        while let Some(t) = ctx.try_recv(topics::TELEOP)? {
            self.input.teleop(&t);
        }
        while let Some(r) = ctx.try_recv(topics::REMOTE)? {
            self.input.remote(&r);
        }
        let pad = self.pads.as_mut().map(read_gilrs);
        if let Some(p) = &pad
            && self.pad_was != Some(p.connected)
        {
            if p.connected {
                tracing::info!("gamepad connected: hold the deadman (right shoulder) to drive");
            } else {
                tracing::warn!("no gamepad found: the keys and the script drive");
            }
            self.pad_was = Some(p.connected);
        }
        while let Some(fb) = ctx.try_recv(topics::FEEDBACK)? {
            // Every Plan published before this Feedback (the Vertut assignment's pose).
            while let Some(p) = ctx.try_recv(topics::PLAN)? {
                self.input.plan(&p);
            }
            self.sleep = self.input.feedback(&fb, pad.as_ref(), ctx.now_ns(), |c| {
                ctx.publish(topics::COMMAND, c)
            })?;
            for (tick, kind, value) in self.input.take_events() {
                match kind {
                    EventKind::LinkLost => {
                        tracing::warn!(age_ms = value, "LINK LOST: the vehicle is halted");
                    }
                    _ => tracing::info!(?kind, value, "remote operator"),
                }
                let text = match kind {
                    EventKind::LinkLost => "LINK LOST: halted; re-arm with a mode key",
                    EventKind::LinkReturned => "link back: halted until re-armed",
                    _ => "re-armed: the station drives",
                };
                ctx.publish(
                    topics::EVENT,
                    Event::new(tick, kind, Source::Input, value, text),
                )?;
            }
        }
        Ok(if self.ticks_by_time {
            Next::Sleep(self.sleep)
        } else {
            Next::Wait
        })
    }
}
