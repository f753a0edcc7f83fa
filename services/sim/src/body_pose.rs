//! The quasi-static body pose: where the body must be, given where the legs put the feet.
//!
//! Each tick the legs have moved (joint angles are the state); the body pose follows from two
//! balances, solved in turn until they agree:
//!
//! * horizontal position and yaw from the no-slip contacts: the least-squares rigid fit of the
//!   body-frame feet onto their world anchors (a 2-D Procrustes problem, closed form);
//! * height, roll and pitch from vertical force and moment balance of the weight on the contact
//!   springs (Newton's method on three equations, piecewise linear in the penetrations).
//!
//! When no equilibrium exists (the weight cannot be carried with the CG over the support), the
//! solve fails: the vehicle is tipping over.

use hexapod_vehicle::LEG_COUNT;
use hexapod_vehicle::kinematics::{LegKinematics as _, wrap_angle};
use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector3};

use crate::terrain::Terrain;

/// The body pose in the world frame. Attitude is Z-Y-X Euler: R = Rz(yaw) Ry(pitch) Rx(roll),
/// REP 103 (positive pitch = nose down, positive roll = right side down).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyPose {
    /// World position of the body origin (the CG).
    pub position_world_m: Point3<f64>,
    /// Heading, unwrapped (keeps counting past +-pi).
    pub yaw_rad: f64,
    /// Pitch.
    pub pitch_rad: f64,
    /// Roll.
    pub roll_rad: f64,
}

impl BodyPose {
    /// Body-to-world rotation.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }

    /// A body-frame point in the world frame.
    pub fn to_world(&self, p_body: &Point3<f64>) -> Point3<f64> {
        self.rotation() * p_body + self.position_world_m.coords
    }
}

/// Contact springs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactModel {
    /// Vertical stiffness of one foot's contact.
    pub stiffness_n_per_m: f64,
    /// Body weight carried by the feet.
    pub weight_n: f64,
    /// Largest |roll| or |pitch| an equilibrium may have.
    pub max_tilt_rad: f64,
    /// Smallest margin of the CG inside the loaded feet's polygon for a stable equilibrium.
    pub min_support_margin_m: f64,
}

/// A solved stance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// The body pose.
    pub pose: BodyPose,
    /// Vertical ground reaction on each foot (0 for a foot off the ground).
    pub force_n: [f64; LEG_COUNT],
    /// Penetration of each foot into the ground (negative = above it).
    pub penetration_m: [f64; LEG_COUNT],
}

/// Why no stable stance exists.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Tipping {
    /// Force and moment balance could not be met within the tilt limit.
    #[error("no equilibrium within {max_tilt_rad:.3} rad of tilt")]
    NoEquilibrium {
        /// The tilt limit.
        max_tilt_rad: f64,
    },
    /// Balance is met only with the CG on or outside the edge of the loaded feet.
    #[error("CG {margin_m:.4} m from the edge of the {loaded} loaded feet")]
    OutsideSupport {
        /// Signed margin of the CG (negative = outside).
        margin_m: f64,
        /// How many feet carry load.
        loaded: usize,
    },
}

/// Horizontal and vertical balances are alternated this many times per tick.
const ROUNDS: usize = 3;
/// Newton iterations allowed for the vertical balance.
const MAX_NEWTON: usize = 80;
/// Largest height change of one Newton step.
const MAX_STEP_Z_M: f64 = 0.02;
/// Largest attitude change of one Newton step.
const MAX_STEP_RAD: f64 = 0.02;
/// Relative residual at which the vertical balance has converged.
const TOLERANCE: f64 = 1e-10;
/// Relative residual accepted when Newton cycles on a foot at an edge instead of converging.
const EDGE_TOLERANCE: f64 = 0.1;

