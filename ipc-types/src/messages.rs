//! The topic types of the process graph (docs/architecture.md). Every one begins with a
//! [`Stamp`]; all are fixed-size and heap-free for zero-copy transport. Units are SI, frames as
//! in the field names (body frame X forward, Y left, Z up).

use crate::{ZeroCopySend, ros_message};

ros_message! {
    /// The header of every sample.
    Stamp = "hexapod_msgs/Stamp" {
        /// The control tick the sample belongs to.
        tick: u64,
        /// The publisher's sample counter.
        seq: u64,
        /// CLOCK_MONOTONIC at publication, ns (timing only, never used by an algorithm).
        t_pub_ns: u64,
        /// The publishing service (see [`crate::Source`]).
        source: u32,
        /// Per-topic flags.
        flags: u32,
    }
}

ros_message! {
    /// A vector.
    Vec3 = "hexapod_msgs/Vec3" {
        /// X component.
        x: f64,
        /// Y component.
        y: f64,
        /// Z component.
        z: f64,
    }
}

ros_message! {
    /// The three joints of a leg, in the leg kind's joint order and units.
    Joint3 = "hexapod_msgs/Joint3" {
        /// Joint 0 (hip yaw).
        q0: f64,
        /// Joint 1 (femur, or horizontal stroke).
        q1: f64,
        /// Joint 2 (knee, or vertical stroke).
        q2: f64,
    }
}

ros_message! {
    /// The remote operator's input as it arrived from a station on another computer (the
    /// robot's bridge -> input): the stick and deadman as held there, and the station's newest
    /// keys. Sent at a steady rate whether or not anything changed: its arrival is the link's
    /// heartbeat, and the input halts the vehicle when it stops (`LINK LOST`).
    Remote = "hexapod_msgs/Remote" {
        /// Header (`tick`: the newest Feedback tick the robot's bridge had seen on arrival;
        /// `t_pub_ns`: the arrival).
        stamp: Stamp,
        /// The station's sample counter.
        station_seq: u64,
        /// CLOCK_MONOTONIC on the station when it was sent, ns (timing only).
        station_sent_ns: u64,
        /// The stick as held (lateral + right, fore/aft + forward, twist + CCW), each in [-1, 1].
        stick: [f64; 3],
        /// The deadman: 1 held, 0 released.
        deadman: u8,
        /// Whether the station has a gamepad (0: its keys alone drive).
        pad_connected: u8,
        /// How many of `keys` are filled (up to 8).
        key_count: u8,
        /// The station's newest keys (console keys and pad buttons as key codes), oldest first:
        /// every sample repeats them, so a key in a lost sample still arrives in the next.
        keys: [u32; 8],
        /// The number of the newest key in `keys` (the station's key counter, from 1; 0: none
        /// yet): the input acts on each key once.
        newest_key: u64,
    }
}

ros_message! {
    /// The state of the link to the other computer, as one bridge sees it (published by each
    /// side's bridge, a few times a second and on every change; recorded on the robot).
    Link = "hexapod_msgs/Link" {
        /// Header.
        stamp: Stamp,
        /// 1 while the other side answers (its liveliness token is there and its samples come).
        connected: u8,
        /// Which side this is: 1 the robot, 2 the station.
        side: u8,
        /// The newest round trip, ns (a station's sample echoed back by the robot; 0 unknown).
        round_trip_ns: u64,
        /// The age of the newest sample from the other side, ns.
        newest_age_ns: u64,
        /// Samples sent to the other side.
        sent: u64,
        /// Samples received from it and passed on.
        received: u64,
        /// Samples dropped on arrival as malformed (length, version, a non-finite number, a
        /// value out of range): never acted on.
        dropped_malformed: u64,
        /// Samples dropped on arrival as late (older than one already passed on).
        dropped_late: u64,
        /// The robot's echo of the newest station sample it received (the station's
        /// `station_sent_ns`), from which the station measures the round trip.
        echo_station_sent_ns: u64,
        /// The other side's name, NUL-padded.
        peer: [u8; 32],
    }
}

