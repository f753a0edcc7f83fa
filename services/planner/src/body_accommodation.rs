//! Body Accommodation (seed section 5.4.1.1; UpDownLimit L3772-3833, XYLimit L3834-3927; AX
//! 8.1-8.2): in Individual Foot Control, when the selected airborne foot reaches a limit of its
//! workspace, the body moves in the commanded direction at `body_accommodation_ratio` (1/3) of
//! the foot command instead, carrying the foot with it, unless a support leg would leave its
//! own limits; then everything stops.

use hexapod_vehicle::{LEG_COUNT, LegId};
use nalgebra::Vector3;

use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType, predict};

/// The direction the selected foot was commanded past its vertical limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vertical {
    /// Up, past its top (the body rises, the support legs stretch).
    Up,
    /// Down, past its bottom (the body lowers, the support legs compress).
    Down,
}

/// UPDOWN LIMIT: the body takes over the selected foot's vertical rate, or, if a support leg is
/// already stretched (Up) or compressed (Down) to its limit, the foot stops. Returns true when
/// it stopped (KINEMATIC LIMIT).
pub fn up_down_limit(
    leg: LegId,
    dir: Vertical,
    feet: &mut [Foot; LEG_COUNT],
    body: &mut BodyRates,
    ctx: &Context,
) -> bool {
    let cfg = ctx.vehicle.config();
    let g = &cfg.geometry;
    let mut leg_limit = false;
    for (j, f) in feet.iter_mut().enumerate() {
        if f.phase == FootPhase::Support {
            let z = ctx.actual_pos_body_m[j].z;
            leg_limit |= match dir {
                Vertical::Up => z <= g.foot_z_min_m,
                Vertical::Down => z >= g.foot_z_max_m,
            };
        } else {
            // Airborne feet ride with the body.
            f.rate_type = RateType::Absolute;
        }
    }
    let i = leg.index();
    if !leg_limit {
        body.linear_m_s.z = feet[i].planned_rate_m_s.z * cfg.thresholds.body_accommodation_ratio;
    }
    feet[i].planned_rate_m_s.z = 0.0;
    leg_limit
}

/// XY LIMIT: the body takes over the selected foot's horizontal rate (at the ratio), the foot
/// rides with the body; if that would take any other foot out of its reach circle one tick
/// ahead, the body and the foot both stop. Returns true when they stopped (KINEMATIC LIMIT).
pub fn xy_limit(
    leg: LegId,
    feet: &mut [Foot; LEG_COUNT],
    body: &mut BodyRates,
    ctx: &Context,
) -> bool {
    let cfg = ctx.vehicle.config();
    let i = leg.index();
    let ratio = cfg.thresholds.body_accommodation_ratio;
    let planned = feet[i].planned_rate_m_s;
    body.linear_m_s.x = planned.x * ratio;
    body.linear_m_s.y = planned.y * ratio;
    feet[i].planned_rate_m_s = Vector3::new(0.0, 0.0, planned.z);
    feet[i].rate_type = RateType::Absolute;
    let ahead = predict(feet, body, ctx.dt_s);
    let leaves = LegId::ALL.iter().any(|&other| {
        let j = other.index();
        let reach = ctx.vehicle.reach(other);
        j != i
            && reach.crossed_outward(
                &feet[j].desired_pos_body_m,
                &ahead[j].desired_pos_body_m,
                1.0,
            )
    });
    if leaves {
        body.linear_m_s = Vector3::zeros();
    }
    leaves
}
