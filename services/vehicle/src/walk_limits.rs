//! Each vehicle as fast as its legs allow: the Dual Tripod's transfer rates and its full-stick
//! rates derived from the joints' rate limits, the reach and the step height, for a vehicle
//! file whose `[gait] full_stick = "derived"` (docs/decisions.md, "Full stick from the legs").
//!
//! The seed's rates are the OSU Hexapod's hydraulics of 1985 (1.1 in/s, seed L4672), and a
//! vehicle built from them by scaling (the PhantomX kit) walks at 7 mm/s. A servo kit's limit
//! is its servos' speed and its legs' reach. As OpenSHC derives its limits from the walkspace:
//!
//! 1. **The foot's speed.** Over a grid of each leg's reach volume, the slowest any foot can
//!    move in a horizontal and in a vertical direction with every joint within its rate limit
//!    (eq. 4.39: joint rates are the inverse Jacobian times the foot rate). A transfer uses
//!    `gait.joint_rate_share` of it: the servo's position correction and the body's own motion
//!    need the rest.
//! 2. **The transfer.** Rising and placing at the vertical speed, returning at the horizontal
//!    one, a transfer foot rises the step height (the second half on its way), crosses its
//!    stride (from the switch circle behind to the foothold ahead,
//!    `(switch_fraction + place_fraction) R_A`) and comes down. The walk is judged where the
//!    gait walks: the reach circle from the ground at the normalized height up to the highest
//!    step height.
//! 3. **The full stick.** The support tripod crosses the same stride while the other transfers,
//!    with the governor's reserve (`gait.governor_margin_s`) to spare: the linear rate is the
//!    stride over that time. The yaw rate moves the farthest equilibrium point from the body's
//!    centre at the same speed.
//!
//! The seed profile always walks at the vehicle file's listed rates.

use nalgebra::Vector3;

use crate::config::VehicleConfig;
use crate::frames::{LEG_COUNT, LegId};
use crate::kinematics::{JointPositions, Leg, LegKinematics};
use crate::model::REACH_GRID;
use crate::reach::ReachCylinder;
use crate::stick_envelope::StickEnvelope;

/// What the legs allow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkLimits {
    /// The slowest horizontal foot speed anywhere in any reach volume, m/s.
    pub foot_horizontal_m_s: f64,
    /// The slowest vertical one, m/s.
    pub foot_vertical_m_s: f64,
    /// Dual Tripod LiftOff and PlaceDown rate, m/s.
    pub lift_place_m_s: f64,
    /// Dual Tripod Return rate, m/s.
    pub return_m_s: f64,
    /// The stride a support foot crosses between two interchanges, m.
    pub stride_m: f64,
    /// One transfer at these rates, s.
    pub transfer_s: f64,
    /// Full-stick linear rate, m/s.
    pub tripod_linear_m_s: f64,
    /// Full-twist yaw rate, rad/s.
    pub tripod_angular_rad_s: f64,
}

/// Why the legs allow no walking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WalkLimitsError {
    /// Some point of a reach volume has no finite foot speed (a singular leg there).
    #[error("{0}: the foot cannot move everywhere in its reach volume (singular Jacobian)")]
    Singular(LegId),
}

/// The speed a leg at `q` can move its foot along unit `direction` with every joint within
/// its rate limit (infinite when no joint needs to move).
fn foot_speed_m_s(leg: &Leg, q: &JointPositions, direction: &Vector3<f64>) -> Option<f64> {
    let qd = leg.joint_rates(q, direction).ok()?;
    let limits = leg.limits();
    let worst = (0..3)
        .map(|j| qd.0[j].abs() / limits.rate[j])
        .fold(0.0_f64, f64::max);
    Some(1.0 / worst)
}

