//! SpecialSection: the forced tripod interchange with the body stopped (seed L1286-1307,
//! Figure 4.17; listing L5092-5382, AX 5.6), used when a support foot reaches the safety circle
//! before the transfer tripod is down.
//!
//! StopLegs, then LegsDown (every foot in the air descends until contact), LiftTripod (the old
//! tripod rises to the transfer height), ReturnTripod (it moves to the footholds of the *current*
//! joystick command, the revised subroutine; or, as the seed's original one did, to the
//! equilibrium positions, L1303-1306, `[gait] special_section = "original"`), then normal
//! walking resumes. Fixes of docs/decisions.md: a foot that touches
//! down here gets transfer state Ground (AX 5.11, else a later lift livelocks); the B tripod's
//! return vector is computed like A's (AX 5.6); only the old tripod's "up" flags are tested.

use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{GaitProfile, LEG_COUNT, LegId, SpecialSectionRule, Tripod};
use nalgebra::Vector3;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{Foot, FootPhase, RateType, TransferState};
use crate::foothold_search::{self, place_down};
use crate::gait;
use crate::gait::{place_point, transfer_point};
use crate::ground_plane::GroundPlane;
use crate::safeguards::tip_ahead::{self, Lift};

/// The sub-state of a SpecialSection (the listing's SpecialSubstates).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpecialState {
    /// Stop every foot for one tick.
    StopLegs,
    /// Lower every foot in the air until contact.
    LegsDown,
    /// Lift the old tripod to the transfer height.
    LiftTripod,
    /// Move the old tripod to its footholds.
    ReturnTripod,
}

/// How LegsDown lowers a foot in the air.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Lowering {
    /// Down, and inward past the safety circle ([`descend`]): Dual Tripod's feet, carried
    /// outward by the body, land within reach.
    IntoReach,
    /// Straight down in the body frame, X and Y fixed (Manual Tripod's interchange, seed L1373,
    /// L1411): the foot lands on the foothold the operator chose, anywhere in its reach circle.
    StraightDown,
}

/// A SpecialSection in progress.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct SpecialSection {
    /// Where it is.
    pub state: SpecialState,
    /// The tripod to lift: the one whose foot reached the safety circle.
    pub old: Tripod,
    /// Its heights and rates: Dual Tripod's gait profile, or the seed's for Manual Tripod's
    /// interchange (a precision mode keeps the listing's transfer height).
    pub profile: GaitProfile,
    /// How the feet in the air are lowered.
    pub lowering: Lowering,
    /// Where the lifted tripod goes.
    pub rule: SpecialSectionRule,
}

impl SpecialSection {
    /// A SpecialSection that will lift `old`, with the heights and rates of `profile`, and
    /// return it to the footholds of the command (the revised subroutine).
    pub fn new(old: Tripod, profile: GaitProfile) -> SpecialSection {
        SpecialSection {
            state: SpecialState::StopLegs,
            old,
            profile,
            lowering: Lowering::IntoReach,
            rule: SpecialSectionRule::Revised,
        }
    }

    /// Dual Tripod's: as [`SpecialSection::new`], returning the tripod as `rule` says.
    pub fn walking(old: Tripod, profile: GaitProfile, rule: SpecialSectionRule) -> SpecialSection {
        SpecialSection {
            rule,
            ..SpecialSection::new(old, profile)
        }
    }

    /// Manual Tripod's interchange: the seed's heights and rates, the feet lowered straight
    /// down where the operator put them.
    pub fn manual(old: Tripod) -> SpecialSection {
        SpecialSection {
            lowering: Lowering::StraightDown,
            ..SpecialSection::new(old, GaitProfile::Seed)
        }
    }