/// Solves the stance for body-frame feet `feet_body_m` and world anchors (`Some` for feet held
/// by no-slip contact), starting from `guess`.
pub fn solve(
    guess: &BodyPose,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
    anchors: &[Option<Point3<f64>>; LEG_COUNT],
    terrain: &Terrain,
    faces: Faces,
    model: &ContactModel,
) -> Result<Equilibrium, Tipping> {
    let mut pose = *guess;
    let mut eq = None;
    for _ in 0..ROUNDS {
        fit_horizontal(&mut pose, feet_body_m, anchors);
        eq = Some(balance_vertical(
            &mut pose,
            feet_body_m,
            anchors,
            terrain,
            faces,
            model,
        )?);
    }
    let eq = eq.ok_or(Tipping::NoEquilibrium {
        max_tilt_rad: model.max_tilt_rad,
    })?;
    check_support(&eq, feet_body_m, model)?;
    Ok(eq)
}

/// Least-squares rigid fit (x, y, yaw) of the anchored feet, at the current roll and pitch.
fn fit_horizontal(
    pose: &mut BodyPose,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
    anchors: &[Option<Point3<f64>>; LEG_COUNT],
) {
    let tilt = Rotation3::from_euler_angles(pose.roll_rad, pose.pitch_rad, 0.0);
    let pairs: Vec<(Point2<f64>, Point2<f64>)> = feet_body_m
        .iter()
        .zip(anchors)
        .filter_map(|(p, a)| a.map(|a| ((tilt * p).xy(), a.xy())))
        .collect();
    let n = pairs.len();
    if n == 0 {
        return;
    }
    let inv = 1.0 / n as f64;
    let q_mean = pairs
        .iter()
        .fold(Vector3::zeros().xy(), |s, (q, _)| s + q.coords)
        * inv;
    let a_mean = pairs
        .iter()
        .fold(Vector3::zeros().xy(), |s, (_, a)| s + a.coords)
        * inv;
    if n >= 2 {
        let (mut c, mut s) = (0.0, 0.0);
        for (q, a) in &pairs {
            let (dq, da) = (q.coords - q_mean, a.coords - a_mean);
            c += dq.dot(&da);
            s += dq.x * da.y - dq.y * da.x;
        }
        if c != 0.0 || s != 0.0 {
            let yaw = s.atan2(c);
            // Keep the heading continuous (unwrapped) from tick to tick.
            pose.yaw_rad += wrap_angle(yaw - pose.yaw_rad);
        }
    }
    let (sy, cy) = pose.yaw_rad.sin_cos();
    let rotated =
        nalgebra::Vector2::new(cy * q_mean.x - sy * q_mean.y, sy * q_mean.x + cy * q_mean.y);
    let t = a_mean - rotated;
    pose.position_world_m.x = t.x;
    pose.position_world_m.y = t.y;
}

/// Whether a free foot deep in the ground stands on it (`Found`: a stance being found, the
/// initial one, whose feet are set down from above) or has come in through a face and stands
/// on nothing (`Walking`: a foot that settles on ground is anchored as soon as it touches, so
/// one deep below it came from the side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Faces {
    /// The initial stance.
    Found,
    /// A tick of walking, with the ground under each foot where it was the tick before and
    /// each foot's height the tick before. A foot below ground that stands more than
    /// [`crate::sim::FACE_M`] higher than its ground has come through a face (one that only
    /// descended onto its ground has not) when it is deep in it, or when it was below that
    /// ground's top the tick before too (it came up the face). It stands on the ground it came
    /// from: in a riser's corner, on the lower tread.
    Walking([f64; LEG_COUNT], [f64; LEG_COUNT]),
}

/// Ground height under each foot: at the anchor for held feet, under the foot for free ones
/// (the ground it came from, for one in a face while walking: [`Faces`]).
fn ground_under(
    world: &Point3<f64>,
    anchor: &Option<Point3<f64>>,
    faces: Faces,
    i: usize,
    terrain: &Terrain,
) -> f64 {
    if let Some(a) = anchor {
        return a.z;
    }
    let g = terrain.height_m(world.x, world.y);
    match faces {
        // In a face: below a riser's top, and deep in it or below it the tick before too.
        Faces::Walking(before, was_z)
            if crate::sim::below_riser_top(terrain, world, before[i])
                && (g - world.z > crate::sim::FACE_M || g > was_z[i]) =>
        {
            before[i]
        }
        _ => g,
    }
}

