//! The ASV's pantograph leg: hip yaw rotates the leg plane; two actuators drive the pantograph so
//! that the foot moves `ratio` times each stroke, horizontal and vertical decoupled (seed L494;
//! model ASSUMED in docs/decisions.md, "Vehicle models"). The Jacobian is nearly constant, which is why the pantograph
//! was chosen; the planner runs on it unchanged.
//!
//! Joint order: `q[0]` hip yaw (rad, zero = straight out from the side), `q[1]` horizontal stroke
//! (m), `q[2]` vertical stroke (m). With rho the horizontal distance from the yaw axis:
//!
//! ```text
//! rho = neutral_reach + ratio q1
//! z   = neutral_z     + ratio q2
//! ```

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use super::{JointLimits, JointPositions, KinematicsError, LegKinematics, mount_yaw, wrap_angle};
use crate::frames::LegId;

/// Horizontal distance from the yaw axis below which the yaw of a target is undefined.
const YAW_AXIS_EPS_M: f64 = 1e-9;

/// One pantograph leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PantographLeg {
    id: LegId,
    hip_xy_m: Point2<f64>,
    mount_yaw_rad: f64,
    ratio: f64,
    neutral_reach_m: f64,
    neutral_z_m: f64,
    limits: JointLimits,
}

impl PantographLeg {
    /// Joint names, in joint order.
    pub const JOINT_NAMES: [&'static str; 3] = ["hip yaw", "horizontal stroke", "vertical stroke"];

    /// A leg with its yaw axis at `hip_xy_m`.
    pub fn new(
        id: LegId,
        hip_xy_m: Point2<f64>,
        ratio: f64,
        neutral_reach_m: f64,
        neutral_z_m: f64,
        limits: JointLimits,
    ) -> PantographLeg {
        PantographLeg {
            id,
            hip_xy_m,
            mount_yaw_rad: mount_yaw(id),
            ratio,
            neutral_reach_m,
            neutral_z_m,
            limits,
        }
    }
}

impl LegKinematics for PantographLeg {
    fn id(&self) -> LegId {
        self.id
    }

    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn forward(&self, q: &JointPositions) -> Point3<f64> {
        let phi = self.mount_yaw_rad + q.0[0];
        let rho = self.neutral_reach_m + self.ratio * q.0[1];
        Point3::new(
            self.hip_xy_m.x + rho * phi.cos(),
            self.hip_xy_m.y + rho * phi.sin(),
            self.neutral_z_m + self.ratio * q.0[2],
        )
    }

    fn inverse(&self, p: &Point3<f64>) -> Result<JointPositions, KinematicsError> {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(KinematicsError::NonFinite { leg: self.id });
        }
        let d = p.xy() - self.hip_xy_m;
        let horizontal_m = d.norm();
        if horizontal_m < YAW_AXIS_EPS_M {
            return Err(KinematicsError::OnYawAxis {
                leg: self.id,
                horizontal_m,
            });
        }
        let q = JointPositions(Vector3::new(
            wrap_angle(d.y.atan2(d.x) - self.mount_yaw_rad),
            (horizontal_m - self.neutral_reach_m) / self.ratio,
            (p.z - self.neutral_z_m) / self.ratio,
        ));
        self.limits.check(self.id, &q)?;
        Ok(q)
    }

    fn jacobian(&self, q: &JointPositions) -> Matrix3<f64> {
        let phi = self.mount_yaw_rad + q.0[0];
        let rho = self.neutral_reach_m + self.ratio * q.0[1];
        let (c, s) = (phi.cos(), phi.sin());
        let k = self.ratio;
        Matrix3::new(-rho * s, k * c, 0.0, rho * c, k * s, 0.0, 0.0, 0.0, k)
    }
}
