//! LOST FOOT: a support foot of the Dual Tripod gait that lost its ground contact (it slid off a
//! rock's edge, the ground gave way under it). Not in the seed, whose gait assumes that a foot
//! once down stays down; rough ground breaks that (docs/decisions.md, "Lost feet"). The default
//! gait profile only: the seed's profile keeps the listing's behaviour.
//!
//! * **Detection.** A support foot whose load (after its tare) stays under half the low contact
//!   threshold (`thresholds.contact_other_n`, 10 lb on the OSU Hexapod: a third of a foot's share
//!   of the weight with six down; [`LOST_LOAD_FRACTION`]) for [`LOST_AFTER_TICKS`] ticks is
//!   lost. One tick alone is a flicker of the force reading.
//! * **Handling.** The body stops. The other tripod, if it is in the air, is put down where it
//!   is, so the vehicle stands on five feet and never on two. The lost foot searches straight
//!   down within its reach (to the lower z limit). If it finds no ground it rises back to where
//!   it stood plus the step height, moves to a second foothold ([`retry_foothold`]) and
//!   searches there. If that fails too it rises again and rejoins its tripod as a transfer
//!   foot, and walking resumes on the other five: the gait lifts a tripod only with all six
//!   down, so the foot is placed again wherever the next interchange puts its tripod down.
//!   Each lost foot raises "LOST FOOT n" for as long as it is searched.

use hexapod_vehicle::{LEG_COUNT, LegId, Tripod};
use nalgebra::{Point2, Vector2, Vector3};

use crate::Warnings;
use crate::context::Context;
use crate::foot::{Foot, FootPhase, RateType, TransferState, descend};
use crate::foothold_search::touchdown_cap_m_s;
use crate::gait;

/// Ticks a support foot must read unloaded to be lost.
pub const LOST_AFTER_TICKS: u8 = 2;

/// The fraction of the low contact threshold under which a support foot reads unloaded. Not
/// the whole threshold: with the centre of gravity near the front edge of the support (the
/// PhantomX down a flight of steps three step heights high, a front foot still in the air) a
/// rear foot on its ground carries only a few per cent of the weight. Lost at the threshold, it
/// was searched down, found at once, lost again, each time pressed a little lower, and the
/// ratchet levered the body over the front feet.
pub const LOST_LOAD_FRACTION: f64 = 0.5;

/// Where the search of one lost foot is.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SearchStage {
    /// Searching down where it stood.
    Down,
    /// No ground there: rising back to where it stood, plus the step height.
    Rise,
    /// Moving over the second foothold.
    Over,
    /// Searching down at the second foothold.
    DownAgain,
    /// No ground there either: rising before it rejoins its tripod.
    GiveUp,
}

/// The search of one lost foot.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Search {
    /// Its stage.
    pub stage: SearchStage,
    /// The body-frame height it stood at when it was lost.
    pub lost_z_m: f64,
    /// The second foothold (body frame).
    pub retry_xy_m: Point2<f64>,
}

/// The lost feet of the gait, between ticks.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct LostFeet {
    /// Consecutive ticks each support foot has read unloaded.
    unloaded_ticks: [u8; LEG_COUNT],
    /// The search of each lost foot.
    search: [Option<Search>; LEG_COUNT],
    /// Feet lost so far.
    pub count: u64,
}

impl LostFeet {
    /// Whether a foot is being searched for (the body stands still meanwhile).
    pub fn any(&self) -> bool {
        self.search.iter().any(Option::is_some)
    }

    /// The search of `leg`, if it is lost.
    pub fn search(&self, leg: LegId) -> Option<&Search> {
        self.search[leg.index()].as_ref()
    }

    /// Forgets every search (Tripod Initialize re-stands the vehicle).
    pub fn reset(&mut self) {
        self.unloaded_ticks = [0; LEG_COUNT];
        self.search = [None; LEG_COUNT];
    }

