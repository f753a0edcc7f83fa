//! The servo chain from desired foot motion to actuator codes (seed L880-921, eqs. 4.37-4.39;
//! listing Main L2894-2990, AX 10.1; decisions in docs/decisions.md "Servo").
//!
//! Per leg and tick:
//! 1. leg servo, a foot-position loop: `rate = desired rate + K_p (desired - measured position)`,
//!    the measured position being the forward kinematics of the joint feedback;
//! 2. joint rates `J^-1 rate` (eq. 4.39); a joint at a limit is not driven further into it;
//! 3. the leg's joint rates scaled down together to respect every joint-rate limit (the foot
//!    keeps its direction);
//! 4. 8-bit actuator codes, 128 = stop (`hexapod_vehicle::data_link`).
//!
//! A leg whose Jacobian is singular gets zero drive and is reported. When told to stop, every
//! drive is zero.

pub mod task;
pub mod tick;
pub use task::ServoTask;
pub use tick::{ServoCheckpointError, ServoTick};

use hexapod_vehicle::data_link::{DRIVE_STOP, Drives, drive_code};
use hexapod_vehicle::{JointPositions, JointRates, LEG_COUNT, LegKinematics, Vehicle};
use nalgebra::{Point3, Vector3};

/// Servo gains and margins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// Foot-position loop gain K_p.
    pub position_gain_per_s: f64,
    /// A joint this close to a limit (as a fraction of its range) is not driven further into it.
    pub limit_margin_fraction: f64,
}

impl Default for ServoParams {
    /// K_p = 5 /s: fast enough to hold a foot within millimetres at walking speeds, slow enough
    /// against the actuators' 30 ms lag.
    fn default() -> ServoParams {
        ServoParams {
            position_gain_per_s: 5.0,
            limit_margin_fraction: 0.005,
        }
    }
}

/// What the servo is asked for one foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootTarget {
    /// Desired foot position in the body frame.
    pub desired_pos_body_m: Point3<f64>,
    /// Desired foot rate in the body frame.
    pub desired_rate_body_m_s: Vector3<f64>,
}

/// The servo's output for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoOutput {
    /// Commanded joint rates after limiting.
    pub joint_rate: [JointRates; LEG_COUNT],
    /// The 18 actuator codes.
    pub drives: Drives,
    /// Per leg: the joint-rate limit scaled the command down.
    pub rate_limited: [bool; LEG_COUNT],
    /// Per leg: a joint was held at its position limit.
    pub at_joint_limit: [bool; LEG_COUNT],
    /// Per leg: the Jacobian was singular; the leg got zero drive.
    pub singular: [bool; LEG_COUNT],
    /// Position servos: each joint's goal, the desired foot by inverse kinematics, within the
    /// joint limits (where the desired foot cannot be reached, the joints hold where they are).
    pub goal_position: [JointPositions; LEG_COUNT],
    /// Position servos: the fastest each joint may approach its goal (its rate limit).
    pub goal_rate: [JointRates; LEG_COUNT],
}

impl ServoOutput {
    /// Zero drive everywhere.
    pub fn stopped() -> ServoOutput {
        ServoOutput {
            joint_rate: [JointRates(Vector3::zeros()); LEG_COUNT],
            drives: Drives::STOP,
            rate_limited: [false; LEG_COUNT],
            at_joint_limit: [false; LEG_COUNT],
            singular: [false; LEG_COUNT],
            goal_position: [JointPositions(Vector3::zeros()); LEG_COUNT],
            goal_rate: [JointRates(Vector3::zeros()); LEG_COUNT],
        }
    }
}

