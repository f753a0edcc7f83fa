//! Vehicle models for the hexapod control stack: the OSU Hexapod and the Adaptive Suspension
//! Vehicle of Messuri (1985), read from TOML (`configs/vehicles/*.toml`).
//!
//! * [`config`]: the vehicle file and its validation.
//! * [`frames`]: body frame, leg numbering, tripods, polygon vertex order.
//! * [`kinematics`]: the leg trait with the arthropod and pantograph legs (FK, IK, Jacobian).
//! * [`reach`]: the reach cylinder of each foot.
//! * [`urdf`]: the vehicle as a URDF robot description, and the legs as chains of joint points.
//! * [`body_motion`]: body motion on an arc and the motion of support feet (eqs. 4.15-4.36).
//! * [`polygon`]: support polygon (convex hull) and static stability margins.
//! * [`walk_limits`]: the Dual Tripod's rates derived from the legs (`full_stick = "derived"`),
//!   and [`stick_envelope`]: what a full stick then asks for in any direction.
//! * [`data_link`]: drive codes, 10-bit feedback scales and the serial frames, shared by both
//!   ends of the link.
//!
//! The crate does no I/O besides reading the vehicle file, and depends on no other crate of the
//! workspace. Units are SI, frames are named in identifiers (`foot_pos_body_m`).

pub mod body_motion;
pub mod config;
pub mod config_file;
pub mod data_link;
pub mod few;
pub mod frames;
pub mod kinematics;
mod model;
pub mod polygon;
pub mod reach;
pub mod stick_envelope;
pub mod urdf;
pub mod walk_limits;

pub use config::{
    CollisionShape, ConfigError, FootholdRule, FullStick, Gait, GaitProfile, SpecialSectionRule,
    StepHeightRange, VehicleConfig, with_gait_profile,
};
pub use frames::{LEG_COUNT, LegId, POLYGON_ORDER, Side, Tripod};
pub use kinematics::{
    JointLimits, JointPositions, JointRates, KinematicsError, Leg, LegKinematics,
};
pub use model::{GRAVITY_M_S2, Vehicle};
pub use reach::ReachCylinder;

/// Directory of the vehicle files shipped with the workspace (`configs/vehicles`).
pub fn bundled_vehicles_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/vehicles")
}
