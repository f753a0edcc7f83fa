//! The UNSTABLE safeguard (CheckBodyStability, seed L3654-3757; AX 7.6-7.7): every tick, before
//! a motion is made, the support feet are predicted two ticks ahead and projected to the level
//! frame at the measured attitude; the static margin of their polygon (CG at the body origin)
//! is compared with the threshold (3.0 in on the OSU Hexapod, seed L6130).
//!
//! Decision (docs/decisions.md, the prose's semantics, L1471): a motion is refused only while the
//! predicted margin is below the threshold *and* lower than the present one, so a motion that
//! improves stability is always allowed and the operator can recover. The listing vetoes any
//! motion below the threshold. A refused motion halts the vehicle for the tick ("UNSTABLE").

use hexapod_vehicle::{GaitProfile, LEG_COUNT};
use nalgebra::Rotation3;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{self, BodyRates, Foot, halt, predict};

/// Ticks ahead the motion is judged (the listing's 2·dt).
pub const PREDICTION_TICKS: f64 = 2.0;

/// Changes of the margin smaller than this are no change (a motion that keeps the polygon,
/// such as a pure height change, must not be refused for rounding).
const MARGIN_EPS_M: f64 = 1e-9;

/// The static margin of the support feet at the measured attitude, if they span an area.
pub fn static_margin_m(feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<f64> {
    foot::static_margin_m(feet, ctx.pitch_rad, ctx.roll_rad, None)
}

/// The static margin of the feet predicted `ahead_s` ahead under `body`'s rates. The listing
/// projects them at the measured attitude, so a turn of the body about the centre of gravity
/// looks to it like feet moving under the body: the polygon it sees swings although the feet
/// stand still. In the default profile the attitude is predicted too (turned by the body's
/// rate), so such a turn keeps the margin it has, as it does on the ground: the body turning
/// toward a foot that hangs over a step down was refused for a margin it did not change.
fn predicted_margin_m(
    ahead: &[Foot; LEG_COUNT],
    body: &BodyRates,
    ahead_s: f64,
    ctx: &Context,
) -> Option<f64> {
    match ctx.vehicle.config().gait.profile {
        GaitProfile::Seed => static_margin_m(ahead, ctx),
        GaitProfile::Governed => {
            let now = Rotation3::from_euler_angles(ctx.roll_rad, ctx.pitch_rad, 0.0);
            let turned = now * Rotation3::from_scaled_axis(body.angular_rad_s * ahead_s);
            foot::static_margin_at_m(ahead, &turned, None)
        }
    }
}

/// Whether the planned motion would take the predicted static margin below the threshold or
/// further below it (the test of [`check_body_stability`]).
pub fn would_destabilize(feet: &[Foot; LEG_COUNT], body: &BodyRates, ctx: &Context) -> bool {
    let threshold = ctx.vehicle.config().thresholds.static_margin_m;
    let ahead_s = PREDICTION_TICKS * ctx.dt_s;
    let ahead = predict(feet, body, ahead_s);
    match (
        static_margin_m(feet, ctx),
        predicted_margin_m(&ahead, body, ahead_s, ctx),
    ) {
        (_, Some(next)) if next >= threshold => false,
        (Some(now), Some(next)) => next < now - MARGIN_EPS_M,
        // The motion would leave no support area at all.
        (Some(_), None) => true,
        // Nothing to judge against (fewer than three feet down already).
        (None, _) => false,
    }
}

/// Refuses the planned motion (halts, warns UNSTABLE) if it would take the predicted static
/// margin below the threshold or further below it. Returns true when it refused.
pub fn check_body_stability(
    feet: &mut [Foot; LEG_COUNT],
    body: &mut BodyRates,
    ctx: &Context,
    warnings: &mut Warnings,
) -> bool {
    let refuse = would_destabilize(feet, body, ctx);
    if refuse {
        halt(feet, body);
        warnings.set(Warnings::UNSTABLE);
    }
    refuse
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::foot::{FootPhase, RateType};
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};
    use nalgebra::{Point3, Vector3};

    fn vehicle() -> Vehicle {
        Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap()
    }

    /// Feet 1-4 down (the middle pair at `middle_x_m`), 5 and 6 in the air: the static margin
    /// is the distance of the CG ahead of the edge 3-4, `-middle_x_m`.
    fn four_feet(middle_x_m: f64) -> [Foot; LEG_COUNT] {
        let xy = [
            (0.58, 0.61),
            (0.58, -0.61),
            (middle_x_m, 0.61),
            (middle_x_m, -0.61),
            (-0.58, 0.61),
            (-0.58, -0.61),
        ];
        core::array::from_fn(|i| {
            let mut f = Foot::standing(Point3::new(xy[i].0, xy[i].1, -0.45));
            if i >= 4 {
                f.phase = FootPhase::Transfer;
                f.rate_type = RateType::Absolute;
            }
            f
        })
    }

    fn ctx(v: &Vehicle) -> Context<'_> {
        Context {
            contact: [true, true, true, true, false, false],
            load_n: [300.0; LEG_COUNT],
            ..Context::at_rest(v)
        }
    }

    fn linear(x: f64, z: f64) -> BodyRates {
        BodyRates {
            linear_m_s: Vector3::new(x, 0.0, z),
            angular_rad_s: Vector3::zeros(),
        }
    }

    /// Whether `body` on `feet` is refused, and what is left of it.
    fn judge(feet: [Foot; LEG_COUNT], body: BodyRates) -> (bool, BodyRates, Warnings) {
        let v = vehicle();
        let (mut feet, mut body, mut w) = (feet, body, Warnings::default());
        let refused = check_body_stability(&mut feet, &mut body, &ctx(&v), &mut w);
        (refused, body, w)
    }

    #[test]
    fn a_motion_that_stays_above_the_threshold_is_allowed() {
        // Margin 0.09 m; backward at 0.5 m/s for two ticks brings the edge 0.01 m closer.
        let (refused, body, w) = judge(four_feet(-0.09), linear(-0.5, 0.0));
        assert!(!refused && body == linear(-0.5, 0.0) && w == Warnings::default());
    }

    #[test]
    fn a_motion_that_crosses_the_threshold_is_refused_with_unstable() {
        // Margin 0.08 m, predicted 0.07 m < 0.0762 m.
        let (refused, body, w) = judge(four_feet(-0.08), linear(-0.5, 0.0));
        assert!(refused && w.has(Warnings::UNSTABLE));
        assert_eq!(body, BodyRates::default());
    }

    #[test]
    fn below_the_threshold_only_a_motion_that_lowers_the_margin_is_refused() {
        // Margin 0.05 m, below the threshold already.
        assert!(
            judge(four_feet(-0.05), linear(-0.5, 0.0)).0,
            "further down: refused"
        );
        assert!(
            !judge(four_feet(-0.05), linear(0.5, 0.0)).0,
            "back up: allowed"
        );
        assert!(
            !judge(four_feet(-0.05), linear(0.0, 0.3)).0,
            "unchanged: allowed"
        );
        assert!(
            !judge(four_feet(-0.05), BodyRates::default()).0,
            "standing: allowed"
        );
    }

    #[test]
    fn below_the_threshold_a_turn_about_the_cg_keeps_the_margin_in_the_default_profile() {
        // Margin 0.05 m, below the threshold. Pitching nose down (about +y) carries the
        // world-fixed feet forward in the body frame, the rear edge 3-4 toward the CG: at the
        // measured attitude (the listing's projection) the margin drops; with the attitude
        // predicted too it stays, as it does on the ground.
        let pitch = BodyRates {
            linear_m_s: Vector3::zeros(),
            angular_rad_s: Vector3::new(0.0, 0.1, 0.0),
        };
        let v = vehicle();
        assert_eq!(v.config().gait.profile, GaitProfile::Governed);
        let c = ctx(&v);
        let ahead = predict(&four_feet(-0.05), &pitch, PREDICTION_TICKS * c.dt_s);
        let listing = static_margin_m(&ahead, &c).unwrap();
        assert!(listing < 0.05 - 1e-4, "the listing sees {listing}");
        assert!(!would_destabilize(&four_feet(-0.05), &pitch, &c));
        // The same turn with the body also moving back (the edge closer) is refused.
        let mut back = pitch;
        back.linear_m_s.x = -0.5;
        assert!(would_destabilize(&four_feet(-0.05), &back, &c));
        // The seed's profile judges as the listing does.
        let mut seed = v.config().clone();
        seed.gait.profile = GaitProfile::Seed;
        let seed = Vehicle::from_config(seed).unwrap();
        assert!(would_destabilize(&four_feet(-0.05), &pitch, &ctx(&seed)));
    }

    #[test]
    fn with_no_support_area_there_is_nothing_to_judge() {
        let v = vehicle();
        let mut feet = four_feet(-0.09);
        // Two support feet: no polygon now, none predicted; the motion is not refused.
        feet[2].phase = FootPhase::Transfer;
        feet[3].phase = FootPhase::Transfer;
        let (mut body, mut w) = (linear(-0.5, 0.0), Warnings::default());
        assert!(!check_body_stability(
            &mut feet,
            &mut body,
            &ctx(&v),
            &mut w
        ));
    }
}
