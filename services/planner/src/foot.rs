//! Per-foot planning state and the foot-rate mixing of the listing (AX 3.5, 10.1).
//!
//! A planner sets, for each foot, a phase, a planned rate and its type. [`mix`] turns that into
//! the desired foot rate and integrates the desired position (MixFootRates, seed L2894-2936):
//! a **Relative** rate is relative to the ground, so the rigid-body rate of a ground point
//! `p x w - V` (eq. 4.36, AX 3.4) is added; an **Absolute** rate is the foot's rate in the body
//! frame. Positions are integrated with explicit Euler at the fixed tick (decisions D2, D3).

use hexapod_vehicle::few::Few;
use hexapod_vehicle::{GaitProfile, LegId};
use nalgebra::{Point2, Point3, Rotation3, Vector3};

use crate::Warnings;
use crate::context::Context;

/// Support or transfer (the listing's FootState).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FootPhase {
    /// On the ground, carrying the body.
    Support,
    /// In the air (or being placed).
    Transfer,
}

/// The transfer sub-state of a foot (the listing's FootSubstate; `Error` is never used).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TransferState {
    /// On the ground.
    Ground,
    /// Rising to the transfer height.
    LiftOff,
    /// Moving to (and hovering over) its foothold.
    Return,
    /// Descending until contact.
    PlaceDown,
}

/// How a planned foot rate is meant (AX 3.5).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RateType {
    /// In the body frame: zero keeps the foot fixed relative to the body.
    Absolute,
    /// Relative to the ground: zero keeps the foot fixed on the ground while the body moves.
    Relative,
}

/// The body's commanded rates in the body frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyRates {
    /// Linear rate.
    pub linear_m_s: Vector3<f64>,
    /// Angular rate.
    pub angular_rad_s: Vector3<f64>,
}

/// Where a foot's search stands.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub enum Search {
    /// Placing, no search (or between candidates: descending on one).
    #[default]
    Placing,
    /// No ground: rising back to the hover height before it moves.
    Rising {
        /// The body-frame foothold it will try.
        to_xy_m: Point2<f64>,
    },
    /// Moving over the next foothold at the hover height.
    Moving {
        /// The body-frame foothold it tries.
        to_xy_m: Point2<f64>,
    },
}

/// The search state of one foot for its present placement.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct FootholdSearch {
    /// Its stage.
    pub stage: Search,
    /// Candidates tried so far.
    pub tried: u8,
    /// Where the first placement found no ground (body frame): the candidates lie round it.
    pub failed_xy_m: Option<Point2<f64>>,
    /// Ticks it has hung at the bottom of its reach over its first foothold, waiting for the
    /// body to come down to the ground there ([`crate::foothold_search::waits_for_body`]).
    pub waited_ticks: u32,
}

/// One foot as the planner sees it.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Foot {
    /// Desired position in the body frame (planning, stability and display use this, D4).
    pub desired_pos_body_m: Point3<f64>,
    /// Desired rate in the body frame after mixing.
    pub desired_rate_body_m_s: Vector3<f64>,
    /// Support or transfer.
    pub phase: FootPhase,
    /// Transfer sub-state.
    pub transfer: TransferState,
    /// The planner's rate for this tick.
    pub planned_rate_m_s: Vector3<f64>,
    /// How `planned_rate_m_s` is meant.
    pub rate_type: RateType,
    /// Vertical force reading captured while airborne (the listing's ZeroForce tare, AX 5.9).
    pub force_tare_n: f64,
    /// The body-frame height of the ground point the foot last lifted from, carried with the
    /// body's motion since ([`mix`]): the default gait profile's step rises the step height
    /// above it (`gait::lift_target_z_m`).
    pub lift_from_z_m: f64,
    /// How much higher than the step height this transfer rises: raised each time the swing
    /// meets a face it cannot pass (the elevator reflex, `gait::elevate`).
    pub clearance_m: f64,
    /// The elevator reflex interrupted this foot's placement: once over its foothold at the
    /// new height it descends again by itself (its tripod was already ordered down).
    pub place_after_rise: bool,
    /// The search for another foothold of this placement (the searching reflex,
    /// [`crate::foothold_search`]).
    pub search: FootholdSearch,
}

impl Foot {
    /// A supporting foot at `desired_pos_body_m`, not moving.
    pub fn standing(desired_pos_body_m: Point3<f64>) -> Foot {
        Foot {
            desired_pos_body_m,
            desired_rate_body_m_s: Vector3::zeros(),
            phase: FootPhase::Support,
            transfer: TransferState::Ground,
            planned_rate_m_s: Vector3::zeros(),
            rate_type: RateType::Relative,
            force_tare_n: 0.0,
            lift_from_z_m: desired_pos_body_m.z,
            clearance_m: 0.0,
            place_after_rise: false,
            search: FootholdSearch::default(),
        }
    }

    /// Leaves the ground: the transfer begins, and the ground point's height is kept.
    pub fn lift(&mut self) {
        self.phase = FootPhase::Transfer;
        self.transfer = TransferState::LiftOff;
        self.lift_from_z_m = self.desired_pos_body_m.z;
        self.clearance_m = 0.0;
        self.place_after_rise = false;
        self.search = FootholdSearch::default();
    }

