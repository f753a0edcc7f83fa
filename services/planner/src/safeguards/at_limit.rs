//! BODY LIMIT (BodyLimit, seed L3401-3540; AX 7.3; and Manual Tripod's reach check in
//! BodyMotion, L5491-5622): a body motion that would take a support foot out of its reach
//! circle, stretch its leg past the bottom limit or squash it past the top one (one tick ahead)
//! is refused; the vehicle halts and "AT-LIMIT n" names the first such foot.
//!
//! Decision (as the UNSTABLE rule of docs/decisions.md): only motion that takes the foot further
//! past its limit is refused, so the operator can always drive back.

use hexapod_vehicle::{LEG_COUNT, LegId};

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, halt, predict};

/// Checks the planned body motion; halts and warns if a support foot would pass a limit.
/// Returns true when it halted.
pub fn body_limit(
    feet: &mut [Foot; LEG_COUNT],
    body: &mut BodyRates,
    ctx: &Context,
    warnings: &mut Warnings,
) -> bool {
    let g = &ctx.vehicle.config().geometry;
    let ahead = predict(feet, body, ctx.dt_s);
    let at_limit = LegId::ALL.into_iter().find(|&leg| {
        let i = leg.index();
        if feet[i].phase != FootPhase::Support {
            return false;
        }
        let reach = ctx.vehicle.reach(leg);
        let (now, next) = (&feet[i].desired_pos_body_m, &ahead[i].desired_pos_body_m);
        let out = reach.crossed_outward(now, next, 1.0);
        let rate_z = ahead[i].desired_rate_body_m_s.z;
        let stretched = next.z <= g.foot_z_min_m && rate_z < 0.0;
        let squashed = next.z >= g.foot_z_max_m && rate_z > 0.0;
        out || stretched || squashed
    });
    match at_limit {
        Some(leg) => {
            halt(feet, body);
            warnings.set(Warnings::at_limit(leg.index()));
            true
        }
        None => false,
    }
}
