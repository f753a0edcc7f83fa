//! The rough-ground pace of the default gait profile (`[gait] rough_joint_rate_share`): a
//! vehicle walking at its servos' speed slows its whole gait on ground that is not level and
//! even, its swings as well as its body, and walks at full speed again once it is.
//!
//! Why the whole gait and not only the body (the velocity governor's answer): at the PhantomX's
//! full speed on a 15 deg incline the feet slip at the tripod interchange, when the load moves
//! to a tripod that touched down fast, and on a flight of steps the body pitches onto a rear
//! foot that unloads. Slowing only the body, to a third of the stick on 15 deg, still slipped
//! feet; the same gait at less than half its share of the servos' speed slipped none, tipped
//! nowhere and crossed every step and ditch, over a spread of settings around the bundled one
//! (docs/decisions.md, "How near the edge the fast gait walks on rough ground").
//!
//! Rough is what the planner can tell without a map, from this tick's stance alone (so it keeps
//! no memory between ticks): the ground under the stance ([`GroundPlane::of_stance`]) sloping
//! `gait.rough_slope_rad` or more from the measured vertical (an incline, or a flight of steps
//! the stance stands across), or a swing that met a face (the elevator reflex raised it) or found
//! no ground where it left it (it reaches below that by more than a step, or searches). Not in
//! the seed, which walks at one set of rates.
//!
//! The slope needs a measured vertical. Without an attitude sensor (a servo bus, whose link says
//! so in the status word) the body's own tilt to the stance would read as a slope: through the
//! simulated bus the PhantomX stood 3.4 deg to a level floor and walked two ticks in five at this
//! pace. There only the swings judge the ground (docs/decisions.md, "The rough-ground pace").

use hexapod_vehicle::LEG_COUNT;
use nalgebra::UnitVector3;

use crate::foot::{Foot, FootPhase};
use crate::ground_plane::GroundPlane;

/// Why the stance is on rough ground, if it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rough {
    /// The ground under the stance slopes this much from the vertical, rad.
    Slope(f64),
    /// A swing met a face or found no ground where it left it.
    Uneven,
}

/// Whether `feet` stand on rough ground, the world's vertical being `up_in_body` (`None`: not
/// measured, the slope unknown) and the step height `step_height_m`, for a vehicle whose ground
/// is rough from `slope_from_rad`.
pub fn underfoot(
    feet: &[Foot; LEG_COUNT],
    up_in_body: Option<&UnitVector3<f64>>,
    step_height_m: f64,
    slope_from_rad: f64,
) -> Option<Rough> {
    let swing_met_something = feet.iter().any(|f| {
        f.phase == FootPhase::Transfer
            && (f.clearance_m > 0.0
                || f.search.tried > 0
                || f.search.waited_ticks > 0
                || f.desired_pos_body_m.z < f.lift_from_z_m - step_height_m)
    });
    if swing_met_something {
        return Some(Rough::Uneven);
    }
    let up_in_body = up_in_body?;
    let slope_rad = GroundPlane::of_stance(feet)?.normal().angle(up_in_body);
    (slope_rad >= slope_from_rad).then_some(Rough::Slope(slope_rad))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use hexapod_vehicle::{LegId, Vehicle, bundled_vehicles_dir};
    use nalgebra::Point3;

    fn phantomx() -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).unwrap()
    }

    /// `underfoot` with the body at `pitch_rad`, at `v`'s step height and slope.
    fn rough(v: &Vehicle, feet: &[Foot; LEG_COUNT], pitch_rad: f64) -> Option<Rough> {
        let gait = &v.config().gait;
        let up = crate::context::up_in_body(0.0, pitch_rad);
        underfoot(feet, Some(&up), gait.step_height_m, gait.rough_slope_rad)
    }

    /// Six feet at their reach centres on ground rising `slope_rad` forward, the body level.
    fn on_incline(v: &Vehicle, slope_rad: f64) -> [Foot; LEG_COUNT] {
        let h = v.config().geometry.normalized_body_height_m;
        LegId::ALL.map(|l| {
            let c = v.reach(l).centre_xy_m;
            Foot::standing(Point3::new(c.x, c.y, c.x * slope_rad.tan() - h))
        })
    }

    #[test]
    fn level_ground_is_not_rough_and_an_incline_past_the_vehicle_s_slope_is() {
        let v = phantomx();
        let from = v.config().gait.rough_slope_rad;
        assert_eq!(rough(&v, &on_incline(&v, 0.0), 0.0), None);
        assert_eq!(rough(&v, &on_incline(&v, 0.5 * from), 0.0), None);
        let Some(Rough::Slope(s)) = rough(&v, &on_incline(&v, 2.0 * from), 0.0) else {
            panic!("an incline twice the slope is rough");
        };
        assert!((s - 2.0 * from).abs() < 1e-9, "{s}");
    }

    #[test]
    fn the_slope_is_the_ground_s_not_the_body_s() {
        // The body pitched nose up along a level floor: the floor is level in the world.
        let v = phantomx();
        let pitch = 0.2;
        let to_body = nalgebra::Rotation3::from_euler_angles(0.0, -pitch, 0.0).inverse();
        let feet = on_incline(&v, 0.0).map(|f| Foot::standing(to_body * f.desired_pos_body_m));
        assert_eq!(rough(&v, &feet, -pitch), None);
        // The same stance read as level by the body is a slope of `pitch` in the world.
        assert!(matches!(rough(&v, &feet, 0.0), Some(Rough::Slope(_))));
        // With nothing measuring the vertical, no slope is judged at all.
        let gait = &v.config().gait;
        assert_eq!(
            underfoot(&feet, None, gait.step_height_m, gait.rough_slope_rad),
            None
        );
    }

    #[test]
    fn a_swing_that_met_a_face_or_found_no_ground_makes_it_rough() {
        let v = phantomx();
        let step = v.config().gait.step_height_m;
        let level = on_incline(&v, 0.0);
        let swinging = |change: &dyn Fn(&mut Foot)| {
            let mut feet = level;
            feet[0].phase = FootPhase::Transfer;
            feet[0].lift_from_z_m = feet[0].desired_pos_body_m.z;
            change(&mut feet[0]);
            rough(&v, &feet, 0.0)
        };
        assert_eq!(swinging(&|_| {}), None);
        assert_eq!(swinging(&|f| f.clearance_m = 0.01), Some(Rough::Uneven));
        assert_eq!(swinging(&|f| f.search.tried = 1), Some(Rough::Uneven));
        assert_eq!(
            swinging(&|f| f.desired_pos_body_m.z -= 1.5 * step),
            Some(Rough::Uneven)
        );
        // A standing foot below the rest is ground, not a swing that found none.
        let mut feet = level;
        feet[0].desired_pos_body_m.z -= 0.1 * step;
        assert_eq!(rough(&v, &feet, 0.0), None);
    }
}
