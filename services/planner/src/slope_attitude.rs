//! The attitude the body holds on a slope (the default gait profile): level where the legs can
//! stand level, otherwise tilted toward the ground just as far as every foot needs to stay in
//! its reach, an uphill foot with a step height of lift above its ground.
//!
//! The seed levels the body in Normalize Body (ErectBody, L4158-4238) and its body servo holds
//! it level (L880-921). On the OSU Hexapod that is always possible: its legs reach half a metre
//! vertically. A small kit is not: the PhantomX reaches 5 cm vertically over a stance 33 cm
//! long, so on a 15 deg incline a level body puts its uphill feet above their reach and its
//! downhill feet below theirs, and a tripod lifted from that stance tips the vehicle. The
//! seed's own answer for terrain its legs cannot level on is to let the body follow the ground
//! (Body Accommodation and Stabilization, section 5.4.1); this holds the body as level as the
//! reach allows and follows the support plane beyond that.

use hexapod_vehicle::{GaitProfile, LEG_COUNT, LegId, Vehicle};
use nalgebra::{UnitVector3, Vector2, Vector3};

use crate::context::Context;
use crate::foot::Foot;
use crate::ground_plane::GroundPlane;

/// The steepest ground, relative to the body, that the stance stands on with every foot inside
/// its reach, in the direction `uphill_body` (a horizontal body-frame direction): the body
/// origin at its normalized height over the ground, the farthest foot of the reach areas along
/// that direction a step height below the top of its reach and the farthest the other way at
/// the bottom of its reach. Zero when the legs have no room at all.
pub fn steepest_relative_slope_rad(
    vehicle: &Vehicle,
    uphill_body: &Vector2<f64>,
    step_height_m: f64,
) -> f64 {
    let n = uphill_body.norm();
    if n == 0.0 {
        return f64::INFINITY;
    }
    let dir = uphill_body / n;
    let g = &vehicle.config().geometry;
    let depth = g.normalized_body_height_m;
    let room_up_m = g.foot_z_max_m - step_height_m + depth;
    let room_down_m = -g.foot_z_min_m - depth;
    let (mut ahead_m, mut behind_m) = (0.0f64, 0.0f64);
    for leg in LegId::ALL {
        let r = vehicle.reach(leg);
        let along = r.centre_xy_m.coords.dot(&dir);
        ahead_m = ahead_m.max(along + r.radius_m);
        behind_m = behind_m.max(-along + r.radius_m);
    }
    let up = (room_up_m.max(0.0) / ahead_m.max(f64::EPSILON)).atan();
    let down = (room_down_m.max(0.0) / behind_m.max(f64::EPSILON)).atan();
    up.min(down)
}

/// The direction, in the body frame, that the body's Z axis turns toward: the world vertical
/// (measured) in the seed profile and wherever the ground is no steeper than
/// [`steepest_relative_slope_rad`]; otherwise the direction at that angle from the stance's
/// ground normal ([`GroundPlane::of_stance`]), on the way to the vertical.
pub fn target_up_body(feet: &[Foot; LEG_COUNT], ctx: &Context) -> UnitVector3<f64> {
    let up = ctx.up_in_body();
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile != GaitProfile::Governed {
        return up;
    }
    let Some(plane) = GroundPlane::of_stance(feet) else {
        return up;
    };
    let normal = plane.normal();
    let apart_rad = normal.angle(&up);
    let steepest = steepest_relative_slope_rad(ctx.vehicle, &plane.slope(), ctx.step_height_m);
    if apart_rad <= steepest {
        return up;
    }
    normal
        .try_slerp(&up, steepest / apart_rad, f64::EPSILON)
        .unwrap_or(up)
}

