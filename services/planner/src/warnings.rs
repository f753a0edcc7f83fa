//! Warnings a plan carries to the operator (seed L1447-1461, AX 11.4), as a bit set so the plan
//! stays fixed-size.

use hexapod_vehicle::LegId;

/// A set of warnings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Warnings(pub u32);

impl Warnings {
    /// Tripod Initialize was asked for before Normalize Body ("Body must first be normalized").
    pub const NOT_NORMALIZED: u32 = 1 << 0;
    /// A SpecialSection (forced tripod interchange with the body stopped) is running.
    pub const SPECIAL_SECTION: u32 = 1 << 1;
    /// Body Stabilization stopped early: a support foot would have left its reach cylinder.
    pub const BODY_LIMIT: u32 = 1 << 2;
    /// First bit of the per-leg "descending foot found no ground by the lower z limit" bits.
    const NO_GROUND_LEG0: u32 = 8;

    /// Sets a flag.
    pub fn set(&mut self, flag: u32) {
        self.0 |= flag;
    }

    /// Whether a flag is set.
    pub fn has(&self, flag: u32) -> bool {
        self.0 & flag != 0
    }

    /// The "no ground" bit of a leg.
    pub fn no_ground(leg: LegId) -> u32 {
        1 << (Self::NO_GROUND_LEG0 + leg.index() as u32)
    }
}
