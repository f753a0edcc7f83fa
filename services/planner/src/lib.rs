//! The locomotion planner of the hexapod control stack (Messuri 1985).
//!
//! One deterministic [`Planner::step`] per tick turns the vehicle's feedback and the operator's
//! command into a [`Plan`]: per-foot phases, desired positions and rates, body rates, stability
//! margins and warnings.
//!
//! * [`mode`]: modes, the operator command, the mode sequencer (AX 4.4).
//! * [`modes`]: what each mode does in a tick: Dual Tripod and its SpecialSection (Close
//!   Maneuvering), the N and I sequences, Body Stabilization (O), Manual Tripod (M) and
//!   Individual Foot Control (F, L, A).
//! * [`safeguards`]: what Precision Footing refuses: kinematic limits, AT-LIMIT, UNSTABLE and
//!   the critical feet.
//! * [`foot`]: per-foot state, the Relative/Absolute foot-rate mixing (AX 3.5, 10.1), and the
//!   foot moves the modes share (foothold, descend).
//! * [`foothold`]: PlacePointCalculated (eqs. 4.83-4.90).
//! * [`foothold_search`]: the searching reflex: another foothold for a foot that finds no
//!   ground.
//! * [`gait`]: the gait profile's heights and rates (seed or default).
//! * [`velocity_governor`]: the default profile's limit on the stick.
//! * [`ground_plane`]: the support feet's plane (body height, the ground at a foothold).
//! * [`body_servo`]: attitude and height feedback on the body rates.
//! * [`slope_attitude`]: the attitude the body holds on a slope its legs cannot level on.
//! * [`body_accommodation`]: Body Accommodation (AX 8.1-8.2).
//! * [`stability`]: ESM, OSP, Level Energy Curves (seed section 5.4.2).
//! * [`ipc`]: conversions to and from the graph's messages.
//! * [`tick`]: the service tick: which Feedback is planned with which Command, and the fallback.
//!
//! Dependencies run one way: `modes` use `safeguards`, `foot`, `foothold` and `stability`;
//! `safeguards` use `foot`; `foot` uses neither.

pub mod body_accommodation;
pub mod body_servo;
pub mod checkpoint;
pub mod context;
pub mod drive_lead;
pub mod foot;
pub mod foothold;
pub mod foothold_search;
pub mod gait;
pub mod ground_plane;
pub mod ipc;
pub mod mode;
pub mod modes;
mod planner;
pub mod rough_ground;
pub mod safeguards;
pub mod slope_attitude;
pub mod stability;
pub mod task;
pub mod tick;
pub mod velocity_governor;

/// The Plan's warning bits (the message contract, so they live with the messages).
pub use hexapod_ipc_types::Warnings;
pub use mode::{Command, ManualSub, Mode};
pub use planner::{BoundaryEdge, BoundaryEdges, FootPlan, Odometry, Plan, Planner, PlannerState};