/// The tilt of the body's Z axis from `target`, rad, and the body-frame axis (not normalized;
/// zero when aligned) about which it turns toward it.
pub fn tilt_toward(target: &UnitVector3<f64>) -> (f64, Vector3<f64>) {
    let z = Vector3::z();
    (target.z.clamp(-1.0, 1.0).acos(), z.cross(target.as_ref()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::bundled_vehicles_dir;
    use nalgebra::{Point3, Rotation3};

    fn vehicle(name: &str) -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join(format!("{name}.toml"))).expect("bundled vehicle")
    }

    /// Six feet at their reach centres on ground rising `slope_rad` forward, seen from a body
    /// pitched `pitch_rad` nose up at the normalized height.
    fn on_incline(v: &Vehicle, slope_rad: f64, pitch_rad: f64) -> [Foot; LEG_COUNT] {
        let h = v.config().geometry.normalized_body_height_m;
        let to_body = Rotation3::from_euler_angles(0.0, -pitch_rad, 0.0).inverse();
        LegId::ALL.map(|l| {
            let c = v.reach(l).centre_xy_m;
            let world = Point3::new(c.x, c.y, c.x * slope_rad.tan() - h);
            Foot::standing(to_body * world)
        })
    }

    #[test]
    fn the_osu_hexapod_and_the_asv_stand_level_on_10_deg_but_the_phantomx_does_not() {
        let forward = Vector2::x();
        for name in ["osu-hexapod", "asv"] {
            let v = vehicle(name);
            let step = v.config().gait.step_height_m;
            assert!(steepest_relative_slope_rad(&v, &forward, step) > 10f64.to_radians());
        }
        let px = vehicle("phantomx");
        let step = px.config().gait.step_height_m;
        let steepest = steepest_relative_slope_rad(&px, &forward, step);
        assert!(
            steepest > 2f64.to_radians() && steepest < 10f64.to_radians(),
            "{steepest}"
        );
        // A higher step leaves less room; past the reach, none.
        assert!(steepest_relative_slope_rad(&px, &forward, 2.0 * step) < steepest);
        assert_eq!(steepest_relative_slope_rad(&px, &forward, 1.0), 0.0);
    }

    #[test]
    fn on_a_slope_past_its_reach_the_body_turns_toward_the_ground_as_far_as_needed() {
        let px = vehicle("phantomx");
        let slope = 15f64.to_radians();
        let feet = on_incline(&px, slope, 0.0);
        let ctx = Context::at_rest(&px);
        let target = target_up_body(&feet, &ctx);
        let steepest = steepest_relative_slope_rad(&px, &Vector2::x(), ctx.step_height_m);
        // Up in the body turned toward the slope's normal: a nose-up target (Z leaning back).
        let (tilt, axis) = tilt_toward(&target);
        assert!((tilt - (slope - steepest)).abs() < 1e-9, "{tilt}");
        assert!(axis.y < 0.0, "{axis:?}");
        // Once the body is pitched that far, it holds there.
        let mut pitched = Context::at_rest(&px);
        pitched.pitch_rad = -(slope - steepest);
        let feet = on_incline(&px, slope, slope - steepest);
        let (tilt, _) = tilt_toward(&target_up_body(&feet, &pitched));
        assert!(tilt < 1e-6, "{tilt}");
    }

    #[test]
    fn where_the_legs_reach_and_in_the_seed_profile_the_target_is_level() {
        let osu = vehicle("osu-hexapod");
        let feet = on_incline(&osu, 10f64.to_radians(), 0.0);
        let ctx = Context::at_rest(&osu);
        assert!(tilt_toward(&target_up_body(&feet, &ctx)).0 < 1e-12);
        let mut config = vehicle("phantomx").config().clone();
        config.gait.profile = GaitProfile::Seed;
        let px = Vehicle::from_config(config).expect("valid");
        let feet = on_incline(&px, 15f64.to_radians(), 0.0);
        let ctx = Context::at_rest(&px);
        assert!(tilt_toward(&target_up_body(&feet, &ctx)).0 < 1e-12);
    }
}
