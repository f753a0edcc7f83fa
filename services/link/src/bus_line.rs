//! The link over a Dynamixel bus (`[link] protocol = "dynamixel1" | "dynamixel2"`): each
//! Joints' position goals go out in one sync write, and the servos' present state comes back
//! as Feedback. Nothing arrives unasked on a bus, so the link numbers the ticks: in lockstep the
//! Feedback read after the goals of Joints(n) is Feedback(n + 1); in real time the link reads
//! the servos once a period, each read the next tick, and writes goals as Joints come.
//!
//! * Goals: each joint's goal angle through the servo map to ticks, its goal rate to the
//!   servo's goal velocity. A Joints with the servo not enabled holds every joint where it is.
//! * Feedback: joint angles and rates through the map; each foot's force on the ground from its
//!   three servos' loads, `F = (J^T)^-1 tau` (the simulator's loads are `J^T F`), which the
//!   planner's contact thresholds judge as they judge a force sensor. There is no attitude
//!   sensor on the bus: pitch and roll read 0, and the status says so
//!   (`STATUS_NO_ATTITUDE_SENSOR`).
//! * Torque goes on at start, holding where each servo stands, and off when the watchdog fires
//!   or the link stops.
//! * A servo that does not answer, or answers corrupted or with its error bits set, is counted
//!   and named; its joint keeps its last good reading. The policy says whether the run goes on
//!   ([`FaultPolicy::Hold`]) or the link stops ([`FaultPolicy::Stop`]). When a servo begins to
//!   fail, fails differently, or answers well again is a [`ServoChange`]: the link sends each as
//!   an Event, once, where the counts grow every tick a servo stays silent.

use hexapod_dynamixel::{Goal, Line, Master, Present, ServoFault, ServoMap};
use hexapod_ipc_types::{self as msg};
use hexapod_vehicle::{JointPositions, LEG_COUNT, LegKinematics, Vehicle};
use nalgebra::Vector3;

/// Reads in a row with no servo answering before the Feedback is stale, by default (the
/// graph file's `[link] stale_ticks`).
pub const DEFAULT_STALE_AFTER_READS: u32 = 3;

/// What a servo fault does to the run (the graph file's `[link] bus_policy`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultPolicy {
    /// Count it, name it, keep the joint's last good reading and its last goal; go on.
    #[default]
    Hold,
    /// Stop the link with the servo's name (the supervisor decides what follows).
    Stop,
}

impl FaultPolicy {
    /// Its name in a configuration (`hold`, `stop`).
    pub const fn name(self) -> &'static str {
        match self {
            FaultPolicy::Hold => "hold",
            FaultPolicy::Stop => "stop",
        }
    }
}

/// The bus's faults so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusCounts {
    /// Answers that did not come.
    pub timeouts: u64,
    /// Answers with a bad checksum or CRC.
    pub bad_checksums: u64,
    /// Answers with error bits set.
    pub servo_errors: u64,
    /// Watchdog stops (torque off for a silent servo stage).
    pub watchdog_stops: u64,
}

/// A servo fault of one read, named.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("servo {id} (leg {leg} {joint}): {fault}")]
pub struct NamedFault {
    /// The servo's ID.
    pub id: u8,
    /// Its leg, 1-6.
    pub leg: usize,
    /// Its joint's name.
    pub joint: &'static str,
    /// What happened, in words.
    pub fault: String,
}

/// A servo's answers changed between reads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ServoChange {
    /// It began to fail, or fails differently now.
    Failed(NamedFault),
    /// It answers well again.
    Recovered {
        /// The servo's ID.
        id: u8,
        /// Its leg, 1-6.
        leg: usize,
        /// Its joint's name.
        joint: &'static str,
    },
}

impl ServoChange {
    /// The servo's ID.
    pub fn id(&self) -> u8 {
        match self {
            ServoChange::Failed(f) => f.id,
            ServoChange::Recovered { id, .. } => *id,
        }
    }
}

