//! The searching reflex (Espenschied, Quinn, Beer and Chiel 1996): a foot being placed that
//! finds no ground by the bottom of its reach (a ditch, the far side of a step down) does not
//! hang there for good. Over its first foothold it hangs while the body comes down two step
//! heights or turns toward it ([`waits_for_body`]). Then it rises back to the height it
//! hovered at, moves to another foothold nearby and descends again: forward along its stride,
//! then back, then inward toward the body, each half the reach radius from where it failed and
//! inside its place circle; when the body has come down as far as it can and the foot still
//! hangs, the far side of its place circle. Only when all fail does it stay, with
//! "NO GROUND n". Meanwhile the foot is not support: the gait lifts a tripod only with all six
//! feet down (SupportPhase's State4), so the other tripod never lifts while the support would
//! rest on a foot without ground.
//!
//! The default gait profile only; the seed's feet stop at the lower limit as the listing's
//! would (AX 5.5). Not in the seed, which places a foot and trusts it (docs/decisions.md,
//! "Rough ground: faces, the elevator and searching reflexes, the body coming down").

use hexapod_vehicle::{GaitProfile, LegId};
use nalgebra::{Point2, Vector2, Vector3};

use crate::Warnings;
use crate::context::Context;
use crate::foot::{Foot, FootPhase, RateType, Search, TransferState, descend};

/// Other footholds a placement tries before it gives up.
pub const CANDIDATES: u8 = 4;

/// Places `foot` at `rate_m_s`: down until contact (as [`descend`]), and in the default
/// profile, at the bottom of its reach without ground, the search for another foothold.
pub fn place_down(
    leg: LegId,
    foot: &mut Foot,
    rate_m_s: f64,
    ctx: &Context,
    warnings: &mut Warnings,
) {
    let cfg = ctx.vehicle.config();
    let top_z = (foot.lift_from_z_m + ctx.step_height_m).min(cfg.geometry.foot_z_max_m);
    let p = foot.desired_pos_body_m;
    let down_m_s = touchdown_m_s(foot, rate_m_s, ctx);
    match foot.search.stage {
        Search::Rising { to_xy_m } => {
            if p.z < top_z {
                foot.plan(Vector3::new(0.0, 0.0, rate_m_s), RateType::Absolute);
            } else {
                foot.search.stage = Search::Moving { to_xy_m };
                foot.plan(Vector3::zeros(), RateType::Absolute);
            }
        }
        Search::Moving { to_xy_m } => {
            if foot.move_across(&to_xy_m, rate_m_s, cfg.rates.arrival_tolerance_m) {
                foot.search.stage = Search::Placing;
                descend(leg, foot, down_m_s, ctx, warnings);
            }
        }
        Search::Placing => {
            let at_bottom = p.z <= cfg.geometry.foot_z_min_m;
            let searching = cfg.gait.profile == GaitProfile::Governed;
            if at_bottom && searching && waits_for_body(foot, ctx) {
                foot.search.waited_ticks += 1;
                descend(leg, foot, down_m_s, ctx, warnings); // holds, NO GROUND n
            } else if at_bottom
                && searching
                && let Some(to_xy_m) = next_candidate(leg, foot, ctx)
            {
                foot.search.failed_xy_m.get_or_insert(Point2::new(p.x, p.y));
                foot.search.tried += 1;
                foot.search.stage = Search::Rising { to_xy_m };
                foot.plan(Vector3::new(0.0, 0.0, rate_m_s), RateType::Absolute);
                warnings.set(Warnings::no_ground(leg.index()));
            } else {
                descend(leg, foot, down_m_s, ctx, warnings);
            }
        }
    }
}

/// From contact to the planner's answer: the contact is felt a tick late and acted on the
/// tick after, and the drives lag the plan, s (measured on the PhantomX at its servos' speed:
/// 3-4 mm of a 164 mm/s place-down).
pub const TOUCHDOWN_LATENCY_S: f64 = 0.03;

/// The rate a foot being placed comes down at in the default profile: `rate_m_s`, and below
/// the ground it left, no faster than presses it into the ground by the arrival tolerance in
/// [`TOUCHDOWN_LATENCY_S`]. A fast place-down ran that far past the ground before it was seen,
/// and the foot pressed into it lifted the body off the other tripod, whose feet were then lost
/// (the PhantomX at its servos' speed lost one every 1.3 s on a random stick). Slowing down
/// earlier, half a step above, let the drives' lag of the swing drag feet already touching.
/// The listed rates come down slower than that anyway.
pub fn touchdown_m_s(foot: &Foot, rate_m_s: f64, ctx: &Context) -> f64 {
    let cfg = ctx.vehicle.config();
    if cfg.gait.profile == GaitProfile::Governed && foot.desired_pos_body_m.z <= foot.lift_from_z_m
    {
        rate_m_s.min(touchdown_cap_m_s(cfg))
    } else {
        rate_m_s
    }
}