ros_message! {
    /// The operator's command for one tick (published by `input`).
    Command = "hexapod_msgs/Command" {
        /// Header.
        stamp: Stamp,
        /// Commanded mode as the listing's key ('H', 'N', 'I', 'D', 'O', ...).
        mode: u8,
        /// Sub-command key (Manual Tripod 'S' / 'T'), 0 for none.
        sub_mode: u8,
        /// Selected leg 1..6, 0 for none.
        leg: u8,
        /// Deadman held (1) or released (0).
        deadman: u8,
        /// Joystick deflections in [-1, 1]: lateral (+ right), fore/aft (+ forward), twist (+ CCW).
        axes: [f64; 3],
        /// The operator's step height, m (the `+` and `-` keys; 0: the vehicle file's). The
        /// planner keeps it within the vehicle's range. Appended last: a recording made before
        /// it existed reads as 0, the vehicle's, which it was.
        step_height_m: f64,
        /// The stick as the operator holds it, each in [-1, 1] (lateral + right, fore/aft +
        /// forward, twist + CCW), before the joystick assignment turns it into `axes`: what the
        /// console's input line shows (the script's while the script drives). Appended, as the two below:
        /// zero in older recordings.
        stick: [f64; 3],
        /// The joystick assignment in force: 1 velocity, 2 turning centre, 3 Vertut.
        assignment: u8,
        /// Who drives this tick ([`crate::Driver`]).
        driver: u8,
        /// Vertut (`assignment` 3): the heading the twist sets, rad, in the odometry frame
        /// (the Plan's `odometry.z`), for the console to draw; 0 in the other assignments.
        /// Appended last: zero in older recordings.
        heading_set_rad: f64,
    }
}

ros_message! {
    /// The vehicle's feedback for one tick, decoded by `link`.
    Feedback = "hexapod_msgs/Feedback" {
        /// Header.
        stamp: Stamp,
        /// Joint positions per leg.
        joint_position: [Joint3; 6],
        /// Joint rates per leg.
        joint_rate: [Joint3; 6],
        /// Body-frame force of each foot on the ground (z < 0 under load).
        foot_force_body_n: [Vec3; 6],
        /// Gyro pitch.
        pitch_rad: f64,
        /// Gyro roll.
        roll_rad: f64,
        /// Status word 0 of the data link.
        status_flags: u32,
        /// The 72 raw feedback words as received.
        words: [u16; 72],
        /// Link frames dropped so far (CRC, bad type).
        link_dropped_frames: u64,
        /// Link bytes skipped so far while resynchronizing.
        link_skipped_bytes: u64,
    }
}

ros_message! {
    /// One foot of a plan.
    FootPlan = "hexapod_msgs/FootPlan" {
        /// Desired position in the body frame.
        desired_pos_body_m: Vec3,
        /// Desired rate in the body frame.
        desired_rate_body_m_s: Vec3,
        /// 0 support, 1 transfer.
        phase: u8,
        /// 0 ground, 1 lift-off, 2 return, 3 place-down.
        transfer: u8,
        /// Measured contact used.
        contact: u8,
    }
}