/// The limits of `legs` in their `reach` volumes, for `config`'s stride and step height.
pub fn derive(
    config: &VehicleConfig,
    legs: &[Leg; LEG_COUNT],
    reach: &[ReachCylinder; LEG_COUNT],
) -> Result<WalkLimits, WalkLimitsError> {
    let horizontal: [Vector3<f64>; 8] = core::array::from_fn(|k| {
        let a = k as f64 * core::f64::consts::FRAC_PI_4;
        Vector3::new(a.cos(), a.sin(), 0.0)
    });
    let vertical = [Vector3::z(), -Vector3::z()];
    let (mut slowest_h, mut slowest_v) = (f64::INFINITY, f64::INFINITY);
    // Where the gait walks: the reach circle, from the ground at the normalized height up to
    // the highest step the operator may choose.
    let g = &config.geometry;
    let walked_z = (
        (-g.normalized_body_height_m).max(g.foot_z_min_m),
        (-g.normalized_body_height_m + config.gait.step_height_range(g).max_m).min(g.foot_z_max_m),
    );
    for (leg, cylinder) in legs.iter().zip(reach) {
        let (rings, spokes, levels) = REACH_GRID;
        let walked = ReachCylinder {
            z_min_m: walked_z.0,
            z_max_m: walked_z.1.max(walked_z.0),
            ..*cylinder
        };
        for p in walked.grid(rings, spokes, levels) {
            let singular = || WalkLimitsError::Singular(leg.id());
            let q = leg.inverse(&p).map_err(|_| singular())?;
            for d in &horizontal {
                slowest_h = slowest_h.min(foot_speed_m_s(leg, &q, d).ok_or_else(singular)?);
            }
            for d in &vertical {
                slowest_v = slowest_v.min(foot_speed_m_s(leg, &q, d).ok_or_else(singular)?);
            }
        }
    }
    let gait = &config.gait;
    let share = gait.joint_rate_share;
    let (lift_place_m_s, return_m_s) = (share * slowest_v, share * slowest_h);
    let stride_m =
        (config.dual_tripod.switch_fraction + gait.place_fraction) * config.geometry.reach_radius_m;
    // Straight up for half the step, the rest of the rise on the way (the default profile's
    // LiftOff, `hexapod_planner::gait::LIFT_CLEAR_FRACTION`), across, and down the step.
    let transfer_s = 1.5 * gait.step_height_m / lift_place_m_s + stride_m / return_m_s;
    let tripod_linear_m_s = stride_m / (transfer_s + gait.governor_margin_s);
    // A turn moves each support foot along an arc through its equilibrium point, the same
    // stride across its reach circle: the farthest one sets the pace.
    let farthest_m = config
        .geometry
        .equilibrium_xy_m
        .iter()
        .map(|[x, y]| x.hypot(*y))
        .fold(0.0_f64, f64::max);
    Ok(WalkLimits {
        foot_horizontal_m_s: slowest_h,
        foot_vertical_m_s: slowest_v,
        lift_place_m_s,
        return_m_s,
        stride_m,
        transfer_s,
        tripod_linear_m_s,
        tripod_angular_rad_s: tripod_linear_m_s / farthest_m,
    })
}

impl WalkLimits {
    /// `config` with its Dual Tripod transfer rates and full-stick rates replaced by these, and
    /// the stick held to what the legs allow in every direction ([`StickEnvelope`]).
    pub fn applied_to(&self, mut config: VehicleConfig) -> VehicleConfig {
        config.rates.dual_tripod_lift_m_s = self.lift_place_m_s;
        config.rates.dual_tripod_place_m_s = self.lift_place_m_s;
        config.rates.dual_tripod_return_m_s = self.return_m_s;
        config.joystick.tripod_linear_m_s = self.tripod_linear_m_s;
        config.joystick.tripod_angular_rad_s = self.tripod_angular_rad_s;
        config.joystick.tripod_envelope = Some(StickEnvelope {
            foot_speed_m_s: self.tripod_linear_m_s,
            equilibrium_xy_m: config.geometry.equilibrium_xy_m,
        });
        config
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GaitProfile, LegId, Vehicle, bundled_vehicles_dir};

    fn limits(file: &str) -> (VehicleConfig, WalkLimits) {
        let mut config = VehicleConfig::load(bundled_vehicles_dir().join(file)).unwrap();
        config.gait.profile = GaitProfile::Governed;
        let v = Vehicle::from_config(config.clone()).unwrap();
        let legs: [Leg; LEG_COUNT] = core::array::from_fn(|i| v.legs()[i]);
        let reach = LegId::ALL.map(|l| *v.reach(l));
        let limits = derive(&config, &legs, &reach).unwrap();
        (config, limits)
    }

    #[test]
    fn the_full_stick_crosses_a_stride_while_the_other_tripod_transfers() {
        for file in ["osu-hexapod.toml", "asv.toml", "phantomx.toml"] {
            let (c, l) = limits(file);
            let g = &c.gait;
            // Every joint within its limit at the transfer's speeds, with the share to spare.
            assert!(l.return_m_s <= g.joint_rate_share * l.foot_horizontal_m_s + 1e-12);
            assert!(l.lift_place_m_s <= g.joint_rate_share * l.foot_vertical_m_s + 1e-12);
            let transfer = 1.5 * g.step_height_m / l.lift_place_m_s + l.stride_m / l.return_m_s;
            assert!((l.transfer_s - transfer).abs() < 1e-12, "{file}");
            let v = l.stride_m / (l.transfer_s + g.governor_margin_s);
            assert!((l.tripod_linear_m_s - v).abs() < 1e-12, "{file}");
            // A support foot at the full stick is well within what its joints allow.
            assert!(l.tripod_linear_m_s < l.foot_horizontal_m_s, "{file}");
            // The farthest equilibrium point turns at the linear rate.
            let far = c
                .geometry
                .equilibrium_xy_m
                .iter()
                .map(|[x, y]| x.hypot(*y))
                .fold(0.0, f64::max);
            assert!((l.tripod_angular_rad_s * far - l.tripod_linear_m_s).abs() < 1e-12);
        }
        // The kit's legs, at 2 rad/s, walk several times the listed (OSU-scaled) 7 mm/s.
        let (c, l) = limits("phantomx.toml");
        assert!(
            l.tripod_linear_m_s > 3.0 * c.joystick.tripod_linear_m_s,
            "{l:?}"
        );
    }
}
