//! The arthropod leg of the OSU Hexapod: hip yaw about body Z, then femur pitch and knee pitch in
//! the leg plane, knee up (seed L474-476; geometry ASSUMED in docs/decisions.md, "Vehicle models").
//!
//! Joint order and sign: `q[0]` hip yaw (rad, positive counter-clockwise seen from above, zero =
//! leg straight out from its side); `q[1]` femur pitch (rad, from horizontal, positive = knee up);
//! `q[2]` knee bend (rad, 0 = straight, positive folds the tibia down). In the leg plane, with
//! rho the horizontal distance from the yaw axis:
//!
//! ```text
//! rho = coxa + femur cos q1 + tibia cos(q1 - q2)
//! z   =        femur sin q1 + tibia sin(q1 - q2)
//! ```

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use super::{JointLimits, JointPositions, KinematicsError, LegKinematics, mount_yaw, wrap_angle};
use crate::frames::LegId;

/// Horizontal distance from the yaw axis below which the yaw of a target is undefined.
const YAW_AXIS_EPS_M: f64 = 1e-9;

/// One arthropod leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArthropodLeg {
    id: LegId,
    hip_xy_m: Point2<f64>,
    mount_yaw_rad: f64,
    coxa_m: f64,
    femur_m: f64,
    tibia_m: f64,
    limits: JointLimits,
}

impl ArthropodLeg {
    /// Joint names, in joint order.
    pub const JOINT_NAMES: [&'static str; 3] = ["hip yaw", "femur", "knee"];

    /// A leg with its yaw axis at `hip_xy_m` (femur joint at body z = 0) and the given links.
    pub fn new(
        id: LegId,
        hip_xy_m: Point2<f64>,
        coxa_m: f64,
        femur_m: f64,
        tibia_m: f64,
        limits: JointLimits,
    ) -> ArthropodLeg {
        ArthropodLeg {
            id,
            hip_xy_m,
            mount_yaw_rad: mount_yaw(id),
            coxa_m,
            femur_m,
            tibia_m,
            limits,
        }
    }

    /// Distance in the leg plane from the femur joint to `foot_pos_body_m`: the span the femur
    /// and tibia must make. Reachable spans lie in [|femur - tibia|, femur + tibia].
    pub fn leg_plane_distance_m(&self, foot_pos_body_m: &Point3<f64>) -> f64 {
        let d = foot_pos_body_m.xy() - self.hip_xy_m;
        (d.norm() - self.coxa_m).hypot(foot_pos_body_m.z)
    }

    /// Shortest and longest span of femur and tibia.
    pub fn span_limits_m(&self) -> (f64, f64) {
        (
            (self.femur_m - self.tibia_m).abs(),
            self.femur_m + self.tibia_m,
        )
    }

    /// Horizontal reach and height in the leg plane for femur and knee angles.
    fn planar(&self, q1: f64, q2: f64) -> (f64, f64) {
        let t = q1 - q2;
        (
            self.coxa_m + self.femur_m * q1.cos() + self.tibia_m * t.cos(),
            self.femur_m * q1.sin() + self.tibia_m * t.sin(),
        )
    }
}

impl LegKinematics for ArthropodLeg {
    fn id(&self) -> LegId {
        self.id
    }

    fn limits(&self) -> &JointLimits {
        &self.limits
    }

    fn forward(&self, q: &JointPositions) -> Point3<f64> {
        let phi = self.mount_yaw_rad + q.0[0];
        let (rho, z) = self.planar(q.0[1], q.0[2]);
        Point3::new(
            self.hip_xy_m.x + rho * phi.cos(),
            self.hip_xy_m.y + rho * phi.sin(),
            z,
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
        let yaw = wrap_angle(d.y.atan2(d.x) - self.mount_yaw_rad);
        let rho = horizontal_m - self.coxa_m;
        let span = rho.hypot(p.z);
        let (min_m, max_m) = self.span_limits_m();
        if span > max_m || span < min_m || span == 0.0 {
            return Err(KinematicsError::OutOfReach {
                leg: self.id,
                distance_m: span,
                min_m,
                max_m,
            });
        }
        let (l1, l2) = (self.femur_m, self.tibia_m);
        // Law of cosines: interior knee angle, then the femur's angle above the hip-foot line.
        let interior = ((l1 * l1 + l2 * l2 - span * span) / (2.0 * l1 * l2))
            .clamp(-1.0, 1.0)
            .acos();
        let alpha = ((l1 * l1 + span * span - l2 * l2) / (2.0 * l1 * span))
            .clamp(-1.0, 1.0)
            .acos();
        let q = JointPositions(Vector3::new(
            yaw,
            p.z.atan2(rho) + alpha,
            core::f64::consts::PI - interior,
        ));
        self.limits.check(self.id, &q)?;
        Ok(q)
    }

    fn jacobian(&self, q: &JointPositions) -> Matrix3<f64> {
        let phi = self.mount_yaw_rad + q.0[0];
        let (q1, t) = (q.0[1], q.0[1] - q.0[2]);
        let (rho, _) = self.planar(q.0[1], q.0[2]);
        let (c, s) = (phi.cos(), phi.sin());
        let drho_dq1 = -self.femur_m * q1.sin() - self.tibia_m * t.sin();
        let dz_dq1 = self.femur_m * q1.cos() + self.tibia_m * t.cos();
        let drho_dq2 = self.tibia_m * t.sin();
        let dz_dq2 = -self.tibia_m * t.cos();
        Matrix3::new(
            -rho * s,
            c * drho_dq1,
            c * drho_dq2,
            rho * c,
            s * drho_dq1,
            s * drho_dq2,
            0.0,
            dz_dq1,
            dz_dq2,
        )
    }
}