    /// ZeroForce (AX 5.9): an airborne foot's reading becomes its zero. In the default profile
    /// a reading that is itself a load (past the low contact threshold from the zero it has) is
    /// not taken: a foot that leaves the ground still touching it, or rides on a rock's top,
    /// reads the ground, and a zero of ten times the threshold (the ASV in a rock field) made
    /// it blind to its next touchdown: it pressed on at the bottom of its reach and rolled the
    /// vehicle over. The seed's profile zeroes every reading, as the listing does.
    pub fn tare(&mut self, load_n: f64, ctx: &Context) {
        if ctx.vehicle.config().gait.profile == GaitProfile::Seed || !self.touches(load_n, ctx) {
            self.force_tare_n = load_n;
        }
    }

    /// Whether `load_n`, from the foot's zero, passes the low contact threshold
    /// (`thresholds.contact_other_n`): the foot stands on something, though it may carry less
    /// than the mode's contact threshold.
    pub fn touches(&self, load_n: f64, ctx: &Context) -> bool {
        load_n - self.force_tare_n >= ctx.vehicle.config().thresholds.contact_other_n
    }

    /// Plans a rate of the given type.
    pub fn plan(&mut self, rate_m_s: Vector3<f64>, rate_type: RateType) {
        self.planned_rate_m_s = rate_m_s;
        self.rate_type = rate_type;
    }

    /// Moves across the body frame toward `to_xy_m` at `rate_m_s`, at its present height.
    /// Returns whether it is already within `tolerance_m` of it (and plans nothing then).
    pub fn move_across(&mut self, to_xy_m: &Point2<f64>, rate_m_s: f64, tolerance_m: f64) -> bool {
        let p = self.desired_pos_body_m;
        let across = to_xy_m - Point2::new(p.x, p.y);
        let d = across.norm();
        if d <= tolerance_m {
            return true;
        }
        let v = across * (rate_m_s / d);
        self.plan(Vector3::new(v.x, v.y, 0.0), RateType::Absolute);
        false
    }

    /// Holds still relative to the ground (the listing's "0, Relative").
    pub fn hold(&mut self) {
        self.plan(Vector3::zeros(), RateType::Relative);
    }
}

/// The support boundary of the desired support feet (D4) at an attitude, CG at the body origin.
pub fn support_boundary(
    feet: &[Foot],
    pitch_rad: f64,
    roll_rad: f64,
) -> Result<crate::stability::SupportBoundary, crate::stability::StabilityError> {
    let support: Few<Point3<f64>> = feet
        .iter()
        .filter(|f| f.phase == FootPhase::Support)
        .map(|f| f.desired_pos_body_m)
        .collect();
    crate::stability::SupportBoundary::new(&support, &Point3::origin(), pitch_rad, roll_rad)
}

/// MixFootRates: desired rate and position of every foot for body rates `body` over `dt_s`.
pub fn mix(feet: &mut [Foot], body: &BodyRates, dt_s: f64) {
    for f in feet {
        let ground = f.desired_pos_body_m.coords.cross(&body.angular_rad_s) - body.linear_m_s;
        f.desired_rate_body_m_s = match f.rate_type {
            RateType::Relative => f.planned_rate_m_s + ground,
            RateType::Absolute => f.planned_rate_m_s,
        };
        f.desired_pos_body_m += f.desired_rate_body_m_s * dt_s;
        // The ground point a transfer foot left moves in the body frame as the body moves (the
        // body servo raises and lowers it, and tilts it): the step stays a step above that
        // ground, so a foot hovering while the body sinks is not carried down into the ground.
        if f.phase == FootPhase::Transfer {
            f.lift_from_z_m += ground.z * dt_s;
        }
    }
}

/// The static stability margin of the support feet (CheckPolygonStability, AX 7.6): level-
/// projected at the attitude, the smallest horizontal distance from the CG (the body origin) to
/// an edge of their convex hull, positive inside; `without` leaves one foot out (the critical-
/// foot test). `None` when they span no area (or a value is not finite).
pub fn static_margin_m(
    feet: &[Foot],
    pitch_rad: f64,
    roll_rad: f64,
    without: Option<usize>,
) -> Option<f64> {
    let level = Rotation3::from_euler_angles(roll_rad, pitch_rad, 0.0);
    static_margin_at_m(feet, &level, without)
}

/// [`static_margin_m`] with the body-to-level rotation given (an attitude predicted ahead).
pub fn static_margin_at_m(
    feet: &[Foot],
    level: &Rotation3<f64>,
    without: Option<usize>,
) -> Option<f64> {
    let points: Few<Point2<f64>> = feet
        .iter()
        .enumerate()
        .filter(|&(i, f)| f.phase == FootPhase::Support && Some(i) != without)
        .map(|(_, f)| (level * f.desired_pos_body_m).xy())
        .collect();
    hexapod_vehicle::polygon::static_margin_m(&points, &Point2::origin())
}