ros_message! {
    /// The planner's output for one tick.
    Plan = "hexapod_msgs/Plan" {
        /// Header.
        stamp: Stamp,
        /// The seq of the Command this plan used.
        command_seq: u64,
        /// The seq of the Feedback this plan used.
        feedback_seq: u64,
        /// Mode in force (key).
        mode: u8,
        /// Normalize Body has completed.
        normalized: u8,
        /// A SpecialSection is running.
        special_section: u8,
        /// `static_margin_m` and `esm_m` are valid.
        has_stability: u8,
        /// Warning bits.
        warnings: u32,
        /// The six feet.
        feet: [FootPlan; 6],
        /// Commanded body linear rate.
        body_linear_m_s: Vec3,
        /// Commanded body angular rate.
        body_angular_rad_s: Vec3,
        /// The commanded planar velocity (u, v, r): the stick's in Dual and Manual Tripod, the
        /// body's commanded rates in the other modes.
        command_velocity: Vec3,
        /// Static margin of the support feet.
        static_margin_m: f64,
        /// Energy Stability Margin of the support feet.
        esm_m: f64,
        /// SpecialSections so far.
        special_count: u64,
        /// Tripod interchanges so far.
        interchange_count: u64,
        /// Dead-reckoned pose (x, y, yaw).
        odometry: Vec3,
        /// `osp_ab_m` is valid.
        has_osp: u8,
        /// Body Stabilization's OSP (a, b) and the progress towards it (a, b).
        osp_ab_m: [f64; 4],
        /// Feet on the support boundary: the first `boundary_count` of `boundary_legs`.
        boundary_count: u8,
        /// The support boundary's vertices counter-clockwise, as leg indices 0-5 (level frame).
        boundary_legs: [u8; 6],
        /// The Energy Stability Level (eq. 5.21) of each boundary edge, from `boundary_legs[k]`
        /// to the next vertex (the seed's energy-level segments, Figure 5.3).
        energy_level_m: [f64; 6],
        /// Critical feet, bit i for leg index i: lifting one would leave less than the
        /// static-margin threshold (seed L6189-6233).
        critical_feet: u8,
        /// The leg under Individual Foot Control, 1-6 (0: none): the predicted support polygon
        /// is the support feet without it.
        selected_leg: u8,
        /// The fraction of the stick the velocity governor held back (0: the stick passed
        /// unchanged; 0.38: the body moved at 62 % of it). Appended last: a recording made
        /// before it existed reads as 0, which it was.
        governor_cut: f64,
        /// The step height in force, m (appended; 0 in older recordings).
        step_height_m: f64,
        /// Support feet lost so far: a foot that lost its ground contact under load (the
        /// per-leg LOST FOOT warnings say which; appended, 0 in older recordings).
        lost_foot_count: u64,
        /// The foot (1-6) this tick's CRITICAL or KINEMATIC LIMIT was about; 0: none. Appended,
        /// as the two below: zero in older recordings.
        refused_leg: u8,
        /// Why it was refused ([`crate::RefusalCode`]).
        refusal: u8,
        /// For a CRITICAL refusal: the static margin lifting the foot would leave, m.
        refusal_margin_m: f64,
        /// CLOCK_MONOTONIC when the planner took the Feedback this answers, ns: with
        /// `stamp.t_pub_ns`, the planner's step inside its process (timing only, never used by
        /// an algorithm; appended, 0 in older recordings).
        t_in_ns: u64,
    }
}

ros_message! {
    /// The servo's output for one tick.
    Joints = "hexapod_msgs/Joints" {
        /// Header.
        stamp: Stamp,
        /// The seq of the Plan this used.
        plan_seq: u64,
        /// The seq of the Feedback this used.
        feedback_seq: u64,
        /// Commanded joint rates per leg.
        joint_rate: [Joint3; 6],
        /// The 18 actuator codes (128 = stop), leg-major.
        drives: [u8; 18],
        /// Per-leg bits: rate-limited.
        rate_limited: u8,
        /// Per-leg bits: a joint held at its limit.
        at_joint_limit: u8,
        /// Per-leg bits: singular Jacobian, zero drive.
        singular: u8,
        /// 0 when the servo is holding (zero drive).
        enabled: u8,
        /// CLOCK_MONOTONIC when the servo took the Plan this answers, ns: with
        /// `stamp.t_pub_ns`, the servo's step (timing only; appended, 0 in older recordings).
        t_in_ns: u64,
        /// Position servos: the joint goals per leg, the desired feet by inverse kinematics,
        /// within the joint limits (appended, as below: zero in older recordings).
        goal_position: [Joint3; 6],
        /// Position servos: the fastest each joint may approach its goal, rad/s (the
        /// vehicle's joint rate limits).
        goal_rate: [Joint3; 6],
    }
}

ros_message! {
    /// The simulator's ground truth (recorded; never read by the control path).
    Truth = "hexapod_msgs/Truth" {
        /// Header.
        stamp: Stamp,
        /// World position of the body origin.
        position_world_m: Vec3,
        /// Heading.
        yaw_rad: f64,
        /// Pitch.
        pitch_rad: f64,
        /// Roll.
        roll_rad: f64,
        /// World foot positions.
        feet_world_m: [Vec3; 6],
        /// Contact per foot.
        contact: [u8; 6],
        /// Vertical ground reaction per foot.
        force_n: [f64; 6],
        /// Slipped this tick, per foot.
        slipped: [u8; 6],
        /// The vehicle has tipped over.
        tipped_over: u8,
        /// What touches an obstacle (the simulator's capsules): bit 0 the body, bit 1 + i leg
        /// index i. Appended: 0 in older recordings.
        collision: u8,
    }
}

