//! Body Stabilization (mode 'O'; seed section 5.4.2.4, L2300-2350; listing OptimizeStability
//! L6393-6547, AX 8.6): stop, find the Optimally Stable Position of the present support
//! pattern, then move the body towards it in the present body plane at the stabilization speed,
//! ending within the arrival tolerance or early when a support foot would leave its reach
//! cylinder (a kinematic limit, L2317). The OSP is expressed in the body plane at the moment of
//! calculation and the progress is dead-reckoned from the commanded rate, as the listing does.

use hexapod_vehicle::{LEG_COUNT, LegId};
use nalgebra::{Point3, Vector2, Vector3};

use crate::Warnings;
use crate::context::Context;
use crate::foot::{BodyRates, Foot, FootPhase, RateType};
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::stability::{OspParams, find_optimum_untraced};

/// The phase of Body Stabilization (the listing's StabilizeMode).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StabilizeState {
    /// Halt for one tick.
    Stop,
    /// Find the OSP.
    Calculate,
    /// Move the body towards it.
    MoveBody,
}

/// How far a foot is outside its reach cylinder (0 inside).
fn outside_m(reach: &hexapod_vehicle::ReachCylinder, p: &Point3<f64>) -> f64 {
    (reach.radius_from_centre_m(p) - reach.radius_m).max(0.0)
        + (reach.z_min_m - p.z).max(0.0)
        + (p.z - reach.z_max_m).max(0.0)
}

/// Body Stabilization between ticks.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct BodyStabilization {
    /// Where it is.
    pub state: StabilizeState,
    /// The OSP as a body-plane displacement (a, b) from the CG at the time of calculation.
    pub osp_ab_m: Option<Vector2<f64>>,
    /// How far the body has moved towards it (dead-reckoned).
    pub present_ab_m: Vector2<f64>,
}

impl Default for BodyStabilization {
    fn default() -> BodyStabilization {
        BodyStabilization {
            state: StabilizeState::Stop,
            osp_ab_m: None,
            present_ab_m: Vector2::zeros(),
        }
    }
}

impl BodyStabilization {
    /// One tick; returns the body rates and whether the sequence is done.
    fn tick(
        &mut self,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context,
        warnings: &mut Warnings,
    ) -> (BodyRates, bool) {
        let cfg = ctx.vehicle.config();
        let s = &cfg.stabilization;
        feet.iter_mut().for_each(Foot::hold);
        match self.state {
            StabilizeState::Stop => {
                self.state = StabilizeState::Calculate;
                (BodyRates::default(), false)
            }
            StabilizeState::Calculate => {
                // Pitch and roll within the dead-band count as level (L6897-6901, with |angle|).
                let deadband = |a: f64| {
                    if a.abs() < s.attitude_deadband_rad {
                        0.0
                    } else {
                        a
                    }
                };
                match crate::foot::support_boundary(
                    feet,
                    deadband(ctx.pitch_rad),
                    deadband(ctx.roll_rad),
                ) {
                    Ok(b) => {
                        let r =
                            find_optimum_untraced(&b, Vector2::zeros(), &OspParams::from_config(s));
                        self.osp_ab_m = Some(r.ab_m);
                        self.present_ab_m = Vector2::zeros();
                        self.state = StabilizeState::MoveBody;
                        (BodyRates::default(), false)
                    }
                    // No support area: nothing to optimize.
                    Err(_) => (BodyRates::default(), true),
                }
            }
            StabilizeState::MoveBody => {
                let Some(osp) = self.osp_ab_m else {
                    return (BodyRates::default(), true);
                };
                let delta = osp - self.present_ab_m;
                let distance = delta.norm();
                if distance <= s.arrival_tolerance_m {
                    return (BodyRates::default(), true);
                }
                let speed = s.speed_m_s.min(distance / ctx.dt_s);
                let v = Vector3::new(delta.x, delta.y, 0.0) * (speed / distance);
                // BodyLimit: the step may not take a support foot (further) out of its reach
                // cylinder. A foot already at a z limit (e.g. the downhill feet on a steep
                // incline) does not block a move in the body plane, which leaves its z alone.
                let leaves = LegId::ALL.iter().any(|&leg| {
                    let f = &feet[leg.index()];
                    let reach = ctx.vehicle.reach(leg);
                    f.phase == FootPhase::Support
                        && outside_m(reach, &(f.desired_pos_body_m - v * ctx.dt_s))
                            > outside_m(reach, &f.desired_pos_body_m)
                });
                if leaves {
                    warnings.set(Warnings::BODY_LIMIT);
                    return (BodyRates::default(), true);
                }
                for f in feet.iter_mut() {
                    let kind = if f.phase == FootPhase::Support {
                        RateType::Relative
                    } else {
                        RateType::Absolute
                    };
                    f.plan(Vector3::zeros(), kind);
                }
                self.present_ab_m += v.xy() * ctx.dt_s;
                (
                    BodyRates {
                        linear_m_s: v,
                        angular_rad_s: Vector3::zeros(),
                    },
                    false,
                )
            }
        }
    }
}

impl ModePlanner for BodyStabilization {
    /// Every entry calculates the Optimally Stable Position afresh.
    fn enter(&mut self, _feet: &[Foot; LEG_COUNT]) {
        *self = BodyStabilization::default();
    }

    fn step(
        &mut self,
        _tick: &ModeTick<'_>,
        feet: &mut [Foot; LEG_COUNT],
        ctx: &Context<'_>,
        warnings: &mut Warnings,
    ) -> Outcome {
        let (body, done) = self.tick(feet, ctx, warnings);
        Outcome {
            body,
            done,
            refusal: None,
        }
    }
}