/// The vertical balance at one pose: residual (total force - weight, roll moment, pitch moment),
/// its Jacobian over (height, roll, pitch), and the per-foot forces and penetrations.
struct Balance {
    residual: Vector3<f64>,
    jacobian: Matrix3<f64>,
    force_n: [f64; LEG_COUNT],
    penetration_m: [f64; LEG_COUNT],
    loaded: usize,
    /// The CG's projection lies strictly inside the loaded feet's polygon.
    surrounds_cg: bool,
}

impl Balance {
    /// Residual size with moments over a 1 m lever, so forces and moments weigh alike.
    fn norm(&self) -> f64 {
        self.residual.norm()
    }
}

fn evaluate(
    pose: &BodyPose,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
    anchors: &[Option<Point3<f64>>; LEG_COUNT],
    terrain: &Terrain,
    faces: Faces,
    model: &ContactModel,
) -> Balance {
    let k = model.stiffness_n_per_m;
    let (rx, ry, rz) = (
        Rotation3::from_axis_angle(&Vector3::x_axis(), pose.roll_rad),
        Rotation3::from_axis_angle(&Vector3::y_axis(), pose.pitch_rad),
        Rotation3::from_axis_angle(&Vector3::z_axis(), pose.yaw_rad),
    );
    let (sr, cr) = pose.roll_rad.sin_cos();
    let (sp, cp) = pose.pitch_rad.sin_cos();
    let d_rx = Matrix3::new(0.0, 0.0, 0.0, 0.0, -sr, -cr, 0.0, cr, -sr);
    let d_ry = Matrix3::new(-sp, 0.0, cp, 0.0, 0.0, 0.0, -cp, 0.0, -sp);
    let r = rz * ry * rx;
    let d_roll = rz.matrix() * ry.matrix() * d_rx;
    let d_pitch = rz.matrix() * d_ry * rx.matrix();
    let t = pose.position_world_m.coords;
    let mut b = Balance {
        residual: Vector3::new(-model.weight_n, 0.0, 0.0),
        jacobian: Matrix3::zeros(),
        force_n: [0.0; LEG_COUNT],
        penetration_m: [0.0; LEG_COUNT],
        loaded: 0,
        surrounds_cg: false,
    };
    let mut loaded_xy = [Point2::origin(); LEG_COUNT];
    for i in 0..LEG_COUNT {
        let p = feet_body_m[i].coords;
        let world = Point3::from(r * p + t);
        let delta = ground_under(&world, &anchors[i], faces, i, terrain) - world.z;
        b.penetration_m[i] = delta;
        if delta <= 0.0 {
            continue;
        }
        let f = k * delta;
        b.force_n[i] = f;
        loaded_xy[b.loaded] = world.xy();
        b.loaded += 1;
        let lever = world.coords - t;
        b.residual += Vector3::new(f, f * lever.y, f * lever.x);
        // Columns: d/dz, d/droll, d/dpitch of the world foot position.
        let dw = [Vector3::z(), d_roll * p, d_pitch * p];
        for (c, dwc) in dw.iter().enumerate() {
            let df = -k * dwc.z;
            b.jacobian[(0, c)] += df;
            b.jacobian[(1, c)] += df * lever.y + f * dwc.y;
            b.jacobian[(2, c)] += df * lever.x + f * dwc.x;
        }
    }
    b.surrounds_cg = b.loaded >= 3
        && hexapod_vehicle::polygon::static_margin_m(
            &loaded_xy[..b.loaded],
            &Point2::new(t.x, t.y),
        )
        .is_some_and(|m| m > 0.0);
    b
}

/// Moves (height, roll, pitch) by `step`.
fn moved(pose: &BodyPose, step: &Vector3<f64>) -> BodyPose {
    let mut p = *pose;
    p.position_world_m.z += step.x;
    p.roll_rad += step.y;
    p.pitch_rad += step.z;
    p
}

