//! Frames, leg numbering and the two tripods.
//!
//! The body frame has its origin at the body centre (taken as the CG), X forward, Y left, Z up
//! (REP 103). This is the frame of the seed's listing ("NOTE: for ASV-84, z-axis is upward",
//! seed L6623), not the Z-down frame of its prose (L485-490); see docs/decisions.md, "Global".

use core::fmt;

/// Number of legs of every supported vehicle.
pub const LEG_COUNT: usize = 6;

/// One of the six legs: 1 left front, 2 right front, 3 left middle, 4 right middle,
/// 5 left rear, 6 right rear (seed L485; equilibrium table L2512-2517). Odd legs are on the left.
#[derive(
    serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash,
)]
pub struct LegId(u8);

impl LegId {
    /// All six legs in numeric order.
    pub const ALL: [LegId; LEG_COUNT] =
        [LegId(1), LegId(2), LegId(3), LegId(4), LegId(5), LegId(6)];

    /// The leg with the seed's number `n` (1..=6), or `None`.
    pub const fn new(n: u8) -> Option<LegId> {
        if n >= 1 && n as usize <= LEG_COUNT {
            Some(LegId(n))
        } else {
            None
        }
    }

    /// The leg whose zero-based array index is `i` (0..=5), or `None`.
    pub const fn from_index(i: usize) -> Option<LegId> {
        if i < LEG_COUNT {
            Some(LegId(i as u8 + 1))
        } else {
            None
        }
    }

    /// The seed's leg number, 1..=6.
    pub const fn number(self) -> u8 {
        self.0
    }

    /// Zero-based index for per-leg arrays.
    pub const fn index(self) -> usize {
        self.0 as usize - 1
    }

    /// Which side of the body the leg is on.
    pub const fn side(self) -> Side {
        if self.0 % 2 == 1 {
            Side::Left
        } else {
            Side::Right
        }
    }

    /// The tripod this leg belongs to.
    pub const fn tripod(self) -> Tripod {
        match self.0 {
            1 | 4 | 5 => Tripod::A,
            _ => Tripod::B,
        }
    }
}

impl fmt::Display for LegId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "leg {}", self.0)
    }
}

/// Body side of a leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// +Y side (odd legs).
    Left,
    /// -Y side (even legs).
    Right,
}

impl Side {
    /// +1 for left, -1 for right: the sign of the body-frame Y of that side's hips and feet.
    pub const fn y_sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// The two alternating tripods of the Dual Tripod gait.
///
/// A = {1, 4, 5} is the listing's `Left` group, B = {2, 3, 6} its `Right` group (seed L1409;
/// code L4889-4893, L5182-5199). Tripod Initialize leaves A supporting (L4632-4637).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tripod {
    /// Legs 1, 4, 5 (the listing's `Left`).
    A,
    /// Legs 2, 3, 6 (the listing's `Right`).
    B,
}

impl Tripod {
    /// The three legs of this tripod, in numeric order.
    pub const fn legs(self) -> [LegId; 3] {
        match self {
            Tripod::A => [LegId(1), LegId(4), LegId(5)],
            Tripod::B => [LegId(2), LegId(3), LegId(6)],
        }
    }

    /// The other tripod.
    pub const fn other(self) -> Tripod {
        match self {
            Tripod::A => Tripod::B,
            Tripod::B => Tripod::A,
        }
    }

    /// Whether `leg` belongs to this tripod.
    pub fn contains(self, leg: LegId) -> bool {
        leg.tripod() == self
    }
}

/// Vertex order of the support polygon, counter-clockwise seen from above: 1, 3, 5, 6, 4, 2
/// (K = 1..6 -> foot 2K-1 for K <= 3, else 14-2K; seed L6154-6157, L7047-7053).
pub const POLYGON_ORDER: [LegId; LEG_COUNT] =
    [LegId(1), LegId(3), LegId(5), LegId(6), LegId(4), LegId(2)];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbering_round_trips_and_rejects_out_of_range() {
        for (i, leg) in LegId::ALL.iter().enumerate() {
            assert_eq!(leg.index(), i);
            assert_eq!(LegId::from_index(i), Some(*leg));
            assert_eq!(LegId::new(leg.number()), Some(*leg));
        }
        assert_eq!(LegId::new(0), None);
        assert_eq!(LegId::new(7), None);
        assert_eq!(LegId::from_index(6), None);
    }

    #[test]
    fn odd_legs_are_left() {
        let left: Vec<u8> = LegId::ALL
            .iter()
            .filter(|l| l.side() == Side::Left)
            .map(|l| l.number())
            .collect();
        assert_eq!(left, vec![1, 3, 5]);
    }

    #[test]
    fn tripods_partition_the_legs() {
        assert_eq!(Tripod::A.legs().map(LegId::number), [1, 4, 5]);
        assert_eq!(Tripod::B.legs().map(LegId::number), [2, 3, 6]);
        for leg in LegId::ALL {
            assert!(leg.tripod().contains(leg));
            assert!(!leg.tripod().other().contains(leg));
        }
    }

    #[test]
    fn polygon_order_is_the_listing_formula() {
        let formula: Vec<u8> = (1..=6u8)
            .map(|k| if k <= 3 { 2 * k - 1 } else { 14 - 2 * k })
            .collect();
        assert_eq!(POLYGON_ORDER.map(LegId::number).to_vec(), formula);
    }
}
