//! The servo as a task ([`hexapod_task`]): woken by each Plan, read where it lies, it makes
//! the Joints from the plan and the Feedback it was made from ([`ServoTick::joints_into`]),
//! built in the loaned sample. The same code runs as the `hexapod-servo` process and in
//! `hexapod replay --check`.

use core::time::Duration;

use hexapod_ipc_types::Source;
use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::ServoTick;

const SUBSCRIBES: [AnyTopic; 1] = [topics::PLAN.erased()];
const READS: [AnyTopic; 1] = [topics::FEEDBACK.erased()];
const PUBLISHES: [AnyTopic; 1] = [topics::JOINTS.erased()];

/// The servo's wiring: Plans wake it, it reads Feedback, it publishes Joints.
pub const WIRING: Wiring = Wiring {
    name: "servo",
    source: Source::Servo,
    subscribes: &SUBSCRIBES,
    triggered: true,
    idle: Idle::After(Duration::from_millis(200)),
    reads: &READS,
    publishes: &PUBLISHES,
};

/// The servo's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoConfig {
    /// The vehicle file.
    pub vehicle: std::path::PathBuf,
}

/// The servo's service tick, as a task.
#[derive(Clone)]
pub struct ServoTask {
    servo: ServoTick,
}

impl ServoTask {
    /// The task of `config`.
    pub fn from_config(config: &ServoConfig) -> Result<ServoTask, hexapod_vehicle::ConfigError> {
        let vehicle = hexapod_vehicle::Vehicle::load(&config.vehicle)?;
        Ok(ServoTask::new(ServoTick::new(
            vehicle,
            crate::ServoParams::default(),
        )))
    }

    /// The task around `servo`.
    pub fn new(servo: ServoTick) -> ServoTask {
        ServoTask { servo }
    }

    /// The tick inside (its checkpoint).
    pub fn tick(&self) -> &ServoTick {
        &self.servo
    }
}

impl Task for ServoTask {
    fn wiring(&self) -> Wiring {
        WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        let servo = &mut self.servo;
        // Each Plan is read where it lies and its Joints built in the loaned sample; the
        // servo keeps copies of the recent Feedback only (to find a plan's own).
        while let Some(sent) = ctx.recv_with(topics::PLAN, |plan| {
            let taken_ns = ctx.now_ns();
            while let Some(fb) = ctx.try_recv(topics::FEEDBACK)? {
                servo.feedback(fb);
            }
            ctx.publish_with(topics::JOINTS, |j| {
                servo.joints_into(plan, j).then(|| j.t_in_ns = taken_ns)
            })
        })? {
            sent?;
        }
        Ok(Next::Wait)
    }
}
