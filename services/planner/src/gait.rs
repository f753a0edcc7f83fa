//! The gait profile's rules for the transfer tripod of Dual Tripod and SpecialSection
//! (`[gait]` in the vehicle file; docs/decisions.md, "Gait profiles").
//!
//! * The seed's profile lifts every foot to the body-frame transfer height (-10 in on the OSU
//!   Hexapod: 8 in above flat ground at the normalized height) and runs SpecialSection at the
//!   slower sequence rates, as the listing.
//! * A transfer foot heads for its place point ([`place_point`]: the foothold of the vehicle
//!   file's rule, at the profile's transfer height).
//! * The default profile lifts a foot `gait.step_height_m` above the ground point it left, and
//!   runs SpecialSection at the Dual Tripod rates and the same height: the transfer is short
//!   enough for the full stick in every direction, and the velocity governor
//!   ([`crate::velocity_governor`]) keeps the stick within what it can follow.

use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{
    FootholdRule, FullStick, GaitProfile, JointRates, LegId, LegKinematics, VehicleConfig,
};
use nalgebra::{Point2, Point3, Vector3};

use crate::context::Context;
use crate::foot::{Foot, TransferState};
use crate::foothold::foothold;
use crate::ground_plane::GroundPlane;

/// The default profile's foot rises straight up off the ground for this fraction of the step
/// height, then sets off for its foothold while it rises the rest.
pub const LIFT_CLEAR_FRACTION: f64 = 0.5;

/// The transfer rates of one sequence, m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferRates {
    /// Rising.
    pub lift_m_s: f64,
    /// Moving to the foothold.
    pub return_m_s: f64,
    /// Descending.
    pub place_m_s: f64,
}

/// Where a transfer foot bound for `foothold_xy` rises to: its body-frame z. In the default
/// profile, `step_height_m` (the operator's, [`crate::context::Context::step_height_m`]) above
/// the higher of the ground it left and the ground at the foothold as the support feet's plane
/// has it (uphill the foothold is the higher).
pub fn lift_target_z_m(
    profile: GaitProfile,
    foot: &Foot,
    foothold_xy: &Point2<f64>,
    ground: Option<&GroundPlane>,
    cfg: &VehicleConfig,
    step_height_m: f64,
) -> f64 {
    let g = &cfg.geometry;
    match profile {
        GaitProfile::Seed => g.transfer_height_m,
        GaitProfile::Governed => {
            let ahead = ground.map_or(foot.lift_from_z_m, |p| p.z_at(foothold_xy));
            (foot.lift_from_z_m.max(ahead) + step_height_m + foot.clearance_m).min(g.foot_z_max_m)
        }
    }
}

/// Dual Tripod's transfer rates (both profiles).
pub fn dual_tripod_rates(cfg: &VehicleConfig) -> TransferRates {
    let r = &cfg.rates;
    TransferRates {
        lift_m_s: r.dual_tripod_lift_m_s,
        return_m_s: r.dual_tripod_return_m_s,
        place_m_s: r.dual_tripod_place_m_s,
    }
}

/// SpecialSection's: the sequence rates in the seed's profile, Dual Tripod's in the default.
pub fn special_section_rates(profile: GaitProfile, cfg: &VehicleConfig) -> TransferRates {
    let r = &cfg.rates;
    match profile {
        GaitProfile::Seed => TransferRates {
            lift_m_s: r.sequence_lift_m_s,
            return_m_s: r.sequence_return_m_s,
            place_m_s: r.sequence_place_m_s,
        },
        GaitProfile::Governed => dual_tripod_rates(cfg),
    }
}

