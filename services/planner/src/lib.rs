//! The locomotion planner of the hexapod control stack (Messuri 1985).
//!
//! One deterministic [`Planner::step`] per tick turns the vehicle's feedback and the operator's
//! command into a [`Plan`]: per-foot phases, desired positions and rates, body rates, stability
//! margins and warnings.
//!
//! * [`mode`]: modes, the operator command, the mode sequencer (AX 4.4).
//! * [`foot`]: per-foot state and the Relative/Absolute foot-rate mixing (AX 3.5, 10.1).
//! * [`body_servo`]: attitude and height feedback on the body rates.
//! * [`foothold`]: PlacePointCalculated (eqs. 4.83-4.90).
//! * [`dual_tripod`], [`special_section`]: Close Maneuvering (seed chapter 4, AX 5).
//! * [`normalize_body`], [`tripod_initialize`]: the N and I sequences (AX 9).
//! * [`body_stabilization`]: Body Stabilization to the OSP (mode O, AX 8.6).
//! * [`manual_tripod`], [`foot_control`]: Precision Footing, modes M, F, L, A (AX 6-7), with
//!   [`kinematic_limits`], [`body_accommodation`] (AX 8.1-8.2), [`body_limit`] (AT-LIMIT),
//!   [`body_stability`] (UNSTABLE) and [`critical_feet`] (CRITICAL).
//! * [`critical_feet`]: DetermineCriticalFeet (AX 7.5).
//! * [`ipc`]: conversions to and from the graph's messages.
//! * [`tick`]: the service tick: which Feedback is planned with which Command, and the fallback.
//! * [`stability`]: ESM, OSP, Level Energy Curves (seed section 5.4.2).

pub mod body_accommodation;
pub mod body_limit;
pub mod body_servo;
pub mod body_stability;
pub mod body_stabilization;
pub mod context;
pub mod critical_feet;
pub mod dual_tripod;
pub mod foot;
pub mod foot_control;
pub mod foothold;
pub mod ipc;
pub mod kinematic_limits;
pub mod manual_tripod;
pub mod mode;
pub mod normalize_body;
mod planner;
pub mod special_section;
pub mod stability;
pub mod tick;
pub mod tripod_initialize;

/// The Plan's warning bits (the message contract, so they live with the messages).
pub use hexapod_ipc_types::Warnings;
pub use mode::{Command, ManualSub, Mode};
pub use planner::{BoundaryEdge, BoundaryEdges, FootPlan, Odometry, Plan, Planner, PlannerState};
