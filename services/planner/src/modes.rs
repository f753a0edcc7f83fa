//! The modes' tick logic, one module per mode of the listing (seed chapters 4-5, AX 5-9), each
//! behind [`ModePlanner`]: the planner enters a mode on the tick it comes into force and steps
//! it every tick after, and nothing else about the modes is written in the planner.

use hexapod_vehicle::LEG_COUNT;
use hexapod_vehicle::body_motion::PlanarVelocity;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot};
use crate::mode::Command;
use crate::safeguards::refusal::Refusal;

pub mod body_stabilization;
pub mod dual_tripod;
pub mod foot_control;
pub mod halt;
pub mod lost_foot;
pub mod manual_tripod;
pub mod normalize_body;
pub mod special_section;
pub mod tripod_initialize;

/// What a mode is given each tick beside the feet and the vehicle's context: the operator's
/// command and what the planner derived from the measurement before the mode ran.
#[derive(Clone, Copy, Debug)]
pub struct ModeTick<'a> {
    /// The operator's command.
    pub command: &'a Command,
    /// The stick as the tripod modes' planar velocity (u, v, r).
    pub velocity: PlanarVelocity,
    /// Each foot's distance from its equilibrium XY this tick.
    pub radius_m: &'a [f64; LEG_COUNT],
    /// The same last tick.
    pub past_radius_m: &'a [f64; LEG_COUNT],
    /// The critical feet as they stand (Individual Foot Control refuses to lift one).
    pub critical: &'a [bool; LEG_COUNT],
    /// Normalize Body has completed since start-up (Tripod Initialize needs it).
    pub normalized: bool,
}

/// What one tick of a mode decided beside the feet's rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outcome {
    /// The body's commanded rates.
    pub body: BodyRates,
    /// A sequence mode (N, I, O) completed this tick.
    pub done: bool,
    /// The foot motion refused this tick, and why (the foot modes).
    pub refusal: Option<Refusal>,
}

impl Outcome {
    /// A tick that moves the body at `body` and goes on.
    pub fn moving(body: BodyRates) -> Outcome {
        Outcome {
            body,
            done: false,
            refusal: None,
        }
    }
}

/// One mode's planner.
pub trait ModePlanner {
    /// The tick the mode comes into force from another mode: its state starts afresh.
    fn enter(&mut self, feet: &[Foot; LEG_COUNT]);

    /// One tick: each foot's phase and planned rate, and the body's rates.
    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome;
}
