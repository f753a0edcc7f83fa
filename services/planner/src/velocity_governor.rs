//! The velocity governor of the default gait profile: one factor in [0, 1] that scales the
//! stick's (u, v, r) before it reaches the Dual Tripod gait, so that the transfer tripod can
//! touch down before any support foot reaches its safety circle (0.95 R_A), where the listing
//! would stop the body for a SpecialSection (docs/decisions.md, "Velocity governor").
//!
//! It is a limit, not a filter: recomputed from the state every tick, with no memory; a stick
//! inside the envelope passes unchanged. A ground-fixed support foot moves in the body frame at
//! `w = p x omega - V`, linear in the stick, so at factor `s` it reaches its circle in `t / s`,
//! where `t` is the time at the full stick along its present motion. The transfer tripod needs
//! `T`: what is left of its lift, its return to the foothold and its place-down, at the
//! vehicle's rates, none of which scale with the stick. The factor is `(t - reserve) / T`,
//! clamped to [0, 1], the smallest over the support feet (and over the feet being placed, each
//! against its own place-down): the transfer tripod lands in time, and a foot stops a reserve
//! short of its circle (`gait.governor_margin_s` at the full stick) when it cannot.

use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{GaitProfile, LEG_COUNT, LegId};
use nalgebra::{Point3, Vector2};

use crate::context::Context;
use crate::foot::{Foot, FootPhase, TransferState};
use crate::gait;
use crate::gait::place_point;
use crate::ground_plane::GroundPlane;

/// Below this the stick asks for nothing: the factor is 1.
const STILL_M_S: f64 = 1e-9;

/// The share of the gap between the switch and the safety circle that the reserve may take
/// at most, for a foot the full stick moves fast (a small vehicle walking at its servos'
/// speed): it stops past its switch circle, where it orders the hovering tripod down.
const RESERVE_GAP_SHARE: f64 = 0.5;

/// The stick scaled by `factor`.
pub fn scaled(cmd: &PlanarVelocity, factor: f64) -> PlanarVelocity {
    PlanarVelocity {
        u_m_s: cmd.u_m_s * factor,
        v_m_s: cmd.v_m_s * factor,
        r_rad_s: cmd.r_rad_s * factor,
    }
}

/// The factor for this tick (1 in the seed's profile).
pub fn factor(feet: &[Foot; LEG_COUNT], cmd: &PlanarVelocity, ctx: &Context) -> f64 {
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile == GaitProfile::Seed {
        return 1.0;
    }
    let ground = GroundPlane::of_support(feet);
    let transfer = transfer_time_s(feet, cmd, ground.as_ref(), ctx);
    let reserve = cfg.gait.governor_margin_s;
    let d = &cfg.dual_tripod;
    let gap_m = (d.safety_fraction - d.switch_fraction) * cfg.geometry.reach_radius_m;
    let mut factor: f64 = 1.0;
    for leg in LegId::ALL {
        let f = &feet[leg.index()];
        // A support foot must not reach its circle before the transfer tripod is down; a foot
        // being placed moves with the ground too, and must land inside its own circle.
        let needed = match (f.phase, f.transfer) {
            (FootPhase::Support, _) => transfer,
            (FootPhase::Transfer, TransferState::PlaceDown) => place_time_s(f, ctx),
            _ => continue,
        };
        if needed <= 0.0 {
            continue;
        }
        let t = time_to_safety_circle_s(leg, f, cmd, ctx);
        // The reserve never reaches back inside the switch circle: a foot held there would
        // never order the hovering tripod down, and the governor would wait for it for good.
        let speed = ground_rate_xy(f, cmd).norm();
        let reserve = if speed > STILL_M_S {
            reserve.min(RESERVE_GAP_SHARE * gap_m / speed)
        } else {
            reserve
        };
        factor = factor.min((t - reserve) / needed);
    }
    factor.clamp(0.0, 1.0)
}