/// The elevator reflex (Espenschied, Quinn, Beer and Chiel 1996): a swinging foot that pushes
/// against something it cannot pass (its horizontal force past the contact threshold) stops
/// where it stands, rises a step height more (within its reach), and goes on. The operator's
/// step height is a minimum, not a ceiling. A foot being placed that meets a face before it
/// touches down (it came down against a riser's edge) does the same, and descends again once
/// over its foothold ([`Foot::place_after_rise`]), and so does a foot on its way across that
/// carries load from below (it rides over a rock's top, higher than its swing). Returns
/// whether it was raised.
pub fn elevate(
    foot: &mut Foot,
    actual: &Point3<f64>,
    felt: Felt,
    cfg: &VehicleConfig,
    step_height_m: f64,
) -> bool {
    let threshold = cfg.thresholds.contact_other_n;
    let placing = foot.transfer == TransferState::PlaceDown && !felt.contact;
    let swinging = placing
        || matches!(
            foot.transfer,
            TransferState::LiftOff | TransferState::Return
        );
    // A foot on its way across that carries load rides on something higher than its swing.
    let riding = foot.transfer == TransferState::Return && felt.load_n >= threshold;
    if cfg.gait.profile != GaitProfile::Governed
        || !swinging
        || (felt.push_n < threshold && !riding)
    {
        return false;
    }
    let room = (cfg.geometry.foot_z_max_m - foot.lift_from_z_m - step_height_m).max(0.0);
    // A foot being placed that has risen as high as its reach lets it would only come down
    // against the same edge again: it goes on down the face, to the ground at its foot.
    if placing && foot.clearance_m >= room {
        return false;
    }
    // Stop pushing: the desired foot goes back to where the foot stands.
    foot.desired_pos_body_m.x = actual.x;
    foot.desired_pos_body_m.y = actual.y;
    // A step higher: at once for a foot being placed (it met the edge on its way down, below
    // its top: counted only at the top, a placement that met the same edge every time rose
    // and came down against it for good, 300 times in a run on the PhantomX's flight of three
    // step heights down, and never reached the room that sends it on down the face); for a
    // swinging foot once above the face already (it pushes while it rises): no higher than
    // it takes.
    if placing || foot.desired_pos_body_m.z >= foot.lift_from_z_m + step_height_m + foot.clearance_m
    {
        foot.clearance_m = (foot.clearance_m + step_height_m).min(room);
    }
    foot.place_after_rise |= placing;
    foot.transfer = TransferState::LiftOff;
    true
}

/// What a swinging foot's sensor tells the elevator reflex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Felt {
    /// The horizontal force in the level frame (a face pushing back).
    pub push_n: f64,
    /// The vertical load from its airborne zero (ground under it).
    pub load_n: f64,
    /// The mode's contact.
    pub contact: bool,
}

/// The foothold of `leg` for the current command: the arc foothold (eqs. 4.83-4.90), or the
/// reach area's centre where the vehicle file's `[gait] foothold = "reach_centre"` asks for the
/// seed's simpler alternative (L961). Its z is the transfer height of `profile`.
pub fn place_point(
    leg: LegId,
    foot: &Foot,
    cmd: &PlanarVelocity,
    profile: GaitProfile,
    ground: Option<&GroundPlane>,
    ctx: &Context,
) -> nalgebra::Point3<f64> {
    let cfg = ctx.vehicle.config();
    let e = ctx.vehicle.reach(leg).centre_xy_m;
    let xy = match cfg.gait.foothold {
        FootholdRule::ReachCentre => e,
        FootholdRule::Arc => foothold(
            &e,
            cmd,
            &Point2::new(foot.desired_pos_body_m.x, foot.desired_pos_body_m.y),
            match profile {
                GaitProfile::Seed => cfg.geometry.reach_radius_m,
                GaitProfile::Governed => cfg.gait.place_fraction * cfg.geometry.reach_radius_m,
            },
            cfg.dual_tripod.small_turn_fraction,
            0.0,
        )
        .xy(),
    };
    transfer_point(xy, profile, foot, ground, ctx)
}

/// A transfer foot's `rate` at `pos`, for a vehicle whose rates come from its legs
/// (`full_stick = "derived"`), scaled down so that no joint moves faster than the share of its
/// rate limit a transfer may use (`gait.joint_rate_share`). Rising and crossing are each that
/// share where the reach is slowest ([`hexapod_vehicle::walk_limits`]); the rise on the way to
/// the foothold asks for both at once, and at a share of 0.7 the servo had to slow the joints
/// there. Listed rates are the vehicle file's, and pass as they are.
pub fn within_joint_share(
    leg: LegId,
    pos: &Point3<f64>,
    rate: Vector3<f64>,
    ctx: &Context,
) -> Vector3<f64> {
    let cfg = ctx.vehicle.config();
    if cfg.gait.full_stick != FullStick::Derived || cfg.gait.profile == GaitProfile::Seed {
        return rate;
    }
    let l = ctx.vehicle.leg(leg);
    let Some(qd) = l
        .inverse(pos)
        .ok()
        .and_then(|q| l.joint_rates(&q, &rate).ok())
    else {
        return rate;
    };
    // Within the share of each limit is within the limits for the rates over the share.
    let (_, scale) = l
        .limits()
        .limit_rates(&JointRates(qd.0 / cfg.gait.joint_rate_share));
    rate * scale
}

