//! The 3D scene of one tick (`/scene`, `foxglove.SceneUpdate`), in the body frame `base_link`:
//! the display's model ([`hexapod_display::TopView`], the seed's Figure 5.3) lifted into 3D, and
//! the legs from the measured joints.
//!
//! Entities, each replaced every update: `body` (a box through the hips), `legs` (a line per leg
//! through its joints), `feet` (a sphere per foot, support and transfer in two colours, the
//! tick's metadata on the entity), `critical` (a box around each critical foot),
//! `support_polygon` and `predicted_polygon` (closed lines through the feet), `cg` (the CG's
//! projection onto the support plane), `energy_levels` (a segment across each support edge, its
//! length the edge's Energy Stability Level) and, in Body Stabilization, `osp`.

use foxglove::messages::{
    Color, CubePrimitive, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3, line_primitive::Type as LineType,
};
use hexapod_display::TopView;
use hexapod_ipc_types::{Feedback, Plan};
use hexapod_vehicle::kinematics::JointPositions;
use hexapod_vehicle::urdf::{BASE_LINK, chain_body_m};
use hexapod_vehicle::{LegId, Vehicle};

/// Support feet.
pub const SUPPORT: Color = rgba(0.95, 0.95, 0.95, 1.0);
/// Feet in transfer.
pub const TRANSFER: Color = rgba(0.23, 0.56, 0.92, 1.0);
/// Critical-foot boxes.
const CRITICAL: Color = rgba(0.9, 0.9, 0.06, 0.8);
/// The present support polygon.
const SUPPORT_POLYGON: Color = rgba(0.07, 0.66, 0.8, 1.0);
/// The predicted one.
const PREDICTED_POLYGON: Color = rgba(0.95, 0.3, 0.3, 1.0);
/// Legs and body.
const LEG: Color = rgba(0.7, 0.7, 0.75, 1.0);
/// See [`LEG`].
const BODY: Color = rgba(0.4, 0.45, 0.55, 0.6);
/// A positive and a negative energy level.
const LEVEL_POSITIVE: Color = rgba(0.05, 0.74, 0.47, 1.0);
/// See [`LEVEL_POSITIVE`].
const LEVEL_NEGATIVE: Color = rgba(0.8, 0.19, 0.19, 1.0);
/// The OSP marker.
const OSP: Color = rgba(0.74, 0.25, 0.74, 1.0);

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// Sphere diameter of a foot, m.
const FOOT_SIZE_M: f64 = 0.06;

fn point(p: [f64; 3]) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn at(p: [f64; 3]) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 {
            x: p[0],
            y: p[1],
            z: p[2],
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    })
}

fn cube(size: f64, p: [f64; 3], color: Color) -> CubePrimitive {
    CubePrimitive {
        pose: at(p),
        size: Some(Vector3 {
            x: size,
            y: size,
            z: size,
        }),
        color: Some(color),
    }
}

fn sphere(size: f64, p: [f64; 3], color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: at(p),
        size: Some(Vector3 {
            x: size,
            y: size,
            z: size,
        }),
        color: Some(color),
    }
}

fn line(kind: LineType, points: Vec<Point3>, thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: at([0.0; 3]),
        thickness,
        scale_invariant: true,
        points,
        color: Some(color),
        ..LinePrimitive::default()
    }
}

