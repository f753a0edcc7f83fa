//! The gait profile's rules for the transfer tripod of Dual Tripod and SpecialSection
//! (`[gait]` in the vehicle file; docs/decisions.md, "Gait profiles").
//!
//! * The seed's profile lifts every foot to the body-frame transfer height (-10 in on the OSU
//!   Hexapod: 8 in above flat ground at the normalized height) and runs SpecialSection at the
//!   slower sequence rates, as the listing.
//! * The default profile lifts a foot `gait.step_height_m` above the ground point it left, and
//!   runs SpecialSection at the Dual Tripod rates and the same height: the transfer is short
//!   enough for the full stick in every direction, and the velocity governor
//!   ([`crate::velocity_governor`]) keeps the stick within what it can follow.

use hexapod_vehicle::{GaitProfile, VehicleConfig};
use nalgebra::Point2;

use crate::foot::Foot;
use crate::ground_plane::GroundPlane;

/// The default profile's foot rises straight up off the ground for this fraction of the step
/// height, then sets off for its foothold while it rises the rest.
pub const LIFT_CLEAR_FRACTION: f64 = 0.5;

/// The transfer rates of one sequence, m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferRates {
    /// Rising.
    pub lift_m_s: f64,
    /// Moving to the foothold.
    pub return_m_s: f64,
    /// Descending.
    pub place_m_s: f64,
}

/// Where a transfer foot bound for `foothold_xy` rises to: its body-frame z. In the default
/// profile, `step_height_m` (the operator's, [`crate::context::Context::step_height_m`]) above
/// the higher of the ground it left and the ground at the foothold as the support feet's plane
/// has it (uphill the foothold is the higher).
pub fn lift_target_z_m(
    profile: GaitProfile,
    foot: &Foot,
    foothold_xy: &Point2<f64>,
    ground: Option<&GroundPlane>,
    cfg: &VehicleConfig,
    step_height_m: f64,
) -> f64 {
    let g = &cfg.geometry;
    match profile {
        GaitProfile::Seed => g.transfer_height_m,
        GaitProfile::Governed => {
            let ahead = ground.map_or(foot.lift_from_z_m, |p| p.z_at(foothold_xy));
            (foot.lift_from_z_m.max(ahead) + step_height_m).min(g.foot_z_max_m)
        }
    }
}

/// Dual Tripod's transfer rates (both profiles).
pub fn dual_tripod_rates(cfg: &VehicleConfig) -> TransferRates {
    let r = &cfg.rates;
    TransferRates {
        lift_m_s: r.dual_tripod_lift_m_s,
        return_m_s: r.dual_tripod_return_m_s,
        place_m_s: r.dual_tripod_place_m_s,
    }
}

/// SpecialSection's: the sequence rates in the seed's profile, Dual Tripod's in the default.
pub fn special_section_rates(profile: GaitProfile, cfg: &VehicleConfig) -> TransferRates {
    let r = &cfg.rates;
    match profile {
        GaitProfile::Seed => TransferRates {
            lift_m_s: r.sequence_lift_m_s,
            return_m_s: r.sequence_return_m_s,
            place_m_s: r.sequence_place_m_s,
        },
        GaitProfile::Governed => dual_tripod_rates(cfg),
    }
}
