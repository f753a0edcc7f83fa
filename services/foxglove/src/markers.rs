//! A scene as ROS 2 markers (`visualization_msgs/msg/MarkerArray`), the type Foxglove's 3D panel
//! and RViz draw from a ROS 2 recording: the scene is built once ([`crate::scene`],
//! [`crate::terrain`]) in Foxglove's primitives and written here as markers.
//!
//! Each entity is a namespace (`ns` = the entity's id), its primitives markers in it, numbered
//! in order, and as few as draw it: its spheres of one size as one `SPHERE_LIST` and its cubes
//! of one size as one `CUBE_LIST` (each point its own colour), its lines as one `LINE_LIST` when
//! it has several of one width (a lone line stays a `LINE_STRIP`, a polygon one closed strip).
//! A tick's scene is then a dozen markers, not fifty (a marker carries some 250 bytes of fields
//! before its points): recordings a third the size, and as many fewer chunks. A tick's scene
//! begins with one `DELETEALL`, as a `SceneUpdate` replaces its entities: a critical-foot box that
//! is gone this tick is gone from the view. The terrain goes on a topic of its own
//! (`/terrain`), which that `DELETEALL` leaves alone. The tick is drawn as a label over the body
//! (`ns` `tick`), where a reader finds it too.
//!
//! Foxglove draws a line's thickness in pixels when it is scale-invariant; a marker's line
//! width is in metres, [`LINE_M_PER_PX`] of them per pixel. A cone or frustum (a cylinder whose
//! top is narrower: the rocks) has no marker type and is written as a triangle list.

use foxglove::messages::{
    Color, CylinderPrimitive, LinePrimitive, Pose, SceneEntity, SceneUpdate,
    line_primitive::Type as LineType,
};

use crate::ros_std::Ros2Writer;

/// A marker's line width per pixel of Foxglove's scale-invariant thickness, m.
pub const LINE_M_PER_PX: f64 = 0.004;
/// The height of the tick label's letters, m.
const LABEL_M: f64 = 0.05;
/// Sides of a frustum's triangle list.
const FRUSTUM_SIDES: usize = 16;

/// Marker types (visualization_msgs/Marker).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
enum Kind {
    Cube = 1,
    Sphere = 2,
    Cylinder = 3,
    LineStrip = 4,
    LineList = 5,
    CubeList = 6,
    SphereList = 7,
    TextViewFacing = 9,
    TriangleList = 11,
}

/// Marker actions.
const ADD: i32 = 0;
const DELETEALL: i32 = 3;

/// One marker's content.
struct Marker<'a> {
    kind: Kind,
    pose: Option<&'a Pose>,
    scale: [f64; 3],
    color: Option<&'a Color>,
    points: Vec<[f64; 3]>,
    /// A colour per point (the lists), or none.
    colors: Vec<[f64; 4]>,
    text: String,
}

fn rgba(c: Option<&Color>) -> [f64; 4] {
    c.map_or([1.0; 4], |c| [c.r, c.g, c.b, c.a])
}

/// How a scene's markers begin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replace {
    /// With a `DELETEALL`: the update replaces everything of its topic (a tick's scene).
    All,
    /// As they are (the terrain, sent once and again with the same ids).
    Same,
}

/// Where a marker goes: its entity's stamp, frame and lock, under a namespace.
#[derive(Clone, Copy)]
struct Ns<'a> {
    stamp_ns: u64,
    frame_id: &'a str,
    frame_locked: bool,
    ns: &'a str,
}