ros_message! {
    /// A body velocity from a Foxglove Teleop panel (`/cmd_vel`, a `geometry_msgs/Twist`), as
    /// the Foxglove view received it; the input service takes it as the stick while they keep
    /// coming.
    Teleop = "hexapod_msgs/Teleop" {
        /// Header (the tick the view had seen when it came).
        stamp: Stamp,
        /// Linear velocity, body frame (x forward, y left), m/s.
        linear_m_s: Vec3,
        /// Angular velocity (z counter-clockwise), rad/s.
        angular_rad_s: Vec3,
    }
}

ros_message! {
    /// A key pressed at the console.
    Key = "hexapod_msgs/Key" {
        /// Header.
        stamp: Stamp,
        /// Unicode scalar value of the key.
        code: u32,
    }
}

ros_message! {
    /// A launcher or fault event.
    Event = "hexapod_msgs/Event" {
        /// Header.
        stamp: Stamp,
        /// What happened (see the launcher's event kinds).
        kind: u32,
        /// The service concerned.
        service: u32,
        /// A number that goes with it (exit code, restart count, ...).
        value: i64,
        /// UTF-8 text, NUL-padded.
        text: [u8; 64],
    }
}

impl Event {
    /// An event of `kind` about `service` at `tick`, with `text` cut to the 64 bytes there are
    /// (at a character's boundary). The publisher stamps the rest.
    pub fn new(
        tick: u64,
        kind: crate::EventKind,
        service: crate::Source,
        value: i64,
        text: &str,
    ) -> Event {
        let mut t = [0u8; 64];
        let mut n = text.len().min(t.len());
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        t[..n].copy_from_slice(&text.as_bytes()[..n]);
        Event {
            stamp: Stamp {
                tick,
                ..Stamp::default()
            },
            kind: kind as u32,
            service: service as u32,
            value,
            text: t,
        }
    }

    /// The text, up to its padding.
    pub fn text(&self) -> String {
        let n = self
            .text
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.text.len());
        String::from_utf8_lossy(&self.text[..n]).into_owned()
    }
}

ros_message! {
    /// A service's health.
    Status = "hexapod_msgs/Status" {
        /// Header.
        stamp: Stamp,
        /// The service.
        service: u32,
        /// 0 starting, 1 running, 2 degraded, 3 stopping.
        state: u32,
        /// Restarts so far.
        restarts: u32,
        /// Deadline misses so far.
        deadline_misses: u64,
        /// Samples dropped so far.
        dropped: u64,
        /// A link on a servo bus: the tick's bus time, ns: the write of its goals and the read
        /// of the servos' state they answer (appended, as the three below: zero in older
        /// recordings and on the OSU link).
        bus_round_trip_ns: u64,
        /// A link on a servo bus: answers that did not come, so far.
        bus_timeouts: u64,
        /// A link on a servo bus: answers with a bad checksum or CRC, so far.
        bus_bad_checksums: u64,
        /// A link on a servo bus: answers with their error bits set, so far.
        bus_servo_errors: u64,
    }
}

/// The message vectors and the libraries' nalgebra vectors, one way and the other: every service
/// converts at its edge, with these.
mod conversions {
    use super::{Joint3, Vec3};
    use nalgebra::{Point3, Vector3};

    impl From<Vector3<f64>> for Vec3 {
        fn from(v: Vector3<f64>) -> Vec3 {
            Vec3 {
                x: v.x,
                y: v.y,
                z: v.z,
            }
        }
    }

    impl From<Point3<f64>> for Vec3 {
        fn from(p: Point3<f64>) -> Vec3 {
            Vec3::from(p.coords)
        }
    }

    impl From<Vec3> for Vector3<f64> {
        fn from(v: Vec3) -> Vector3<f64> {
            Vector3::new(v.x, v.y, v.z)
        }
    }

    impl From<Vector3<f64>> for Joint3 {
        fn from(q: Vector3<f64>) -> Joint3 {
            Joint3 {
                q0: q.x,
                q1: q.y,
                q2: q.z,
            }
        }
    }

    impl From<Joint3> for Vector3<f64> {
        fn from(j: Joint3) -> Vector3<f64> {
            Vector3::new(j.q0, j.q1, j.q2)
        }
    }
}
