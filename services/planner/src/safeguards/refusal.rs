//! What a refusal was about: the foot and the reason behind the operator's CRITICAL and
//! KINEMATIC LIMIT (the seed shows the bare word, L1447-1461; the Plan carries which foot and
//! why, so that the console can name them: "CRITICAL: foot 2, lifting it leaves 61 mm < 76 mm").

use hexapod_vehicle::LegId;

use crate::safeguards::kinematic_limits::KinematicLimit;

/// One tick's refusal of a foot motion.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    /// CRITICAL: the selected support foot may not be lifted.
    Critical {
        /// The foot.
        leg: LegId,
        /// The static margin the other support feet would leave (None: no support area).
        margin_m: Option<f64>,
    },
    /// KINEMATIC LIMIT: the foot is held at a limit the body could not take over.
    Kinematic {
        /// The foot.
        leg: LegId,
        /// Which limit.
        limit: KinematicLimit,
    },
}