/// Newton's method with a backtracking line search on (total vertical force - weight, roll
/// moment, pitch moment) over (height, roll, pitch). While the loaded feet do not surround the
/// CG the balance has no solution on them, so the body first sinks until more feet carry it.
fn balance_vertical(
    pose: &mut BodyPose,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
    anchors: &[Option<Point3<f64>>; LEG_COUNT],
    terrain: &Terrain,
    faces: Faces,
    model: &ContactModel,
) -> Result<Equilibrium, Tipping> {
    let fail = Tipping::NoEquilibrium {
        max_tilt_rad: model.max_tilt_rad,
    };
    let tolerance = TOLERANCE * model.weight_n.max(1.0);
    let mut b = evaluate(pose, feet_body_m, anchors, terrain, faces, model);
    let mut best: Option<(f64, Equilibrium)> = None;
    for _ in 0..MAX_NEWTON {
        let here = Equilibrium {
            pose: *pose,
            force_n: b.force_n,
            penetration_m: b.penetration_m,
        };
        if b.loaded > 0 && b.residual.iter().all(|x| x.abs() <= tolerance) {
            return Ok(here);
        }
        if b.surrounds_cg && best.as_ref().is_none_or(|(n, _)| b.norm() < *n) {
            best = Some((b.norm(), here));
        }
        let step = if b.loaded == 0 {
            // Airborne: drop until the lowest foot just touches.
            let highest = b
                .penetration_m
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            Vector3::new(highest - 1e-6, 0.0, 0.0)
        } else if !b.surrounds_cg {
            // Feet that do not surround the CG cannot hold it: the body tips onto more feet.
            // Sink at least until the next lowest foot touches (then Newton balances height and
            // tilt); with no other foot left to land on there is no equilibrium.
            let next_gap = b
                .penetration_m
                .iter()
                .zip(&b.force_n)
                .filter(|(_, f)| **f == 0.0)
                .map(|(p, _)| -p)
                .fold(f64::INFINITY, f64::min);
            if !next_gap.is_finite() {
                return Err(fail);
            }
            let for_weight = -b.residual.x / (model.stiffness_n_per_m * b.loaded as f64);
            let sink = for_weight.max(next_gap + 1e-6);
            Vector3::new(-sink.min(MAX_STEP_Z_M), 0.0, 0.0)
        } else {
            let newton = b
                .jacobian
                .lu()
                .solve(&-b.residual)
                .unwrap_or_else(Vector3::zeros);
            // Shrink the whole step into the limits: clamping components alone would turn it
            // away from the Newton direction.
            let scale = [
                MAX_STEP_Z_M / newton.x.abs(),
                MAX_STEP_RAD / newton.y.abs(),
                MAX_STEP_RAD / newton.z.abs(),
            ]
            .into_iter()
            .fold(1.0_f64, f64::min);
            newton * scale
        };
        if !step.iter().all(|x| x.is_finite()) {
            return Err(fail);
        }
        // Backtrack while the step makes the balance worse (active-set changes are nonsmooth).
        let mut alpha = 1.0;
        let mut next = moved(pose, &step);
        let mut nb = evaluate(&next, feet_body_m, anchors, terrain, faces, model);
        while b.surrounds_cg && nb.norm() >= b.norm() && alpha > 1e-3 {
            alpha *= 0.5;
            next = moved(pose, &(step * alpha));
            nb = evaluate(&next, feet_body_m, anchors, terrain, faces, model);
        }
        *pose = next;
        b = nb;
        if pose.roll_rad.abs() > model.max_tilt_rad || pose.pitch_rad.abs() > model.max_tilt_rad {
            return Err(fail);
        }
    }
    // A foot on an edge (a riser's, as it rises past it) touches at one sub-millimetre step of
    // the pose and not at the next, and Newton cycles between the two: the real foot rocks on
    // the edge. The closest balance on feet around the CG stands, within a few per cent.
    match best {
        Some((norm, eq)) if norm <= EDGE_TOLERANCE * model.weight_n => Ok(eq),
        _ => Err(fail),
    }
}

