//! NORMALIZE BODY (mode 'N'; seed L1259; listing OSUNORMAL.PAS L4385-4532, AX 9.1): level the
//! body (Erection), re-place tripod A at the centres of its reach areas (Move1), then tripod B
//! (Move2), then bring the body to its normalized height (Elevation).
//!
//! Erection levels the *measured* attitude (gyro pitch and roll) at the erection rate until the
//! tilt is within the level tolerance (2 deg). In the default profile, on a slope steeper than
//! the legs can stand level on, it stops as near level as they reach ([`slope_attitude`]). The listing levelled its desired rotation matrix,
//! which equals the attitude only while nothing else tilts the body; against a real or simulated
//! vehicle the measured attitude is what must become level.

use hexapod_vehicle::{LEG_COUNT, LegId, Tripod};
use nalgebra::{Point3, Vector3};

use crate::Warnings;
use crate::context::Context;
use crate::foot::descend;
use crate::foot::{BodyRates, Foot, FootPhase, RateType, TransferState};
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::slope_attitude;

/// The phase of Normalize Body (the listing's NormalizeMode).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NormalState {
    /// Not started.
    Ready,
    /// Levelling the body.
    Erection,
    /// Re-placing tripod A.
    Move1,
    /// Re-placing tripod B.
    Move2,
    /// Adjusting the body height.
    Elevation,
}

/// Normalize Body between ticks.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct NormalizeBody {
    /// Where it is.
    pub state: NormalState,
    /// Per foot: MoveFoot has put it down at its centre.
    pub moved: [bool; LEG_COUNT],
}

impl Default for NormalizeBody {
    fn default() -> NormalizeBody {
        NormalizeBody {
            state: NormalState::Ready,
            moved: [false; LEG_COUNT],
        }
    }
}

impl ModePlanner for NormalizeBody {
    /// Every entry starts the sequence from Erection.
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {
        *self = NormalizeBody::default();
    }

    /// One tick; done when the whole sequence is.
    fn step(
        &mut self,
        _tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        let cfg = ctx.vehicle.config();
        let mut body = BodyRates::default();
        feet.iter_mut().for_each(Foot::hold);
        let mut done = false;
        match self.state {
            NormalState::Ready => self.state = NormalState::Erection,
            NormalState::Erection => match erection_rate(feet, ctx) {
                Some(w) => body.angular_rad_s = w,
                None => {
                    self.state = NormalState::Move1;
                    self.moved = [false; LEG_COUNT];
                }
            },
            NormalState::Move1 | NormalState::Move2 => {
                let tripod = if self.state == NormalState::Move1 {
                    Tripod::A
                } else {
                    Tripod::B
                };
                for leg in tripod.legs() {
                    if !self.moved[leg.index()] {
                        self.moved[leg.index()] =
                            move_foot(leg, &mut feet[leg.index()], ctx, warnings);
                    }
                }
                if tripod.legs().iter().all(|l| self.moved[l.index()]) {
                    self.state = if tripod == Tripod::A {
                        NormalState::Move2
                    } else {
                        NormalState::Elevation
                    };
                }
            }
            NormalState::Elevation => {
                // ElevateBody (L4339-4381): average body height over the six feet.
                let height =
                    -feet.iter().map(|f| f.desired_pos_body_m.z).sum::<f64>() / LEG_COUNT as f64;
                let error = cfg.geometry.normalized_body_height_m - height;
                if error.abs() <= cfg.normalize.height_tolerance_m {
                    self.state = NormalState::Ready;
                    done = true;
                } else {
                    body.linear_m_s =
                        Vector3::new(0.0, 0.0, cfg.normalize.elevation_rate_m_s * error.signum());
                }
            }
        }
        Outcome {
            body,
            done,
            refusal: None,
        }
    }
}

/// The body angular rate that levels the measured attitude, or `None` when it is level.
/// The rotation axis is horizontal in the body frame (no yaw): the body's Z axis turns toward
/// the world vertical; in the default profile, on a slope the legs cannot level on, toward the
/// attitude nearest level that they reach ([`slope_attitude`]).
fn erection_rate(feet: &[Foot; LEG_COUNT], ctx: &Context) -> Option<Vector3<f64>> {
    let cfg = ctx.vehicle.config();
    let (tilt, axis) = slope_attitude::tilt_toward(&slope_attitude::target_up_body(feet, ctx));
    if tilt <= cfg.normalize.level_tolerance_rad {
        return None;
    }
    let n = axis.norm();
    if n == 0.0 {
        return None;
    }
    Some(axis * (cfg.normalize.erection_rate_rad_s / n))
}

/// MoveFoot (L4239-4335): lift, move to the centre of the reach area at the transfer height, and
/// put down until contact, with the slower sequence rates. Returns true once the foot is down.
fn move_foot(leg: LegId, f: &mut Foot, ctx: &Context, warnings: &mut Warnings) -> bool {
    let cfg = ctx.vehicle.config();
    let rates = &cfg.rates;
    let c = ctx.vehicle.reach(leg).centre_xy_m;
    let place = Point3::new(c.x, c.y, cfg.geometry.transfer_height_m);
    let i = leg.index();
    // Transitions.
    match f.transfer {
        TransferState::Ground => {
            f.transfer = TransferState::LiftOff;
            f.phase = FootPhase::Transfer;
        }
        TransferState::LiftOff => {
            if f.desired_pos_body_m.z >= place.z && !ctx.contact[i] {
                f.transfer = TransferState::Return;
                f.force_tare_n = ctx.load_n[i];
            }
        }
        TransferState::Return => {
            if (place - f.desired_pos_body_m).norm() <= rates.arrival_tolerance_m {
                f.transfer = TransferState::PlaceDown;
            }
        }
        TransferState::PlaceDown => {
            if ctx.contact[i] {
                f.transfer = TransferState::Ground;
                f.phase = FootPhase::Support;
                f.hold();
                return true;
            }
        }
    }
    // Rates.
    match f.transfer {
        TransferState::Ground => f.hold(),
        TransferState::LiftOff => f.plan(
            Vector3::new(0.0, 0.0, rates.sequence_lift_m_s),
            RateType::Relative,
        ),
        TransferState::Return => {
            let delta = place - f.desired_pos_body_m;
            let d = delta.norm();
            let rate = if d > 0.0 {
                delta * (rates.sequence_return_m_s.min(d / ctx.dt_s) / d)
            } else {
                Vector3::zeros()
            };
            f.plan(rate, RateType::Absolute);
        }
        TransferState::PlaceDown => descend(leg, f, rates.sequence_place_m_s, ctx, warnings),
    }
    false
}