/// PredictedPosition (seed L3541-3594): the feet `dt_s` ahead under their planned rates and
/// the body rates, on a copy (the safeguards judge a motion before it is made).
pub fn predict<const N: usize>(feet: &[Foot; N], body: &BodyRates, dt_s: f64) -> [Foot; N] {
    let mut ahead = *feet;
    mix(&mut ahead, body, dt_s);
    ahead
}

/// HaltVehicle (AX 12.1): every foot holds still relative to the ground, the body stops.
pub fn halt(feet: &mut [Foot], body: &mut BodyRates) {
    feet.iter_mut().for_each(Foot::hold);
    *body = BodyRates::default();
}

/// Lower a foot straight down (relative to the ground) at `rate`, or stop at the lower z limit.
///
/// A foot is never put down outside its reach circle: beyond the safety circle a descending foot
/// moves toward its equilibrium point (in the body frame) while it descends, instead of following
/// its ground point outward. (The listing lowers straight down; a tripod carried outward while it
/// rose, or by a changed command while it descends, would otherwise land beyond reach.)
pub fn descend(leg: LegId, foot: &mut Foot, rate_m_s: f64, ctx: &Context, warnings: &mut Warnings) {
    let cfg = ctx.vehicle.config();
    if foot.desired_pos_body_m.z <= cfg.geometry.foot_z_min_m {
        foot.hold();
        warnings.set(Warnings::no_ground(leg.index()));
        return;
    }
    let reach = ctx.vehicle.reach(leg);
    let p = foot.desired_pos_body_m;
    if reach.radius_fraction(&p) > cfg.dual_tripod.safety_fraction {
        let inward = (reach.centre_xy_m - Point2::new(p.x, p.y)).normalize() * rate_m_s;
        foot.plan(
            Vector3::new(inward.x, inward.y, -rate_m_s),
            RateType::Absolute,
        );
    } else {
        foot.plan(Vector3::new(0.0, 0.0, -rate_m_s), RateType::Relative);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reading_that_is_a_load_is_not_taken_for_the_zero_but_in_the_seeds_profile() {
        let vehicle = hexapod_vehicle::Vehicle::load(
            hexapod_vehicle::bundled_vehicles_dir().join("osu-hexapod.toml"),
        )
        .unwrap();
        let ctx = Context::at_rest(&vehicle);
        let threshold = vehicle.config().thresholds.contact_other_n;
        let mut foot = Foot::standing(Point3::new(0.5, 0.6, -0.45));
        foot.tare(0.3 * threshold, &ctx);
        assert_eq!(foot.force_tare_n, 0.3 * threshold);
        // Resting on a rock's top: the reading is the rock, not the sensor's zero.
        foot.tare(1.5 * threshold, &ctx);
        assert_eq!(foot.force_tare_n, 0.3 * threshold);
        let mut config = vehicle.config().clone();
        config.gait.profile = GaitProfile::Seed;
        let seed = hexapod_vehicle::Vehicle::from_config(config).unwrap();
        foot.tare(1.5 * threshold, &Context::at_rest(&seed));
        assert_eq!(foot.force_tare_n, 1.5 * threshold);
    }

    #[test]
    fn relative_zero_stays_on_the_ground_absolute_zero_stays_with_the_body() {
        let body = BodyRates {
            linear_m_s: Vector3::new(0.1, 0.0, 0.0),
            angular_rad_s: Vector3::new(0.0, 0.0, 0.2),
        };
        let mut feet = [Foot::standing(Point3::new(0.5, 0.6, -0.45)); 2];
        feet[1].plan(Vector3::zeros(), RateType::Absolute);
        mix(&mut feet, &body, 0.01);
        // eq. 4.36: (r y - u, -r x - v)
        let want = Vector3::new(0.2 * 0.6 - 0.1, -0.2 * 0.5, 0.0);
        assert!((feet[0].desired_rate_body_m_s - want).norm() < 1e-15);
        assert_eq!(feet[1].desired_rate_body_m_s, Vector3::zeros());
        assert_eq!(feet[1].desired_pos_body_m, Point3::new(0.5, 0.6, -0.45));
    }

    #[test]
    fn a_transfer_foot_keeps_the_height_of_the_ground_it_left_as_the_body_sinks() {
        let sinking = BodyRates {
            linear_m_s: Vector3::new(0.0, 0.0, -0.02),
            angular_rad_s: Vector3::zeros(),
        };
        let mut feet = [Foot::standing(Point3::new(0.5, 0.6, -0.45)); 2];
        feet[1].lift();
        feet[1].plan(Vector3::zeros(), RateType::Absolute);
        for _ in 0..100 {
            mix(&mut feet, &sinking, 0.01);
        }
        // The ground came 2 cm closer to the body; a hovering foot's step rises with it.
        assert!((feet[1].lift_from_z_m - (-0.43)).abs() < 1e-12);
        // A support foot's record is not a transfer's and is left alone.
        assert_eq!(feet[0].lift_from_z_m, -0.45);
        assert!((feet[0].desired_pos_body_m.z - (-0.43)).abs() < 1e-12);
    }
}
