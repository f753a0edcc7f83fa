//! The body servo: attitude and height feedback on the commanded body rates (seed L880-921;
//! BodyServo in the listing's main loop, AX 10.1).
//!
//! The listing's build passed desired values as actual ones, so its body servo only forwarded
//! the commanded rates. With compliant feet that leaves a ratchet in the Dual Tripod gait: a
//! tripod touches down when its load reaches the contact threshold, then takes the whole weight
//! when the other tripod lifts, so every interchange lowers the body by the difference in
//! compression (about 7 mm on the OSU Hexapod model) and bakes the present tilt into the new
//! footholds. The body servo therefore closes the loops the original design had: it turns the
//! measured tilt back to level and holds the mean support-foot height at the normalized height,
//! each at most at the Normalize Body rates (erection and elevation rates). In the default
//! profile, "level" is as level as the legs reach on a slope ([`crate::slope_attitude`]).

use hexapod_vehicle::{GaitProfile, LEG_COUNT};

use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase};
use crate::ground_plane::GroundPlane;
use crate::slope_attitude;
use nalgebra::{Vector2, Vector3};

/// Attitude loop gain, 1/s.
pub const ATTITUDE_GAIN_PER_S: f64 = 1.0;
/// Height loop gain, 1/s.
pub const HEIGHT_GAIN_PER_S: f64 = 1.0;

/// Adds the attitude and height corrections to `body`.
pub fn regulate(body: &mut BodyRates, feet: &[Foot; LEG_COUNT], ctx: &Context) {
    let cfg = ctx.vehicle.config();
    // Attitude: rotate about the horizontal axis that brings the body's Z to the vertical (in
    // the default profile, as near it as the legs reach on a slope).
    let (tilt, axis) = slope_attitude::tilt_toward(&slope_attitude::target_up_body(feet, ctx));
    if axis.norm() > 0.0 {
        let rate = (ATTITUDE_GAIN_PER_S * tilt).min(cfg.normalize.erection_rate_rad_s);
        body.angular_rad_s += axis.normalize() * rate;
    }
    // Height: the mean support-foot depth below the body, as ElevateBody measures it; in the
    // default gait profile, the depth of the support feet's plane (the same for either tripod
    // on an incline, where the mean of a tripod with two uphill feet is not).
    let support: hexapod_vehicle::few::Few<f64> = feet
        .iter()
        .filter(|f| f.phase == FootPhase::Support)
        .map(|f| f.desired_pos_body_m.z)
        .collect();
    if !support.is_empty() {
        let mean = -support.iter().sum::<f64>() / support.len() as f64;
        let height = match cfg.gait.profile {
            GaitProfile::Seed => mean,
            GaitProfile::Governed => GroundPlane::of_support(feet).map_or(mean, |g| g.depth_m()),
        };
        let limit = cfg.normalize.elevation_rate_m_s;
        let error = cfg.geometry.normalized_body_height_m - height;
        body.linear_m_s.z += (HEIGHT_GAIN_PER_S * error).clamp(-limit, limit);
    }
}