    /// One tick; false once it has finished (walking resumes next tick).
    pub fn step(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        cmd: &PlanarVelocity,
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> bool {
        let cfg = ctx.vehicle.config();
        let rates = gait::special_section_rates(self.profile, cfg);
        let old = self.old.legs();
        let ground = GroundPlane::of_support(feet);
        // Rates for the present state.
        let mut returned = [true; 3];
        match self.state {
            SpecialState::StopLegs => feet.iter_mut().for_each(Foot::hold),
            SpecialState::LegsDown => {
                for leg in LegId::ALL {
                    let f = &mut feet[leg.index()];
                    // In the default profile a support foot stays where it stands: one lightly
                    // loaded as the weight shifts is not lowered into the ground, which would
                    // lever the body over the others (a lost one is LOST FOOT's, outside).
                    let standing =
                        self.profile == GaitProfile::Governed && f.phase == FootPhase::Support;
                    let touching = f.phase == FootPhase::Transfer
                        && foothold_search::touches_at_bottom(leg, f, ctx);
                    if ctx.contact[leg.index()] || standing || touching {
                        if f.phase == FootPhase::Transfer {
                            f.phase = FootPhase::Support;
                            f.transfer = TransferState::Ground;
                        }
                        f.hold();
                    } else {
                        match self.lowering {
                            Lowering::IntoReach => {
                                place_down(leg, f, rates.place_m_s, ctx, warnings);
                            }
                            Lowering::StraightDown => {
                                lower_straight(leg, f, rates.place_m_s, ctx, warnings);
                            }
                        }
                    }
                }
            }
            SpecialState::LiftTripod => {
                feet.iter_mut().for_each(Foot::hold);
                for leg in old {
                    let f = &mut feet[leg.index()];
                    if f.transfer != TransferState::LiftOff {
                        f.lift();
                    }
                    if !self.is_up(f, cmd, ground.as_ref(), ctx, leg) {
                        f.plan(Vector3::new(0.0, 0.0, rates.lift_m_s), RateType::Relative);
                    }
                }
            }
            SpecialState::ReturnTripod => {
                feet.iter_mut().for_each(Foot::hold);
                for (k, leg) in old.iter().enumerate() {
                    let f = &mut feet[leg.index()];
                    // In the default profile a returning foot that touches is down where it
                    // stands, as in LegsDown: one carried on toward a foothold lower than the
                    // ground it met (the support's plane, astride a step down) was pressed into
                    // it, and levered the body off the support it stood on.
                    if self.profile == GaitProfile::Governed
                        && f.phase == FootPhase::Transfer
                        && ctx.contact[leg.index()]
                    {
                        f.phase = FootPhase::Support;
                        f.transfer = TransferState::Ground;
                    }
                    // Down, it stands (held with the rest above).
                    if f.phase == FootPhase::Support {
                        continue;
                    }
                    let target = match self.rule {
                        SpecialSectionRule::Revised => {
                            place_point(*leg, f, cmd, self.profile, ground.as_ref(), ctx)
                        }
                        SpecialSectionRule::Original => {
                            let e = ctx.vehicle.reach(*leg).centre_xy_m;
                            transfer_point(e, self.profile, f, ground.as_ref(), ctx)
                        }
                    };
                    let delta = target - f.desired_pos_body_m;
                    let distance = delta.norm();
                    if distance <= cfg.rates.arrival_tolerance_m {
                        f.plan(Vector3::zeros(), RateType::Absolute);
                    } else {
                        returned[k] = false;
                        f.plan(delta * (rates.return_m_s / distance), RateType::Absolute);
                    }
                }
            }
        }
        // Transitions.
        match self.state {
            SpecialState::StopLegs => self.state = SpecialState::LegsDown,
            SpecialState::LegsDown => {
                if feet.iter().all(|f| f.phase == FootPhase::Support)
                    && self.back_off(feet, ctx).is_none()
                {
                    self.state = SpecialState::LiftTripod;
                }
            }
            SpecialState::LiftTripod => {
                if old
                    .iter()
                    .all(|&l| self.is_up(&feet[l.index()], cmd, ground.as_ref(), ctx, l))
                {
                    for l in old {
                        feet[l.index()].transfer = TransferState::Return;
                        feet[l.index()].force_tare_n = ctx.load_n[l.index()];
                    }
                    self.state = SpecialState::ReturnTripod;
                }
            }
            SpecialState::ReturnTripod => {
                if returned.iter().all(|&r| r) {
                    return false;
                }
            }
        }
        true
    }

    /// With every foot down, whether the old tripod may lift: in the default profile, as
    /// walking does ([`tip_ahead::judge`]), only onto a tripod that carries the body; else
    /// the rate at which the body backs off toward it first (six feet down, the body may move).
    /// Once lifted, the tripod is not judged again: the body stands still until it is down.
    pub fn back_off(&self, feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<Vector3<f64>> {
        if self.profile != GaitProfile::Governed
            || self.state != SpecialState::LegsDown
            || feet.iter().any(|f| f.phase != FootPhase::Support)
        {
            return None;
        }
        match tip_ahead::judge(self.old, feet, ctx) {
            Lift::Carried => None,
            Lift::BackOff(rate) => Some(rate),
        }
    }

    /// An old-tripod foot is up when it reached the transfer height (the profile's) and left
    /// the ground.
    fn is_up(
        &self,
        f: &Foot,
        cmd: &PlanarVelocity,
        ground: Option<&GroundPlane>,
        ctx: &Context,
        leg: LegId,
    ) -> bool {
        f.desired_pos_body_m.z >= place_point(leg, f, cmd, self.profile, ground, ctx).z
            && !ctx.contact[leg.index()]
    }
}

/// Lowers a foot straight down in the body frame at `rate`, X and Y fixed, or holds it at the
/// lower z limit ("NO GROUND n").
fn lower_straight(
    leg: LegId,
    foot: &mut Foot,
    rate_m_s: f64,
    ctx: &Context,
    warnings: &mut Warnings,
) {
    if foot.desired_pos_body_m.z <= ctx.vehicle.config().geometry.foot_z_min_m {
        foot.hold();
        warnings.set(Warnings::no_ground(leg.index()));
    } else {
        foot.plan(Vector3::new(0.0, 0.0, -rate_m_s), RateType::Absolute);
    }
}
