//! A tip seen coming: before a tripod lifts, the Dual Tripod predicts whether the other tripod
//! alone carries the body (the default gait profile; the seed's lifts whenever SupportPhase
//! says so, L4868-4979). The feet that will carry it are judged as UNSTABLE judges a motion:
//! level-projected at the measured attitude, the CG at the body origin, their static margin
//! against `thresholds.static_margin_m`. A tripod that would leave less is not lifted; with
//! all six feet still down the body backs off instead, toward the centroid of the tripod that
//! is to carry it, at the Body Stabilization speed (the listing's own motion toward a more
//! stable position), until the margin is there. On ground that tilts the stance (a rock under
//! one foot, a step under three) this keeps the body from rolling over the edge of a tripod.

use hexapod_vehicle::{LEG_COUNT, Tripod};
use nalgebra::{Point2, Rotation3, Vector3};

use crate::context::Context;
use crate::foot::Foot;

/// Nearer than this to the carrying tripod's centroid the body has backed off as far as it
/// can, m: the lift goes ahead if the tripod has any margin at all.
const AT_CENTROID_M: f64 = 1e-3;

/// What lifting `lifting` would leave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lift {
    /// The other tripod carries the body with the threshold's margin (or all it can have).
    Carried,
    /// It would not: the body backs off at this rate (body frame) first.
    BackOff(Vector3<f64>),
}

/// Whether `lifting` may lift, judged on the desired positions of the other tripod's feet.
pub fn judge(lifting: Tripod, feet: &[Foot; LEG_COUNT], ctx: &Context) -> Lift {
    let cfg = ctx.vehicle.config();
    let level = Rotation3::from_euler_angles(ctx.roll_rad, ctx.pitch_rad, 0.0);
    let carrying = lifting.other().legs();
    let points: [Point2<f64>; 3] =
        carrying.map(|l| (level * feet[l.index()].desired_pos_body_m).xy());
    let margin = hexapod_vehicle::polygon::static_margin_m(&points, &Point2::origin());
    let centroid = Point2::from((points[0].coords + points[1].coords + points[2].coords) / 3.0);
    let to_centroid = centroid.coords;
    let distance = to_centroid.norm();
    match margin {
        Some(m) if m >= cfg.thresholds.static_margin_m => Lift::Carried,
        Some(m) if m > 0.0 && distance <= AT_CENTROID_M => Lift::Carried,
        // A tripod that spans no area never carries the body: it waits (the operator moves).
        _ if distance <= AT_CENTROID_M => Lift::BackOff(Vector3::zeros()),
        _ => {
            // Back toward the centroid, in the body frame (the level frame's XY, turned back).
            let speed = cfg.stabilization.speed_m_s.min(distance / ctx.dt_s);
            let level_rate = Vector3::new(to_centroid.x, to_centroid.y, 0.0) * (speed / distance);
            Lift::BackOff(level.inverse() * level_rate)
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use hexapod_vehicle::{LegId, Vehicle, bundled_vehicles_dir};
    use nalgebra::Point3;

    #[test]
    fn a_tripod_is_lifted_only_onto_one_that_carries_the_body_else_the_body_backs_off() {
        let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
        let ctx = Context::at_rest(&v);
        let z = -v.config().geometry.normalized_body_height_m;
        let stance = |shift_x: f64| -> [Foot; LEG_COUNT] {
            LegId::ALL.map(|l| {
                let c = v.reach(l).centre_xy_m;
                Foot::standing(Point3::new(c.x + shift_x, c.y, z))
            })
        };
        // At the equilibrium stance either tripod carries the body.
        assert_eq!(judge(Tripod::A, &stance(0.0), &ctx), Lift::Carried);
        assert_eq!(judge(Tripod::B, &stance(0.0), &ctx), Lift::Carried);
        // Tripod B (2, 3, 6: two feet on the right) shifted far behind the body: the body would
        // roll off its front edge. Lifting A is refused, and the body backs off toward B
        // (backward and to the right), at the Body Stabilization speed.
        let mut feet = stance(0.0);
        for l in Tripod::B.legs() {
            feet[l.index()].desired_pos_body_m.x -= 0.5;
        }
        match judge(Tripod::A, &feet, &ctx) {
            Lift::BackOff(rate) => {
                assert!(rate.x < 0.0, "{rate:?}");
                let speed = v.config().stabilization.speed_m_s;
                assert!((rate.norm() - speed).abs() < 1e-12, "{rate:?}");
            }
            Lift::Carried => panic!("lifted onto a tripod that does not carry the body"),
        }
        // Lifting B onto A, which still stands round the body, is allowed.
        assert_eq!(judge(Tripod::B, &feet, &ctx), Lift::Carried);
    }
}
