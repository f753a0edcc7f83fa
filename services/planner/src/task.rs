//! The planner as a task ([`hexapod_task`]): woken by each Feedback, it plans every one it is
//! to plan ([`PlannerTick::select`]) with its tick's Command, waiting for that Command as the
//! run's clock says ([`PlannerTick::step`]). The same code runs as the `hexapod-planner`
//! process and in `hexapod replay --check`.

use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_ipc_types::{Feedback, Source};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::tick::{Decision, PlannerTick};

const SUBSCRIBES: [AnyTopic; 2] = [topics::FEEDBACK.erased(), topics::COMMAND.erased()];
const PUBLISHES: [AnyTopic; 1] = [topics::PLAN.erased()];

/// The planner's wiring: Feedback wakes it, it waits on Commands, it publishes Plans.
pub const WIRING: Wiring = Wiring {
    name: "planner",
    source: Source::Planner,
    subscribes: &SUBSCRIBES,
    triggered: true,
    // Real time wakes every tick to notice a silent line; lockstep waits as long as it takes.
    idle: Idle::Clock,
    reads: &[],
    publishes: &PUBLISHES,
};

/// The planner's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// The vehicle file.
    pub vehicle: std::path::PathBuf,
    /// Without a fresh Command past its wait, keep the last one for this long, s, then halt.
    #[serde(default = "default_grace_s")]
    pub grace_s: f64,
}

fn default_grace_s() -> f64 {
    0.25
}

impl PlannerConfig {
    /// The planner of the vehicle file at `vehicle`, with the default grace.
    pub fn new(vehicle: std::path::PathBuf) -> PlannerConfig {
        PlannerConfig {
            vehicle,
            grace_s: default_grace_s(),
        }
    }
}

/// The planner's service tick, as a task.
#[derive(Clone)]
pub struct PlannerTask {
    tick: PlannerTick,
    /// The Feedback of one wake-up (kept, so a step allocates nothing once warm).
    batch: Vec<Feedback>,
}

impl PlannerTask {
    /// The task of `config` on the run's `clock`.
    pub fn from_config(
        config: &PlannerConfig,
        clock: hexapod_task::Clock,
    ) -> Result<PlannerTask, hexapod_vehicle::ConfigError> {
        let planner = crate::Planner::new(hexapod_vehicle::Vehicle::load(&config.vehicle)?);
        let tick = crate::tick::TickConfig {
            clock,
            grace_s: config.grace_s,
        };
        Ok(PlannerTask::new(PlannerTick::new(planner, tick)))
    }

    /// The task around `tick`.
    pub fn new(tick: PlannerTick) -> PlannerTask {
        PlannerTask {
            tick,
            batch: Vec::new(),
        }
    }

    /// The tick inside (its planner, its checkpoint).
    pub fn tick(&self) -> &PlannerTick {
        &self.tick
    }
}

impl Task for PlannerTask {
    fn wiring(&self) -> Wiring {
        WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        self.batch.clear();
        while let Some(fb) = ctx.try_recv(topics::FEEDBACK)? {
            self.batch.push(fb);
        }
        self.tick.select(&mut self.batch);
        for fb in &self.batch {
            let arrived_ns = ctx.now_ns();
            loop {
                while let Some(c) = ctx.try_recv(topics::COMMAND)? {
                    self.tick.command(c, ctx.now_ns());
                }
                // The Plan is built in the loaned sample; a wait hands it back unsent.
                let mut wait = None;
                let tick = &mut self.tick;
                let sent = ctx.publish_with(topics::PLAN, |plan| {
                    match tick.step(fb, arrived_ns, ctx.now_ns(), plan) {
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
                if !ctx.running() {
                    return Ok(Next::Stop);
                }
                ctx.wait_for(topics::COMMAND, w.unwrap_or(ctx.clock().wake_every()))?;
            }
        }
        Ok(Next::Wait)
    }
}
