//! The live view as a task ([`hexapod_task`]): a reader of every graph topic (no wake-up is
//! sent to it, so it never holds up the control path). Each pass hands every sample to the
//! Foxglove server as it is recorded, feeds the 3D view, publishes a Teleop panel's newest
//! Twist for the input, and draws the 3D channels for a viewer. The server is the process's.

use core::time::Duration;
use std::sync::Arc;

use hexapod_ipc_types::topics::{self, AnyTopic, Topic};
use hexapod_ipc_types::{RosMessage, Source};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::teleop::{TeleopCounts, TeleopSlot};
use crate::{Bridge, View3d};

/// How often the 3D channels are drawn, and the topics passed on.
pub const PERIOD: Duration = Duration::from_millis(10);
/// How often the robot description (and the terrain) are sent again, ns: a viewer that joins
/// later gets them.
const DESCRIPTION_EVERY_NS: u64 = 1_000_000_000;

const READS: [AnyTopic; 8] = [
    topics::COMMAND.erased(),
    topics::FEEDBACK.erased(),
    topics::PLAN.erased(),
    topics::JOINTS.erased(),
    topics::KEY.erased(),
    topics::EVENT.erased(),
    topics::STATUS.erased(),
    topics::TRUTH.erased(),
];
const PUBLISHES: [AnyTopic; 1] = [topics::TELEOP.erased()];

/// The view's wiring: every topic read, the teleop published.
pub const WIRING: Wiring = Wiring {
    name: "foxglove",
    source: Source::Foxglove,
    subscribes: &[],
    triggered: false,
    idle: Idle::Clock,
    reads: &READS,
    publishes: &PUBLISHES,
};

/// The live view, as a task.
pub struct FoxgloveTask {
    bridge: Bridge,
    view: View3d,
    slot: Arc<TeleopSlot>,
    teleop_on: bool,
    /// The viewer's clock for the 3D channels' stamps (wall time: Foxglove shows dates).
    stamp_ns: fn() -> u64,
    /// The newest tick seen.
    tick: u64,
    counts: TeleopCounts,
    /// When the teleop counts and the description were last sent, ns (the context's clock).
    reported_ns: Option<u64>,
    described_ns: Option<u64>,
}

impl FoxgloveTask {
    /// The view serving through `bridge`, taking teleop from `slot` when `teleop_on`; its 3D
    /// channels stamped by `stamp_ns`.
    pub fn new(
        bridge: Bridge,
        view: View3d,
        slot: Arc<TeleopSlot>,
        teleop_on: bool,
        stamp_ns: fn() -> u64,
    ) -> FoxgloveTask {
        FoxgloveTask {
            bridge,
            view,
            slot,
            teleop_on,
            stamp_ns,
            tick: 0,
            counts: TeleopCounts::default(),
            reported_ns: None,
            described_ns: None,
        }
    }

    /// A Teleop panel's newest Twist, stamped with the newest tick seen: the input holds it
    /// for its teleop time from that tick. One a pass at most; the rest are counted.
    fn teleop(&mut self, ctx: &Context<'_>) -> Result<(), TaskError> {
        let taken = self.slot.take();
        if let Some(mut t) = taken.twist.filter(|_| self.teleop_on) {
            t.stamp.tick = self.tick;
            ctx.publish(topics::TELEOP, t)?;
            self.counts.published += 1;
        }
        self.counts.add(&taken, self.teleop_on);
        if let Some(why) = &taken.last_refusal
            && self.counts.refused.is_power_of_two()
        {
            tracing::warn!(
                refused = self.counts.refused,
                "a /cmd_vel message was refused: {why}"
            );
        }
        // The counts in the log (and so the recording), once a second while teleop comes.
        let now = ctx.now_ns();
        if self.counts.changed
            && self
                .reported_ns
                .is_none_or(|t| now.saturating_sub(t) >= DESCRIPTION_EVERY_NS)
        {
            tracing::info!(
                published = self.counts.published,
                dropped = self.counts.dropped(),
                refused = self.counts.refused,
                "teleop: /cmd_vel taken at most once a pass, the rest dropped"
            );
            self.counts.changed = false;
            self.reported_ns = Some(now);
        }
        Ok(())
    }
}

/// Every waiting sample of `topic` to the server, each also to `also`.
fn pass<T: RosMessage + Copy + 'static>(
    ctx: &Context<'_>,
    bridge: &Bridge,
    topic: Topic<T>,
    mut also: impl FnMut(T),
) -> Result<(), TaskError> {
    while let Some(m) = ctx.try_recv(topic)? {
        bridge.raw(topic.erased(), &m.to_cdr());
        also(m);
    }
    Ok(())
}

impl Task for FoxgloveTask {
    fn wiring(&self) -> Wiring {
        WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        let (bridge, view, tick) = (&self.bridge, &mut self.view, &mut self.tick);
        pass(ctx, bridge, topics::COMMAND, |_| {})?;
        pass(ctx, bridge, topics::FEEDBACK, |m| view.feedback(m))?;
        pass(ctx, bridge, topics::PLAN, |m| {
            *tick = (*tick).max(m.stamp.tick);
            view.plan(m);
        })?;
        pass(ctx, bridge, topics::JOINTS, |_| {})?;
        pass(ctx, bridge, topics::KEY, |_| {})?;
        pass(ctx, bridge, topics::EVENT, |_| {})?;
        pass(ctx, bridge, topics::STATUS, |_| {})?;
        pass(ctx, bridge, topics::TRUTH, |m| view.truth(m))?;
        self.teleop(ctx)?;
        let stamp = (self.stamp_ns)();
        // Drawn only for a viewer (the plans wait, a bounded few, for one to come).
        if self.bridge.watched()
            && let Some((_, messages)) = self.view.take(stamp)
        {
            self.bridge.tick(&messages);
        }
        let now = ctx.now_ns();
        if self
            .described_ns
            .is_none_or(|t| now.saturating_sub(t) >= DESCRIPTION_EVERY_NS)
        {
            self.bridge
                .robot_description(&self.view.robot_description());
            if let Some(t) = self.view.terrain(stamp) {
                self.bridge.terrain(&t);
            }
            self.described_ns = Some(now);
        }
        Ok(Next::Sleep(PERIOD))
    }
}
