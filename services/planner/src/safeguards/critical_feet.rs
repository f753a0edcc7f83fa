//! DetermineCriticalFeet (seed L6189-6233, AX 7.5): a support foot is critical when the support
//! polygon left without it would not hold the CG (at the body origin) the static-margin
//! threshold inside every edge (CheckPolygonStability, 3.0 in on the OSU Hexapod, seed L6130).
//! The display boxes critical feet; Individual Foot Control refuses to lift one ("CRITICAL").
//! Every leg is checked, not only leg 1 as printed (docs/decisions.md, prose L1475).

use crate::foot::{Foot, FootPhase, static_margin_m};
use hexapod_vehicle::LEG_COUNT;

/// Which feet are critical, from the desired foot positions (body frame) projected to the
/// level frame at the measured attitude. A foot in transfer is never critical; when lifting a
/// foot leaves fewer than three, or only collinear feet, it is critical.
pub fn critical_feet(
    feet: &[Foot; LEG_COUNT],
    pitch_rad: f64,
    roll_rad: f64,
    threshold_m: f64,
) -> [bool; LEG_COUNT] {
    core::array::from_fn(|lifted| {
        feet[lifted].phase == FootPhase::Support
            && static_margin_m(feet, pitch_rad, roll_rad, Some(lifted))
                .is_none_or(|m| m < threshold_m)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// Six feet on a hexagon-like stance: (x, y) in m, all at z = -0.5.
    fn stance(xy: [(f64, f64); LEG_COUNT]) -> [Foot; LEG_COUNT] {
        xy.map(|(x, y)| Foot::standing(Point3::new(x, y, -0.5)))
    }

    /// Legs in the seed's numbering: 1, 2 front (left, right), 3, 4 middle, 5, 6 rear.
    const WIDE: [(f64, f64); LEG_COUNT] = [
        (0.5, 0.4),
        (0.5, -0.4),
        (0.0, 0.5),
        (0.0, -0.5),
        (-0.5, 0.4),
        (-0.5, -0.4),
    ];

    #[test]
    fn with_six_feet_down_no_foot_of_a_wide_stance_is_critical() {
        assert_eq!(critical_feet(&stance(WIDE), 0.0, 0.0, 0.0762), [false; 6]);
    }

    #[test]
    fn on_a_tripod_every_support_foot_is_critical_and_no_transfer_foot() {
        let mut feet = stance(WIDE);
        for i in [1, 2, 5] {
            feet[i].phase = FootPhase::Transfer;
        }
        let c = critical_feet(&feet, 0.0, 0.0, 0.0762);
        assert_eq!(c, [true, false, false, true, true, false]);
    }

    #[test]
    fn a_foot_is_critical_when_the_rest_leave_the_cg_near_or_past_an_edge() {
        // The middle pair just ahead of the CG, foot 5 in transfer. Lifting 6 leaves only feet
        // ahead of the CG (margin -0.05 m); lifting 3 leaves the CG on the diagonal 6-1
        // (margin 0); lifting 1, 2 or 4 leaves at least 0.2 m.
        let mut xy = WIDE;
        xy[2] = (0.05, 0.5);
        xy[3] = (0.05, -0.5);
        let mut feet = stance(xy);
        feet[4].phase = FootPhase::Transfer;
        let c = critical_feet(&feet, 0.0, 0.0, 0.0762);
        assert_eq!(c, [false, false, true, false, false, true]);
    }

    #[test]
    fn the_threshold_decides_and_attitude_projects() {
        let feet = stance(WIDE);
        // With a threshold larger than any five-foot margin every foot is critical.
        assert_eq!(critical_feet(&feet, 0.0, 0.0, 10.0), [true; 6]);
        // Non-finite attitude cannot be judged: every support foot is treated as critical.
        assert_eq!(critical_feet(&feet, f64::NAN, 0.0, 0.0762), [true; 6]);
    }
}
