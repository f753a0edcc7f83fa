//! Close Maneuvering: the Dual Tripod leg-placement gait (seed chapter 4, L680-1338; listing
//! OSUDUTRI1.PAS L4700-5478, AX 5.1-5.11).
//!
//! The body moves at the joystick's (u, v, r) without filtering (L951). Support feet hold their
//! ground points. A support foot that passes the switch circle (`switch_fraction` R_A, 0.56 by
//! the prose, L949) moving outward makes the transfer tripod descend (SupportPhase State2/3);
//! once all six are down, the next support foot moving outward past the switch circle lifts its
//! own tripod (State4), which rises (LiftOff), hovers over its foothold for the current command
//! (Return, [`crate::foothold`]), and descends on the next switch (PlaceDown) until its load
//! reaches the contact threshold. A support foot reaching the safety circle (0.95 R_A) before the
//! interchange completes starts a [`SpecialSection`] with the body stopped. A support foot that
//! loses its ground stops the body until it is found again ([`LostFeet`]).

use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{GaitProfile, LEG_COUNT, LegId, Tripod};
use nalgebra::Vector3;

use crate::Warnings;
use crate::body_servo;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType, TransferState};
use crate::foothold_search::{place_down, touches_at_bottom};
use crate::gait;
use crate::gait::place_point;
use crate::ground_plane::GroundPlane;
use crate::modes::lost_foot::{LostFeet, put_down, tripod_index};
use crate::modes::special_section::SpecialSection;
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::safeguards::tip_ahead::{self, Lift};
use crate::safeguards::unstable::would_destabilize;
use crate::velocity_governor;

/// The support-leg state of SupportPhase (the listing's FiveSubstates).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SupportState {
    /// Inside the switch circle or not moving outward: hold.
    State1,
    /// A foot of tripod B past the switch circle: lower tripod A.
    State2,
    /// A foot of tripod A past the switch circle: lower tripod B.
    State3,
    /// All six down, a foot past the switch circle: lift its own tripod.
    State4,
    /// Past the safety circle before the interchange: SpecialSection.
    Special,
}

/// Dual Tripod state between ticks.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct DualTripod {
    /// Each support foot's last SupportPhase state.
    pub support_state: [SupportState; LEG_COUNT],
    /// Per tripod (A, B): commanded down and not lifted since (Tripod145Down, Tripod236Down).
    pub tripod_down: [bool; 2],
    /// The SpecialSection in progress.
    pub special: Option<SpecialSection>,
    /// SpecialSections started so far (for the plan and the statistics).
    pub special_count: u64,
    /// Tripod interchanges completed so far (a tripod lifted by State4).
    pub interchange_count: u64,
    /// The velocity governor's factor of the last tick (1: the stick passed unchanged).
    pub speed_factor: f64,
    /// Support feet that lost their ground, and their searches.
    pub lost: LostFeet,
}

impl Default for DualTripod {
    fn default() -> DualTripod {
        DualTripod {
            support_state: [SupportState::State1; LEG_COUNT],
            tripod_down: [false; 2],
            special: None,
            special_count: 0,
            interchange_count: 0,
            speed_factor: 1.0,
            lost: LostFeet::default(),
        }
    }
}

/// What SupportPhase asks of the leg loop.
enum Next {
    Continue,
    Restart,
    Special,
    /// A lift the other tripod would not carry ([`tip_ahead`]): the body backs off at this
    /// rate this tick instead of following the stick.
    BackOff(Vector3<f64>),
}

/// The default profile's least outward step of a foot's radius in one tick that counts as moving
/// outward, m (1 mm/s at 100 Hz; the full stick moves a foot 0.3 mm or more a tick).
const OUTWARD_DEADBAND_M: f64 = 1e-5;

