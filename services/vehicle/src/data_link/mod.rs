//! Scales of the OSU data link (seed L476-483): 18 drive words of 8 data bits from the computer to
//! the vehicle, 72 feedback words of 10 data bits back.
//!
//! The seed gives no scale factors (AX 10.2); these are ours, derived from the vehicle file, and
//! shared here because both ends (the simulated or real vehicle, and the servo and link driver)
//! must agree on them without depending on each other. For the same reason the frames that
//! carry the words on the serial line ([`wire`], with its [`crc16`]) are defined here.

pub mod crc16;
pub mod wire;

use nalgebra::Vector3;

use crate::config::Sensors;
use crate::frames::LEG_COUNT;
use crate::kinematics::{JointLimits, JointPositions, JointRates, LegKinematics};
use crate::model::Vehicle;

/// Number of drive (command) words: one per joint actuator (seed L478).
pub const DRIVE_WORDS: usize = 18;

/// Number of feedback words (seed L478-483).
pub const FEEDBACK_WORDS: usize = 72;

/// The 18 drive codes, `[leg index][joint]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Drives(pub [[u8; 3]; LEG_COUNT]);

impl Drives {
    /// Every actuator stopped.
    pub const STOP: Drives = Drives([[DRIVE_STOP; 3]; LEG_COUNT]);
}

/// Status-word 0 bit: the vehicle has tipped over.
pub const STATUS_TIPPED_OVER: u16 = 1 << 0;
/// Status-word 0 bit: the vehicle's command watchdog has zeroed the drives.
pub const STATUS_WATCHDOG_TRIPPED: u16 = 1 << 1;
/// Status-word 0 bit: at least one joint is against a hard stop.
pub const STATUS_JOINT_AT_LIMIT: u16 = 1 << 2;
/// Status-word 0 bit: nothing measures the attitude (a servo bus): pitch and roll read 0, which
/// is not level but unknown.
pub const STATUS_NO_ATTITUDE_SENSOR: u16 = 1 << 3;

/// The 72 feedback words, typed by the seed's allocation (L481-483): 18 joint positions,
/// 18 joint rates, 18 foot-force components, 4 attitude channels, 14 status channels.
/// Every word holds 10 data bits.
///
/// Status channels: word 0 holds the `STATUS_*` flags; words 1..=6 hold, per leg, bit j set when
/// joint j is at its lower stop and bit 3+j when at its upper stop; words 7..=13 are not used by
/// this vehicle model and read 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeedbackWords {
    /// Joint position codes, `[leg index][joint]`.
    pub joint_position: [[u16; 3]; LEG_COUNT],
    /// Joint rate codes.
    pub joint_rate: [[u16; 3]; LEG_COUNT],
    /// Body-frame force of each foot on the ground, x, y, z codes (z < 0 under load, as the
    /// listing's `-ActualForce.Z >= threshold` contact test expects, seed L2954).
    pub foot_force: [[u16; 3]; LEG_COUNT],
    /// Gyro pitch, gyro roll, pendulum pitch, pendulum roll.
    pub attitude: [u16; 4],
    /// Status and diagnostic channels.
    pub status: [u16; 14],
}

impl FeedbackWords {
    /// The words in link order: positions, rates, forces (leg-major, joint or axis minor),
    /// attitude, status.
    pub fn to_words(&self) -> [u16; FEEDBACK_WORDS] {
        let mut w = [0u16; FEEDBACK_WORDS];
        for leg in 0..LEG_COUNT {
            for j in 0..3 {
                w[3 * leg + j] = self.joint_position[leg][j];
                w[18 + 3 * leg + j] = self.joint_rate[leg][j];
                w[36 + 3 * leg + j] = self.foot_force[leg][j];
            }
        }
        w[54..58].copy_from_slice(&self.attitude);
        w[58..72].copy_from_slice(&self.status);
        w
    }

    /// The inverse of [`FeedbackWords::to_words`].
    pub fn from_words(w: &[u16; FEEDBACK_WORDS]) -> FeedbackWords {
        let per_leg = |base: usize| {
            core::array::from_fn(|leg| core::array::from_fn(|j| w[base + 3 * leg + j]))
        };
        FeedbackWords {
            joint_position: per_leg(0),
            joint_rate: per_leg(18),
            foot_force: per_leg(36),
            attitude: core::array::from_fn(|i| w[54 + i]),
            status: core::array::from_fn(|i| w[58 + i]),
        }
    }
}