/// `xy` at the transfer height of `profile` for `foot`.
pub fn transfer_point(
    xy: Point2<f64>,
    profile: GaitProfile,
    foot: &Foot,
    ground: Option<&GroundPlane>,
    ctx: &Context,
) -> nalgebra::Point3<f64> {
    let cfg = ctx.vehicle.config();
    nalgebra::Point3::new(
        xy.x,
        xy.y,
        lift_target_z_m(profile, foot, &xy, ground, cfg, ctx.step_height_m),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};

    fn cfg() -> VehicleConfig {
        Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml"))
            .map(|v| v.config().clone())
            .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn a_swing_that_meets_a_face_stops_rises_a_step_more_and_no_more_than_its_reach() {
        let cfg = cfg();
        let step = cfg.gait.step_height_m;
        let mut foot = Foot::standing(Point3::new(0.7, 0.6, -0.45));
        foot.lift();
        foot.transfer = TransferState::Return;
        foot.desired_pos_body_m = Point3::new(0.75, 0.6, -0.45 + step);
        let actual = Point3::new(0.72, 0.6, -0.45 + step);
        let threshold = cfg.thresholds.contact_other_n;
        // A horizontal push of `share` times the threshold, the foot touching down or not.
        let push = |foot: &mut Foot, share: f64, touching: bool| {
            let felt = Felt {
                push_n: share * threshold,
                load_n: 0.0,
                contact: touching,
            };
            elevate(foot, &actual, felt, &cfg, step)
        };
        // A push below the threshold is no face.
        assert!(!push(&mut foot, 0.5, false));
        assert_eq!(foot.transfer, TransferState::Return);
        // Against a face: held where it stands, back to rising, a step higher.
        assert!(push(&mut foot, 2.0, false));
        assert_eq!(foot.transfer, TransferState::LiftOff);
        assert_eq!(
            (foot.desired_pos_body_m.x, foot.desired_pos_body_m.y),
            (0.72, 0.6)
        );
        assert!((foot.clearance_m - step).abs() < 1e-12);
        // Pushing again while it rises to the new height: not higher yet.
        assert!(push(&mut foot, 2.0, false));
        assert!((foot.clearance_m - step).abs() < 1e-12);
        // At the new height and still against it: higher again, but never past the reach.
        for _ in 0..100 {
            foot.desired_pos_body_m.z = foot.lift_from_z_m + step + foot.clearance_m;
            push(&mut foot, 2.0, false);
        }
        let top = foot.lift_from_z_m + step + foot.clearance_m;
        assert!((top - cfg.geometry.foot_z_max_m).abs() < 1e-9, "{top}");
        // A new lift starts at the operator's step height again.
        foot.lift();
        assert_eq!(foot.clearance_m, 0.0);
        // A foot being placed that comes down against a riser's edge before it touches: up
        // again, and down by itself once over its foothold.
        let mut placing = Foot::standing(Point3::new(0.7, 0.6, -0.45));
        placing.lift();
        placing.transfer = TransferState::PlaceDown;
        assert!(push(&mut placing, 2.0, false));
        assert_eq!(placing.transfer, TransferState::LiftOff);
        assert!(placing.place_after_rise);
        // Each time a step higher, below its top as it is (it met the edge on the way down),
        // until its reach is used up.
        let room = cfg.geometry.foot_z_max_m - placing.lift_from_z_m - step;
        assert!((placing.clearance_m - step.min(room)).abs() < 1e-12);
        for _ in 0..100 {
            placing.transfer = TransferState::PlaceDown;
            if !push(&mut placing, 2.0, false) {
                break;
            }
        }
        assert!(
            (placing.clearance_m - room).abs() < 1e-12,
            "{}",
            placing.clearance_m
        );
        // One that has risen as high as its reach lets goes on down the face instead (up
        // again, it would only come down against the same edge: the PhantomX's rear foot in a
        // riser's corner did for 16 s).
        placing.transfer = TransferState::PlaceDown;
        placing.place_after_rise = false;
        assert!(!push(&mut placing, 2.0, false));
        assert_eq!(placing.transfer, TransferState::PlaceDown);
        // A foot on its way across that carries load from below rides on something higher
        // than its swing: up again, as against a face.
        let mut riding = Foot::standing(Point3::new(0.7, 0.6, -0.45));
        riding.lift();
        riding.transfer = TransferState::Return;
        let felt = |load_n: f64| Felt {
            push_n: 0.0,
            load_n,
            contact: false,
        };
        assert!(!elevate(
            &mut riding,
            &actual,
            felt(0.5 * threshold),
            &cfg,
            step
        ));
        assert!(elevate(
            &mut riding,
            &actual,
            felt(2.0 * threshold),
            &cfg,
            step
        ));
        assert_eq!(riding.transfer, TransferState::LiftOff);
        // Once it has touched down, a push is the ground's friction, not a face.
        let mut landed = placing;
        landed.transfer = TransferState::PlaceDown;
        landed.place_after_rise = false;
        assert!(!push(&mut landed, 2.0, true));
        assert_eq!(landed.transfer, TransferState::PlaceDown);
        // A foot on the ground is never raised.
        let mut standing = Foot::standing(Point3::new(0.7, 0.6, -0.45));
        assert!(!push(&mut standing, 2.0, true));
    }
}