/// The default profile sets a touched foot's plan where it stands once its drives lag it by more
/// than this share of the arrival tolerance. Not the whole tolerance: a servo kit at its
/// servos' speed touches down 1-2 mm short of its plan (the drives lag the swing's end), a
/// tenth of its body height or more, and its servo then dragged the anchored foot the rest of
/// the way while the support carried on, which slipped it (the PhantomX at 87 mm/s, on a
/// 10 deg incline under a random stick: 695 slipped feet in 120 s, none at a fifth). Not none
/// either: a plan moved for a tenth of a millimetre changes nothing but where chance puts the
/// next foothold.
pub const TOUCHDOWN_REBASE_FRACTION: f64 = 0.2;

/// Restarts of the leg loop allowed in one tick (each needs a flag change, so few ever happen).
const MAX_RESTARTS: usize = 16;

impl DualTripod {
    /// DTInitialize (L4730-4735), called by Tripod Initialize: no SpecialSection, flags clear.
    pub fn reset(&mut self) {
        self.special = None;
        self.tripod_down = [false; 2];
        self.support_state = [SupportState::State1; LEG_COUNT];
        self.lost.reset();
    }

    /// Support feet lost so far.
    pub fn lost_foot_count(&self) -> u64 {
        self.lost.count
    }

    /// One tick of the gait (the DualTripod driver, L5383-5478). `radii` are each foot's
    /// distance from its equilibrium XY this tick and last tick; `held` is the operator's stick
    /// when the governor scaled it down to `cmd`. Without the body servo, which
    /// [`ModePlanner::step`] adds outside a SpecialSection.
    pub fn gait(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        radii: (&[f64; LEG_COUNT], &[f64; LEG_COUNT]),
        cmd: &PlanarVelocity,
        held: Option<&PlanarVelocity>,
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> BodyRates {
        if self.special.is_some() {
            return self.run_special(feet, cmd, ctx, warnings);
        }
        if self.lost.any() {
            return self.search_lost(feet, ctx, warnings);
        }
        // The ground under the footholds, as the support feet stand at the start of the tick.
        let ground = GroundPlane::of_support(feet);
        // The footholds follow the stick's way: the governor scales how fast the body goes,
        // not where. Held to nothing, the command has no way, and its foothold would be where
        // the foot hangs, at the back of its stride: that tripod, put down there, was lifted
        // again at once, over and over until a SpecialSection.
        let way = held.unwrap_or(cmd);
        let mut back_off = None;
        let mut restarts = 0;
        'legs: loop {
            for leg in LegId::ALL {
                if feet[leg.index()].phase == FootPhase::Support {
                    match self.support_phase(leg, feet, radii, held, ctx) {
                        Next::Continue => {}
                        Next::BackOff(rate) => back_off = Some(rate),
                        Next::Restart if restarts < MAX_RESTARTS => {
                            restarts += 1;
                            continue 'legs;
                        }
                        Next::Restart => {}
                        Next::Special => return self.run_special(feet, cmd, ctx, warnings),
                    }
                } else {
                    transfer_phase(
                        leg,
                        &mut feet[leg.index()],
                        way,
                        ground.as_ref(),
                        ctx,
                        warnings,
                    );
                }
            }
            break;
        }
        if let Some(rate) = back_off {
            return BodyRates {
                linear_m_s: rate,
                angular_rad_s: Vector3::zeros(),
            };
        }
        BodyRates {
            linear_m_s: Vector3::new(cmd.u_m_s, cmd.v_m_s, 0.0),
            angular_rad_s: Vector3::new(0.0, 0.0, cmd.r_rad_s),
        }
    }

