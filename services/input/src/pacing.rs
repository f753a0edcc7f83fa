//! The input's service tick: when each tick's Command is made and published.
//!
//! Command(n + 1) (and at 1 kHz a few more, see [`lead_ticks`]) is published as soon as
//! Feedback(n) arrives, so it is waiting at the planner when Feedback(n + 1) comes: the control
//! path feedback -> planner -> servo -> link then has three hops, not four (the operator's state
//! is sampled a period or a few ms earlier, which a person at a joystick cannot notice). The
//! first Feedback seen also brings its own tick's Command, so a (re)started input never leaves
//! the planner waiting. No Command is made for the run's end tick or later.
//!
//! In real time the input does not wake on feedback: it reads it and sleeps until half a period
//! after the latest (a wake-up on Feedback would land on the planner's core at the planner's
//! moment, and delay it). [`InputTick::feedback`] returns that sleep; the clock comes in as a
//! value.
//!
//! The Vertut assignment closes its loop on the planner's odometry. The Commands made on
//! Feedback(n) use the pose of Plan(n - 1), never a later one: Plan(n - 1) is certainly here
//! once Feedback(n) is (it went to the servo and the link first), while Plan(n) is being made
//! at the same moment. So in lockstep the same run gives the same Commands, whatever the timing.

use std::ops::Range;
use std::path::Path;
use std::time::Duration;

use anyhow::Context as _;
use hexapod_ipc_types::{self as msg};

use crate::gamepad::PadState;
use crate::remote::RemoteOperator;
use crate::vertut::Pose;
use crate::{Operator, OperatorConfig, Timeline};

/// How many recent Plan poses are kept (the one wanted is at most a few ticks old).
const POSES_KEPT: usize = 8;

/// The least time ahead a Command is published, s.
pub const LEAD_S: f64 = 0.003;

/// How many ticks ahead Commands are published: at least one, and at least [`LEAD_S`], so a
/// burst of Feedback (a vehicle catching up after a stall of its line) finds its Commands
/// waiting instead of waiting for the input's next wake-up.
pub fn lead_ticks(dt_s: f64) -> u64 {
    ((LEAD_S / dt_s).ceil() as u64).clamp(1, 16)
}

/// The operator, the script, and the pacing of the Commands.
pub struct InputTick {
    operator: Operator,
    timeline: Timeline,
    end_tick: u64,
    lead: u64,
    half_period_ns: u64,
    /// The next tick without a Command.
    next: Option<u64>,
    /// Keys pressed since the last Command.
    keys: Vec<char>,
    /// The newest Teleop Twist: the tick it was stamped with and its stick.
    teleop: Option<(u64, [f64; 3])>,
    /// A Twist holds this many ticks.
    teleop_hold_ticks: u64,
    /// The latest Plans' poses by tick, oldest first.
    poses: std::collections::VecDeque<(u64, Pose)>,
    /// The remote station, when the robot listens for one.
    remote: Option<RemoteOperator>,
    /// Events not yet published: the tick, the kind and the value.
    events: Vec<(u64, msg::EventKind, i64)>,
    dt_s: f64,
}

impl InputTick {
    /// An input for `timeline` ending at `end_tick` (default: the script's end).
    pub fn new(operator: Operator, timeline: Timeline, dt_s: f64, end_tick: Option<u64>) -> Self {
        InputTick {
            end_tick: end_tick.unwrap_or(timeline.end_tick),
            timeline,
            lead: lead_ticks(dt_s),
            half_period_ns: (dt_s * 0.5e9) as u64,
            next: None,
            keys: Vec::new(),
            teleop: None,
            teleop_hold_ticks: (operator.teleop_hold_s() / dt_s).round().max(1.0) as u64,
            poses: std::collections::VecDeque::with_capacity(POSES_KEPT),
            operator,
            remote: None,
            events: Vec::new(),
            dt_s,
        }
    }

    /// Takes input from a remote station too (the robot listens for one): Halt until it arms
    /// the vehicle, and whenever its input is older than the operator file's deadline.
    pub fn with_remote(mut self) -> InputTick {
        self.remote = Some(RemoteOperator::new(
            self.operator.remote_deadline_s(),
            self.dt_s,
        ));
        self
    }

    /// A remote station's sample came through the bridge (ignored without [`Self::with_remote`]).
    pub fn remote(&mut self, r: &msg::Remote) {
        if let Some(o) = self.remote.as_mut() {
            o.arrive(r);
        }
    }

