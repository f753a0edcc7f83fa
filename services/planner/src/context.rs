//! What every mode sees of the vehicle in one tick.

use hexapod_vehicle::{LEG_COUNT, Vehicle};
use nalgebra::Point3;

/// Per-tick inputs of the mode planners, derived from the feedback.
#[derive(Clone, Copy, Debug)]
pub struct Context<'a> {
    /// The vehicle.
    pub vehicle: &'a Vehicle,
    /// Foot contact from the measured force against the mode's threshold, after the tare.
    pub contact: [bool; LEG_COUNT],
    /// Measured vertical load of each foot, -F_z in N (before the tare).
    pub load_n: [f64; LEG_COUNT],
    /// Measured foot positions in the body frame (forward kinematics of the joint feedback).
    pub actual_pos_body_m: [Point3<f64>; LEG_COUNT],
    /// Measured pitch (gyro).
    pub pitch_rad: f64,
    /// Measured roll (gyro).
    pub roll_rad: f64,
    /// The tick.
    pub dt_s: f64,
}
