//! The simulated vehicle as one pure function: `step(state, drives, dt) -> (state, feedback)`.
//!
//! Per tick: the command watchdog, the 18 actuators, forward kinematics of the six legs, the
//! quasi-static stance (`body_pose`), the no-slip contact anchors, and the data-link sensors.
//! Everything is a function of the state and the inputs: the same inputs give the same bits.

use hexapod_vehicle::data_link::{
    Drives, FeedbackScales, FeedbackWords, STATUS_JOINT_AT_LIMIT, STATUS_TIPPED_OVER,
    STATUS_WATCHDOG_TRIPPED, drive_rate,
};
use hexapod_vehicle::{JointPositions, JointRates, LEG_COUNT, LegKinematics, Vehicle};
use nalgebra::{Point2, Point3, Vector3};

use crate::actuator::{JointState, Stop, lag_factor, step_joint_at};
use crate::body_pose::{self, BodyPose, ContactModel, Equilibrium, Tipping};
use crate::collision::{self, Collisions, Solid};
use crate::terrain::Terrain;

/// Physical parameters of the simulation (scenario `[sim]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimParams {
    /// First-order time constant of every joint actuator.
    pub actuator_time_constant_s: f64,
    /// Vertical stiffness of one foot contact.
    pub foot_stiffness_n_per_m: f64,
    /// The vehicle zeroes its drives when no command arrived for this long.
    pub watchdog_timeout_s: f64,
    /// Largest |roll| or |pitch| of a stance before the vehicle counts as tipped.
    pub max_tilt_rad: f64,
    /// Largest attitude change in one tick: a quasi-static vehicle that must rotate more is
    /// falling onto another foot.
    pub max_tilt_step_rad: f64,
    /// Smallest margin of the CG inside the loaded feet for a stable stance.
    pub min_support_margin_m: f64,
    /// Horizontal mismatch between a contact foot's leg and its ground point that the leg and
    /// contact compliance absorb; beyond it the foot slips (friction is exceeded).
    pub slip_distance_m: f64,
}

impl SimParams {
    /// Defaults for `vehicle` on `terrain`. Contact stiffness is such that three feet carrying
    /// the weight compress by 2 % of the normalized body height (about 9 mm on the OSU Hexapod),
    /// so a touchdown builds force over a few ticks as a load cell sees it. The tilt limit is
    /// 0.2 rad beyond the base slope, so a body parallel to an incline stands.
    ///
    /// Why a tilt limit: a quasi-static rigid body whose tripod support foot is withdrawn does
    /// not drop the foot; it hinges about the edge of the two other feet and follows it down,
    /// kinematically the same as a commanded body rotation. What marks that failure is the tilt
    /// it produces (on the OSU Hexapod, about 15 deg at the leg's stop).
    pub fn defaults_for(vehicle: &Vehicle, terrain: &Terrain) -> SimParams {
        let h = vehicle.config().geometry.normalized_body_height_m;
        SimParams {
            actuator_time_constant_s: 0.03,
            foot_stiffness_n_per_m: vehicle.weight_n() / (3.0 * 0.02 * h),
            watchdog_timeout_s: 0.25,
            max_tilt_rad: 0.2 + terrain.base_normal().z.acos(),
            max_tilt_step_rad: 0.05,
            min_support_margin_m: 1e-3,
            slip_distance_m: 0.01 * h,
        }
    }
}