/// What is left of a foot's place-down, s.
fn place_time_s(f: &Foot, ctx: &Context) -> f64 {
    (f.desired_pos_body_m.z - f.lift_from_z_m).max(0.0)
        / gait::dual_tripod_rates(ctx.vehicle.config()).place_m_s
}

/// The rate of a ground-fixed foot in the body plane under `cmd`: p x omega - V, omega =
/// (0, 0, r).
pub fn ground_rate_xy(foot: &Foot, cmd: &PlanarVelocity) -> Vector2<f64> {
    let p = foot.desired_pos_body_m;
    Vector2::new(
        cmd.r_rad_s * p.y - cmd.u_m_s,
        -cmd.r_rad_s * p.x - cmd.v_m_s,
    )
}

/// How long, at the full stick, support foot `leg` takes along its present motion to reach
/// its safety circle (infinite when it does not move; zero when it is outside and leaving).
pub fn time_to_safety_circle_s(
    leg: LegId,
    foot: &Foot,
    cmd: &PlanarVelocity,
    ctx: &Context,
) -> f64 {
    let cfg = ctx.vehicle.config();
    let radius = cfg.dual_tripod.safety_fraction * cfg.geometry.reach_radius_m;
    let p = foot.desired_pos_body_m;
    let w = ground_rate_xy(foot, cmd);
    let q = Vector2::new(p.x, p.y) - ctx.vehicle.reach(leg).centre_xy_m.coords;
    let a = w.norm_squared();
    if a < STILL_M_S * STILL_M_S {
        return f64::INFINITY;
    }
    // |q + w t| = radius: the positive root (the exit).
    let b = q.dot(&w);
    let c = q.norm_squared() - radius * radius;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return f64::INFINITY; // cannot happen from inside; outside and passing by
    }
    ((-b + disc.sqrt()) / a).max(0.0)
}

/// What is left of the transfer tripod's lift, return and place-down, s (the slowest foot).
pub fn transfer_time_s(
    feet: &[Foot; LEG_COUNT],
    cmd: &PlanarVelocity,
    ground: Option<&GroundPlane>,
    ctx: &Context,
) -> f64 {
    let cfg = ctx.vehicle.config();
    let rates = gait::dual_tripod_rates(cfg);
    let mut worst: f64 = 0.0;
    for leg in LegId::ALL {
        let f = &feet[leg.index()];
        if f.phase != FootPhase::Transfer {
            continue;
        }
        let z = f.desired_pos_body_m.z;
        // A foot that has not lifted yet leaves from where it stands.
        let ground_z = if f.transfer == TransferState::Ground {
            z
        } else {
            f.lift_from_z_m
        };
        let mut lifted = *f;
        lifted.lift_from_z_m = ground_z;
        let target = place_point(leg, &lifted, cmd, cfg.gait.profile, ground, ctx);
        let top = target.z;
        let place_time = (top - ground_z).max(0.0) / rates.place_m_s;
        let t = match f.transfer {
            TransferState::Ground | TransferState::LiftOff => {
                let rise = (top - z).max(0.0) / rates.lift_m_s;
                let at_top = Point3::new(f.desired_pos_body_m.x, f.desired_pos_body_m.y, top);
                // Above the clear height it already travels toward the foothold.
                let clear = ground_z + gait::LIFT_CLEAR_FRACTION * ctx.step_height_m;
                let travelled = (top - z.max(clear)).max(0.0) / rates.lift_m_s * rates.return_m_s;
                let back = ((target - at_top).norm() - travelled).max(0.0) / rates.return_m_s;
                rise + back + place_time
            }
            TransferState::Return => {
                let back = (target - f.desired_pos_body_m).norm() / rates.return_m_s;
                back + (z - ground_z).max(0.0) / rates.place_m_s
            }
            TransferState::PlaceDown => place_time_s(f, ctx),
        };
        worst = worst.max(t);
    }
    worst
}