    /// Finds the support feet lost this tick. A lost foot starts its search; the other tripod,
    /// if any of it is in the air, is ordered down (`tripod_down` records it, as SupportPhase
    /// does). Returns whether any foot is lost now.
    pub fn detect(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        tripod_down: &mut [bool; 2],
        ctx: &Context,
    ) -> bool {
        for leg in LegId::ALL {
            let i = leg.index();
            let f = &mut feet[i];
            let unloaded = ctx.load_n[i] - f.force_tare_n
                < LOST_LOAD_FRACTION * ctx.vehicle.config().thresholds.contact_other_n;
            if f.phase != FootPhase::Support || self.search[i].is_some() || !unloaded {
                self.unloaded_ticks[i] = 0;
                continue;
            }
            self.unloaded_ticks[i] = self.unloaded_ticks[i].saturating_add(1);
            if self.unloaded_ticks[i] < LOST_AFTER_TICKS {
                continue;
            }
            self.unloaded_ticks[i] = 0;
            self.count += 1;
            self.search[i] = Some(Search {
                stage: SearchStage::Down,
                lost_z_m: f.desired_pos_body_m.z,
                retry_xy_m: retry_foothold(leg, f, ctx),
            });
            f.phase = FootPhase::Transfer;
            f.transfer = TransferState::PlaceDown;
            put_down(leg.tripod().other(), feet, tripod_down);
        }
        self.any()
    }

    /// One tick of the search of lost foot `leg` (its rates are the Dual Tripod's). Returns the
    /// tripod whose "down" flag must be cleared when the foot rejoins it in the air.
    pub fn step(
        &mut self,
        leg: LegId,
        foot: &mut Foot,
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> Option<Tripod> {
        let i = leg.index();
        let s = self.search[i].as_mut()?;
        warnings.set(Warnings::lost_foot(i));
        let cfg = ctx.vehicle.config();
        let rates = gait::dual_tripod_rates(cfg);
        let top_z = (s.lost_z_m + ctx.step_height_m).min(cfg.geometry.foot_z_max_m);
        let at_bottom = foot.desired_pos_body_m.z <= cfg.geometry.foot_z_min_m;
        match s.stage {
            SearchStage::Down | SearchStage::DownAgain if found(i, foot, ctx) => {
                foot.phase = FootPhase::Support;
                foot.transfer = TransferState::Ground;
                foot.hold();
                self.search[i] = None;
            }
            SearchStage::Down | SearchStage::DownAgain if at_bottom => {
                descend(leg, foot, rates.place_m_s, ctx, warnings); // holds, NO GROUND n
                s.stage = if s.stage == SearchStage::Down {
                    SearchStage::Rise
                } else {
                    SearchStage::GiveUp
                };
                foot.transfer = TransferState::LiftOff;
            }
            SearchStage::Down | SearchStage::DownAgain => {
                // As slowly as a foot reaching for ground comes down: at the Dual Tripod's fast
                // rate a found foot was pressed past its ground before it was felt, lifted the
                // body off the others, and lost them in turn.
                let down_m_s = rates.place_m_s.min(touchdown_cap_m_s(cfg));
                descend(leg, foot, down_m_s, ctx, warnings);
            }
            SearchStage::Rise | SearchStage::GiveUp if foot.desired_pos_body_m.z < top_z => {
                foot.plan(Vector3::new(0.0, 0.0, rates.lift_m_s), RateType::Absolute);
            }
            SearchStage::Rise => {
                s.stage = SearchStage::Over;
                foot.transfer = TransferState::Return;
                foot.force_tare_n = ctx.load_n[i];
                foot.plan(Vector3::zeros(), RateType::Absolute);
            }
            SearchStage::Over => {
                let arrived = foot.move_across(
                    &s.retry_xy_m,
                    rates.return_m_s,
                    cfg.rates.arrival_tolerance_m,
                );
                if arrived {
                    s.stage = SearchStage::DownAgain;
                    foot.transfer = TransferState::PlaceDown;
                    foot.plan(Vector3::zeros(), RateType::Absolute);
                }
            }
            SearchStage::GiveUp => {
                // Up again: a transfer foot of its tripod, which the gait lowers again.
                foot.transfer = TransferState::Return;
                foot.force_tare_n = ctx.load_n[i];
                foot.plan(Vector3::zeros(), RateType::Absolute);
                self.search[i] = None;
                return Some(leg.tripod());
            }
        }
        None
    }
}

/// A lost foot searching down has found ground when its load passes the low contact threshold
/// it was lost under (or the mode's own). Not the Dual Tripod's higher threshold alone: a lost
/// foot that stands on ground but carries little, because the body leans on the others, would
/// press on until it carried that much, levering the body over the feet that carry it (the ASV
/// and the PhantomX down a flight of steps). Its tare is the airborne reading from its last
/// lift, not this reading: a foot lost while it still touched read part of its load.
fn found(i: usize, foot: &Foot, ctx: &Context) -> bool {
    ctx.contact[i] || foot.touches(ctx.load_n[i], ctx)
}

/// Orders the feet of `tripod` that are in the air down where they are, and records it in the
/// gait's "down" flags (SupportPhase's Tripod145Down, Tripod236Down).
pub fn put_down(tripod: Tripod, feet: &mut [Foot; LEG_COUNT], tripod_down: &mut [bool; 2]) {
    for l in tripod.legs() {
        let f = &mut feet[l.index()];
        if f.phase == FootPhase::Transfer {
            f.transfer = TransferState::PlaceDown;
        }
    }
    tripod_down[tripod_index(tripod)] = true;
}

/// The index of a tripod in the gait's per-tripod flags.
pub fn tripod_index(t: Tripod) -> usize {
    match t {
        Tripod::A => 0,
        Tripod::B => 1,
    }
}

/// The second foothold of a lost foot: the centre of its reach area, or, when the foot stood
/// within half the reach radius of it, half the reach radius beyond it, away from the body (the
/// support polygon only grows there).
pub fn retry_foothold(leg: LegId, foot: &Foot, ctx: &Context) -> Point2<f64> {
    let reach = ctx.vehicle.reach(leg);
    let centre = reach.centre_xy_m;
    let half = ctx.vehicle.config().geometry.reach_radius_m / 2.0;
    let p = Point2::new(foot.desired_pos_body_m.x, foot.desired_pos_body_m.y);
    if (p - centre).norm() > half {
        return centre;
    }
    let outward = centre.coords;
    let dir = if outward.norm() > 0.0 {
        outward.normalize()
    } else {
        Vector2::x()
    };
    centre + dir * half
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};
    use nalgebra::Point3;

