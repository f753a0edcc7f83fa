//! Manual Tripod (mode 'M'; seed section 5.2, L1361-1425; OSUMNTRI4.PAS L5482-5792; AX 6):
//! the operator places each tripod by hand.
//!
//! * T: the body holds still and the transfer tripod moves at the stick's rate (XY from the
//!   stick, up and down from twist, on the tripod linear scale: docs/decisions.md), within its
//!   [`safeguards::kinematic_limits`] without body accommodation; a foot that touches the ground becomes
//!   support and can then only be lifted.
//! * S, the first time after a T (or on entering M): the tripods interchange. The supporting
//!   tripod changes; every foot not in contact is lowered straight down in the body frame (X and
//!   Y fixed, seed L1373, L1411: it lands on the foothold the operator chose) until all six are
//!   loaded, the old
//!   tripod is lifted to the transfer height and moved to the foothold of the present stick
//!   command (the prose's optional feature, L1413-1417): the [`SpecialSection`] sequence.
//! * S afterwards: the body moves at the stick's (u, v, r) on the supporting tripod, the other
//!   tripod riding with it, within [`safeguards::at_limit`] ("AT-LIMIT n").

use hexapod_vehicle::{LEG_COUNT, Tripod};
use nalgebra::Vector3;

use crate::Warnings;
use crate::body_servo;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType};
use crate::mode::{Command, ManualSub};
use crate::modes::special_section::SpecialSection;
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::safeguards::at_limit::body_limit;
use crate::safeguards::kinematic_limits::{Controller, kinematic_limits};
use crate::safeguards::refusal::Refusal;

/// Manual Tripod state between ticks.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct ManualTripod {
    /// The tripod that supports (or will, once an interchange completes): SupportTripod.
    pub support: Tripod,
    /// The interchange in progress (NewTripodDown is its absence).
    pub interchange: Option<SpecialSection>,
    /// The sub-command of the last tick (an S after anything else starts an interchange).
    last_sub: Option<ManualSub>,
    /// Interchanges completed.
    pub interchange_count: u64,
    /// The first transfer foot held at a kinematic limit this tick.
    held: Option<Refusal>,
}

impl Default for ManualTripod {
    fn default() -> ManualTripod {
        ManualTripod {
            support: Tripod::A,
            interchange: None,
            last_sub: None,
            interchange_count: 0,
            held: None,
        }
    }
}

impl ManualTripod {
    /// Entering M: the supporting tripod is the one with every foot down (A if both are).
    fn start(&mut self, feet: &[Foot; LEG_COUNT]) {
        let down = |t: Tripod| {
            t.legs()
                .iter()
                .all(|l| feet[l.index()].phase == FootPhase::Support)
        };
        self.support = if !down(Tripod::A) && down(Tripod::B) {
            Tripod::B
        } else {
            Tripod::A
        };
        self.interchange = None;
        self.last_sub = None;
    }

    /// One tick.
    fn tick(
        &mut self,
        command: &Command,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> BodyRates {
        let cfg = ctx.vehicle.config();
        let mut body = BodyRates::default();
        self.held = None;
        let sub = command.sub_mode;
        match sub {
            None => feet.iter_mut().for_each(Foot::hold),
            Some(ManualSub::Transfer) => {
                // A T abandons an interchange in progress (the listing's local flag).
                self.interchange = None;
                feet.iter_mut().for_each(Foot::hold);
                let rate = command.manual_foot_rate(&cfg.joystick);
                for leg in self.support.other().legs() {
                    feet[leg.index()].plan(rate, RateType::Absolute);
                    if let Some(limit) =
                        kinematic_limits(leg, Controller::ManualTripod, feet, &mut body, ctx)
                    {
                        warnings.set(Warnings::KINEMATIC_LIMIT);
                        self.held = self.held.or(Some(Refusal::Kinematic { leg, limit }));
                    }
                }
            }
            Some(ManualSub::Support) => {
                if self.last_sub != Some(ManualSub::Support) {
                    // The first S: the other tripod takes the load, this one is lifted.
                    let old = self.support;
                    self.support = old.other();
                    self.interchange = Some(SpecialSection::manual(old));
                }
                let velocity = command.tripod_velocity(&cfg.joystick);
                if let Some(interchange) = &mut self.interchange {
                    if !interchange.step(feet, &velocity, ctx, warnings) {
                        self.interchange = None;
                        self.interchange_count += 1;
                    }
                } else {
                    // BodyMotion: the supporting tripod holds the ground, the other rides.
                    for f in feet.iter_mut() {
                        match f.phase {
                            FootPhase::Support => f.hold(),
                            FootPhase::Transfer => f.plan(Vector3::zeros(), RateType::Absolute),
                        }
                    }
                    body = BodyRates {
                        linear_m_s: Vector3::new(velocity.u_m_s, velocity.v_m_s, 0.0),
                        angular_rad_s: Vector3::new(0.0, 0.0, velocity.r_rad_s),
                    };
                    body_servo::regulate(&mut body, feet, ctx);
                    body_limit(feet, &mut body, ctx, warnings);
                }
            }
        }
        self.last_sub = sub;
        body
    }
}

impl ModePlanner for ManualTripod {
    fn enter(&mut self, feet: &[Foot; LEG_COUNT]) {
        self.start(feet);
    }

    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        let body = self.tick(tick.command, feet, ctx, warnings);
        Outcome {
            refusal: self.held,
            ..Outcome::moving(body)
        }
    }
}
