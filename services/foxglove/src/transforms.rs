//! The frames of the scene (`/tf`): `world` to `base_link` (the body), from the simulator's
//! truth when there is one and from the plan's dead reckoning otherwise, and `base_link` to
//! each `legN_foot_desired` at the plan's desired foot position (the URDF's own `legN_foot` follows
//! the measured joints).

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use hexapod_ipc_types::{Plan, Truth};
use hexapod_vehicle::LegId;
use nalgebra::{Rotation3, UnitQuaternion};

/// The fixed frame.
pub const WORLD: &str = "world";

/// A foot's frame.
pub fn foot_frame(leg: LegId) -> String {
    format!("leg{}_foot_desired", leg.number())
}

/// A rotation as Foxglove's quaternion.
pub fn quaternion(r: &Rotation3<f64>) -> Quaternion {
    let q = UnitQuaternion::from_rotation_matrix(r);
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// The body's pose in the world: position and rotation (roll, pitch, yaw as the simulator
/// composes them), from truth, else the plan's odometry at `body_height_m`.
pub fn body_pose(
    plan: &Plan,
    truth: Option<&Truth>,
    body_height_m: f64,
) -> (Vector3, Rotation3<f64>) {
    match truth {
        Some(t) => (
            Vector3 {
                x: t.position_world_m.x,
                y: t.position_world_m.y,
                z: t.position_world_m.z,
            },
            Rotation3::from_euler_angles(t.roll_rad, t.pitch_rad, t.yaw_rad),
        ),
        None => (
            Vector3 {
                x: plan.odometry.x,
                y: plan.odometry.y,
                z: body_height_m,
            },
            Rotation3::from_euler_angles(0.0, 0.0, plan.odometry.z),
        ),
    }
}

/// The transforms of one tick.
pub fn transforms(
    plan: &Plan,
    truth: Option<&Truth>,
    body_height_m: f64,
    stamp: Timestamp,
) -> FrameTransforms {
    let (position, rotation) = body_pose(plan, truth, body_height_m);
    let mut out = vec![FrameTransform {
        timestamp: Some(stamp),
        parent_frame_id: WORLD.to_owned(),
        child_frame_id: hexapod_vehicle::urdf::BASE_LINK.to_owned(),
        translation: Some(position),
        rotation: Some(quaternion(&rotation)),
    }];
    out.extend(LegId::ALL.iter().map(|&leg| {
        let p = plan.feet[leg.index()].desired_pos_body_m;
        FrameTransform {
            timestamp: Some(stamp),
            parent_frame_id: hexapod_vehicle::urdf::BASE_LINK.to_owned(),
            child_frame_id: foot_frame(leg),
            translation: Some(Vector3 {
                x: p.x,
                y: p.y,
                z: p.z,
            }),
            rotation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }
    }));
    FrameTransforms { transforms: out }
}