/// Feedback in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Joint positions per leg.
    pub joint_position: [JointPositions; LEG_COUNT],
    /// Joint rates per leg.
    pub joint_rate: [JointRates; LEG_COUNT],
    /// Body-frame force of each foot on the ground (z < 0 under load).
    pub foot_force_body_n: [Vector3<f64>; LEG_COUNT],
    /// Gyro pitch.
    pub pitch_rad: f64,
    /// Gyro roll.
    pub roll_rad: f64,
    /// Status word 0.
    pub status_flags: u16,
}

/// Largest 10-bit feedback code.
pub const FEEDBACK_MAX_CODE: u16 = (1 << 10) - 1;

/// The drive code that commands zero joint rate.
pub const DRIVE_STOP: u8 = 128;

/// Codes on either side of [`DRIVE_STOP`] that reach the full rate limit.
const DRIVE_HALF_SPAN: f64 = 127.0;

/// The commanded joint rate of an 8-bit drive code: linear, 128 = stop, 1 and 255 = -/+ full
/// rate; code 0 saturates like 1.
pub fn drive_rate(code: u8, rate_limit: f64) -> f64 {
    ((f64::from(code) - f64::from(DRIVE_STOP)) / DRIVE_HALF_SPAN).clamp(-1.0, 1.0) * rate_limit
}

/// The 8-bit drive code nearest to joint rate `rate` (saturating at the limit; NaN = stop).
pub fn drive_code(rate: f64, rate_limit: f64) -> u8 {
    let fraction = (rate / rate_limit).clamp(-1.0, 1.0);
    if fraction.is_nan() {
        return DRIVE_STOP;
    }
    // In 1..=255 by the clamp above; the cast cannot truncate.
    (f64::from(DRIVE_STOP) + (fraction * DRIVE_HALF_SPAN).round()) as u8
}

/// A linear 10-bit quantizer over [min, max].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantizer {
    /// Value of code 0.
    pub min: f64,
    /// Value of code 1023.
    pub max: f64,
}

impl Quantizer {
    /// A quantizer symmetric about zero.
    pub fn symmetric(full_scale: f64) -> Quantizer {
        Quantizer {
            min: -full_scale,
            max: full_scale,
        }
    }

    /// The nearest code, saturating at the ends; NaN encodes as code 0.
    pub fn encode(&self, x: f64) -> u16 {
        let t = ((x - self.min) / (self.max - self.min)).clamp(0.0, 1.0);
        if t.is_nan() {
            return 0;
        }
        // In 0..=1023 by the clamp above.
        (t * f64::from(FEEDBACK_MAX_CODE)).round() as u16
    }

    /// The value of a code (codes above 1023 read as 1023).
    pub fn decode(&self, code: u16) -> f64 {
        let c = f64::from(code.min(FEEDBACK_MAX_CODE));
        self.min + (self.max - self.min) * c / f64::from(FEEDBACK_MAX_CODE)
    }

    /// One code step.
    pub fn resolution(&self) -> f64 {
        (self.max - self.min) / f64::from(FEEDBACK_MAX_CODE)
    }
}

/// Every feedback scale of a vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackScales {
    /// Joint positions, per joint of a leg, over the joint limits.
    pub joint_position: [Quantizer; 3],
    /// Joint rates, per joint, over +-the rate limits.
    pub joint_rate: [Quantizer; 3],
    /// Each foot-force component.
    pub foot_force: Quantizer,
    /// Pitch and roll.
    pub attitude: Quantizer,
    /// Rate limits that scale the drive codes, per joint.
    pub drive_rate_limit: [f64; 3],
}

impl FeedbackScales {
    /// The scales of `vehicle` (all legs of a vehicle share one joint table).
    pub fn for_vehicle(vehicle: &Vehicle) -> FeedbackScales {
        let limits = vehicle.leg(crate::LegId::ALL[0]).limits();
        FeedbackScales::from_parts(limits, &vehicle.config().sensors)
    }