/// One servo tick for all six legs. `enabled = false` (shutdown, missing plan) gives zero drive.
pub fn servo(
    vehicle: &Vehicle,
    params: &ServoParams,
    measured: &[JointPositions; LEG_COUNT],
    targets: &[FootTarget; LEG_COUNT],
    enabled: bool,
) -> ServoOutput {
    let mut out = ServoOutput::stopped();
    if !enabled {
        return out;
    }
    for (i, leg) in vehicle.legs().iter().enumerate() {
        let q = &measured[i];
        let t = &targets[i];
        let limits = leg.limits();
        // Position servos: the desired foot's joints, each within its limits; a foot out of
        // reach holds its joints (the rate servo below reports it).
        out.goal_position[i] = match leg.inverse(&t.desired_pos_body_m) {
            Ok(goal) => JointPositions(Vector3::from_fn(|j, _| {
                goal.0[j].clamp(limits.min[j], limits.max[j])
            })),
            Err(_) => *q,
        };
        out.goal_rate[i] = JointRates(Vector3::from(limits.rate));
        let actual = leg.forward(q);
        let rate =
            t.desired_rate_body_m_s + (t.desired_pos_body_m - actual) * params.position_gain_per_s;
        let Ok(mut qd) = leg.joint_rates(q, &rate) else {
            out.singular[i] = true;
            continue;
        };
        for j in 0..3 {
            let margin = params.limit_margin_fraction * (limits.max[j] - limits.min[j]);
            let into_max = q.0[j] >= limits.max[j] - margin && qd.0[j] > 0.0;
            let into_min = q.0[j] <= limits.min[j] + margin && qd.0[j] < 0.0;
            if into_max || into_min {
                qd.0[j] = 0.0;
                out.at_joint_limit[i] = true;
            }
        }
        let (limited, scale) = limits.limit_rates(&qd);
        out.rate_limited[i] = scale < 1.0;
        out.joint_rate[i] = limited;
        out.drives.0[i] = core::array::from_fn(|j| {
            let code = drive_code(limited.0[j], limits.rate[j]);
            if limited.0[j] == 0.0 {
                DRIVE_STOP
            } else {
                code
            }
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::data_link::drive_rate;
    use hexapod_vehicle::{LegId, bundled_vehicles_dir};

    fn osu() -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap()
    }

    fn at_stance(v: &Vehicle) -> ([JointPositions; LEG_COUNT], [FootTarget; LEG_COUNT]) {
        let q = core::array::from_fn(|i| {
            v.legs()[i]
                .inverse(&v.stance_foot_body_m(LegId::ALL[i]))
                .unwrap()
        });
        let t = core::array::from_fn(|i| FootTarget {
            desired_pos_body_m: v.stance_foot_body_m(LegId::ALL[i]),
            desired_rate_body_m_s: Vector3::zeros(),
        });
        (q, t)
    }

    #[test]
    fn on_target_and_still_means_stop() {
        let v = osu();
        let (q, t) = at_stance(&v);
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        assert_eq!(out.drives, Drives::STOP);
        assert_eq!(
            servo(&v, &ServoParams::default(), &q, &t, false),
            ServoOutput::stopped()
        );
    }

    #[test]
    fn feedforward_rate_becomes_the_matching_joint_rates() {
        let v = osu();
        let (q, mut t) = at_stance(&v);
        let want = Vector3::new(0.02, -0.01, 0.03);
        t[2].desired_rate_body_m_s = want;
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        let leg = &v.legs()[2];
        let foot = leg.foot_rate(&q[2], &out.joint_rate[2]);
        assert!((foot - want).norm() < 1e-12);
        // The codes reproduce it within their resolution.
        let from_codes = JointRates(Vector3::from_fn(|j, _| {
            drive_rate(out.drives.0[2][j], leg.limits().rate[j])
        }));
        assert!((leg.foot_rate(&q[2], &from_codes) - want).norm() < 0.01);
        // Other legs: stopped.
        assert_eq!(out.drives.0[0], [DRIVE_STOP; 3]);
    }

    #[test]
    fn position_error_is_corrected_and_rates_are_limited_together() {
        let v = osu();
        let (q, mut t) = at_stance(&v);
        t[0].desired_pos_body_m.z += 0.01;
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        let up = v.legs()[0].foot_rate(&q[0], &out.joint_rate[0]);
        assert!((up - Vector3::new(0.0, 0.0, 0.05)).norm() < 1e-9, "{up:?}");
        // A huge request is scaled down to the rate limits, keeping its direction.
        t[1].desired_rate_body_m_s = Vector3::new(0.0, -5.0, 0.0);
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        assert!(out.rate_limited[1]);
        let rate = v.legs()[1].foot_rate(&q[1], &out.joint_rate[1]);
        assert!(rate.normalize().dot(&Vector3::new(0.0, -1.0, 0.0)) > 0.999);
        let lim = v.legs()[1].limits();
        assert!((0..3).all(|j| out.joint_rate[1].0[j].abs() <= lim.rate[j] + 1e-12));
        assert!((0..3).any(|j| (out.joint_rate[1].0[j].abs() - lim.rate[j]).abs() < 1e-12));
    }

    #[test]
    fn position_goals_are_the_desired_feet_within_the_limits() {
        let v = osu();
        let (q, mut t) = at_stance(&v);
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        for (i, (goal, q)) in out.goal_position.iter().zip(&q).enumerate() {
            assert!((goal.0 - q.0).norm() < 1e-9);
            assert_eq!(out.goal_rate[i].0, Vector3::from(v.legs()[i].limits().rate));
        }
        // A foot 2 cm up: its joints' goals are where the leg reaches it.
        t[0].desired_pos_body_m.z += 0.02;
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        let reached = v.legs()[0].forward(&out.goal_position[0]);
        assert!((reached - t[0].desired_pos_body_m).norm() < 1e-9);
        // Out of reach: the joints hold where they are.
        t[1].desired_pos_body_m.y -= 5.0;
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        assert_eq!(out.goal_position[1], q[1]);
    }

    #[test]
    fn joints_at_a_limit_are_not_driven_further_and_singular_legs_stop() {
        let v = osu();
        let (mut q, mut t) = at_stance(&v);
        let lim = *v.legs()[3].limits();
        q[3].0[0] = lim.max[0];
        // Ask the foot to swing forward (positive yaw for a right leg moves it... either way,
        // whatever drives joint 0 further past its max must be zeroed).
        t[3].desired_rate_body_m_s =
            v.legs()[3].foot_rate(&q[3], &JointRates(Vector3::new(0.5, 0.0, 0.0)));
        let out = servo(
            &v,
            &ServoParams {
                position_gain_per_s: 0.0,
                ..ServoParams::default()
            },
            &q,
            &t,
            true,
        );
        assert!(out.at_joint_limit[3] && out.joint_rate[3].0[0] == 0.0);
        // Straight knee: singular Jacobian, zero drive for that leg.
        q[4] = JointPositions(Vector3::new(0.0, -0.3, 0.0));
        let out = servo(&v, &ServoParams::default(), &q, &t, true);
        assert!(out.singular[4] && out.drives.0[4] == [DRIVE_STOP; 3]);
    }
}

/// Conversions to and from the graph's messages.
pub mod ipc {
    use hexapod_ipc_types as msg;
    use hexapod_vehicle::{JointPositions, LEG_COUNT};
    use nalgebra::{Point3, Vector3};

    use super::{FootTarget, ServoOutput};

    /// The servo's targets from a Plan message.
    pub fn targets(plan: &msg::Plan) -> [FootTarget; LEG_COUNT] {
        core::array::from_fn(|i| {
            let f = &plan.feet[i];
            FootTarget {
                desired_pos_body_m: Point3::new(
                    f.desired_pos_body_m.x,
                    f.desired_pos_body_m.y,
                    f.desired_pos_body_m.z,
                ),
                desired_rate_body_m_s: Vector3::new(
                    f.desired_rate_body_m_s.x,
                    f.desired_rate_body_m_s.y,
                    f.desired_rate_body_m_s.z,
                ),
            }
        })
    }

    /// The measured joint positions of a Feedback message.
    pub fn joint_positions(fb: &msg::Feedback) -> [JointPositions; LEG_COUNT] {
        fb.joint_position.map(|j| JointPositions(j.into()))
    }

    fn bits(flags: &[bool; LEG_COUNT]) -> u8 {
        flags
            .iter()
            .enumerate()
            .fold(0, |b, (i, &f)| b | (u8::from(f) << i))
    }

    /// The Joints message of a servo output.
    pub fn joints(
        out: &ServoOutput,
        stamp: msg::Stamp,
        plan_seq: u64,
        feedback_seq: u64,
        enabled: bool,
    ) -> msg::Joints {
        let mut j = msg::Joints::default();
        write_joints(&mut j, out, stamp, plan_seq, feedback_seq, enabled);
        j
    }

    /// Writes the Joints message of a servo output into `j` (a loaned sample: in place).
    pub fn write_joints(
        j: &mut msg::Joints,
        out: &ServoOutput,
        stamp: msg::Stamp,
        plan_seq: u64,
        feedback_seq: u64,
        enabled: bool,
    ) {
        *j = msg::Joints {
            stamp,
            plan_seq,
            feedback_seq,
            joint_rate: out.joint_rate.map(|r| r.0.into()),
            drives: core::array::from_fn(|k| out.drives.0[k / 3][k % 3]),
            rate_limited: bits(&out.rate_limited),
            at_joint_limit: bits(&out.at_joint_limit),
            singular: bits(&out.singular),
            enabled: u8::from(enabled),
            t_in_ns: 0,
            goal_position: out.goal_position.map(|q| q.0.into()),
            goal_rate: out.goal_rate.map(|r| r.0.into()),
        };
    }
}
