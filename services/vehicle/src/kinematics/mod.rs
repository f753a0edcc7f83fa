//! Leg kinematics behind one trait, so the planner and servo never see the leg's mechanism.
//!
//! The seed lists no kinematics (the `Cartesian` routine is not in the appendix, AX 3.3): it only
//! uses `CommandJointRate = InverseJacobian · FootRate` (seed L2979-2982, eq. 4.39). Each
//! implementation here supplies forward kinematics, inverse kinematics that never panics or
//! returns NaN, the Jacobian of eq. 4.37/4.38 and its inverse, and the joint limits.

mod arthropod;
mod pantograph;

pub use arthropod::ArthropodLeg;
pub use pantograph::PantographLeg;

use nalgebra::{Matrix3, Point3, Vector3};

use crate::frames::LegId;

/// Joint positions of one leg, in the leg kind's joint order and units (revolute joints in rad,
/// prismatic strokes in m; see each implementation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointPositions(pub Vector3<f64>);

/// Joint rates of one leg, in the same order, in rad/s or m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointRates(pub Vector3<f64>);

/// Position and rate limits of the three joints of a leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit per joint.
    pub min: [f64; 3],
    /// Upper position limit per joint.
    pub max: [f64; 3],
    /// Largest allowed |rate| per joint.
    pub rate: [f64; 3],
    /// Joint names for messages, in joint order.
    pub names: [&'static str; 3],
}

impl JointLimits {
    /// Whether every joint is within its position limits.
    pub fn contains(&self, q: &JointPositions) -> bool {
        (0..3).all(|j| q.0[j] >= self.min[j] && q.0[j] <= self.max[j])
    }

    /// The first joint outside its position limits, as an error for `leg`.
    pub fn check(&self, leg: LegId, q: &JointPositions) -> Result<(), KinematicsError> {
        match (0..3).find(|&j| !(q.0[j] >= self.min[j] && q.0[j] <= self.max[j])) {
            None => Ok(()),
            Some(j) => Err(KinematicsError::JointLimit {
                leg,
                joint: self.names[j],
                value: q.0[j],
                min: self.min[j],
                max: self.max[j],
            }),
        }
    }

    /// Each joint clamped into its position limits.
    pub fn clamp_positions(&self, q: &JointPositions) -> JointPositions {
        JointPositions(Vector3::from_fn(|j, _| {
            q.0[j].clamp(self.min[j], self.max[j])
        }))
    }

    /// The rates scaled down uniformly so that no joint exceeds its rate limit; the direction in
    /// joint space (and so, to first order, the foot direction) is kept. Returns the scale applied
    /// (1 when nothing was limited). Non-finite rates give zero rates and scale 0.
    pub fn limit_rates(&self, qd: &JointRates) -> (JointRates, f64) {
        if !qd.0.iter().all(|x| x.is_finite()) {
            return (JointRates(Vector3::zeros()), 0.0);
        }
        let worst = (0..3)
            .map(|j| qd.0[j].abs() / self.rate[j])
            .fold(0.0_f64, f64::max);
        if worst <= 1.0 {
            (*qd, 1.0)
        } else {
            let scale = 1.0 / worst;
            (JointRates(qd.0 * scale), scale)
        }
    }
}

/// Why a kinematics request has no answer. Every failure is a value, never a panic or a NaN.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The target had a NaN or infinite coordinate.
    #[error("{leg}: target foot position is not finite")]
    NonFinite {
        /// The leg asked.
        leg: LegId,
    },
    /// The target is on (or too close to) the hip yaw axis, where yaw is undefined.
    #[error("{leg}: target is on the hip yaw axis ({horizontal_m:.6} m from it)")]
    OnYawAxis {
        /// The leg asked.
        leg: LegId,
        /// Horizontal distance of the target from the yaw axis.
        horizontal_m: f64,
    },
    /// The target is farther or nearer than the leg's links can span.
    #[error(
        "{leg}: target out of reach: leg-plane distance {distance_m:.4} m outside [{min_m:.4}, {max_m:.4}] m"
    )]
    OutOfReach {
        /// The leg asked.
        leg: LegId,
        /// Distance from the femur joint to the target in the leg plane.
        distance_m: f64,
        /// Shortest span of the links.
        min_m: f64,
        /// Longest span of the links.
        max_m: f64,
    },
    /// The only solution puts a joint outside its limits.
    #[error("{leg}: {joint} would be {value:.4}, outside its limits [{min:.4}, {max:.4}]")]
    JointLimit {
        /// The leg asked.
        leg: LegId,
        /// Name of the joint.
        joint: &'static str,
        /// The joint value the target needs.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// The Jacobian is (numerically) singular at this configuration.
    #[error("{leg}: Jacobian is singular (normalized determinant {normalized_det:.3e})")]
    Singular {
        /// The leg asked.
        leg: LegId,
        /// |det J| divided by the product of its column norms (1 = well conditioned, 0 = singular).
        normalized_det: f64,
    },
}

/// Below this normalized determinant the Jacobian is treated as singular.
pub const SINGULARITY_THRESHOLD: f64 = 1e-6;

/// Kinematics of one leg in the body frame.
pub trait LegKinematics {
    /// The leg this model belongs to.
    fn id(&self) -> LegId;

    /// Position and rate limits.
    fn limits(&self) -> &JointLimits;

    /// Foot position in the body frame for joint positions `q`.
    fn forward(&self, q: &JointPositions) -> Point3<f64>;

