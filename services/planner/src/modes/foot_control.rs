//! Individual Foot Control (seed section 5.3, L1427-1540; DMGUIDE L3206-3342; AX 7.1-7.2): the
//! operator in the loop for extremely rough terrain.
//!
//! * LEG MOTION (mode 'F' with a leg 1-6): the body holds still; the selected foot moves at the
//!   commanded Cartesian rate (resolved-motion rate control), within its [`safeguards::kinematic_limits`],
//!   with the body accommodating at its limits. A critical foot (AX 7.5) may not be lifted:
//!   the vehicle holds and "CRITICAL" is shown (every leg, docs/decisions.md).
//! * LINEAR MOTION ('L') and ANGULAR MOTION ('A'): every foot holds (support feet on the
//!   ground, airborne feet with the body), a foot in the air that touches something becomes
//!   support (prose L1441), and the body moves at the commanded rates within [`safeguards::at_limit`].

use hexapod_vehicle::LEG_COUNT;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType, TransferState, static_margin_m};
use crate::mode::Command;
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::safeguards::at_limit::body_limit;
use crate::safeguards::kinematic_limits::{Controller, kinematic_limits};
use crate::safeguards::refusal::Refusal;

/// The rate type that keeps a foot where it is: on the ground if support, with the body if not.
fn hold_type(f: &Foot) -> RateType {
    match f.phase {
        FootPhase::Support => RateType::Relative,
        FootPhase::Transfer => RateType::Absolute,
    }
}

/// LEG MOTION: one tick of foot control of the command's leg (none selected: everything holds).
pub fn leg_motion(
    command: &Command,
    critical: &[bool; LEG_COUNT],
    feet: &mut [Foot; LEG_COUNT],
    ctx: &Context,
    warnings: &mut Warnings,
) -> Outcome {
    let mut body = BodyRates::default();
    for f in feet.iter_mut() {
        let t = hold_type(f);
        f.plan(nalgebra::Vector3::zeros(), t);
    }
    let Some(leg) = command.leg else {
        return Outcome::moving(body);
    };
    let i = leg.index();
    if critical[i] && feet[i].phase == FootPhase::Support {
        warnings.set(Warnings::CRITICAL);
        let margin_m = static_margin_m(feet, ctx.pitch_rad, ctx.roll_rad, Some(i));
        return Outcome {
            refusal: Some(Refusal::Critical { leg, margin_m }),
            ..Outcome::moving(body)
        };
    }
    let t = feet[i].rate_type;
    feet[i].plan(command.foot_rate(&ctx.vehicle.config().joystick), t);
    let limit = kinematic_limits(leg, Controller::FootControl, feet, &mut body, ctx);
    if limit.is_some() {
        warnings.set(Warnings::KINEMATIC_LIMIT);
    }
    Outcome {
        refusal: limit.map(|limit| Refusal::Kinematic { leg, limit }),
        ..Outcome::moving(body)
    }
}

/// Which body motion the stick commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyAxes {
    /// LINEAR MOTION: fore/aft, lateral and altitude.
    Linear,
    /// ANGULAR MOTION: roll, pitch and yaw.
    Angular,
}

/// LINEAR or ANGULAR MOTION: one tick of body motion on the feet as they stand.
pub fn body_motion(
    axes: BodyAxes,
    command: &Command,
    feet: &mut [Foot; LEG_COUNT],
    ctx: &Context,
    warnings: &mut Warnings,
) -> BodyRates {
    for (i, f) in feet.iter_mut().enumerate() {
        if ctx.contact[i] {
            f.phase = FootPhase::Support;
            f.transfer = TransferState::Ground;
        }
        let t = hold_type(f);
        f.plan(nalgebra::Vector3::zeros(), t);
    }
    let scale = &ctx.vehicle.config().joystick;
    let mut body = match axes {
        BodyAxes::Linear => BodyRates {
            linear_m_s: command.body_linear_rate(scale),
            ..BodyRates::default()
        },
        BodyAxes::Angular => BodyRates {
            angular_rad_s: command.body_angular_rate(scale),
            ..BodyRates::default()
        },
    };
    body_limit(feet, &mut body, ctx, warnings);
    body
}

/// INDIVIDUAL FOOT CONTROL's LEG MOTION (mode 'F'): no state of its own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FootControl;

impl ModePlanner for FootControl {
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {}

    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        leg_motion(tick.command, tick.critical, feet, ctx, warnings)
    }
}

/// LINEAR and ANGULAR MOTION (modes 'L' and 'A'): the body moved on the feet as they stand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyMotion(pub BodyAxes);

impl ModePlanner for BodyMotion {
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {}

    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        Outcome::moving(body_motion(self.0, tick.command, feet, ctx, warnings))
    }
}