/// The fastest a foot reaching for ground may come down in the default profile: the arrival
/// tolerance in [`TOUCHDOWN_LATENCY_S`] (a lost foot searched for is at its ground already).
pub fn touchdown_cap_m_s(cfg: &hexapod_vehicle::VehicleConfig) -> f64 {
    cfg.rates.arrival_tolerance_m / TOUCHDOWN_LATENCY_S
}

/// The next foothold to try after `foot.search.tried` have failed, or `None` when none is left:
/// half the reach radius forward along the stride from where the first one failed, back, then
/// inward, and, once the body can come no lower, the far side of the place circle (a ditch
/// nearly as wide as the reach area leaves ground only there); each inside its place circle and
/// far enough from the failed one to be other ground.
pub fn next_candidate(leg: LegId, foot: &Foot, ctx: &Context) -> Option<Point2<f64>> {
    let cfg = ctx.vehicle.config();
    let ra = cfg.geometry.reach_radius_m;
    let centre = ctx.vehicle.reach(leg).centre_xy_m;
    let at = foot
        .search
        .failed_xy_m
        .unwrap_or_else(|| Point2::new(foot.desired_pos_body_m.x, foot.desired_pos_body_m.y));
    let step = 0.5 * ra;
    let place = cfg.gait.place_fraction * ra;
    let forward = (at - centre).try_normalize(1e-9).unwrap_or_else(Vector2::x);
    let inward = (-centre.coords).try_normalize(1e-9).unwrap_or(-forward);
    let within = |p: Point2<f64>| {
        let off = p - centre;
        let r = off.norm();
        if r > place {
            centre + off * (place / r)
        } else {
            p
        }
    };
    let near = [at + forward * step, at - forward * step, at + inward * step];
    // The far side last, and only once the body can come no lower: over a step down a lower
    // body reaches the lower tread, and a foot put back on the upper one would only shorten
    // every stride.
    let far = body_at_its_lowest(ctx).then_some(centre - forward * place);
    near.into_iter()
        .chain(far)
        .map(within)
        .filter(|p| (p - at).norm() >= 0.5 * step)
        .nth(usize::from(foot.search.tried))
        .filter(|_| foot.search.tried < CANDIDATES)
}

/// Step heights of the body's way down that a foot without ground waits for over its first
/// foothold where the body can come down ([`waits_for_body`]): past a step down the lower tread
/// may lie two step heights below the leg's reach (the rough suite's flights three step
/// heights high).
pub const WAIT_STEP_HEIGHTS_DOWN: f64 = 2.0;

/// The same where the body can only turn toward the foot: one. Longer, the PhantomX's front
/// foot over its steps down waited for a turn that did not bring it down more often than it
/// gained (66 % of the stick, against 71).
pub const WAIT_STEP_HEIGHTS_TURN: f64 = 1.0;

/// Whether `foot`, at the bottom of its reach over its first foothold with no ground, hangs
/// there before it tries another foothold: for as long as the body takes to come down
/// [`WAIT_STEP_HEIGHTS_DOWN`] step heights where every support foot has room
/// ([`crate::body_servo::lower_for_reach`]), else [`WAIT_STEP_HEIGHTS_TURN`], while the body
/// turns toward it where the support feet stay in reach
/// ([`crate::body_servo::tilt_for_reach`]). Past a step down the lower tread is where the stride
/// put the foot, and a foothold back on the upper tread is at the back of its reach, where the
/// next stride at once lifts it again: the ASV down three step heights stood in SpecialSections
/// while its front foot went back to the upper tread, and the PhantomX, whose rear feet have no
/// room to come down astride its steps, stepped its front foot back and forth for a minute.
pub fn waits_for_body(foot: &Foot, ctx: &Context) -> bool {
    let cfg = ctx.vehicle.config();
    let step_heights = if body_at_its_lowest(ctx) {
        WAIT_STEP_HEIGHTS_TURN
    } else {
        WAIT_STEP_HEIGHTS_DOWN
    };
    let wait_ticks =
        (step_heights * ctx.step_height_m / cfg.normalize.elevation_rate_m_s / ctx.dt_s).ceil();
    foot.search.tried == 0 && f64::from(foot.search.waited_ticks) < wait_ticks
}

/// Whether the body can come no lower for a foot out of reach: a foot on the ground has less
/// than a step height of room above it ([`crate::body_servo::room_to_lower`], by which
/// [`crate::body_servo::lower_for_reach`] stops).
fn body_at_its_lowest(ctx: &Context) -> bool {
    ctx.actual_pos_body_m
        .iter()
        .zip(ctx.contact)
        .any(|(p, down)| down && !crate::body_servo::room_to_lower(p.z, ctx))
}

