//! The console as a task ([`hexapod_task`]): it only reads (the newest Plan, Feedback,
//! Command, Status and every Event: no wake-up is ever sent to it, and a slow terminal cannot
//! hold up a publisher), draws a frame, and publishes the operator's keys until the frame's end.
//! q, Esc or Ctrl-C ends it.

use core::time::Duration;

use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_ipc_types::{Key, Source, Stamp};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::Console;
use crate::keys::keys_until;

/// Feedback older than this is shown as a fault, ns.
const STALE_AFTER_NS: u64 = 1_000_000_000;

const READS: [AnyTopic; 6] = [
    topics::PLAN.erased(),
    topics::FEEDBACK.erased(),
    topics::COMMAND.erased(),
    topics::STATUS.erased(),
    topics::EVENT.erased(),
    topics::LINK.erased(),
];
const PUBLISHES: [AnyTopic; 1] = [topics::KEY.erased()];

/// The console's wiring: readers only, and the keys.
pub const WIRING: Wiring = Wiring {
    name: "display",
    source: Source::Display,
    subscribes: &[],
    triggered: false,
    idle: Idle::Clock,
    reads: &READS,
    publishes: &PUBLISHES,
};

/// The console's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisplayConfig {
    /// The vehicle file (its reach circles).
    pub vehicle: std::path::PathBuf,
    /// Frames per second, in (0, 200].
    #[serde(default = "default_fps")]
    pub fps: f64,
    /// The script's end, when the run goes on past it once the operator takes over (the input
    /// line counts it down).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub script_end_tick: Option<u64>,
}

fn default_fps() -> f64 {
    20.0
}

impl DisplayConfig {
    /// The console of the vehicle file at `vehicle` at the default frame rate, counting down
    /// to `script_end_tick` if the run goes on past it.
    pub fn new(vehicle: std::path::PathBuf, script_end_tick: Option<u64>) -> DisplayConfig {
        DisplayConfig {
            vehicle,
            fps: default_fps(),
            script_end_tick,
        }
    }
}

/// The console on a terminal, as a task.
pub struct DisplayTask {
    console: Console,
    terminal: ratatui::DefaultTerminal,
    period: Duration,
    /// When Feedback last came, ns.
    last_feedback_ns: Option<u64>,
}

impl DisplayTask {
    /// The console of `config` on the run's `clock`, drawn on `terminal`.
    pub fn new(
        config: &DisplayConfig,
        clock: &hexapod_task::Clock,
        terminal: ratatui::DefaultTerminal,
    ) -> anyhow::Result<DisplayTask> {
        if !(config.fps.is_finite() && config.fps > 0.0 && config.fps <= 200.0) {
            anyhow::bail!("--fps must be in (0, 200], not {}", config.fps);
        }
        let console = Console::new(hexapod_vehicle::Vehicle::load(&config.vehicle)?).with_clock(
            crate::RunClock {
                dt_s: clock.period_s(),
                script_end_tick: config.script_end_tick,
            },
        );
        Ok(DisplayTask {
            console,
            terminal,
            period: Duration::from_secs_f64(1.0 / config.fps),
            last_feedback_ns: None,
        })
    }
}

impl Task for DisplayTask {
    fn wiring(&self) -> Wiring {
        WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        let frame_end = std::time::Instant::now() + self.period;
        let console = &mut self.console;
        // The newest of each; events all, in order.
        while let Some(p) = ctx.try_recv(topics::PLAN)? {
            console.plan(p);
        }
        while let Some(f) = ctx.try_recv(topics::FEEDBACK)? {
            console.feedback(f);
            self.last_feedback_ns = Some(ctx.now_ns());
        }
        while let Some(c) = ctx.try_recv(topics::COMMAND)? {
            console.command(c);
        }
        while let Some(s) = ctx.try_recv(topics::STATUS)? {
            console.status(s);
        }
        while let Some(e) = ctx.try_recv(topics::EVENT)? {
            console.event(e);
        }
        while let Some(l) = ctx.try_recv(topics::LINK)? {
            console.remote_link(l);
        }
        let now = ctx.now_ns();
        console.set_stale(
            self.last_feedback_ns
                .is_some_and(|t| now.saturating_sub(t) > STALE_AFTER_NS),
        );
        self.terminal.draw(|f| console.draw(f))?;
        let mut ignored = Vec::new();
        let quit = keys_until(
            frame_end,
            |c| {
                let stamp = Stamp {
                    tick: console.tick(),
                    ..Stamp::default()
                };
                ctx.publish(
                    topics::KEY,
                    Key {
                        stamp,
                        code: u32::from(c),
                    },
                )?;
                console.key_sent(c);
                Ok::<_, TaskError>(())
            },
            |c| ignored.push(c),
        )?;
        ignored.into_iter().for_each(|c| console.key_ignored(c));
        Ok(if quit { Next::Stop } else { Next::Wait })
    }
}