    /// A tick with a foot lost: the body stands, the support feet hold, the lost feet search,
    /// and the other transfer feet go on (down, when the loss put them down).
    fn search_lost(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> BodyRates {
        let ground = GroundPlane::of_support(feet);
        let still = PlanarVelocity::default();
        for leg in LegId::ALL {
            let foot = &mut feet[leg.index()];
            if self.lost.search(leg).is_some() {
                if let Some(rejoined) = self.lost.step(leg, foot, ctx, warnings) {
                    self.tripod_down[tripod_index(rejoined)] = false;
                }
            } else if foot.phase == FootPhase::Support {
                foot.hold();
            } else {
                transfer_phase(leg, foot, &still, ground.as_ref(), ctx, warnings);
            }
        }
        BodyRates::default()
    }

    /// UNSTABLE in the default gait: the body waits, and a tripod hovering over its footholds is
    /// put down, so that the motion is allowed again on six feet. (The planner's generic
    /// refusal, [`crate::safeguards::unstable::check_body_stability`], would also stop the
    /// transfer tripod, and with the body and that tripod still nothing could change.)
    fn steady(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        body: &mut BodyRates,
        warnings: &mut Warnings,
    ) {
        *body = BodyRates::default();
        warnings.set(Warnings::UNSTABLE);
        for t in [Tripod::A, Tripod::B] {
            let legs = t.legs();
            let hovering = legs
                .iter()
                .any(|l| feet[l.index()].transfer == TransferState::Return)
                && legs
                    .iter()
                    .all(|l| feet[l.index()].transfer != TransferState::LiftOff);
            if hovering && !self.tripod_down[tripod_index(t)] {
                put_down(t, feet, &mut self.tripod_down);
            }
        }
    }

    /// The body's turn toward a foot out of reach ([`body_servo::tilt_for_reach`]), not while a
    /// support foot is searched for: it reads unloaded because the body leans on the others,
    /// and a turn would lean it further.
    fn turn_for_reach(&self, feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<Vector3<f64>> {
        body_servo::tilt_for_reach(feet, ctx).filter(|_| !self.lost.any())
    }

    fn run_special(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        cmd: &PlanarVelocity,
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> BodyRates {
        warnings.set(Warnings::SPECIAL_SECTION);
        if let Some(special) = &mut self.special
            && !special.step(feet, cmd, ctx, warnings)
        {
            self.special = None;
            self.tripod_down = [false; 2];
        }
        // The body stands still, unless it backs off toward the tripod that is to carry it.
        let linear_m_s = self
            .special
            .and_then(|s| s.back_off(feet, ctx))
            .unwrap_or_default();
        BodyRates {
            linear_m_s,
            ..BodyRates::default()
        }
    }

    /// SupportPhase (L4868-4979): the state of support foot `leg` and its action.
    fn support_phase(
        &mut self,
        leg: LegId,
        feet: &mut [Foot; LEG_COUNT],
        (radius, past_radius): (&[f64; LEG_COUNT], &[f64; LEG_COUNT]),
        held: Option<&PlanarVelocity>,
        ctx: &Context,
    ) -> Next {
        let i = leg.index();
        let state = classify(leg, feet, (radius[i], past_radius[i]), held, ctx);
        self.support_state[i] = state;
        match state {
            SupportState::State1 => {
                feet[i].hold();
                Next::Continue
            }
            SupportState::State2 | SupportState::State3 => {
                // The other tripod is in the air: start lowering it, once. A tripod still rising
                // is not lowered: from LiftOff it would land back on the ground points it just
                // left, behind and moving out of reach. The support tripod carries on; at the
                // safety circle a SpecialSection places everything with the body stopped.
                let other = leg.tripod().other();
                let rising = other
                    .legs()
                    .iter()
                    .any(|l| feet[l.index()].transfer == TransferState::LiftOff);
                // A foot of its own tripod in the air (it rose alone, to search or after a
                // loss, while the rest of its tripod carried on) is put down: the own tripod
                // lifts next, once all six stand, and the other, standing with room, gives no
                // order while the governor holds the body for the foot at its circle.
                let own = leg.tripod().legs();
                let hovering = |f: &Foot| {
                    f.phase == FootPhase::Transfer
                        && f.transfer == TransferState::Return
                        && !f.place_after_rise
                };
                if ctx.vehicle.config().gait.profile == GaitProfile::Governed
                    && own.iter().any(|l| hovering(&feet[l.index()]))
                {
                    for l in own {
                        let f = &mut feet[l.index()];
                        if hovering(f) {
                            f.transfer = TransferState::PlaceDown;
                        }
                    }
                    feet[i].hold();
                    return Next::Restart;
                }
                if self.tripod_down[tripod_index(other)] || rising {
                    feet[i].hold();
                    Next::Continue
                } else {
                    for l in other.legs() {
                        feet[l.index()].transfer = TransferState::PlaceDown;
                    }
                    self.tripod_down[tripod_index(other)] = true;
                    Next::Restart
                }
            }
            SupportState::State4 => {
                let own = leg.tripod();
                // The other tripod must carry the body alone: if it would not, every foot
                // holds and the body backs off toward it first (the default profile).
                if ctx.vehicle.config().gait.profile == GaitProfile::Governed
                    && let Lift::BackOff(rate) = tip_ahead::judge(own, feet, ctx)
                {
                    feet[i].hold();
                    return Next::BackOff(rate);
                }
                for l in own.legs() {
                    feet[l.index()].phase = FootPhase::Transfer;
                    feet[l.index()].transfer = TransferState::Ground;
                }
                self.tripod_down[tripod_index(own)] = false;
                self.interchange_count += 1;
                Next::Restart
            }
            SupportState::Special => {
                let gait = &ctx.vehicle.config().gait;
                self.special = Some(SpecialSection::walking(
                    leg.tripod(),
                    gait.profile,
                    gait.special_section,
                ));
                self.special_count += 1;
                Next::Special
            }
        }
    }
}

/// The boundary evaluation of SupportPhase (L4868-4908): past the switch circle and moving
/// outward (radius grew since last tick) decides; the safety circle forces a SpecialSection.
/// `held` is the operator's stick when the governor held it back this tick.
fn classify(
    leg: LegId,
    feet: &[Foot; LEG_COUNT],
    (r, r_prev): (f64, f64),
    held: Option<&PlanarVelocity>,
    ctx: &Context,
) -> SupportState {
    let cfg = ctx.vehicle.config();
    let ra = cfg.geometry.reach_radius_m;
    let d = &cfg.dual_tripod;
    // Moving outward. The default profile does not count the body servo's sub-millimetre
    // sway of a foot the governor holds still as motion, and counts a foot the governor holds
    // back as moving where the stick sends it: else a foot stopped short of its safety circle
    // never orders the hovering tripod down, and the governor waits for that tripod for good.
    let outward = match cfg.gait.profile {
        GaitProfile::Seed => r > r_prev,
        GaitProfile::Governed => {
            r > r_prev + OUTWARD_DEADBAND_M
                || held.is_some_and(|stick| sent_outward(leg, &feet[leg.index()], stick, ctx))
        }
    };
    if r >= d.switch_fraction * ra && outward {
        if feet.iter().all(|f| f.phase == FootPhase::Support) {
            SupportState::State4
        } else if r >= d.safety_fraction * ra {
            SupportState::Special
        } else if leg.tripod() == Tripod::B {
            SupportState::State2
        } else {
            SupportState::State3
        }
    } else {
        SupportState::State1
    }
}

/// Whether `stick` moves support foot `leg` away from the centre of its reach circle.
fn sent_outward(leg: LegId, foot: &Foot, stick: &PlanarVelocity, ctx: &Context) -> bool {
    let p = foot.desired_pos_body_m;
    let out = nalgebra::Point2::new(p.x, p.y) - ctx.vehicle.reach(leg).centre_xy_m;
    out.dot(&velocity_governor::ground_rate_xy(foot, stick)) > 0.0
}

/// The body's rates `linear_m_s` with the turn `w`, if they keep the static margin
/// ([`would_destabilize`]).
fn steady_turn(
    feet: &[Foot; LEG_COUNT],
    linear_m_s: Vector3<f64>,
    w: Vector3<f64>,
    ctx: &Context,
) -> Option<BodyRates> {
    let turn = BodyRates {
        linear_m_s,
        angular_rad_s: w,
    };
    (!would_destabilize(feet, &turn, ctx)).then_some(turn)
}

/// TransferPhase (L4980-5088): transitions first, then the rate of the new state, with the
/// Dual Tripod's fast rates. A descending foot that finds no ground by the lower z limit stops
/// there and raises a warning (the listing has no limit, AX 5.5).
fn transfer_phase(
    leg: LegId,
    foot: &mut Foot,
    cmd: &PlanarVelocity,
    ground: Option<&GroundPlane>,
    ctx: &Context,
    warnings: &mut Warnings,
) {
    let cfg = ctx.vehicle.config();
    let rates = gait::dual_tripod_rates(cfg);
    let i = leg.index();
    gait::elevate(
        foot,
        &ctx.actual_pos_body_m[i],
        gait::Felt {
            push_n: ctx.push_n[i],
            load_n: ctx.load_n[i] - foot.force_tare_n,
            contact: ctx.contact[i],
        },
        cfg,
        ctx.step_height_m,
    );
    match foot.transfer {
        TransferState::Ground => foot.lift(),
        TransferState::LiftOff => {
            // Up at the transfer height (the step height above where it left) and off the
            // ground.
            let top = place_point(leg, foot, cmd, cfg.gait.profile, ground, ctx).z;
            if foot.desired_pos_body_m.z >= top && !ctx.contact[i] {
                foot.transfer = TransferState::Return;
                foot.tare(ctx.load_n[i], ctx);
            }
        }
        // The listing zeroes the sensor every tick of the swing. The default profile keeps the
        // zero of the lift: a reading that creeps up as the foot rides onto a rock would be
        // zeroed tick by tick, each step under the threshold, and hide the rock.
        TransferState::Return if cfg.gait.profile == GaitProfile::Seed => {
            foot.tare(ctx.load_n[i], ctx)
        }
        TransferState::Return => {}
        TransferState::PlaceDown => {
            if ctx.contact[i] || touches_at_bottom(leg, foot, ctx) {
                foot.transfer = TransferState::Ground;
                foot.phase = FootPhase::Support;
                // Down where it touched: a foot whose drives still lag its swing would be
                // dragged, anchored, to where it was asked to be, and pressed into the ground as
                // far as its place-down ran ahead, lifting the body off the other tripod.
                let actual = ctx.actual_pos_body_m[i];
                let lag = (foot.desired_pos_body_m.xy() - actual.xy()).norm();
                if cfg.gait.profile == GaitProfile::Governed
                    && lag > TOUCHDOWN_REBASE_FRACTION * cfg.rates.arrival_tolerance_m
                {
                    foot.desired_pos_body_m.x = actual.x;
                    foot.desired_pos_body_m.y = actual.y;
                }
            }
        }
    }
    match foot.transfer {
        TransferState::Ground => foot.hold(),
        TransferState::LiftOff => {
            let target = place_point(leg, foot, cmd, cfg.gait.profile, ground, ctx);
            let clear = foot.lift_from_z_m
                + gait::LIFT_CLEAR_FRACTION * ctx.step_height_m
                + foot.clearance_m;
            if cfg.gait.profile == GaitProfile::Governed && foot.desired_pos_body_m.z >= clear {
                // Clear of the ground: on its way to the foothold while it rises the rest.
                let mut across = target - foot.desired_pos_body_m;
                across.z = 0.0;
                let d = across.norm();
                let horizontal = if d > cfg.rates.arrival_tolerance_m {
                    across * (rates.return_m_s / d)
                } else {
                    Vector3::zeros()
                };
                let rate = horizontal + Vector3::new(0.0, 0.0, rates.lift_m_s);
                foot.plan(
                    gait::within_joint_share(leg, &foot.desired_pos_body_m, rate, ctx),
                    RateType::Absolute,
                );
            } else {
                foot.plan(Vector3::new(0.0, 0.0, rates.lift_m_s), RateType::Relative)
            }
        }
        TransferState::Return => {
            let delta = place_point(leg, foot, cmd, cfg.gait.profile, ground, ctx)
                - foot.desired_pos_body_m;
            let distance = delta.norm();
            if distance > cfg.rates.arrival_tolerance_m {
                foot.plan(delta * (rates.return_m_s / distance), RateType::Absolute);
            } else if foot.place_after_rise {
                // Over its foothold again after the elevator reflex: down, as it was ordered.
                foot.place_after_rise = false;
                foot.transfer = TransferState::PlaceDown;
                place_down(leg, foot, rates.place_m_s, ctx, warnings);
            } else {
                foot.plan(Vector3::zeros(), RateType::Absolute);
            }
        }
        TransferState::PlaceDown => place_down(leg, foot, rates.place_m_s, ctx, warnings),
    }
}

impl ModePlanner for DualTripod {
    /// The gait goes on from the stance it finds (Tripod Initialize resets it, [`DualTripod::reset`]).
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {}

    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        // A support foot without ground stops the body until it is found (the default profile;
        // the seed's gait assumes a foot once down stays down). Not in a SpecialSection, which
        // puts every foot down with the body stopped anyway.
        if self.special.is_none() && ctx.vehicle.config().gait.profile == GaitProfile::Governed {
            self.lost.detect(feet, &mut self.tripod_down, ctx);
        }
        // The governor limits the stick (the default profile; the seed's passes it as it is).
        self.speed_factor = if self.special.is_some() || self.lost.any() {
            1.0
        } else {
            velocity_governor::factor(feet, &tick.velocity, ctx)
        };
        let velocity = velocity_governor::scaled(&tick.velocity, self.speed_factor);
        // A foot the governor holds back still goes where the stick sends it.
        let held = (self.speed_factor < 1.0).then_some(&tick.velocity);
        let mut body = self.gait(
            feet,
            (tick.radius_m, tick.past_radius_m),
            &velocity,
            held,
            ctx,
            warnings,
        );
        // The body stands still through a SpecialSection (seed L5139-5140).
        if self.special.is_none() {
            body_servo::regulate(&mut body, feet, ctx);
            if let Some(vz) = body_servo::raise_for_reach(feet, ctx) {
                body.linear_m_s.z = vz;
            }
            let tilt = self.turn_for_reach(feet, ctx);
            if let Some(w) = tilt {
                body.angular_rad_s = w;
            }
            if ctx.vehicle.config().gait.profile == GaitProfile::Governed
                && would_destabilize(feet, &body, ctx)
            {
                self.steady(feet, &mut body, warnings);
                // The turn toward a foot out of reach goes on alone: about the centre of
                // gravity it keeps the margin (the stick's motion was what lowered it).
                if let Some(turn) = tilt.and_then(|w| steady_turn(feet, Vector3::zeros(), w, ctx)) {
                    body = turn;
                }
                // Waiting for a foot whose ground is below its reach, with nothing else
                // moving: as in a SpecialSection, the body goes straight down to it (a pure
                // height change keeps the support polygon).
                if let Some(vz) = body_servo::lower_for_reach(feet, ctx) {
                    body.linear_m_s.z = vz;
                }
            }
        } else {
            if let Some(vz) = body_servo::lower_for_reach(feet, ctx) {
                // A foot whose ground is below its reach: in the SpecialSection, with nothing
                // else moving, the body goes straight down to it (the default profile).
                body.linear_m_s.z = vz;
            }
            // And it turns toward it: a turn about the centre of gravity moves no foot on the
            // ground and keeps the support polygon, so the body still stands in the sense of
            // seed L5139-5140 (it goes nowhere). Without it a foot over a ditch with every
            // foothold tried and no room for the body to come down waited for good.
            if let Some(turn) = self
                .turn_for_reach(feet, ctx)
                .and_then(|w| steady_turn(feet, body.linear_m_s, w, ctx))
            {
                body = turn;
            }
        }
        Outcome::moving(body)
    }
}