/// Below this ratio of the smaller spread of a footprint to its larger, the feet stand on a line.
const LINE_SPREAD_RATIO: f64 = 0.02;

/// The ground each foot stands over (world): its ground point while it holds one, else the
/// point at `ground_m` (the height of the ground under it, [`crate::SimState::ground_m`]) below
/// where it is. The slope a stance leans with is this ground's ([`stance_slope_rad`]): on a
/// flight of steps the tripod that stands may stand on one tread, and the flight is under the
/// other.
pub fn ground_under_feet(
    anchors: &[Option<Point3<f64>>; LEG_COUNT],
    feet_world_m: &[Point3<f64>; LEG_COUNT],
    ground_m: &[f64; LEG_COUNT],
) -> [Option<Point3<f64>>; LEG_COUNT] {
    core::array::from_fn(|i| {
        anchors[i].or(Some(Point3::new(
            feet_world_m[i].x,
            feet_world_m[i].y,
            ground_m[i],
        )))
    })
}

/// The slope of the plane through the anchored feet, rad, when they span an area (the smaller
/// spread of their footprint at least [`LINE_SPREAD_RATIO`] of the larger). Feet on a line show
/// only their slope along it: across it they may be hinging (feet along one side of the body,
/// as when the other side has dropped into a pit, lean no way their line does not), but a line
/// running down a flight of steps (two feet on its upper treads, two on its lower, the others
/// in the air) leans with the flight. `None` for fewer than three feet.
pub fn stance_slope_rad(anchors: &[Option<Point3<f64>>; LEG_COUNT]) -> Option<f64> {
    let points = || anchors.iter().flatten();
    let count = points().count();
    if count < 3 {
        return None;
    }
    let mean = points().fold(Vector3::zeros(), |m, p| m + p.coords) / count as f64;
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points() {
        let d = p.coords - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
        sxz += d.x * d.z;
        syz += d.y * d.z;
    }
    // The footprint's spreads: the eigenvalues of its 2x2 covariance.
    let half_trace = 0.5 * (sxx + syy);
    let gap = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (small, large) = (half_trace - gap, half_trace + gap);
    if large <= 0.0 {
        return None;
    }
    if small < LINE_SPREAD_RATIO * large {
        // Along the line: its principal direction, the eigenvector of the larger spread.
        let (ax, ay) = if (large - syy).abs() >= (large - sxx).abs() {
            (large - syy, sxy)
        } else {
            (sxy, large - sxx)
        };
        let n = ax.hypot(ay);
        if n <= 0.0 {
            return None;
        }
        let (ax, ay) = (ax / n, ay / n);
        let along_z = ax * sxz + ay * syz;
        return Some((along_z / large).abs().atan());
    }
    let det = sxx * syy - sxy * sxy;
    let b = (sxz * syy - syz * sxy) / det;
    let c = (syz * sxx - sxz * sxy) / det;
    Some(b.hypot(c).atan())
}

/// A balanced stance is stable only with at least three loaded feet around the CG.
fn check_support(
    eq: &Equilibrium,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
    model: &ContactModel,
) -> Result<(), Tipping> {
    let loaded: Vec<Point2<f64>> = (0..LEG_COUNT)
        .filter(|&i| eq.force_n[i] > 0.0)
        .map(|i| eq.pose.to_world(&feet_body_m[i]).xy())
        .collect();
    let cg = eq.pose.position_world_m.xy();
    let margin_m =
        hexapod_vehicle::polygon::static_margin_m(&loaded, &cg).unwrap_or(f64::NEG_INFINITY);
    if margin_m < model.min_support_margin_m {
        return Err(Tipping::OutsideSupport {
            margin_m,
            loaded: loaded.len(),
        });
    }
    Ok(())
}

/// The world feet of a stance, for ground truth.
pub fn world_feet(
    pose: &BodyPose,
    feet_body_m: &[Point3<f64>; LEG_COUNT],
) -> [Point3<f64>; LEG_COUNT] {
    feet_body_m.map(|p| pose.to_world(&p))
}