    /// Feedback codes for physical values.
    pub fn encode(
        &self,
        joint_position: &[JointPositions; LEG_COUNT],
        joint_rate: &[JointRates; LEG_COUNT],
        foot_force_body_n: &[Vector3<f64>; LEG_COUNT],
        pitch_rad: f64,
        roll_rad: f64,
        status: [u16; 14],
    ) -> FeedbackWords {
        FeedbackWords {
            joint_position: core::array::from_fn(|leg| {
                core::array::from_fn(|j| self.joint_position[j].encode(joint_position[leg].0[j]))
            }),
            joint_rate: core::array::from_fn(|leg| {
                core::array::from_fn(|j| self.joint_rate[j].encode(joint_rate[leg].0[j]))
            }),
            foot_force: core::array::from_fn(|leg| {
                core::array::from_fn(|k| self.foot_force.encode(foot_force_body_n[leg][k]))
            }),
            attitude: [pitch_rad, roll_rad, pitch_rad, roll_rad].map(|a| self.attitude.encode(a)),
            status,
        }
    }

    /// Physical values of feedback codes.
    pub fn decode(&self, f: &FeedbackWords) -> Measured {
        Measured {
            joint_position: core::array::from_fn(|leg| {
                JointPositions(Vector3::from_fn(|j, _| {
                    self.joint_position[j].decode(f.joint_position[leg][j])
                }))
            }),
            joint_rate: core::array::from_fn(|leg| {
                JointRates(Vector3::from_fn(|j, _| {
                    self.joint_rate[j].decode(f.joint_rate[leg][j])
                }))
            }),
            foot_force_body_n: core::array::from_fn(|leg| {
                Vector3::from_fn(|k, _| self.foot_force.decode(f.foot_force[leg][k]))
            }),
            pitch_rad: self.attitude.decode(f.attitude[0]),
            roll_rad: self.attitude.decode(f.attitude[1]),
            status_flags: f.status[0],
        }
    }

    fn from_parts(limits: &JointLimits, sensors: &Sensors) -> FeedbackScales {
        FeedbackScales {
            joint_position: core::array::from_fn(|j| Quantizer {
                min: limits.min[j],
                max: limits.max[j],
            }),
            joint_rate: core::array::from_fn(|j| Quantizer::symmetric(limits.rate[j])),
            foot_force: Quantizer::symmetric(sensors.foot_force_full_scale_n),
            attitude: Quantizer::symmetric(sensors.attitude_full_scale_rad),
            drive_rate_limit: limits.rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_codes_round_trip_and_saturate() {
        assert_eq!(drive_rate(DRIVE_STOP, 1.0), 0.0);
        assert_eq!(drive_rate(255, 2.0), 2.0);
        assert_eq!(drive_rate(1, 2.0), -2.0);
        assert_eq!(drive_rate(0, 2.0), -2.0);
        assert_eq!(drive_code(0.0, 1.0), DRIVE_STOP);
        assert_eq!(drive_code(5.0, 1.0), 255);
        assert_eq!(drive_code(-5.0, 1.0), 1);
        assert_eq!(drive_code(f64::NAN, 1.0), DRIVE_STOP);
        for code in 1..=255u8 {
            assert_eq!(drive_code(drive_rate(code, 0.7), 0.7), code);
        }
    }

    #[test]
    fn feedback_words_round_trip_in_link_order() {
        let mut f = FeedbackWords {
            joint_position: [[0; 3]; LEG_COUNT],
            joint_rate: [[0; 3]; LEG_COUNT],
            foot_force: [[0; 3]; LEG_COUNT],
            attitude: [0; 4],
            status: [0; 14],
        };
        f.joint_position[0][0] = 1;
        f.joint_rate[5][2] = 2;
        f.foot_force[1][2] = 3;
        f.attitude[3] = 4;
        f.status[13] = 5;
        let w = f.to_words();
        assert_eq!((w[0], w[35], w[41], w[57], w[71]), (1, 2, 3, 4, 5));
        assert_eq!(w.iter().filter(|&&x| x != 0).count(), 5);
        assert_eq!(FeedbackWords::from_words(&w), f);
    }

    #[test]
    fn quantizer_is_ten_bits_and_saturates() {
        let q = Quantizer {
            min: -1.0,
            max: 3.0,
        };
        assert_eq!(q.encode(-1.0), 0);
        assert_eq!(q.encode(3.0), 1023);
        assert_eq!(q.encode(99.0), 1023);
        assert_eq!(q.encode(-99.0), 0);
        assert_eq!(q.encode(f64::NAN), 0);
        assert_eq!(q.decode(5000), 3.0);
        for i in 0..1000 {
            let x = -1.0 + 4.0 * f64::from(i) / 1000.0;
            let err = (q.decode(q.encode(x)) - x).abs();
            assert!(err <= q.resolution() / 2.0 + 1e-12, "{x}: {err}");
        }
    }
}