    /// Every foot down at its reach centre; feet 1-5 carry a fifth of the weight each.
    fn standing(v: &Vehicle) -> [Foot; LEG_COUNT] {
        let depth = v.config().geometry.normalized_body_height_m;
        LegId::ALL.map(|l| {
            let c = v.reach(l).centre_xy_m;
            Foot::standing(Point3::new(c.x, c.y, -depth))
        })
    }

    /// Whether foot 6 is lost after `LOST_AFTER_TICKS` ticks of reading `load_n`.
    fn lost_at(load_n: f64) -> bool {
        let v = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).expect("bundled");
        let mut load = [v.weight_n() / 5.0; LEG_COUNT];
        load[5] = load_n;
        let ctx = Context {
            load_n: load,
            ..Context::at_rest(&v)
        };
        let mut feet = standing(&v);
        let (mut lost, mut down) = (LostFeet::default(), [true; 2]);
        for _ in 0..LOST_AFTER_TICKS {
            lost.detect(&mut feet, &mut down, &ctx);
        }
        lost.search(LegId::ALL[5]).is_some()
    }

    #[test]
    fn a_support_foot_is_lost_only_once_it_carries_less_than_half_the_low_threshold() {
        let v = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).expect("bundled");
        let low = v.config().thresholds.contact_other_n;
        // A rear foot the body leans off (the CG near the front edge down a flight of steps)
        // still stands on its ground: not lost, not pressed down after a load it cannot get.
        assert!(!lost_at(0.8 * low));
        assert!(!lost_at(0.5 * low + 1e-6));
        // Ground that gave way: lost.
        assert!(lost_at(0.4 * low));
        assert!(lost_at(0.0));
    }

    /// A lost foot is searched for at its ground: it comes down no faster than a placed foot
    /// near its ground, even where the Dual Tripod's place rate (derived from fast servos) is
    /// several times that.
    #[test]
    fn a_lost_foot_is_searched_down_no_faster_than_a_touchdown() {
        let v = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).expect("bundled");
        let mut config = v.config().clone();
        let cap = touchdown_cap_m_s(&config);
        config.rates.dual_tripod_place_m_s = 4.0 * cap;
        let v = Vehicle::from_config(config).expect("valid");
        let mut load = [v.weight_n() / 5.0; LEG_COUNT];
        load[5] = 0.0;
        let ctx = Context {
            load_n: load,
            contact: [true, true, true, true, true, false],
            ..Context::at_rest(&v)
        };
        let mut feet = standing(&v);
        let (mut lost, mut down) = (LostFeet::default(), [true; 2]);
        for _ in 0..LOST_AFTER_TICKS {
            lost.detect(&mut feet, &mut down, &ctx);
        }
        let leg = LegId::ALL[5];
        assert!(lost.search(leg).is_some());
        let mut w = Warnings::default();
        lost.step(leg, &mut feet[5], &ctx, &mut w);
        let down_m_s = -feet[5].planned_rate_m_s.z;
        assert!(
            (down_m_s - cap).abs() < 1e-12,
            "{down_m_s} m/s, the cap {cap}"
        );
    }
}