/// The scene of one tick: the plan (and its feedback's joints and attitude) as the operator
/// sees it.
pub fn scene(vehicle: &Vehicle, plan: &Plan, feedback: &Feedback, stamp: Timestamp) -> SceneUpdate {
    let view = TopView::new(vehicle, plan, feedback);
    let entity = |id: &str| SceneEntity {
        timestamp: Some(stamp),
        frame_id: BASE_LINK.to_owned(),
        id: id.to_owned(),
        frame_locked: true,
        metadata: vec![KeyValuePair {
            key: "tick".to_owned(),
            value: plan.stamp.tick.to_string(),
        }],
        ..SceneEntity::default()
    };
    let foot = |i: usize| view.feet[i].pos_body_m;
    let support_z = {
        let z: Vec<f64> = view
            .feet
            .iter()
            .filter(|f| f.support)
            .map(|f| f.pos_body_m[2])
            .collect();
        if z.is_empty() {
            -vehicle.config().geometry.normalized_body_height_m
        } else {
            z.iter().sum::<f64>() / z.len() as f64
        }
    };
    // A closed line through the feet of `legs` (none under three), as one entity.
    let polygon = |id: &str, legs: &[usize], thickness: f64, color: Color| {
        let mut e = entity(id);
        if legs.len() >= 3 {
            let points = legs.iter().map(|&i| point(foot(i))).collect();
            e.lines
                .push(line(LineType::LineLoop, points, thickness, color));
        }
        e
    };
    let hips: Vec<[f64; 3]> = LegId::ALL
        .iter()
        .map(|&l| {
            let c = chain_body_m(vehicle, l, &JointPositions(nalgebra::Vector3::zeros()));
            [c[0].x, c[0].y, c[0].z]
        })
        .collect();
    let (len, wid) = hips.iter().fold((0.0f64, 0.0f64), |(l, w), h| {
        (l.max(h[0].abs()), w.max(h[1].abs()))
    });

    let mut body = entity("body");
    body.cubes.push(CubePrimitive {
        pose: at([0.0; 3]),
        size: Some(Vector3 {
            x: 2.0 * len,
            y: 2.0 * wid,
            z: 0.2 * wid,
        }),
        color: Some(BODY),
    });

    let mut legs = entity("legs");
    for leg in LegId::ALL {
        let q = JointPositions(feedback.joint_position[leg.index()].into());
        let chain = chain_body_m(vehicle, leg, &q);
        legs.lines.push(line(
            LineType::LineStrip,
            chain.iter().map(|p| point([p.x, p.y, p.z])).collect(),
            4.0,
            LEG,
        ));
    }

    let mut feet = entity("feet");
    let mut critical = entity("critical");
    for (i, f) in view.feet.iter().enumerate() {
        feet.spheres.push(sphere(
            FOOT_SIZE_M,
            foot(i),
            if f.support { SUPPORT } else { TRANSFER },
        ));
        if f.critical {
            critical
                .cubes
                .push(cube(2.0 * FOOT_SIZE_M, foot(i), CRITICAL));
        }
    }

    let support = polygon(
        "support_polygon",
        &view.support_polygon,
        3.0,
        SUPPORT_POLYGON,
    );
    let predicted = polygon(
        "predicted_polygon",
        &view.predicted_polygon,
        2.0,
        PREDICTED_POLYGON,
    );

    let mut cg = entity("cg");
    cg.lines.push(line(
        LineType::LineStrip,
        vec![point([0.0; 3]), point([0.0, 0.0, support_z])],
        1.0,
        SUPPORT,
    ));
    cg.cubes.push(cube(0.04, [0.0, 0.0, support_z], SUPPORT));

    let mut levels = entity("energy_levels");
    for e in &view.edges {
        let (a, b) = view.level_segment(e);
        levels.lines.push(line(
            LineType::LineStrip,
            vec![
                point([a[0], a[1], support_z]),
                point([b[0], b[1], support_z]),
            ],
            4.0,
            if e.energy_level_m >= 0.0 {
                LEVEL_POSITIVE
            } else {
                LEVEL_NEGATIVE
            },
        ));
    }

    let mut entities = vec![body, legs, feet, critical, support, predicted, cg, levels];
    let mut osp = entity("osp");
    if let Some([a, b]) = view.osp_ab_m {
        osp.spheres.push(sphere(0.05, [a, b, support_z], OSP));
    }
    entities.push(osp);
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_ipc_types::{FootPlan, Phase, Vec3};
    use hexapod_vehicle::bundled_vehicles_dir;

    #[test]
    fn the_scene_holds_six_feet_and_the_support_polygon_through_the_support_feet() {
        let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
        let support = [true, false, false, true, true, false];
        let mut plan = Plan {
            mode: b'D',
            boundary_count: 3,
            boundary_legs: [0, 4, 3, 0, 0, 0],
            critical_feet: 0b11001,
            ..Plan::default()
        };
        for (i, leg) in LegId::ALL.iter().enumerate() {
            let p = v.stance_foot_body_m(*leg);
            plan.feet[i] = FootPlan {
                desired_pos_body_m: Vec3 {
                    x: p.x,
                    y: p.y,
                    z: if support[i] { p.z } else { p.z + 0.1 },
                },
                phase: if support[i] {
                    Phase::Support
                } else {
                    Phase::Transfer
                } as u8,
                ..FootPlan::default()
            };
        }
        let s = scene(&v, &plan, &Feedback::default(), Timestamp::new(1, 0));
        let get = |id: &str| {
            s.entities
                .iter()
                .find(|e| e.id == id)
                .unwrap_or_else(|| panic!("{id}"))
        };
        let feet = &get("feet").spheres;
        assert_eq!(feet.len(), 6);
        assert_eq!(feet.iter().filter(|f| f.color == Some(SUPPORT)).count(), 3);
        let poly = &get("support_polygon").lines[0].points;
        assert_eq!(poly.len(), 3);
        for p in poly {
            let i = (0..6)
                .find(|&i| {
                    let f = plan.feet[i].desired_pos_body_m;
                    (f.x - p.x).abs() < 1e-12 && (f.y - p.y).abs() < 1e-12
                })
                .unwrap_or_else(|| panic!("{p:?} is no foot"));
            assert!(support[i], "vertex at foot {}", i + 1);
        }
        assert_eq!(get("critical").cubes.len(), 3);
        assert_eq!(get("legs").lines.len(), 6);
        assert!(get("osp").spheres.is_empty(), "no OSP outside mode O");
    }
}
