//! HALT (mode 'H'; HaltVehicle, AX 12.1): every foot holds, the body does not move. The mode
//! between all others, and where every sequence ends.

use hexapod_vehicle::LEG_COUNT;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot};
use crate::modes::{ModePlanner, ModeTick, Outcome};

/// Every foot holds; returns the body's rates (none).
pub fn halt(feet: &mut [Foot; LEG_COUNT]) -> BodyRates {
    feet.iter_mut().for_each(Foot::hold);
    BodyRates::default()
}

/// The Halt mode: no state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Halt;

impl ModePlanner for Halt {
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {}

    fn step(
        &mut self,
        _tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        _ctx: &Context<'_>,
        _warnings: &mut Warnings,
    ) -> Outcome {
        Outcome::moving(halt(feet))
    }
}
