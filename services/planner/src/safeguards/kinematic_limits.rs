//! KINEMATIC LIMITS (KinematicLimits, seed L3931-4110; AX 7.4): what the operator may do with a
//! foot under direct control, in Manual Tripod's T (each foot of the transfer tripod) and in
//! Individual Foot Control (the selected foot).
//!
//! * A foot in contact is support: it may not slide (no X/Y rate) and may not push further
//!   down; it may only be lifted. A foot that still reads contact when lifted to its top limit
//!   has a drifting force sensor: the reading is taken as the new tare (the operator's
//!   recalibration) and the lift stops.
//! * A foot in the air is transfer. At its top (`foot_z_max_m`, -7 in) it may not rise, at its
//!   bottom (`foot_z_min_m`, -27 in) it may not descend, and its XY may not leave the reach
//!   circle (checked one tick ahead). Manual Tripod just stops that component; Individual Foot
//!   Control lets the body follow ([`crate::body_accommodation`]).
//!
//! Decision (as the UNSTABLE rule of docs/decisions.md): the reach check refuses only motion that
//! takes the foot further out, so a foot found outside can always be brought back.

use hexapod_vehicle::{LEG_COUNT, LegId};

use crate::body_accommodation::{Vertical, up_down_limit, xy_limit};
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, TransferState, predict};

/// Who applies the limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controller {
    /// Manual Tripod (mode 'M'): a component that would pass a limit stops.
    ManualTripod,
    /// Individual Foot Control (mode 'F'): the body accommodates (UPDOWN and XY LIMIT).
    FootControl,
}

/// The limit a foot was held at (what the operator's KINEMATIC LIMIT names).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KinematicLimit {
    /// In the air at its top (`foot_z_max_m`), commanded up.
    Top,
    /// In the air at its bottom (`foot_z_min_m`), commanded down.
    Bottom,
    /// On its reach circle, commanded outward.
    Reach,
    /// Lifted to its top and still loaded: the force reading was taken as the new tare.
    Retared,
}