/// Everything that changes from tick to tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimState {
    /// Ticks simulated so far.
    pub tick: u64,
    /// Joint positions and rates, `[leg index][joint]`.
    pub joints: [[JointState; 3]; LEG_COUNT],
    /// Hard-stop status of each joint.
    pub stops: [[Stop; 3]; LEG_COUNT],
    /// Body pose in the world.
    pub pose: BodyPose,
    /// World point of each no-slip contact (`None` for a foot off the ground).
    pub anchors: [Option<Point3<f64>>; LEG_COUNT],
    /// Which contact feet slipped this tick.
    pub slipped: [bool; LEG_COUNT],
    /// Vertical ground reaction on each foot.
    pub force_n: [f64; LEG_COUNT],
    /// The drive codes in force (last received).
    pub drives: Drives,
    /// Time since the last command arrived.
    pub since_command_s: f64,
    /// Whether the watchdog has zeroed the drives.
    pub watchdog_tripped: bool,
    /// Set once the vehicle has tipped over; integration stops.
    pub tipped_over: Option<Tipping>,
    /// Each foot in the air stopped against a face of the ground this tick (a riser, a rock's
    /// side, a ditch's far wall): the world-frame push the face gives it (zero when free).
    pub face_push_n: [Vector3<f64>; LEG_COUNT],
    /// The height of the ground each foot last stood on or moved above: its ground point's
    /// while it holds one, the ground under it while it is above ground, and kept while it is
    /// deep in a face (a foot standing at the foot of a riser whose leg drifts under the next
    /// step's edge is in the riser's corner, not on the step).
    pub ground_m: [f64; LEG_COUNT],
}

/// Ground truth of one tick: what the vehicle really did (never seen by the control path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Tick of this truth.
    pub tick: u64,
    /// Body pose in the world.
    pub pose: BodyPose,
    /// World foot positions: the ground point for a foot in contact, the leg's foot otherwise.
    pub feet_world_m: [Point3<f64>; LEG_COUNT],
    /// Which feet are in contact.
    pub contact: [bool; LEG_COUNT],
    /// Vertical ground reaction on each foot.
    pub force_n: [f64; LEG_COUNT],
    /// Which contact feet slipped this tick.
    pub slipped: [bool; LEG_COUNT],
    /// Whether the vehicle has tipped over.
    pub tipped_over: bool,
    /// Which parts touch an obstacle.
    pub collisions: Collisions,
}

/// Why a simulation cannot start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A foot of the initial stance is outside what its leg can reach.
    #[error("initial stance: {0}")]
    Unreachable(#[from] hexapod_vehicle::KinematicsError),
    /// The initial stance cannot carry the vehicle.
    #[error("initial stance is not stable: {0}")]
    Unstable(Tipping),
}

/// A contact whose ground dropped more than this under it has lost that ground, m.
const GIVEN_WAY_M: f64 = 1e-3;

/// A foot in the air meets a face when the ground rises more than this within one tick's
/// move and stands above the foot by as much, m (a foot moves a few millimetres a tick, so a
/// slope of a rock or an incline never rises this much; a riser or a wall does).
pub const FACE_M: f64 = 3e-3;

/// Whether `p` (world) is below the ground under it, that ground standing more than [`FACE_M`]
/// above `ground_m`, the ground the foot came from: in a riser's face, not on its tread.
pub(crate) fn below_riser_top(terrain: &Terrain, p: &Point3<f64>, ground_m: f64) -> bool {
    let here = terrain.height_m(p.x, p.y);
    here > p.z && here - ground_m > FACE_M
}

/// The ground point at `xy` of a foot that stands at height `stood_z_m`: the terrain there, or,
/// where the terrain stands more than [`FACE_M`] above (a foot in a riser's corner, a foot slid
/// into one), the ground it stands on. A foot slid off an edge falls to the ground below it.
fn ground_point(terrain: &Terrain, xy: Point2<f64>, stood_z_m: f64) -> Point3<f64> {
    let here = terrain.height_m(xy.x, xy.y);
    let z = if here - stood_z_m > FACE_M {
        stood_z_m
    } else {
        here
    };
    Point3::new(xy.x, xy.y, z)
}

/// Where a contact at `from` that slips toward `to` (world xy) comes to rest: `to`, or, where
/// the ground along the way rises more than [`FACE_M`] above the contact (a riser, a rock's
/// side), at the face (the last point of the way outside it, to a thousandth). A foot dragged
/// along the ground stops at a step's riser; it does not slide on into the step (a foot once
/// inside the solid walked on inside it, held at the height it had stood at). No standoff, as
/// a foot in the air has: the contact stays at the lower ground however close it stands.
fn slide_short_of_face(terrain: &Terrain, from: &Point3<f64>, to: Point2<f64>) -> Point2<f64> {
    let start = from.xy();
    let in_face = |p: Point2<f64>| terrain.height_m(p.x, p.y) - from.z > FACE_M;
    if !in_face(to) || in_face(start) {
        return to;
    }
    start + (to - start) * last_outside(|s| in_face(start + (to - start) * s))
}