impl std::fmt::Display for ServoChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ServoChange::Failed(fault) => fault.fmt(f),
            ServoChange::Recovered { id, leg, joint } => {
                write!(f, "servo {id} (leg {leg} {joint}): answers again")
            }
        }
    }
}

/// The link's side of a Dynamixel bus.
pub struct BusLine {
    master: Master,
    map: ServoMap,
    vehicle: Vehicle,
    policy: FaultPolicy,
    ids: [u8; 18],
    goals: [Goal; 18],
    present: [Result<Present, ServoFault>; 18],
    /// The last good reading of each joint: angle, rate and torque.
    last: [[(f64, f64, f64); 3]; LEG_COUNT],
    counts: BusCounts,
    /// What each servo's last read found wrong (None: it answered well).
    failing: [Option<String>; 18],
    /// The changes of `failing` not yet taken.
    changes: Vec<ServoChange>,
    torque_on: bool,
    tick: u64,
    /// Reads in a row in which no servo answered at all.
    silent_reads: u32,
    /// After this many silent reads the Feedback is stale ([`msg::StampFlags::STALE`]).
    stale_after_reads: u32,
    /// The map's goal lead over the tick period: how many ticks of its motion each goal is
    /// sent ahead.
    lead_ticks: f64,
    /// The joint goals of the last tick's write, rad (None after a hold, or before the first).
    last_goal: Option<[[f64; 3]; LEG_COUNT]>,
}

impl BusLine {
    /// A line for the robot of `map` (whose vehicle is `vehicle`), waiting `timeout` for each
    /// answer.
    pub fn new(
        map: ServoMap,
        vehicle: Vehicle,
        policy: FaultPolicy,
        timeout: std::time::Duration,
    ) -> BusLine {
        let model = map.servo[0][0].model;
        let ids = map.ids();
        BusLine {
            master: Master::new(model, timeout),
            goals: core::array::from_fn(|k| Goal {
                id: ids[k],
                position_tick: 0,
                velocity: 1,
            }),
            ids,
            map,
            vehicle,
            policy,
            present: [Err(ServoFault::Timeout); 18],
            last: [[(0.0, 0.0, 0.0); 3]; LEG_COUNT],
            counts: BusCounts::default(),
            failing: Default::default(),
            changes: Vec::new(),
            torque_on: false,
            tick: 0,
            silent_reads: 0,
            stale_after_reads: DEFAULT_STALE_AFTER_READS,
            lead_ticks: 0.0,
            last_goal: None,
        }
    }

    /// Goals sent `map.goal_lead_s` ahead of the plan on ticks of `period_s`: each joint's
    /// goal moved on by its change since the last tick, that many ticks over (a velocity
    /// feed-forward; a lead of 0 sends the plan's goals as they are).
    pub fn tick_period(mut self, period_s: f64) -> BusLine {
        self.lead_ticks = if period_s > 0.0 {
            self.map.goal_lead_s / period_s
        } else {
            0.0
        };
        self
    }

    /// Feedback after `reads` silent reads in a row is stale (at least 1).
    pub fn stale_after(mut self, reads: u32) -> BusLine {
        self.stale_after_reads = reads.max(1);
        self
    }

    /// Reads in a row in which no servo answered.
    pub fn silent_reads(&self) -> u32 {
        self.silent_reads
    }

    /// Whether the last Feedback was stale: the whole bus silent for the stale limit, so it
    /// only repeats the last good readings.
    pub fn stale(&self) -> bool {
        self.silent_reads >= self.stale_after_reads
    }

    /// The faults so far.
    pub fn counts(&self) -> BusCounts {
        self.counts
    }

    /// Whether the servos' torque is on.
    pub fn torque_on(&self) -> bool {
        self.torque_on
    }

    /// The servos whose answers changed (began to fail, fail differently, recovered) since
    /// the last call, in the order of the reads.
    pub fn take_changes(&mut self) -> Vec<ServoChange> {
        std::mem::take(&mut self.changes)
    }