impl<'a> Ns<'a> {
    /// An entity's own namespace.
    fn of(e: &'a SceneEntity) -> Ns<'a> {
        Ns {
            stamp_ns: e.timestamp.map_or(0, |s| s.total_nanos()),
            frame_id: &e.frame_id,
            frame_locked: e.frame_locked,
            ns: &e.id,
        }
    }
}

fn write_marker(w: &mut Ros2Writer, e: Ns<'_>, id: i32, action: i32, m: &Marker) {
    w.header(e.stamp_ns, e.frame_id);
    w.string(e.ns);
    w.i32(id);
    w.i32(m.kind as i32);
    w.i32(action);
    let (p, q) = m.pose.map_or(([0.0; 3], [0.0, 0.0, 0.0, 1.0]), |pose| {
        let p = pose.position.unwrap_or_default();
        let q = pose
            .orientation
            .map_or([0.0, 0.0, 0.0, 1.0], |q| [q.x, q.y, q.z, q.w]);
        ([p.x, p.y, p.z], q)
    });
    for x in p.into_iter().chain(q).chain(m.scale) {
        w.f64(x);
    }
    for x in rgba(m.color) {
        w.f32(x as f32);
    }
    // lifetime 0: until replaced.
    w.time(0);
    w.u8(u8::from(e.frame_locked));
    w.u32(m.points.len() as u32);
    for p in &m.points {
        for &x in p {
            w.f64(x);
        }
    }
    w.u32(m.colors.len() as u32);
    for c in &m.colors {
        for &x in c {
            w.f32(x as f32);
        }
    }
    // texture_resource, texture (header, format, data), uv_coordinates.
    w.string("");
    w.header(0, "");
    w.string("");
    w.u32(0);
    w.u32(0);
    w.string(&m.text);
    // mesh_resource, mesh_file (filename, data), mesh_use_embedded_materials.
    w.string("");
    w.string("");
    w.u32(0);
    w.u8(0);
}

fn size(v: Option<foxglove::messages::Vector3>) -> [f64; 3] {
    v.map_or([0.0; 3], |v| [v.x, v.y, v.z])
}

fn line(l: &LinePrimitive) -> Marker<'_> {
    let mut points: Vec<[f64; 3]> = l.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let kind = match LineType::try_from(l.r#type) {
        Ok(LineType::LineList) => Kind::LineList,
        Ok(LineType::LineLoop) => {
            if let Some(&first) = points.first() {
                points.push(first);
            }
            Kind::LineStrip
        }
        _ => Kind::LineStrip,
    };
    let width_m = if l.scale_invariant {
        l.thickness * LINE_M_PER_PX
    } else {
        l.thickness
    };
    Marker {
        kind,
        pose: l.pose.as_ref(),
        scale: [width_m, 0.0, 0.0],
        color: l.color.as_ref(),
        points,
        colors: Vec::new(),
        text: String::new(),
    }
}

/// A cylinder, or a frustum as triangles about its pose (its axis along the pose's z).
fn cylinder(c: &CylinderPrimitive) -> Marker<'_> {
    let [sx, sy, sz] = size(c.size);
    if c.top_scale == 1.0 && c.bottom_scale == 1.0 {
        return Marker {
            kind: Kind::Cylinder,
            pose: c.pose.as_ref(),
            scale: [sx, sy, sz],
            color: c.color.as_ref(),
            points: Vec::new(),
            colors: Vec::new(),
            text: String::new(),
        };
    }
    let ring = |scale: f64, z: f64, k: usize| {
        let a = std::f64::consts::TAU * k as f64 / FRUSTUM_SIDES as f64;
        [scale * sx / 2.0 * a.cos(), scale * sy / 2.0 * a.sin(), z]
    };
    let (bottom, top) = (-sz / 2.0, sz / 2.0);
    let mut points = Vec::with_capacity(FRUSTUM_SIDES * 12);
    for k in 0..FRUSTUM_SIDES {
        let (b0, b1) = (
            ring(c.bottom_scale, bottom, k),
            ring(c.bottom_scale, bottom, k + 1),
        );
        let (t0, t1) = (ring(c.top_scale, top, k), ring(c.top_scale, top, k + 1));
        // The side as two triangles, then the top's and the bottom's slices.
        points.extend([b0, b1, t1, b0, t1, t0]);
        points.extend([[0.0, 0.0, top], t0, t1, [0.0, 0.0, bottom], b1, b0]);
    }
    Marker {
        kind: Kind::TriangleList,
        pose: c.pose.as_ref(),
        scale: [1.0; 3],
        color: c.color.as_ref(),
        points,
        colors: Vec::new(),
        text: String::new(),
    }
}

