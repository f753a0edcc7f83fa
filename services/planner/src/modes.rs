//! The modes' tick logic, one module per mode of the listing (seed chapters 4-5, AX 5-9).

pub mod body_stabilization;
pub mod dual_tripod;
pub mod foot_control;
pub mod manual_tripod;
pub mod normalize_body;
pub mod special_section;
pub mod tripod_initialize;