    /// The tick of the next Feedback.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Reads every servo: the faulty ones named (and counted), or all good.
    fn read(&mut self, line: &mut impl Line) -> std::io::Result<Vec<NamedFault>> {
        self.master
            .read_present(line, &self.ids, &mut self.present)?;
        let mut faults = Vec::new();
        let names = self.vehicle.legs()[0].limits().names;
        for k in 0..18 {
            let (leg, j) = (k / 3, k % 3);
            match self.present[k] {
                Ok(p) => {
                    let m = &self.map.servo[leg][j];
                    let spec = m.model.spec();
                    let gear = m.ticks_per_rad / spec.ticks_per_rad;
                    let rate = m.sign * f64::from(p.velocity) * spec.velocity_unit_rad_s / gear;
                    let torque =
                        m.sign * f64::from(p.load) * spec.load_unit * spec.stall_torque_nm * gear;
                    self.last[leg][j] = (m.angle_rad(p.position_tick), rate, torque);
                    if self.failing[k].take().is_some() {
                        self.changes.push(ServoChange::Recovered {
                            id: self.ids[k],
                            leg: leg + 1,
                            joint: names[j],
                        });
                    }
                }
                Err(f) => {
                    let fault = match f {
                        ServoFault::Timeout => {
                            self.counts.timeouts += 1;
                            "no answer".to_owned()
                        }
                        ServoFault::BadChecksum => {
                            self.counts.bad_checksums += 1;
                            "a corrupted answer".to_owned()
                        }
                        ServoFault::Error(e) => {
                            self.counts.servo_errors += 1;
                            hexapod_dynamixel::error::describe(self.map.protocol, e)
                        }
                        ServoFault::ShortAnswer => {
                            self.counts.servo_errors += 1;
                            "a short answer".to_owned()
                        }
                    };
                    let named = NamedFault {
                        id: self.ids[k],
                        leg: leg + 1,
                        joint: names[j],
                        fault,
                    };
                    if self.failing[k].as_ref() != Some(&named.fault) {
                        self.failing[k] = Some(named.fault.clone());
                        self.changes.push(ServoChange::Failed(named.clone()));
                    }
                    faults.push(named);
                }
            }
        }
        Ok(faults)
    }

    /// Start-up: reads every servo (all must answer) and switches the torque on. A servo
    /// whose torque comes on holds its goal, which after power-up is where it stands (and
    /// after a restart of the link, the last goal sent): no goals are written here, since a
    /// write of the goals is a tick to a lockstep simulator. The changes of the attempts
    /// before all answered (a bus still powering up) are not kept.
    pub fn start(&mut self, line: &mut impl Line) -> std::io::Result<Result<(), Vec<NamedFault>>> {
        let faults = self.read(line)?;
        if !faults.is_empty() {
            return Ok(Err(faults));
        }
        self.changes.clear();
        self.master.set_torque(line, &self.ids, true)?;
        self.torque_on = true;
        Ok(Ok(()))
    }

    /// Every servo's goal where it stands now.
    fn hold(&mut self, line: &mut impl Line) -> std::io::Result<()> {
        self.last_goal = None;
        for k in 0..18 {
            let (leg, j) = (k / 3, k % 3);
            let m = &self.map.servo[leg][j];
            self.goals[k].position_tick = m.tick(self.last[leg][j].0);
            self.goals[k].velocity = m
                .model
                .spec()
                .rate_to_goal_velocity(m.servo_rate(self.vehicle.legs()[leg].limits().rate[j]));
        }
        self.master.write_goals(line, &self.goals)
    }