fn solid<'a>(
    kind: Kind,
    pose: &'a Option<Pose>,
    s: Option<foxglove::messages::Vector3>,
    color: &'a Option<Color>,
) -> Marker<'a> {
    Marker {
        kind,
        pose: pose.as_ref(),
        scale: size(s),
        color: color.as_ref(),
        points: Vec::new(),
        colors: Vec::new(),
        text: String::new(),
    }
}

/// The position of a primitive's pose, and whether the pose turns nothing (a list's points
/// share the marker's orientation).
fn at(pose: &Option<Pose>) -> ([f64; 3], bool) {
    let p = pose.as_ref().and_then(|p| p.position).unwrap_or_default();
    let level = pose
        .as_ref()
        .and_then(|p| p.orientation)
        .is_none_or(|q| q.x == 0.0 && q.y == 0.0 && q.z == 0.0);
    ([p.x, p.y, p.z], level)
}

/// Solids of one kind as one list marker when they share a size and none is turned, else one
/// marker each.
fn solids<'a>(
    out: &mut Vec<Marker<'a>>,
    one: Kind,
    list: Kind,
    items: impl Iterator<
        Item = (
            &'a Option<Pose>,
            Option<foxglove::messages::Vector3>,
            &'a Option<Color>,
        ),
    >,
) {
    let items: Vec<_> = items.collect();
    let listable = items.len() > 1
        && items
            .iter()
            .all(|(p, s, _)| at(p).1 && size(*s) == size(items[0].1));
    if listable {
        out.push(Marker {
            kind: list,
            pose: None,
            scale: size(items[0].1),
            color: None,
            points: items.iter().map(|(p, _, _)| at(p).0).collect(),
            colors: items.iter().map(|(_, _, c)| rgba(c.as_ref())).collect(),
            text: String::new(),
        });
    } else {
        out.extend(items.into_iter().map(|(p, s, c)| solid(one, p, s, c)));
    }
}

/// An entity's lines: one strip alone, several of one width (not turned) as one list of
/// segments, each point coloured.
fn lines<'a>(out: &mut Vec<Marker<'a>>, e: &'a SceneEntity) {
    let same = e.lines.iter().all(|l| {
        at(&l.pose).1
            && at(&l.pose).0 == [0.0; 3]
            && l.thickness == e.lines[0].thickness
            && l.scale_invariant == e.lines[0].scale_invariant
    });
    if e.lines.len() < 2 || !same {
        out.extend(e.lines.iter().map(line));
        return;
    }
    let mut merged = Marker {
        kind: Kind::LineList,
        ..line(&e.lines[0])
    };
    merged.points.clear();
    for l in &e.lines {
        let strip = line(l);
        let color = rgba(l.color.as_ref());
        let segments: Vec<[f64; 3]> = match strip.kind {
            Kind::LineList => strip.points.clone(),
            _ => strip.points.windows(2).flat_map(|w| [w[0], w[1]]).collect(),
        };
        merged
            .colors
            .extend(std::iter::repeat_n(color, segments.len()));
        merged.points.extend(segments);
    }
    out.push(merged);
}

/// The markers of an entity's primitives, in order: cubes, spheres, cylinders, lines (the
/// kinds the scene and the terrain use).
fn markers(e: &SceneEntity) -> Vec<Marker<'_>> {
    let mut out = Vec::new();
    solids(
        &mut out,
        Kind::Cube,
        Kind::CubeList,
        e.cubes.iter().map(|c| (&c.pose, c.size, &c.color)),
    );
    solids(
        &mut out,
        Kind::Sphere,
        Kind::SphereList,
        e.spheres.iter().map(|c| (&c.pose, c.size, &c.color)),
    );
    out.extend(e.cylinders.iter().map(cylinder));
    lines(&mut out, e);
    out
}