/// How fast the body lowers so that a foot with no ground within its reach finds it (the
/// default profile, [`crate::foothold_search::out_of_reach`]): down at the Normalize Body
/// elevation rate while some foot hangs out of reach (or over its first foothold, for a step
/// height of the body's way down) and every support foot has a step height of room above it;
/// `None` when no foot needs it.
pub fn lower_for_reach(feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<f64> {
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile != GaitProfile::Governed {
        return None;
    }
    let hanging = hexapod_vehicle::LegId::ALL
        .iter()
        .any(|&l| crate::foothold_search::out_of_reach(l, &feet[l.index()], ctx));
    if !hanging {
        return None;
    }
    let room = feet
        .iter()
        .filter(|f| f.phase == FootPhase::Support)
        .all(|f| room_to_lower(f.desired_pos_body_m.z, ctx));
    Some(if room {
        -cfg.normalize.elevation_rate_m_s
    } else {
        0.0
    })
}

/// Whether a foot on the ground this high in the body frame lets the body come lower: it keeps
/// a step height of room under the top of its reach (to lift from there).
pub fn room_to_lower(foot_z_body_m: f64, ctx: &Context) -> bool {
    foot_z_body_m < ctx.vehicle.config().geometry.foot_z_max_m - ctx.step_height_m
}

/// How fast the body rises so that a swinging foot held at a face at the top of its reach
/// clears it (the default profile): the elevator reflex lifts a foot against a riser as high as
/// its reach goes, and a riser higher than that held it there for good (the PhantomX on steps two
/// step heights high, with its 5 cm of vertical reach). Up at the Normalize Body elevation rate
/// while some foot is held so and every support foot stays within its reach below;
/// `None` when no foot needs it.
pub fn raise_for_reach(feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<f64> {
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile != GaitProfile::Governed {
        return None;
    }
    let g = &cfg.geometry;
    if !feet
        .iter()
        .zip(ctx.push_n)
        .any(|(f, push_n)| held_at_top(f, push_n, ctx))
    {
        return None;
    }
    let rate = cfg.normalize.elevation_rate_m_s;
    let room = feet
        .iter()
        .filter(|f| f.phase == FootPhase::Support)
        .all(|f| f.desired_pos_body_m.z - rate * ctx.dt_s > g.foot_z_min_m);
    Some(if room { rate } else { 0.0 })
}

/// Whether `foot` swings at the top of its reach, pushed back by a face it has not cleared.
fn held_at_top(foot: &Foot, push_n: f64, ctx: &Context) -> bool {
    let cfg = ctx.vehicle.config();
    foot.phase == FootPhase::Transfer
        && foot.desired_pos_body_m.z >= cfg.geometry.foot_z_max_m
        && push_n >= cfg.thresholds.contact_other_n
}

/// How the body turns so that feet its height alone cannot serve get within reach (the
/// default profile): astride a flight of steps steeper than the legs reach level over, a front
/// foot is held at a riser at the top of its reach while a rear one hangs with no ground at the
/// bottom of its own, and neither raising nor lowering the body helps both. A turn about the
/// body origin (the centre of gravity) brings the one down and the other up, and it leaves the
/// support polygon and the static margin as they are. The body turns at the Normalize Body
/// erection rate about the horizontal axis that serves every such foot best, while every
/// support foot stays within its reach; `None` when no foot needs it or no turn helps.
pub fn tilt_for_reach(feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<Vector3<f64>> {
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile != GaitProfile::Governed {
        return None;
    }
    // A world-fixed point at body (x, y) rises in the body frame at `w_y x - w_x y` while the
    // body turns at `w`: each foot that needs its ground higher (hanging) or lower (held)
    // pulls the axis its way.
    let mut pull = Vector2::zeros();
    for leg in hexapod_vehicle::LegId::ALL {
        let (i, f) = (leg.index(), &feet[leg.index()]);
        let up = if crate::foothold_search::out_of_reach(leg, f, ctx) {
            1.0
        } else if held_at_top(f, ctx.push_n[i], ctx) {
            -1.0
        } else {
            continue;
        };
        let p = f.desired_pos_body_m;
        pull += up * Vector2::new(-p.y, p.x);
    }
    let n = pull.norm();
    if n < f64::EPSILON {
        return None;
    }
    let w = pull / n * cfg.normalize.erection_rate_rad_s;
    let g = &cfg.geometry;
    let room = feet
        .iter()
        .filter(|f| f.phase == FootPhase::Support)
        .all(|f| {
            let p = f.desired_pos_body_m;
            let z = p.z + (w.y * p.x - w.x * p.y) * ctx.dt_s;
            z > g.foot_z_min_m && z < g.foot_z_max_m
        });
    room.then(|| Vector3::new(w.x, w.y, 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::foot::TransferState;
    use hexapod_vehicle::{LegId, Vehicle, bundled_vehicles_dir};
    use nalgebra::Point3;

    fn phantomx() -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).expect("bundled")
    }

    /// Every foot on the ground at its reach centre, the body at its normalized height.
    fn standing(v: &Vehicle) -> [Foot; LEG_COUNT] {
        let depth = v.config().geometry.normalized_body_height_m;
        LegId::ALL.map(|l| {
            let c = v.reach(l).centre_xy_m;
            Foot::standing(Point3::new(c.x, c.y, -depth))
        })
    }

    #[test]
    fn a_swing_held_at_a_face_at_the_top_of_its_reach_raises_the_body_while_the_others_reach_down()
    {
        let v = phantomx();
        let g = &v.config().geometry;
        let mut ctx = Context::at_rest(&v);
        let mut feet = standing(&v);
        // Nothing held: no answer.
        assert_eq!(raise_for_reach(&feet, &ctx), None);
        // Foot 1 swinging at the top of its reach, pushed back by a riser.
        feet[0].lift();
        feet[0].transfer = TransferState::LiftOff;
        feet[0].desired_pos_body_m.z = g.foot_z_max_m;
        ctx.push_n[0] = 2.0 * v.config().thresholds.contact_other_n;
        let rate = v.config().normalize.elevation_rate_m_s;
        assert_eq!(raise_for_reach(&feet, &ctx), Some(rate));
        // A support foot already at the bottom of its reach: the body stays.
        feet[3].desired_pos_body_m.z = g.foot_z_min_m;
        assert_eq!(raise_for_reach(&feet, &ctx), Some(0.0));
        // Below the top, the elevator reflex still has room: no answer.
        feet[3].desired_pos_body_m.z = -g.normalized_body_height_m;
        feet[0].desired_pos_body_m.z = g.foot_z_max_m - 0.01;
        assert_eq!(raise_for_reach(&feet, &ctx), None);
    }

    /// How fast a world-fixed point at body `p` rises in the body frame while it turns at `w`.
    fn rise(w: &Vector3<f64>, p: &Point3<f64>) -> f64 {
        w.y * p.x - w.x * p.y
    }

    #[test]
    fn a_front_foot_held_at_a_riser_and_a_rear_foot_hanging_turn_the_body_nose_up() {
        let v = phantomx();
        let g = &v.config().geometry;
        let mut ctx = Context::at_rest(&v);
        let mut feet = standing(&v);
        assert_eq!(tilt_for_reach(&feet, &ctx), None);
        // Foot 1 (left front) held at a riser at the top of its reach: its ground comes down.
        feet[0].lift();
        feet[0].transfer = TransferState::Return;
        feet[0].desired_pos_body_m.z = g.foot_z_max_m;
        ctx.push_n[0] = 2.0 * v.config().thresholds.contact_other_n;
        let rate = v.config().normalize.erection_rate_rad_s;
        let w = tilt_for_reach(&feet, &ctx).expect("a turn");
        assert!((w.norm() - rate).abs() < 1e-12 && w.z == 0.0, "{w:?}");
        assert!(rise(&w, &feet[0].desired_pos_body_m) < 0.0, "{w:?}");
        // Foot 5 (left rear) also hanging at the bottom of its reach with nothing left to
        // try: nose up about the lateral axis, its ground comes up as foot 1's comes down.
        feet[4].lift();
        feet[4].transfer = TransferState::PlaceDown;
        feet[4].desired_pos_body_m.z = g.foot_z_min_m;
        feet[4].search.tried = crate::foothold_search::CANDIDATES;
        ctx.contact[4] = false;
        let w = tilt_for_reach(&feet, &ctx).expect("a turn");
        assert!(w.y < 0.0 && w.x.abs() < 1e-12, "nose up: {w:?}");
        assert!(rise(&w, &feet[4].desired_pos_body_m) > 0.0);
        assert!(rise(&w, &feet[0].desired_pos_body_m) < 0.0);
        // A support foot the turn would take out of its reach: no turn.
        feet[1].desired_pos_body_m.z = g.foot_z_min_m + 1e-6;
        assert_eq!(tilt_for_reach(&feet, &ctx), None);
        // The seed's gait never turns the body for a foot.
        feet[1].desired_pos_body_m.z = -g.normalized_body_height_m;
        let mut seed = v.config().clone();
        seed.gait.profile = GaitProfile::Seed;
        let seed = Vehicle::from_config(seed).expect("seed profile");
        let seed_ctx = Context {
            vehicle: &seed,
            ..ctx
        };
        assert_eq!(tilt_for_reach(&feet, &seed_ctx), None);
    }
}