    /// Joint positions that put the foot at `foot_pos_body_m`, within the joint limits.
    fn inverse(&self, foot_pos_body_m: &Point3<f64>) -> Result<JointPositions, KinematicsError>;

    /// The Jacobian d(foot position)/d(q) at `q` (eq. 4.37): foot rate = J · joint rates.
    fn jacobian(&self, q: &JointPositions) -> Matrix3<f64>;

    /// The inverse Jacobian at `q` (eq. 4.39), or `Singular` near a singularity.
    fn inverse_jacobian(&self, q: &JointPositions) -> Result<Matrix3<f64>, KinematicsError> {
        let j = self.jacobian(q);
        let scale = j.column(0).norm() * j.column(1).norm() * j.column(2).norm();
        let normalized_det = if scale > 0.0 {
            j.determinant().abs() / scale
        } else {
            0.0
        };
        if normalized_det.is_nan() || normalized_det < SINGULARITY_THRESHOLD {
            return Err(KinematicsError::Singular {
                leg: self.id(),
                normalized_det,
            });
        }
        j.try_inverse().ok_or(KinematicsError::Singular {
            leg: self.id(),
            normalized_det,
        })
    }

    /// Foot rate in the body frame produced by joint rates `qd` at `q` (eq. 4.37).
    fn foot_rate(&self, q: &JointPositions, qd: &JointRates) -> Vector3<f64> {
        self.jacobian(q) * qd.0
    }

    /// Joint rates that produce the body-frame foot rate `foot_rate_body_m_s` at `q` (eq. 4.39).
    fn joint_rates(
        &self,
        q: &JointPositions,
        foot_rate_body_m_s: &Vector3<f64>,
    ) -> Result<JointRates, KinematicsError> {
        if !foot_rate_body_m_s.iter().all(|x| x.is_finite()) {
            return Err(KinematicsError::NonFinite { leg: self.id() });
        }
        Ok(JointRates(self.inverse_jacobian(q)? * foot_rate_body_m_s))
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(core::f64::consts::TAU);
    if w > core::f64::consts::PI {
        w - core::f64::consts::TAU
    } else {
        w
    }
}

/// Yaw of a leg's zero-yaw direction: straight out from its side of the body.
pub(crate) fn mount_yaw(leg: LegId) -> f64 {
    leg.side().y_sign() * core::f64::consts::FRAC_PI_2
}

/// Any leg of a supported kind; static dispatch keeps per-leg calls cheap and `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Leg {
    /// Three revolute joints (OSU Hexapod).
    Arthropod(ArthropodLeg),
    /// Yaw plus pantograph (ASV).
    Pantograph(PantographLeg),
}

macro_rules! dispatch {
    ($self:ident, $leg:ident => $e:expr) => {
        match $self {
            Leg::Arthropod($leg) => $e,
            Leg::Pantograph($leg) => $e,
        }
    };
}

impl LegKinematics for Leg {
    fn id(&self) -> LegId {
        dispatch!(self, l => l.id())
    }
    fn limits(&self) -> &JointLimits {
        dispatch!(self, l => l.limits())
    }
    fn forward(&self, q: &JointPositions) -> Point3<f64> {
        dispatch!(self, l => l.forward(q))
    }
    fn inverse(&self, p: &Point3<f64>) -> Result<JointPositions, KinematicsError> {
        dispatch!(self, l => l.inverse(p))
    }
    fn jacobian(&self, q: &JointPositions) -> Matrix3<f64> {
        dispatch!(self, l => l.jacobian(q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> JointLimits {
        JointLimits {
            min: [-1.0, -1.0, 0.0],
            max: [1.0, 1.0, 2.0],
            rate: [1.0, 2.0, 0.5],
            names: ["a", "b", "c"],
        }
    }

    #[test]
    fn rate_limit_scales_uniformly() {
        let (r, s) = limits().limit_rates(&JointRates(Vector3::new(0.5, 4.0, 0.25)));
        assert!((s - 0.5).abs() < 1e-15);
        assert_eq!(r.0, Vector3::new(0.25, 2.0, 0.125));
        let (r, s) = limits().limit_rates(&JointRates(Vector3::new(0.5, 1.0, 0.25)));
        assert_eq!((r.0, s), (Vector3::new(0.5, 1.0, 0.25), 1.0));
        let (r, s) = limits().limit_rates(&JointRates(Vector3::new(f64::NAN, 0.0, 0.0)));
        assert_eq!((r.0, s), (Vector3::zeros(), 0.0));
    }

    #[test]
    fn check_names_the_joint() {
        let leg = LegId::ALL[2];
        let err = limits()
            .check(leg, &JointPositions(Vector3::new(0.0, 0.0, 2.5)))
            .unwrap_err();
        assert_eq!(
            err,
            KinematicsError::JointLimit {
                leg,
                joint: "c",
                value: 2.5,
                min: 0.0,
                max: 2.0
            }
        );
        assert!(
            limits()
                .check(leg, &JointPositions(Vector3::new(f64::NAN, 0.0, 1.0)))
                .is_err()
        );
    }

    #[test]
    fn wrap_angle_range() {
        use core::f64::consts::PI;
        for a in [-7.0, -PI, -1.0, 0.0, 1.0, PI, 4.0, 10.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let turns = (w - a) / core::f64::consts::TAU;
            assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}");
        }
    }
}