/// The scene as a MarkerArray. `label`: the tick, drawn over the entity `at` (its frame) as
/// `tick N`.
pub fn marker_array(update: &SceneUpdate, replace: Replace, label: Option<(u64, &str)>) -> Vec<u8> {
    let mut w = Ros2Writer::default();
    let per_entity: Vec<(&SceneEntity, Vec<Marker>)> =
        update.entities.iter().map(|e| (e, markers(e))).collect();
    let labelled = label.and_then(|(tick, at)| {
        let e = update.entities.iter().find(|e| e.id == at)?;
        Some((e, tick))
    });
    let count = per_entity.iter().map(|(_, m)| m.len()).sum::<usize>()
        + usize::from(replace == Replace::All)
        + usize::from(labelled.is_some());
    w.u32(count as u32);
    if replace == Replace::All {
        // The DELETEALL: in the first entity's frame, of no namespace.
        let all = update.entities.first().map_or(
            Ns {
                stamp_ns: 0,
                frame_id: "",
                frame_locked: false,
                ns: "",
            },
            |e| Ns {
                ns: "",
                ..Ns::of(e)
            },
        );
        let nothing = Marker {
            kind: Kind::Cube,
            pose: None,
            scale: [0.0; 3],
            color: None,
            points: Vec::new(),
            colors: Vec::new(),
            text: String::new(),
        };
        write_marker(&mut w, all, 0, DELETEALL, &nothing);
    }
    for (e, ms) in &per_entity {
        for (id, m) in ms.iter().enumerate() {
            write_marker(&mut w, Ns::of(e), id as i32, ADD, m);
        }
    }
    if let Some((e, tick)) = labelled {
        let text = Ns {
            ns: "tick",
            ..Ns::of(e)
        };
        let white = Color {
            r: 1.0,
            g: 1.0,
            b: 1.0,
            a: 1.0,
        };
        let pose = Pose {
            position: Some(foxglove::messages::Vector3 {
                x: 0.0,
                y: 0.0,
                z: 3.0 * LABEL_M,
            }),
            orientation: None,
        };
        let m = Marker {
            kind: Kind::TextViewFacing,
            pose: Some(&pose),
            scale: [0.0, 0.0, LABEL_M],
            color: Some(&white),
            points: Vec::new(),
            colors: Vec::new(),
            text: format!("tick {tick}"),
        };
        write_marker(&mut w, text, 0, ADD, &m);
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::messages::{SpherePrimitive, Vector3};

    fn count(bytes: &[u8]) -> u32 {
        u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]])
    }

    fn sphere(x: f64, size: f64) -> SpherePrimitive {
        SpherePrimitive {
            pose: Some(Pose {
                position: Some(Vector3 { x, y: 0.0, z: 0.0 }),
                orientation: None,
            }),
            size: Some(Vector3 {
                x: size,
                y: size,
                z: size,
            }),
            color: None,
        }
    }

    #[test]
    fn spheres_of_one_size_are_one_list_and_a_tick_s_scene_begins_with_a_delete_all() {
        let update = |spheres: Vec<SpherePrimitive>| SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                id: "feet".into(),
                spheres,
                ..SceneEntity::default()
            }],
        };
        let six: Vec<_> = (0..6).map(|i| sphere(f64::from(i), 0.06)).collect();
        let listed = marker_array(&update(six), Replace::All, Some((7, "feet")));
        // DELETEALL, one SPHERE_LIST, the tick's label.
        assert_eq!(count(&listed), 3);
        let mixed = vec![sphere(0.0, 0.06), sphere(1.0, 0.05)];
        let each = marker_array(&update(mixed), Replace::Same, None);
        assert_eq!(count(&each), 2, "two sizes: a marker each");
        let one = marker_array(&update(vec![sphere(0.0, 0.06)]), Replace::Same, None);
        assert_eq!(count(&one), 1, "a lone sphere stays a SPHERE");
    }
}
