//! The Precision Footing safeguards (seed section 5.2, AX 7-8): each refuses or limits a motion
//! and raises its warning.
//!
//! * [`kinematic_limits`]: KINEMATIC LIMIT, a foot at its reach or joint limits.
//! * [`at_limit`]: AT-LIMIT, a body motion that would take a support foot out of reach.
//! * [`unstable`]: UNSTABLE, a motion that would take the static margin below the threshold.
//! * [`critical_feet`]: CRITICAL, the feet whose lifting would leave the vehicle unstable.
//! * [`tip_ahead`]: the Dual Tripod's tripod that would not carry the body is not lifted.
//! * [`refusal`]: which foot a CRITICAL or KINEMATIC LIMIT was about, and why.

pub mod at_limit;
pub mod critical_feet;
pub mod kinematic_limits;
pub mod refusal;
pub mod tip_ahead;
pub mod unstable;