/// Whether `foot`, being placed in the default profile, stands on ground at the bottom of its
/// reach: it touches (its load past the low contact threshold, `thresholds.contact_other_n`)
/// but can press no further to reach the mode's contact threshold. It is down: the body's
/// weight comes onto it when the other tripod lifts. (Astride a flight of steps down, a foot
/// reaches the lowest tread only at the bottom of its reach.)
pub fn touches_at_bottom(leg: LegId, foot: &Foot, ctx: &Context) -> bool {
    let cfg = ctx.vehicle.config();
    cfg.gait.profile == GaitProfile::Governed
        && foot.desired_pos_body_m.z <= cfg.geometry.foot_z_min_m
        && foot.touches(ctx.load_n[leg.index()], ctx)
}

/// Whether `foot` hangs at the bottom of its reach with no ground and no foothold left to try,
/// or none it tries before the body has come down ([`waits_for_body`]): the ground is below
/// what the leg reaches from where the body stands (a step down deeper than its vertical
/// reach), and only a lower body, or one turned toward it, brings it within reach.
pub fn out_of_reach(leg: LegId, foot: &Foot, ctx: &Context) -> bool {
    let cfg = ctx.vehicle.config();
    foot.phase == FootPhase::Transfer
        && foot.transfer == TransferState::PlaceDown
        && foot.search.stage == Search::Placing
        && foot.desired_pos_body_m.z <= cfg.geometry.foot_z_min_m
        && !ctx.contact[leg.index()]
        && !touches_at_bottom(leg, foot, ctx)
        && (waits_for_body(foot, ctx)
            || foot.search.tried >= CANDIDATES
            || next_candidate(leg, foot, ctx).is_none())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::{LEG_COUNT, Vehicle, bundled_vehicles_dir};
    use nalgebra::Point3;

    fn ctx(v: &Vehicle) -> Context<'_> {
        Context {
            contact: [false; LEG_COUNT],
            ..Context::at_rest(v)
        }
    }

    /// Runs `foot`'s placement for 200 s of ticks and returns the footholds it moved to.
    fn search(leg: LegId, foot: &mut Foot, c: &Context, w: &mut Warnings) -> Vec<Point2<f64>> {
        let mut tried = Vec::new();
        for _ in 0..20_000 {
            place_down(
                leg,
                foot,
                c.vehicle.config().rates.dual_tripod_place_m_s,
                c,
                w,
            );
            if let Search::Moving { to_xy_m } = foot.search.stage
                && tried.last() != Some(&to_xy_m)
            {
                tried.push(to_xy_m);
            }
            crate::foot::mix(
                core::slice::from_mut(foot),
                &crate::foot::BodyRates::default(),
                c.dt_s,
            );
        }
        tried
    }

    #[test]
    fn a_foot_without_ground_waits_for_the_body_to_come_down_or_turn_before_it_moves() {
        let v = Vehicle::load(bundled_vehicles_dir().join("asv.toml")).unwrap();
        let c = ctx(&v);
        let cfg = v.config();
        let leg = LegId::ALL[0];
        let centre = v.reach(leg).centre_xy_m;
        let mut hanging =
            Foot::standing(Point3::new(centre.x, centre.y, cfg.geometry.foot_z_min_m));
        hanging.lift();
        hanging.transfer = TransferState::PlaceDown;
        let mut w = Warnings::default();
        let rate = cfg.rates.dual_tripod_place_m_s;
        // The body's way down a step height, in ticks.
        let step = c.step_height_m / cfg.normalize.elevation_rate_m_s / c.dt_s;
        let wait = (WAIT_STEP_HEIGHTS_DOWN * step).ceil() as u32;
        let mut foot = hanging;
        for tick in 0..wait {
            assert!(
                out_of_reach(leg, &foot, &c),
                "tick {tick}: the body comes down to it"
            );
            place_down(leg, &mut foot, rate, &c, &mut w);
            assert_eq!(foot.search.stage, Search::Placing, "tick {tick}: it hangs");
        }
        assert!(w.has(Warnings::no_ground(leg.index())));
        assert_eq!(foot.search.waited_ticks, wait);
        // Then the next foothold.
        place_down(leg, &mut foot, rate, &c, &mut w);
        assert!(
            matches!(foot.search.stage, Search::Rising { .. }),
            "{:?}",
            foot.search
        );
        // With a support foot that has no room to come down it waits while the body may turn
        // toward it, and the body does not come down.
        let mut lowest = ctx(&v);
        lowest.contact[1] = true;
        lowest.actual_pos_body_m[1].z = cfg.geometry.foot_z_max_m;
        let mut feet = [hanging; LEG_COUNT];
        feet[1] = Foot::standing(Point3::new(0.0, 0.0, cfg.geometry.foot_z_max_m));
        assert_eq!(
            crate::body_servo::lower_for_reach(&feet, &lowest),
            Some(0.0),
            "no room to come down"
        );
        let mut foot = hanging;
        for _ in 0..(WAIT_STEP_HEIGHTS_TURN * step).ceil() as u32 {
            place_down(leg, &mut foot, rate, &lowest, &mut w);
            assert_eq!(foot.search.stage, Search::Placing);
        }
        place_down(leg, &mut foot, rate, &lowest, &mut w);
        assert!(
            matches!(foot.search.stage, Search::Rising { .. }),
            "{:?}",
            foot.search
        );
    }

    #[test]
    fn a_foot_without_ground_tries_forward_back_and_inward_then_stays() {
        let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
        let c = ctx(&v);
        let cfg = v.config();
        let leg = LegId::ALL[0];
        let centre = v.reach(leg).centre_xy_m;
        let ra = cfg.geometry.reach_radius_m;
        // Placed half the reach radius ahead of its centre, at the bottom of its reach.
        let mut foot = Foot::standing(Point3::new(
            centre.x + 0.5 * ra,
            centre.y,
            cfg.geometry.foot_z_min_m,
        ));
        foot.lift();
        foot.transfer = TransferState::PlaceDown;
        foot.desired_pos_body_m.z = cfg.geometry.foot_z_min_m;
        let mut w = Warnings::default();
        let tried = search(leg, &mut foot, &c, &mut w);
        let place = cfg.gait.place_fraction * ra;
        assert_eq!(tried.len(), 3, "{tried:?}");
        // Forward (clamped to the place circle), back, inward (toward the body).
        assert!((tried[0].x - (centre.x + place)).abs() < 1e-9, "{tried:?}");
        assert!((tried[1].x - centre.x).abs() < 1e-9, "{tried:?}");
        assert!(tried[2].coords.norm() < (centre.coords + Vector2::x() * 0.5 * ra).norm());
        assert!(tried.iter().all(|p| (p - centre).norm() <= place + 1e-9));
        // All tried: it stays at the bottom, saying so, and the body may come down to it.
        assert!(out_of_reach(leg, &foot, &c));
        assert!(w.has(Warnings::no_ground(leg.index())));
        // Once the body is as low as it comes (a foot on the ground has less than a step
        // height above it), the far side of its place circle, behind where it failed.
        let mut lowest = ctx(&v);
        lowest.contact[1] = true;
        lowest.actual_pos_body_m[1].z = cfg.geometry.foot_z_max_m;
        assert!(!out_of_reach(leg, &foot, &lowest));
        let far = search(leg, &mut foot, &lowest, &mut w);
        assert_eq!(far.len(), 1, "{far:?}");
        assert!((far[0].x - (centre.x - place)).abs() < 1e-9, "{far:?}");
        assert_eq!(foot.search.tried, CANDIDATES);
        assert!(out_of_reach(leg, &foot, &lowest));
        // The seed's profile never searches.
        let mut seed_cfg = cfg.clone();
        seed_cfg.gait.profile = GaitProfile::Seed;
        let seed = Vehicle::from_config(seed_cfg).unwrap();
        let mut f = Foot::standing(Point3::new(centre.x, centre.y, cfg.geometry.foot_z_min_m));
        f.lift();
        f.transfer = TransferState::PlaceDown;
        place_down(leg, &mut f, 0.1, &ctx(&seed), &mut w);
        assert_eq!(f.search.stage, Search::Placing);
    }

    #[test]
    fn a_fast_place_down_slows_below_the_ground_it_left_in_the_default_profile_only() {
        let v = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).unwrap();
        let c = ctx(&v);
        let tolerance = v.config().rates.arrival_tolerance_m;
        let fast = 4.0 * tolerance / TOUCHDOWN_LATENCY_S;
        let centre = v.reach(LegId::ALL[0]).centre_xy_m;
        let mut foot = Foot::standing(Point3::new(centre.x, centre.y, -0.09));
        foot.lift();
        // Above the ground it left: as fast as asked.
        foot.desired_pos_body_m.z += 0.005;
        assert_eq!(touchdown_m_s(&foot, fast, &c), fast);
        // Down where the ground is expected: no faster than sees it within the tolerance.
        foot.desired_pos_body_m.z = foot.lift_from_z_m;
        let slow = touchdown_m_s(&foot, fast, &c);
        assert!(
            (slow * TOUCHDOWN_LATENCY_S - tolerance).abs() < 1e-15,
            "{slow}"
        );
        // A slow rate is kept, and the seed's profile comes down as asked.
        assert_eq!(touchdown_m_s(&foot, 0.5 * slow, &c), 0.5 * slow);
        let mut config = v.config().clone();
        config.gait.profile = GaitProfile::Seed;
        let seed = Vehicle::from_config(config).unwrap();
        assert_eq!(touchdown_m_s(&foot, fast, &ctx(&seed)), fast);
    }
}