/// Applies the limits to foot `leg`'s planned rate (and, in foot control, to the body rates).
/// Returns the limit the foot was held at when the body could not take it over (KINEMATIC
/// LIMIT); a vertical limit is named before the reach circle.
pub fn kinematic_limits(
    leg: LegId,
    controller: Controller,
    feet: &mut [Foot; LEG_COUNT],
    body: &mut BodyRates,
    ctx: &Context,
) -> Option<KinematicLimit> {
    let cfg = ctx.vehicle.config();
    let g = &cfg.geometry;
    let i = leg.index();
    let actual_z = ctx.actual_pos_body_m[i].z;
    if ctx.contact[i] {
        let f = &mut feet[i];
        f.phase = FootPhase::Support;
        f.transfer = TransferState::Ground;
        f.planned_rate_m_s.x = 0.0;
        f.planned_rate_m_s.y = 0.0;
        if f.planned_rate_m_s.z < 0.0 {
            f.planned_rate_m_s.z = 0.0;
        } else if actual_z >= g.foot_z_max_m {
            // Lifted to the top and still "loaded": re-tare (seed L4003-4011).
            f.force_tare_n = ctx.load_n[i];
            f.planned_rate_m_s.z = 0.0;
            return Some(KinematicLimit::Retared);
        }
        return None;
    }
    {
        let f = &mut feet[i];
        f.phase = FootPhase::Transfer;
        if f.transfer == TransferState::Ground {
            f.transfer = TransferState::LiftOff;
        }
    }
    let rate_z = feet[i].planned_rate_m_s.z;
    let vertical = if rate_z > 0.0 && actual_z >= g.foot_z_max_m {
        Some(Vertical::Up)
    } else if rate_z < 0.0 && actual_z <= g.foot_z_min_m {
        Some(Vertical::Down)
    } else {
        None
    };
    let mut limited = None;
    if let Some(dir) = vertical {
        let held = match controller {
            Controller::ManualTripod => {
                feet[i].planned_rate_m_s.z = 0.0;
                true
            }
            Controller::FootControl => up_down_limit(leg, dir, feet, body, ctx),
        };
        if held {
            limited = Some(match dir {
                Vertical::Up => KinematicLimit::Top,
                Vertical::Down => KinematicLimit::Bottom,
            });
        }
    }
    let reach = ctx.vehicle.reach(leg);
    let ahead = predict(feet, body, ctx.dt_s);
    if reach.crossed_outward(
        &feet[i].desired_pos_body_m,
        &ahead[i].desired_pos_body_m,
        1.0,
    ) {
        let held = match controller {
            Controller::ManualTripod => {
                feet[i].planned_rate_m_s.x = 0.0;
                feet[i].planned_rate_m_s.y = 0.0;
                true
            }
            Controller::FootControl => xy_limit(leg, feet, body, ctx),
        };
        if held {
            limited = limited.or(Some(KinematicLimit::Reach));
        }
    }
    limited
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::foot::RateType;
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};
    use nalgebra::{Point3, Vector3};

    fn vehicle() -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap()
    }

    fn stance(v: &Vehicle) -> [Foot; LEG_COUNT] {
        core::array::from_fn(|i| Foot::standing(v.stance_foot_body_m(LegId::ALL[i])))
    }

    fn ctx<'a>(v: &'a Vehicle, feet: &[Foot; LEG_COUNT], contact: bool) -> Context<'a> {
        let mut c = [true; LEG_COUNT];
        c[0] = contact;
        Context {
            contact: c,
            load_n: [400.0; LEG_COUNT],
            actual_pos_body_m: feet.map(|f| f.desired_pos_body_m),
            ..Context::at_rest(v)
        }
    }

    fn leg1() -> LegId {
        LegId::ALL[0]
    }

    #[test]
    fn a_foot_in_contact_cannot_slide_or_push_and_is_support() {
        let v = vehicle();
        let mut feet = stance(&v);
        feet[0].phase = FootPhase::Transfer;
        feet[0].plan(Vector3::new(0.1, 0.1, -0.1), RateType::Relative);
        let c = ctx(&v, &feet, true);
        let mut body = BodyRates::default();
        let limited = kinematic_limits(leg1(), Controller::FootControl, &mut feet, &mut body, &c);
        assert_eq!(limited, None);
        assert_eq!(feet[0].phase, FootPhase::Support);
        assert_eq!(feet[0].planned_rate_m_s, Vector3::zeros());
    }

    #[test]
    fn a_foot_still_loaded_at_its_top_is_re_tared() {
        let v = vehicle();
        let mut feet = stance(&v);
        feet[0].desired_pos_body_m.z = v.config().geometry.foot_z_max_m;
        feet[0].plan(Vector3::new(0.0, 0.0, 0.1), RateType::Relative);
        let c = ctx(&v, &feet, true);
        let mut body = BodyRates::default();
        assert_eq!(
            kinematic_limits(leg1(), Controller::FootControl, &mut feet, &mut body, &c),
            Some(KinematicLimit::Retared)
        );
        assert_eq!(feet[0].force_tare_n, 400.0);
        assert_eq!(feet[0].planned_rate_m_s.z, 0.0);
    }

    /// Foot 1 in the air at `pos`, commanded at `rate`: what Manual Tripod and foot control
    /// make of it (limited?, the foot's planned rate, the body rates).
    fn both(
        v: &Vehicle,
        pos: Point3<f64>,
        rate: Vector3<f64>,
    ) -> [(Option<KinematicLimit>, Vector3<f64>, BodyRates); 2] {
        let mut feet = stance(v);
        feet[0].desired_pos_body_m = pos;
        feet[0].plan(rate, RateType::Absolute);
        let c = ctx(v, &feet, false);
        [Controller::ManualTripod, Controller::FootControl].map(|who| {
            let (mut f, mut body) = (feet, BodyRates::default());
            let limited = kinematic_limits(leg1(), who, &mut f, &mut body, &c);
            (limited, f[0].planned_rate_m_s, body)
        })
    }

    #[test]
    fn manual_tripod_clamps_and_foot_control_accommodates() {
        let v = vehicle();
        let g = v.config().geometry.clone();
        let ratio = v.config().thresholds.body_accommodation_ratio;
        // In the air at the top, commanded up.
        let top = Point3::new(0.58, 0.61, g.foot_z_max_m);
        let [m, f] = both(&v, top, Vector3::new(0.0, 0.0, 0.1));
        assert_eq!(
            m,
            (
                Some(KinematicLimit::Top),
                Vector3::zeros(),
                BodyRates::default()
            )
        );
        assert!(f.0.is_none() && f.1 == Vector3::zeros());
        assert!((f.2.linear_m_s.z - 0.1 * ratio).abs() < 1e-12);
        // On its reach circle, commanded outward.
        let r = v.reach(leg1());
        let edge = Point3::new(r.centre_xy_m.x + r.radius_m, r.centre_xy_m.y, -0.3);
        let [m, f] = both(&v, edge, Vector3::new(0.1, 0.0, 0.0));
        assert_eq!(
            m,
            (
                Some(KinematicLimit::Reach),
                Vector3::zeros(),
                BodyRates::default()
            )
        );
        assert!(f.0.is_none() && f.1 == Vector3::zeros());
        assert!((f.2.linear_m_s.x - 0.1 * ratio).abs() < 1e-12);
        // Inward from outside is always allowed.
        let mut feet = stance(&v);
        feet[0].desired_pos_body_m.x = r.centre_xy_m.x + 1.05 * r.radius_m;
        feet[0].desired_pos_body_m.z = -0.3;
        feet[0].plan(Vector3::new(-0.1, 0.0, 0.0), RateType::Absolute);
        let c = ctx(&v, &feet, false);
        let mut body = BodyRates::default();
        assert_eq!(
            kinematic_limits(leg1(), Controller::ManualTripod, &mut feet, &mut body, &c),
            None
        );
        assert_eq!(feet[0].planned_rate_m_s.x, -0.1);
    }
}
