//! What every mode sees of the vehicle in one tick.

use hexapod_vehicle::{LEG_COUNT, Vehicle};
use nalgebra::{Point3, Rotation3, UnitVector3, Vector3};

/// Per-tick inputs of the mode planners, derived from the feedback.
#[derive(Clone, Copy, Debug)]
pub struct Context<'a> {
    /// The vehicle.
    pub vehicle: &'a Vehicle,
    /// Foot contact from the measured force against the mode's threshold, after the tare.
    pub contact: [bool; LEG_COUNT],
    /// Measured vertical load of each foot, -F_z in N (before the tare).
    pub load_n: [f64; LEG_COUNT],
    /// Measured horizontal force of each foot, N, in the level frame: a foot in the air
    /// pushing against something (a riser, a rock's side).
    pub push_n: [f64; LEG_COUNT],
    /// Measured foot positions in the body frame (forward kinematics of the joint feedback).
    pub actual_pos_body_m: [Point3<f64>; LEG_COUNT],
    /// Measured pitch (gyro).
    pub pitch_rad: f64,
    /// Measured roll (gyro).
    pub roll_rad: f64,
    /// The tick.
    pub dt_s: f64,
    /// The default profile's step height in force: the operator's, within the vehicle's range.
    pub step_height_m: f64,
}

impl Context<'_> {
    /// The measured tilt from level, rad, and the horizontal body-frame axis (not normalized;
    /// zero when level) about which the body's Z axis turns toward the world vertical. Yaw plays
    /// no part: both ErectBody (L4158-4238) and the attitude loop level the body
    /// about this axis.
    pub fn tilt_from_vertical(&self) -> (f64, Vector3<f64>) {
        let up_in_body = self.up_in_body();
        let tilt_rad = up_in_body.z.clamp(-1.0, 1.0).acos();
        (tilt_rad, Vector3::z().cross(&up_in_body))
    }

    /// The world vertical in the body frame, from the measured pitch and roll.
    pub fn up_in_body(&self) -> UnitVector3<f64> {
        up_in_body(self.roll_rad, self.pitch_rad)
    }
}

/// The world's vertical in the body frame of a body at `roll_rad` and `pitch_rad`.
pub fn up_in_body(roll_rad: f64, pitch_rad: f64) -> UnitVector3<f64> {
    let attitude = Rotation3::from_euler_angles(roll_rad, pitch_rad, 0.0);
    UnitVector3::new_unchecked(attitude.inverse() * Vector3::z())
}

#[cfg(test)]
impl<'a> Context<'a> {
    /// The tests' context: `vehicle` level and still, every foot in contact with nothing on its
    /// sensors, at 100 Hz and the vehicle file's step height. A test sets what it is about.
    pub(crate) fn at_rest(vehicle: &'a Vehicle) -> Context<'a> {
        Context {
            vehicle,
            contact: [true; LEG_COUNT],
            load_n: [0.0; LEG_COUNT],
            push_n: [0.0; LEG_COUNT],
            actual_pos_body_m: [Point3::origin(); LEG_COUNT],
            pitch_rad: 0.0,
            roll_rad: 0.0,
            dt_s: 0.01,
            step_height_m: vehicle.config().gait.step_height_m,
        }
    }
}