    /// The events made since the last call (the tick, the kind, the value): the link to a
    /// remote station lost, returned, re-armed.
    pub fn take_events(&mut self) -> std::vec::Drain<'_, (u64, msg::EventKind, i64)> {
        self.events.drain(..)
    }

    /// The input of a run: the scenario's script, the vehicle's joystick rates, and the
    /// operator file (assignment, deadzone, gamepad mapping) if one is given.
    pub fn load(
        scenario: &Path,
        vehicle: &Path,
        operator: Option<&Path>,
        dt_s: f64,
        end_tick: Option<u64>,
    ) -> anyhow::Result<InputTick> {
        let text = hexapod_vehicle::config_file::read_text(scenario)
            .with_context(|| format!("reading {}", scenario.display()))?;
        let timeline = Timeline::parse(&text, dt_s)
            .with_context(|| format!("scenario {}", scenario.display()))?;
        let vehicle = hexapod_vehicle::Vehicle::load(vehicle)?;
        let config = match operator {
            Some(path) => {
                let text = hexapod_vehicle::config_file::read_text(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                toml::from_str::<OperatorConfig>(&text)
                    .with_context(|| format!("operator file {}", path.display()))?
            }
            None => OperatorConfig::default(),
        };
        let j = &vehicle.config().joystick;
        let cfg = vehicle.config();
        let operator = Operator::new(
            config,
            j.tripod_linear_m_s,
            j.tripod_angular_rad_s,
            cfg.gait.step_height_range(&cfg.geometry),
        );
        Ok(InputTick::new(operator, timeline, dt_s, end_tick))
    }

    /// The real-time sleep before the first Feedback: half a period.
    pub fn first_sleep(&self) -> Duration {
        Duration::from_nanos(self.half_period_ns)
    }

    /// A Teleop Twist came from the Foxglove view.
    pub fn teleop(&mut self, t: &msg::Teleop) {
        let stick = self
            .operator
            .teleop_stick(t.linear_m_s.x, t.linear_m_s.y, t.angular_rad_s.z);
        self.teleop = Some((t.stamp.tick, stick));
    }

    /// A Plan came from the planner: its dead-reckoned pose, for the Vertut assignment.
    pub fn plan(&mut self, p: &msg::Plan) {
        if self.poses.len() == POSES_KEPT {
            self.poses.pop_front();
        }
        self.poses.push_back((
            p.stamp.tick,
            Pose {
                x_m: p.odometry.x,
                y_m: p.odometry.y,
                yaw_rad: p.odometry.z,
            },
        ));
    }

    /// The pose of the newest Plan before tick `n`.
    fn pose_before(&self, n: u64) -> Option<Pose> {
        self.poses
            .iter()
            .rev()
            .find(|(tick, _)| *tick < n)
            .map(|(_, pose)| *pose)
    }

    /// A key came from the console (a Unicode scalar value; anything else is ignored).
    pub fn key(&mut self, code: u32) {
        self.keys.extend(char::from_u32(code));
    }

    /// Feedback(n) arrived (published at `fb.stamp.t_pub_ns`, read at `now_ns`): the Commands
    /// of the ticks now due, each sent through `send` (stamped with its tick; seq, source and
    /// time are the publisher's), and how long to sleep in real time.
    pub fn feedback<E>(
        &mut self,
        fb: &msg::Feedback,
        pad: Option<&PadState>,
        now_ns: u64,
        mut send: impl FnMut(msg::Command) -> Result<(), E>,
    ) -> Result<Duration, E> {
        self.operator.set_pose(self.pose_before(fb.stamp.tick));
        for tick in self.due(fb.stamp.tick) {
            let hold = self.teleop_hold_ticks;
            self.operator.set_teleop(
                self.teleop
                    .filter(|(at, _)| tick <= at + hold)
                    .map(|(_, stick)| stick),
            );
            let remote = self.remote.as_mut().map(|r| r.tick(tick));
            if let Some(r) = &remote {
                self.keys.extend(&r.keys);
                self.operator.set_remote(r.stick);
                self.events
                    .extend(r.events.iter().map(|&(kind, value)| (tick, kind, value)));
            }
            let mut c = self
                .operator
                .command(&self.keys, pad, &self.timeline.at(tick));
            self.keys.clear();
            let halted = remote.as_ref().is_some_and(|r| r.halted);
            if halted {
                // LINK LOST (or not yet armed): Halt with the stick centred, whatever any
                // source asked; the operator's own mode waits for the re-arm.
                c.mode = b'H';
                c.axes = [0.0; 3];
                c.stick = [0.0; 3];
                c.deadman = 0;
            }
            send(msg::Command {
                stamp: msg::Stamp {
                    tick,
                    flags: if halted {
                        msg::StampFlags::LINK_LOST.0
                    } else {
                        0
                    },
                    ..msg::Stamp::default()
                },
                mode: c.mode,
                sub_mode: c.sub_mode,
                leg: c.leg,
                deadman: c.deadman,
                axes: c.axes,
                step_height_m: c.step_height_m,
                stick: c.stick,
                assignment: c.assignment,
                driver: c.driver as u8,
                heading_set_rad: c.heading_set_rad,
            })?;
        }
        self.next = Some(fb.stamp.tick + 1 + self.lead);
        // Wake again half a period after this feedback (mid-way to the next).
        let wake_ns = fb.stamp.t_pub_ns + self.half_period_ns;
        Ok(Duration::from_nanos(
            wake_ns
                .saturating_sub(now_ns)
                .clamp(self.half_period_ns / 4, 2 * self.half_period_ns),
        ))
    }

    /// The ticks whose Commands are due once Feedback(`tick`) is here.
    fn due(&self, tick: u64) -> Range<u64> {
        let from = self.next.map_or(tick, |t| t.max(tick));
        from..(tick + 1 + self.lead).min(self.end_tick)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const MS: u64 = 1_000_000;

    fn input(dt_s: f64, end_tick: u64) -> InputTick {
        let timeline = Timeline::parse("duration_s = 10.0\n", dt_s).unwrap();
        let steps = hexapod_vehicle::StepHeightRange {
            default_m: 0.05,
            min_m: 0.025,
            max_m: 0.1,
            increment_m: 0.0125,
        };
        let operator = Operator::new(OperatorConfig::default(), 0.1, 0.1, steps);
        InputTick::new(operator, timeline, dt_s, Some(end_tick))
    }

    fn feedback(tick: u64, t_pub_ns: u64) -> msg::Feedback {
        msg::Feedback {
            stamp: msg::Stamp {
                tick,
                t_pub_ns,
                ..msg::Stamp::default()
            },
            ..msg::Feedback::default()
        }
    }

    fn ticks(i: &mut InputTick, fb: &msg::Feedback, now_ns: u64) -> (Vec<u64>, Duration) {
        let mut out = Vec::new();
        let sleep = i
            .feedback(fb, None, now_ns, |c| {
                out.push(c.stamp.tick);
                Ok::<(), ()>(())
            })
            .unwrap();
        (out, sleep)
    }

    #[test]
    fn commands_run_a_period_ahead_and_the_first_feedback_brings_its_own() {
        let mut i = input(0.01, 100);
        assert_eq!(ticks(&mut i, &feedback(5, 0), 0).0, [5, 6]);
        assert_eq!(ticks(&mut i, &feedback(6, 0), 0).0, [7]);
        // Feedback repeated (a restarted link): nothing new is due.
        assert_eq!(ticks(&mut i, &feedback(6, 0), 0).0, Vec::<u64>::new());
    }

    #[test]
    fn at_1_khz_commands_lead_by_three_ms_and_stop_at_the_end_tick() {
        assert_eq!(lead_ticks(0.001), 3);
        assert_eq!(lead_ticks(0.01), 1);
        let mut i = input(0.001, 6);
        assert_eq!(ticks(&mut i, &feedback(0, 0), 0).0, [0, 1, 2, 3]);
        assert_eq!(ticks(&mut i, &feedback(1, 0), 0).0, [4]);
        assert_eq!(ticks(&mut i, &feedback(2, 0), 0).0, [5]);
        assert_eq!(ticks(&mut i, &feedback(3, 0), 0).0, Vec::<u64>::new());
    }

    #[test]
    fn real_time_sleeps_until_half_a_period_after_the_feedback_within_bounds() {
        let mut i = input(0.01, 100);
        assert_eq!(i.first_sleep(), Duration::from_millis(5));
        assert_eq!(
            ticks(&mut i, &feedback(0, 10 * MS), 12 * MS).1,
            Duration::from_millis(3)
        );
        // Read late (a stall): at least a quarter of the half period.
        let late = ticks(&mut i, &feedback(1, 10 * MS), 40 * MS).1;
        assert_eq!(late, Duration::from_micros(1250));
        // From the future (clocks of two processes): at most a period.
        let early = ticks(&mut i, &feedback(2, 90 * MS), 0).1;
        assert_eq!(early, Duration::from_millis(10));
    }

    fn plan(tick: u64, yaw_rad: f64) -> msg::Plan {
        msg::Plan {
            stamp: msg::Stamp {
                tick,
                ..msg::Stamp::default()
            },
            odometry: msg::Vec3 {
                z: yaw_rad,
                ..msg::Vec3::default()
            },
            ..msg::Plan::default()
        }
    }

    #[test]
    fn commands_on_feedback_n_use_the_pose_of_plan_n_minus_1_only() {
        let mut i = input(0.01, 100);
        assert_eq!(i.pose_before(5), None);
        i.plan(&plan(3, 0.3));
        i.plan(&plan(4, 0.4));
        // Plan(5) raced in before Feedback(5) was handled: not used.
        i.plan(&plan(5, 0.5));
        assert_eq!(i.pose_before(5).map(|p| p.yaw_rad), Some(0.4));
        for t in 6..30 {
            i.plan(&plan(t, 0.0));
        }
        assert_eq!(i.poses.len(), POSES_KEPT);
    }

    #[test]
    fn keys_go_into_the_next_command_only() {
        let mut i = input(0.01, 100);
        i.key(u32::from('D'));
        let mut modes = Vec::new();
        i.feedback(&feedback(0, 0), None, 0, |c| {
            modes.push(c.mode);
            Ok::<(), ()>(())
        })
        .unwrap();
        assert_eq!(modes, [b'D', b'D']);
        i.key(0xD800); // not a scalar value: ignored
        assert!(i.keys.is_empty());
    }
}