/// The last share `s` in [0, 1] of a move, to [`FACE_BISECTIONS`] halvings, at which it is not
/// yet in a face (`inside(s)`), for a move that starts outside one and ends inside.
fn last_outside(inside: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..FACE_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if inside(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Whether `p` (world) is more than [`FACE_M`] below the ground under it: in a face, not on it.
fn deep_in_face(terrain: &Terrain, p: &Point3<f64>) -> bool {
    terrain.height_m(p.x, p.y) - p.z > FACE_M
}

/// How far from a face a foot it stopped is left, m (about a foot's radius).
const FACE_STANDOFF_M: f64 = 5e-3;

/// Bisections that find where a move met a face (to a thousandth of the move).
const FACE_BISECTIONS: usize = 10;

/// What moves the joints in a tick.
#[derive(Clone, Copy, Debug)]
pub enum Actuation<'a> {
    /// The OSU data link's drive codes: the command that arrived this tick, or `None` (the
    /// vehicle's watchdog counts the silence).
    Drives(Option<&'a Drives>),
    /// The joint rates the servos command (position servos decide them from their goals).
    Rates(&'a [[f64; 3]; LEG_COUNT]),
}

/// The vehicle, its terrain and the physical parameters: everything that does not change.
#[derive(Clone, Debug)]
pub struct Simulator {
    vehicle: Vehicle,
    terrain: Terrain,
    params: SimParams,
    scales: FeedbackScales,
    contact: ContactModel,
    /// The terrain's obstacles, for the collision check.
    solids: Vec<Solid>,
}

impl Simulator {
    /// A simulator for `vehicle` on `terrain`.
    pub fn new(vehicle: Vehicle, terrain: Terrain, params: SimParams) -> Simulator {
        let scales = FeedbackScales::for_vehicle(&vehicle);
        let contact = ContactModel {
            stiffness_n_per_m: params.foot_stiffness_n_per_m,
            weight_n: vehicle.weight_n(),
            max_tilt_rad: params.max_tilt_rad,
            min_support_margin_m: params.min_support_margin_m,
        };
        Simulator {
            solids: collision::solids(&terrain),
            vehicle,
            terrain,
            params,
            scales,
            contact,
        }
    }

    /// The simulated vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The physical parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The scales of the feedback words.
    pub fn scales(&self) -> &FeedbackScales {
        &self.scales
    }

    /// A settled state for the body at `pose` with its feet at `feet_body_m` (body frame): the
    /// joints come from inverse kinematics, feet on or in the ground become contacts, and the
    /// body settles onto its springs.
    pub fn settle(
        &self,
        pose: BodyPose,
        feet_body_m: &[Point3<f64>; LEG_COUNT],
    ) -> Result<SimState, SimError> {
        let mut joints = [[JointState::default(); 3]; LEG_COUNT];
        for (i, leg) in self.vehicle.legs().iter().enumerate() {
            let q = leg.inverse(&feet_body_m[i])?;
            joints[i] = core::array::from_fn(|j| JointState {
                position: q.0[j],
                rate: 0.0,
            });
        }
        let mut state = SimState {
            tick: 0,
            joints,
            stops: [[Stop::None; 3]; LEG_COUNT],
            pose,
            anchors: [None; LEG_COUNT],
            slipped: [false; LEG_COUNT],
            force_n: [0.0; LEG_COUNT],
            drives: Drives::STOP,
            since_command_s: 0.0,
            watchdog_tripped: false,
            tipped_over: None,
            face_push_n: [Vector3::zeros(); LEG_COUNT],
            ground_m: [0.0; LEG_COUNT],
        };
        let feet = self.feet_body(&state);
        let terrain = self.terrain.at(0.0);
        let world = body_pose::world_feet(&state.pose, &feet);
        state.ground_m = world.map(|p| terrain.height_m(p.x, p.y));
        // Contacts settle in a few passes: each pass anchors the feet the last one loaded.
        for _ in 0..4 {
            let eq = body_pose::solve(
                &state.pose,
                &feet,
                &state.anchors,
                &terrain,
                body_pose::Faces::Found,
                &self.contact,
            )
            .map_err(SimError::Unstable)?;
            self.apply(&mut state, &eq, (None, &feet), &terrain);
        }
        Ok(state)
    }

    /// One tick: `drives` is the command that arrived this tick, or `None` when none did.
    pub fn step(
        &self,
        state: &SimState,
        drives: Option<&Drives>,
        dt_s: f64,
    ) -> (SimState, FeedbackWords) {
        self.actuate(state, Actuation::Drives(drives), dt_s)
    }

    /// One tick under `actuation`: the OSU drive codes, or the rates position servos command.
    pub fn actuate(
        &self,
        state: &SimState,
        actuation: Actuation<'_>,
        dt_s: f64,
    ) -> (SimState, FeedbackWords) {
        let mut next = *state;
        next.tick += 1;
        match actuation {
            Actuation::Drives(Some(d)) => {
                next.drives = *d;
                next.since_command_s = 0.0;
                next.watchdog_tripped = false;
            }
            Actuation::Drives(None) => {
                next.since_command_s += dt_s;
                if next.since_command_s > self.params.watchdog_timeout_s {
                    next.watchdog_tripped = true;
                }
            }
            // Position servos hold their last goal: the vehicle has no watchdog of its own
            // (the link's is what stops them).
            Actuation::Rates(_) => {
                next.since_command_s = 0.0;
                next.watchdog_tripped = false;
            }
        }
        if next.tipped_over.is_some() {
            // A tipped vehicle is not integrated further.
            let feedback = self.sensors(&next);
            return (next, feedback);
        }
        let effective = if next.watchdog_tripped {
            Drives::STOP
        } else {
            next.drives
        };
        let lag = lag_factor(dt_s, self.params.actuator_time_constant_s);
        for (i, leg) in self.vehicle.legs().iter().enumerate() {
            let limits = leg.limits();
            for j in 0..3 {
                let commanded = match actuation {
                    Actuation::Drives(_) => drive_rate(effective.0[i][j], limits.rate[j]),
                    Actuation::Rates(r) => r[i][j],
                };
                let (joint, stop) =
                    step_joint_at(state.joints[i][j], commanded, limits, j, lag, dt_s);
                next.joints[i][j] = joint;
                next.stops[i][j] = stop;
            }
        }
        let terrain = self.terrain.at(next.tick as f64 * dt_s);
        let feet = self.feet_body(&next);
        // Ground that gave way under a contact lets it go.
        let mut anchors = state.anchors;
        for a in anchors.iter_mut() {
            if a.is_some_and(|p| terrain.height_m(p.x, p.y) < p.z - GIVEN_WAY_M) {
                *a = None;
            }
        }
        let before = body_pose::world_feet(&state.pose, &self.feet_body(state));
        let ground_before = state.ground_m;
        // A stance that leans with the ground it stands over has not fallen: on a flight of
        // steps steeper than the base the tilt limit counts from the slope of the ground under
        // all six feet (a foot in the air over the ground under it), not of whichever tripod
        // stands (on one tread, or two, its slope is not the flight's: three step heights down
        // at its servos' speed, the PhantomX "tipped" pitched 0.27 rad on a 0.36 rad flight,
        // the lifted tripod's ground left out).
        let base_slope_rad = terrain.base_normal().z.clamp(-1.0, 1.0).acos();
        let under = body_pose::ground_under_feet(&anchors, &before, &ground_before);
        let leaning_rad = body_pose::stance_slope_rad(&under)
            .map_or(0.0, |slope| (slope - base_slope_rad).max(0.0));
        let contact = ContactModel {
            max_tilt_rad: self.contact.max_tilt_rad + leaning_rad,
            ..self.contact
        };
        match body_pose::solve(
            &state.pose,
            &feet,
            &anchors,
            &terrain,
            body_pose::Faces::Walking(ground_before, before.map(|p| p.z)),
            &contact,
        ) {
            Ok(eq) => {
                let tilt_step = (eq.pose.roll_rad - state.pose.roll_rad)
                    .abs()
                    .max((eq.pose.pitch_rad - state.pose.pitch_rad).abs());
                if tilt_step > self.params.max_tilt_step_rad {
                    next = Self::tipped(
                        state,
                        next.tick,
                        Tipping::NoEquilibrium {
                            max_tilt_rad: self.params.max_tilt_step_rad,
                        },
                    );
                } else {
                    next.anchors = anchors;
                    self.apply(&mut next, &eq, (Some(&before), &feet), &terrain);
                    self.keep_out_of_faces(state, &mut next, (&before, &feet), &terrain, dt_s);
                    next.ground_m = self.ground_of_feet(&next, &terrain);
                }
            }
            Err(reason) => next = Self::tipped(state, next.tick, reason),
        }
        let feedback = self.sensors(&next);
        (next, feedback)
    }

    /// A foot in the air cannot pass into the ground: one that this tick's move (of its leg,
    /// or of the body carrying it) took below ground that it was above, ground rising more
    /// than [`FACE_M`] along the move (a riser, a rock's side, a ditch's far wall), is held at
    /// the face: its leg gives, the foot staying where along its move it met the face, and the
    /// face pushes back on it with its share of the weight against the move, which its force
    /// sensor feels, as on the real vehicle.
    /// `before` is where each foot stood last tick (world frame), `after` where the legs put it
    /// this tick (body frame).
    fn keep_out_of_faces(
        &self,
        state: &SimState,
        next: &mut SimState,
        (before, after): (&[Point3<f64>; LEG_COUNT], &[Point3<f64>; LEG_COUNT]),
        terrain: &Terrain,
        dt_s: f64,
    ) {
        let push = self.vehicle.weight_n() / LEG_COUNT as f64;
        // Below the ground at all, not only deep: a foot a millimetre under a riser's top meets
        // its edge too (within `FACE_M` of the top it used to pass onto the tread's edge, and
        // stand on it at one trial pose of the balance and not at the next).
        let below = |p: &Point3<f64>| terrain.height_m(p.x, p.y) > p.z;
        let rises = |a: &Point3<f64>, b: &Point3<f64>| {
            terrain.height_m(b.x, b.y) - terrain.height_m(a.x, a.y) > FACE_M
        };
        for (i, leg) in self.vehicle.legs().iter().enumerate() {
            next.face_push_n[i] = Vector3::zeros();
            if next.anchors[i].is_some() {
                continue;
            }
            let (mut a, b) = (before[i], next.pose.to_world(&after[i]));
            // A foot that leaves the ground stood where its ground point is, not where its
            // leg's strain put it: against a riser that may be a millimetre inside the face.
            if let Some(stood) = state.anchors[i]
                && below(&a)
            {
                a = Point3::new(stood.x, stood.y, a.z.max(stood.z));
            }
            if !below(&b) || below(&a) || !rises(&a, &b) {
                continue;
            }
            // The face stops the move across it, not along it: a foot pressed up (or down) and
            // into a riser slides up (or down) its face. Where it stands after the vertical
            // move, the last point of the horizontal move still out of the face (bisection);
            // when the vertical move alone goes into the ground, the last point of the whole
            // move.
            let slid = Point3::new(a.x, a.y, b.z);
            let path = |s: f64| {
                if below(&slid) {
                    a + (b - a) * s
                } else {
                    slid + (b - slid) * s
                }
            };
            let lo = last_outside(|s| below(&path(s)));
            // A standoff from the face (never back past where the foot was): a foot left on
            // the line of a riser would stand on its edge or beside it at the next
            // millimetre of the body's sway, which no balance settles.
            let mut back = a - b;
            back.z = 0.0;
            let back = back.try_normalize(1e-12).unwrap_or_default();
            let met = path(lo);
            let room = (met.xy() - a.xy()).norm().min(FACE_STANDOFF_M);
            let at = met + back * room;
            let at_body = next.pose.rotation().inverse() * (at - next.pose.position_world_m);
            // The leg as it stands at the face; where that is past its reach, as it stood last
            // tick (the foot was out of the face then).
            let q = leg
                .inverse(&Point3::from(at_body))
                .map_or_else(|_| state.joints[i].map(|j| j.position), |q| q.0.into());
            // Each joint moved as far as the face let it: that is its rate this tick (zero
            // for a foot held still, the slide's for one sliding along the face).
            for ((joint, position), was) in next.joints[i].iter_mut().zip(q).zip(state.joints[i]) {
                *joint = JointState {
                    position,
                    rate: (position - was.position) / dt_s,
                };
            }
            next.face_push_n[i] = back * push;
        }
    }

    /// [`SimState::ground_m`] after a tick.
    fn ground_of_feet(&self, state: &SimState, terrain: &Terrain) -> [f64; LEG_COUNT] {
        let world = body_pose::world_feet(&state.pose, &self.feet_body(state));
        core::array::from_fn(|i| match state.anchors[i] {
            Some(a) => a.z,
            // In a face (however shallow, below a riser's top it came up): its ground is still
            // the one it came from, not the tread above.
            None if deep_in_face(terrain, &world[i])
                || below_riser_top(terrain, &world[i], state.ground_m[i]) =>
            {
                state.ground_m[i]
            }
            None => terrain.height_m(world[i].x, world[i].y),
        })
    }

    /// The last stable state, frozen and flagged.
    fn tipped(last: &SimState, tick: u64, reason: Tipping) -> SimState {
        SimState {
            tick,
            tipped_over: Some(reason),
            ..*last
        }
    }

    /// Takes over a solved stance: pose, forces, and contact anchors. New contacts are anchored
    /// where they touched (short of a face they came down against, from where they were
    /// `before` in the world); unloaded feet are released; a contact whose leg has moved more
    /// than the slip distance from its ground point slides to that distance (friction
    /// exceeded), and no further than a face in its way.
    fn apply(
        &self,
        state: &mut SimState,
        eq: &Equilibrium,
        (before, feet): (Option<&[Point3<f64>; LEG_COUNT]>, &[Point3<f64>; LEG_COUNT]),
        terrain: &Terrain,
    ) {
        state.pose = eq.pose;
        state.force_n = eq.force_n;
        for (i, foot) in feet.iter().enumerate() {
            state.slipped[i] = false;
            let w = eq.pose.to_world(foot);

            state.anchors[i] = match state.anchors[i] {
                _ if eq.penetration_m[i] <= 0.0 => None,
                // Where the balance found it standing: a foot that came down against a riser
                // and was swayed a millimetre into it stands at the riser's foot, not in it.
                None => {
                    let z = w.z + eq.penetration_m[i];
                    let xy = before.map_or(w.xy(), |b| {
                        slide_short_of_face(terrain, &Point3::new(b[i].x, b[i].y, z), w.xy())
                    });
                    Some(ground_point(terrain, xy, z))
                }
                Some(a) => {
                    let strain = w.xy() - a.xy();
                    let excess = strain.norm() - self.params.slip_distance_m;
                    if excess > 0.0 {
                        state.slipped[i] = true;
                        let to = a.xy() + strain * (excess / strain.norm());
                        Some(ground_point(
                            terrain,
                            slide_short_of_face(terrain, &a, to),
                            a.z,
                        ))
                    } else {
                        Some(a)
                    }
                }
            };
        }
    }

    /// Body-frame foot positions of a state.
    pub fn feet_body(&self, state: &SimState) -> [Point3<f64>; LEG_COUNT] {
        body_pose::feet_body(&self.vehicle, &joint_positions(state))
    }

    /// The 72 feedback words of a state.
    pub fn sensors(&self, state: &SimState) -> FeedbackWords {
        let rotation = state.pose.rotation();
        let force: [Vector3<f64>; LEG_COUNT] =
            core::array::from_fn(|i| self.foot_force_body(state, &rotation, i));
        let rates: [JointRates; LEG_COUNT] =
            core::array::from_fn(|i| JointRates(Vector3::from_fn(|j, _| state.joints[i][j].rate)));
        let mut status = [0u16; 14];
        if state.tipped_over.is_some() {
            status[0] |= STATUS_TIPPED_OVER;
        }
        if state.watchdog_tripped {
            status[0] |= STATUS_WATCHDOG_TRIPPED;
        }
        for (leg, stops) in state.stops.iter().enumerate() {
            for (j, stop) in stops.iter().enumerate() {
                match stop {
                    Stop::None => {}
                    Stop::Min => status[1 + leg] |= 1 << j,
                    Stop::Max => status[1 + leg] |= 1 << (3 + j),
                }
            }
            if status[1 + leg] != 0 {
                status[0] |= STATUS_JOINT_AT_LIMIT;
            }
        }
        self.scales.encode(
            &joint_positions(state),
            &rates,
            &force,
            state.pose.pitch_rad,
            state.pose.roll_rad,
            status,
        )
    }

    /// The body-frame force of foot `i` on the ground: down by its load, and into a face it
    /// pushes against (the face's push on it, reversed).
    fn foot_force_body(
        &self,
        state: &SimState,
        rotation: &nalgebra::Rotation3<f64>,
        i: usize,
    ) -> Vector3<f64> {
        rotation.inverse() * (Vector3::new(0.0, 0.0, -state.force_n[i]) - state.face_push_n[i])
    }

    /// The torque each joint exerts to hold its foot's load, N m (or N for a stroke): `J^T F`,
    /// with F the force the foot puts on the ground, in the body frame (what a servo's
    /// present load reads).
    pub fn joint_torques(&self, state: &SimState) -> [[f64; 3]; LEG_COUNT] {
        let rotation = state.pose.rotation();
        let q = joint_positions(state);
        core::array::from_fn(|i| {
            let force = self.foot_force_body(state, &rotation, i);
            let tau = self.vehicle.legs()[i].jacobian(&q[i]).transpose() * force;
            [tau.x, tau.y, tau.z]
        })
    }

    /// Ground truth of a state.
    pub fn truth(&self, state: &SimState) -> Truth {
        let legs = body_pose::world_feet(&state.pose, &self.feet_body(state));
        Truth {
            tick: state.tick,
            pose: state.pose,
            feet_world_m: core::array::from_fn(|i| state.anchors[i].unwrap_or(legs[i])),
            contact: state.anchors.map(|a| a.is_some()),
            force_n: state.force_n,
            slipped: state.slipped,
            tipped_over: state.tipped_over.is_some(),
            collisions: collision::collisions(
                &self.vehicle,
                &self.solids,
                &state.pose,
                &joint_positions(state),
            ),
        }
    }
}

/// The joint positions of a state, per leg.
pub fn joint_positions(state: &SimState) -> [JointPositions; LEG_COUNT] {
    core::array::from_fn(|i| JointPositions(Vector3::from_fn(|j, _| state.joints[i][j].position)))
}

/// The Truth message of a state's ground truth.
pub fn truth_message(t: &Truth, stamp: hexapod_ipc_types::Stamp) -> hexapod_ipc_types::Truth {
    let v = |p: &Point3<f64>| hexapod_ipc_types::Vec3::from(*p);
    hexapod_ipc_types::Truth {
        stamp,
        position_world_m: v(&t.pose.position_world_m),
        yaw_rad: t.pose.yaw_rad,
        pitch_rad: t.pose.pitch_rad,
        roll_rad: t.pose.roll_rad,
        feet_world_m: core::array::from_fn(|i| v(&t.feet_world_m[i])),
        contact: t.contact.map(u8::from),
        force_n: t.force_n,
        slipped: t.slipped.map(u8::from),
        tipped_over: u8::from(t.tipped_over),
        collision: t.collisions.bits(),
    }
}
