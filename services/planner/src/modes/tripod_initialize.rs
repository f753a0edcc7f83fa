//! TRIPOD INITIALIZE (mode 'I'; seed L1259, L1392; listing OSUINTRI.PAS L4584-4643, AX 9.2):
//! from a normalized stance, lift tripod B straight up to the transfer height, leaving tripod A
//! supporting at the centres of its reach areas: the starting stance of the Dual Tripod gait.
//!
//! Decisions (docs/decisions.md): the transfer states are set explicitly (A Ground, B Return) and both
//! "tripod down" flags cleared; entered before Normalize Body it falls back to Halt with the
//! warning "Body must first be normalized".

use hexapod_vehicle::{LEG_COUNT, Tripod};
use nalgebra::Vector3;

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType, TransferState};
use crate::modes::dual_tripod::DualTripod;
use crate::modes::halt::halt;
use crate::modes::{ModePlanner, ModeTick, Outcome};

/// One tick; returns whether tripod B is up (the sequence is done).
pub fn step(feet: &mut [Foot; LEG_COUNT], ctx: &Context) -> bool {
    let cfg = ctx.vehicle.config();
    let mut all_up = true;
    for leg in Tripod::A.legs() {
        let f = &mut feet[leg.index()];
        f.phase = FootPhase::Support;
        f.transfer = TransferState::Ground;
        f.hold();
    }
    for leg in Tripod::B.legs() {
        let i = leg.index();
        let f = &mut feet[i];
        f.phase = FootPhase::Transfer;
        if f.desired_pos_body_m.z >= cfg.geometry.transfer_height_m && !ctx.contact[i] {
            f.transfer = TransferState::Return;
            f.force_tare_n = ctx.load_n[i];
            f.plan(Vector3::zeros(), RateType::Relative);
        } else {
            all_up = false;
            f.transfer = TransferState::LiftOff;
            f.plan(
                Vector3::new(0.0, 0.0, cfg.rates.sequence_lift_m_s),
                RateType::Relative,
            );
        }
    }
    all_up
}

/// Tripod Initialize on the Dual Tripod gait's state, which it resets on entry (DTInitialize).
#[derive(Debug)]
pub struct TripodInitialize<'a> {
    /// The gait it prepares.
    pub gait: &'a mut DualTripod,
}

impl ModePlanner for TripodInitialize<'_> {
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {
        self.gait.reset();
    }

    fn step(
        &mut self,
        tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        if tick.normalized {
            Outcome {
                body: BodyRates::default(),
                done: step(feet, ctx),
                refusal: None,
            }
        } else {
            warnings.set(Warnings::NOT_NORMALIZED);
            Outcome {
                body: halt(feet),
                done: true,
                refusal: None,
            }
        }
    }
}