/// Body-frame feet of a vehicle at joint positions `q`.
pub fn feet_body(
    vehicle: &hexapod_vehicle::Vehicle,
    q: &[hexapod_vehicle::JointPositions; LEG_COUNT],
) -> [Point3<f64>; LEG_COUNT] {
    core::array::from_fn(|i| vehicle.legs()[i].forward(&q[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stance_slope_is_the_planes_of_the_anchored_feet_and_a_lines_own_along_it() {
        // A tripod on ground rising 20 deg forward.
        let rise = 20f64.to_radians().tan();
        let at = |x: f64, y: f64| Some(Point3::new(x, y, x * rise));
        let tripod = [
            at(0.12, 0.21),
            None,
            None,
            at(0.0, -0.25),
            at(-0.12, 0.21),
            None,
        ];
        let slope = stance_slope_rad(&tripod).expect("a triangle spans an area");
        assert!((slope - 20f64.to_radians()).abs() < 1e-9, "{slope}");
        // Feet along one side (the other side dropped into a pit): a line, only its own slope.
        let side = [
            at(0.12, 0.21),
            None,
            at(0.0, 0.21),
            None,
            at(-0.12, 0.21),
            None,
        ];
        let along = stance_slope_rad(&side).expect("a line has a slope along itself");
        assert!((along - 20f64.to_radians()).abs() < 1e-9, "{along}");
        let across = [
            at(0.12, 0.21),
            None,
            at(0.12, 0.0),
            None,
            at(0.12, -0.21),
            None,
        ];
        assert_eq!(stance_slope_rad(&across), Some(0.0));
        // A diagonal line down the flight: its slope along itself, less than the flight's.
        let diagonal = [at(0.12, 0.21), None, None, None, None, at(-0.12, -0.21)];
        assert_eq!(stance_slope_rad(&diagonal), None, "two feet");
        let diagonal = [diagonal[0], None, at(0.0, 0.0), None, None, diagonal[5]];
        let slope = stance_slope_rad(&diagonal).expect("a line");
        let expected = (0.24 * rise / 0.24f64.hypot(0.42)).atan();
        assert!((slope - expected).abs() < 1e-9, "{slope} {expected}");
        // Fewer than three feet.
        assert_eq!(
            stance_slope_rad(&[at(0.1, 0.2), None, None, None, None, at(-0.1, -0.2)]),
            None
        );
    }

    #[test]
    fn a_stance_leans_with_the_ground_under_all_six_feet_not_the_tripod_that_stands() {
        // Down a flight: the standing tripod's feet at one height, the lifted tripod's over
        // ground falling 37 mm for each 120 mm ahead.
        let x = [0.12, 0.12, 0.0, 0.0, -0.12, -0.12];
        let y = [0.21, -0.21, 0.25, -0.25, 0.21, -0.21];
        let tread = |i: usize| -0.037 * (x[i] / 0.12);
        let standing = [0, 3, 4];
        let anchors: [Option<Point3<f64>>; LEG_COUNT] = core::array::from_fn(|i| {
            standing
                .contains(&i)
                .then(|| Point3::new(x[i], y[i], tread(0)))
        });
        assert_eq!(stance_slope_rad(&anchors), Some(0.0), "one tread");
        let feet: [Point3<f64>; LEG_COUNT] =
            core::array::from_fn(|i| Point3::new(x[i], y[i], 0.03));
        let ground: [f64; LEG_COUNT] = core::array::from_fn(tread);
        let under = ground_under_feet(&anchors, &feet, &ground);
        for i in standing {
            assert_eq!(under[i], anchors[i], "a standing foot at its ground point");
        }
        assert_eq!(
            under[5],
            Some(Point3::new(-0.12, -0.21, 0.037)),
            "a lifted one over its ground"
        );
        let slope = stance_slope_rad(&under).expect("six feet span an area");
        assert!(slope > 0.1, "the flight's lean: {slope}");
    }
}