    /// The goals of `joints` out, in one sync write (torque back on if the watchdog had
    /// taken it off). Lockstep: the Feedback of tick `joints.stamp.tick + 1` follows.
    pub fn goals(&mut self, line: &mut impl Line, joints: &msg::Joints) -> std::io::Result<()> {
        if !self.torque_on {
            self.master.set_torque(line, &self.ids, true)?;
            self.torque_on = true;
        }
        self.tick = self.tick.max(joints.stamp.tick + 1);
        if joints.enabled == 0 {
            return self.hold(line);
        }
        let goal: [[f64; 3]; LEG_COUNT] =
            core::array::from_fn(|leg| Vector3::from(joints.goal_position[leg]).into());
        for k in 0..18 {
            let (leg, j) = (k / 3, k % 3);
            let m = &self.map.servo[leg][j];
            let limits = self.vehicle.legs()[leg].limits();
            // Led by its motion since the last tick, within the joint's limits.
            let moved = self
                .last_goal
                .map_or(0.0, |last| goal[leg][j] - last[leg][j]);
            let led = (goal[leg][j] + self.lead_ticks * moved).clamp(limits.min[j], limits.max[j]);
            let rate = Vector3::from(joints.goal_rate[leg])[j];
            self.goals[k].position_tick = m.tick(led);
            self.goals[k].velocity = m.model.spec().rate_to_goal_velocity(m.servo_rate(rate));
        }
        self.last_goal = Some(goal);
        self.master.write_goals(line, &self.goals)
    }

    /// Reads the servos into `out`, the Feedback of the current tick; then the tick advances
    /// (real time: the next period's Feedback is the next tick, goals or not). Returns the
    /// faults of the read; with the Stop policy, any is an error.
    pub fn feedback(
        &mut self,
        line: &mut impl Line,
        out: &mut msg::Feedback,
    ) -> std::io::Result<Result<Vec<NamedFault>, Vec<NamedFault>>> {
        let faults = self.read(line)?;
        let silent = faults.len() == self.ids.len()
            && self
                .present
                .iter()
                .all(|p| matches!(p, Err(ServoFault::Timeout)));
        self.silent_reads = if silent {
            self.silent_reads.saturating_add(1)
        } else {
            0
        };
        self.write_feedback(out);
        if self.stale() {
            out.stamp.flags |= msg::StampFlags::STALE.0;
        }
        self.tick += 1;
        Ok(match (self.policy, faults.is_empty()) {
            (FaultPolicy::Stop, false) => Err(faults),
            _ => Ok(faults),
        })
    }

    /// The watchdog fired (no Joints for its time, real time): torque off.
    pub fn watchdog(&mut self, line: &mut impl Line) -> std::io::Result<()> {
        if self.torque_on {
            self.counts.watchdog_stops += 1;
        }
        self.release(line)
    }

    /// Torque off (the watchdog, or the link stopping).
    pub fn release(&mut self, line: &mut impl Line) -> std::io::Result<()> {
        self.master.set_torque(line, &self.ids, false)?;
        self.torque_on = false;
        Ok(())
    }

    fn write_feedback(&self, out: &mut msg::Feedback) {
        let stats = self.master.decode_stats();
        *out = msg::Feedback {
            stamp: msg::Stamp {
                tick: self.tick,
                ..msg::Stamp::default()
            },
            link_dropped_frames: stats.bad_checksums,
            link_skipped_bytes: stats.skipped_bytes,
            status_flags: u32::from(hexapod_vehicle::data_link::STATUS_NO_ATTITUDE_SENSOR),
            ..msg::Feedback::default()
        };
        for (leg, kin) in self.vehicle.legs().iter().enumerate() {
            let [a, b, c] = self.last[leg];
            let q = JointPositions(Vector3::new(a.0, b.0, c.0));
            out.joint_position[leg] = q.0.into();
            out.joint_rate[leg] = Vector3::new(a.1, b.1, c.1).into();
            let tau = Vector3::new(a.2, b.2, c.2);
            let force = kin
                .jacobian(&q)
                .transpose()
                .try_inverse()
                .map_or(Vector3::zeros(), |jt_inv| jt_inv * tau);
            out.foot_force_body_n[leg] = force.into();
        }
    }
}
