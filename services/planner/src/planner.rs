//! The planner: one deterministic `step(feedback, command, dt) -> plan` per tick.
//!
//! Order within a tick (the listing's main loop, AX 4.2): contacts from the measured forces
//! (after the airborne tare, against the mode's threshold), foot radii, the mode sequencer, the
//! mode's planner (foot phases, planned rates, body rates), the foot-rate mixing, and the plan.
//! No wall clock, no hash maps: the same inputs give the same plan.

use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::data_link::Measured;
use hexapod_vehicle::{GaitProfile, LEG_COUNT, LegId, LegKinematics, Vehicle};
use nalgebra::{Point3, Vector2, Vector3};

use crate::Warnings;
use crate::context::Context;
use crate::foot::{self, BodyRates, Foot, FootPhase, TransferState};
use crate::mode::{Command, Mode, sequence};
use crate::modes::body_stabilization::BodyStabilization;
use crate::modes::dual_tripod::DualTripod;
use crate::modes::foot_control::{BodyAxes, BodyMotion, FootControl};
use crate::modes::halt::Halt;
use crate::modes::manual_tripod::ManualTripod;
use crate::modes::normalize_body::NormalizeBody;
use crate::modes::tripod_initialize::TripodInitialize;
use crate::modes::{ModePlanner, ModeTick, Outcome};
use crate::rough_ground::{self, Rough};
use crate::safeguards::critical_feet::critical_feet;
use crate::safeguards::refusal::Refusal;
use crate::safeguards::unstable::check_body_stability;
use crate::stability::EdgeLevel;

/// The body's planar pose dead-reckoned from the commanded rates (world frame of the start).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, Default, PartialEq)]
pub struct Odometry {
    /// Forward of the start.
    pub x_m: f64,
    /// Left of the start.
    pub y_m: f64,
    /// Heading change since the start.
    pub yaw_rad: f64,
}

/// Everything the planner remembers between ticks. Only the planner changes it; the accessors
/// are for the display's and the tests' eyes.
#[derive(serde::Serialize, serde::Deserialize, Clone, Debug, PartialEq)]
pub struct PlannerState {
    tick: u64,
    mode: Mode,
    /// None until the first feedback arrived.
    feet: Option<[Foot; LEG_COUNT]>,
    /// Each foot's distance from its equilibrium XY, this tick.
    radius_m: [f64; LEG_COUNT],
    /// The radii this tick's are compared with: last tick's (the seed profile), or in the
    /// default profile last tick's as its gait left the plans, before they moved on.
    past_radius_m: [f64; LEG_COUNT],
    modes: Modes,
    normalized: bool,
    odometry: Odometry,
    /// A sequence (N, I) that completed while still commanded: its command is consumed until
    /// the commanded mode changes, as the listing sets Commanded := 'H' (AX 4.4).
    consumed: Option<Mode>,
    /// The vehicle has tipped over: Halt, whatever is commanded, for good.
    tipped: bool,
}

/// Each foot's distance from the centre of its reach circle.
fn radii(v: &Vehicle, feet: &[Foot; LEG_COUNT]) -> [f64; LEG_COUNT] {
    core::array::from_fn(|i| {
        let p = feet[i].desired_pos_body_m;
        (Vector2::new(p.x, p.y) - v.reach(LegId::ALL[i]).centre_xy_m.coords).norm()
    })
}

/// Whether the feedback says the vehicle has tipped over: its status word says so, or its
/// attitude sensor reads beyond `limit_rad` of pitch or roll.
fn tipped(measured: &Measured, limit_rad: f64) -> bool {
    measured.status_flags & hexapod_vehicle::data_link::STATUS_TIPPED_OVER != 0
        || measured.pitch_rad.abs() > limit_rad
        || measured.roll_rad.abs() > limit_rad
}

/// The modes that keep state between ticks (the others have none).
#[derive(serde::Serialize, serde::Deserialize, Clone, Debug, Default, PartialEq)]
struct Modes {
    dual: DualTripod,
    normalize: NormalizeBody,
    stabilize: BodyStabilization,
    manual: ManualTripod,
}

impl Modes {
    /// Runs `f` on the planner of `mode`.
    fn with<R>(&mut self, mode: Mode, f: impl FnOnce(&mut dyn ModePlanner) -> R) -> R {
        match mode {
            Mode::Halt => f(&mut Halt),
            Mode::Normalize => f(&mut self.normalize),
            Mode::TripodInitialize => f(&mut TripodInitialize {
                gait: &mut self.dual,
            }),
            Mode::DualTripod => f(&mut self.dual),
            Mode::Optimize => f(&mut self.stabilize),
            Mode::ManualTripod => f(&mut self.manual),
            Mode::FootControl => f(&mut FootControl),
            Mode::LinearMotion => f(&mut BodyMotion(BodyAxes::Linear)),
            Mode::AngularMotion => f(&mut BodyMotion(BodyAxes::Angular)),
        }
    }
}

impl PlannerState {
    /// Ticks planned.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The mode in force.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The six feet (None until the first feedback arrived).
    pub fn feet(&self) -> Option<&[Foot; LEG_COUNT]> {
        self.feet.as_ref()
    }

    /// Normalize Body has completed since start-up.
    pub fn normalized(&self) -> bool {
        self.normalized
    }

    /// Dead-reckoned body pose.
    pub fn odometry(&self) -> Odometry {
        self.odometry
    }

    /// The Dual Tripod gait's state.
    pub fn dual(&self) -> &DualTripod {
        &self.modes.dual
    }

    /// Manual Tripod's state.
    pub fn manual(&self) -> &ManualTripod {
        &self.modes.manual
    }

    /// Body Stabilization's state.
    pub fn stabilize(&self) -> &BodyStabilization {
        &self.modes.stabilize
    }
}

/// One foot of a plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootPlan {
    /// Desired position in the body frame.
    pub desired_pos_body_m: Point3<f64>,
    /// Desired rate in the body frame, as the servo is sent it: led by the drives' lag where
    /// the vehicle file asks (`gait.drive_lead_s`, [`crate::drive_lead`]).
    pub desired_rate_body_m_s: Vector3<f64>,
    /// Support or transfer.
    pub phase: FootPhase,
    /// Transfer sub-state.
    pub transfer: TransferState,
    /// Measured contact used this tick.
    pub contact: bool,
}

/// The planner's output for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Tick number.
    pub tick: u64,
    /// Mode in force.
    pub mode: Mode,
    /// The six feet.
    pub feet: [FootPlan; LEG_COUNT],
    /// Commanded body rates.
    pub body: BodyRates,
    /// The commanded planar velocity: the stick's (u, v, r) in the tripod modes (D, M; in D
    /// scaled by the velocity governor's factor), the body's commanded planar rates after the
    /// safeguards in the others.
    pub command: PlanarVelocity,
    /// Static stability margin of the desired support feet (level frame), if they span an area.
    pub static_margin_m: Option<f64>,
    /// Energy Stability Margin of the desired support feet, if they span an area.
    pub esm_m: Option<f64>,
    /// The support boundary (counter-clockwise) with each edge's Energy Stability Level, for
    /// the display's energy-level segments (seed Figure 5.3); empty without an area.
    pub support_boundary: BoundaryEdges,
    /// Critical feet: lifting one would leave less than the static-margin threshold (AX 7.5).
    pub critical_feet: [bool; LEG_COUNT],
    /// The leg under Individual Foot Control, for the display's predicted support polygon.
    pub selected_leg: Option<LegId>,
    /// Warnings.
    pub warnings: Warnings,
    /// Normalize Body has completed.
    pub normalized: bool,
    /// A Dual Tripod SpecialSection is running (false in every other mode).
    pub special_section: bool,
    /// SpecialSections started so far.
    pub special_count: u64,
    /// The factor on the stick (Dual Tripod; 1 elsewhere and when the stick passed unchanged):
    /// the velocity governor's, and on rough ground the rough-ground pace's as well
    /// ([`crate::rough_ground`]).
    pub speed_factor: f64,
    /// Why the vehicle moves at its rough-ground pace this tick, if it does.
    pub rough_ground: Option<Rough>,
    /// Tripod interchanges so far.
    pub interchange_count: u64,
    /// The step height in force (the operator's, within the vehicle's range), m; 0 in the seed's
    /// gait profile, which lifts to the fixed transfer height.
    pub step_height_m: f64,
    /// Support feet lost so far (Dual Tripod's LOST FOOT).
    pub lost_foot_count: u64,
    /// The foot motion refused this tick and why (CRITICAL, KINEMATIC LIMIT).
    pub refusal: Option<Refusal>,
    /// Dead-reckoned body pose.
    pub odometry: Odometry,
    /// Body Stabilization's Optimally Stable Position (body-plane displacement at the time of
    /// calculation) and the progress towards it, for the display's OSP marker.
    pub osp: Option<(Vector2<f64>, Vector2<f64>)>,
}

/// The planner for one vehicle.
#[derive(Clone, Debug)]
pub struct Planner {
    vehicle: Vehicle,
    /// The vehicle at its rough-ground pace, where its file asks for one
    /// ([`crate::rough_ground`]).
    rough: Option<Vehicle>,
    state: PlannerState,
}

impl Planner {
    /// A planner in Halt, waiting for its first feedback.
    pub fn new(vehicle: Vehicle) -> Planner {
        Planner {
            rough: vehicle.on_rough_ground(),
            vehicle,
            state: PlannerState {
                tick: 0,
                mode: Mode::Halt,
                feet: None,
                radius_m: [0.0; LEG_COUNT],
                past_radius_m: [0.0; LEG_COUNT],
                modes: Modes::default(),
                normalized: false,
                odometry: Odometry::default(),
                consumed: None,
                tipped: false,
            },
        }
    }

    /// The vehicle planned for.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// A planner resumed in `state` (a checkpoint's).
    pub(crate) fn with_state(vehicle: Vehicle, state: PlannerState) -> Planner {
        Planner {
            rough: vehicle.on_rough_ground(),
            vehicle,
            state,
        }
    }

    /// The state between ticks.
    pub fn state(&self) -> &PlannerState {
        &self.state
    }

    /// One tick: the measured feedback of this tick and the operator's command.
    pub fn step(&mut self, measured: &Measured, command: &Command, dt_s: f64) -> Plan {
        // The operator's step height, within the vehicle's range (the same at either pace).
        let step_height_m = {
            let cfg = self.vehicle.config();
            cfg.gait
                .step_height_range(&cfg.geometry)
                .clamp(command.step_height_m)
        };
        let on_rough = self.on_rough_ground(measured, step_height_m);
        let v = paced(&self.vehicle, self.rough.as_ref(), on_rough);
        let cfg = v.config();
        let actual: [Point3<f64>; LEG_COUNT] =
            core::array::from_fn(|i| v.legs()[i].forward(&measured.joint_position[i]));
        let load_n: [f64; LEG_COUNT] = measured.foot_force_body_n.map(|f| -f.z);
        let mut feet = self
            .state
            .feet
            .unwrap_or_else(|| initial_feet(&actual, &load_n, cfg.thresholds.contact_other_n));
        let rate_before = feet.map(|f| f.desired_rate_body_m_s);
        let threshold = if self.state.mode.uses_tripod_contact_threshold() {
            cfg.thresholds.contact_tripod_n
        } else {
            cfg.thresholds.contact_other_n
        };
        let contact: [bool; LEG_COUNT] =
            core::array::from_fn(|i| load_n[i] - feet[i].force_tare_n >= threshold);
        // The feet's forces in the level frame: what of each is horizontal.
        let level =
            nalgebra::Rotation3::from_euler_angles(measured.roll_rad, measured.pitch_rad, 0.0);
        let push_n = measured.foot_force_body_n.map(|f| (level * f).xy().norm());
        let ctx = Context {
            vehicle: v,
            contact,
            load_n,
            push_n,
            actual_pos_body_m: actual,
            pitch_rad: measured.pitch_rad,
            roll_rad: measured.roll_rad,
            dt_s,
            step_height_m,
        };
        // Radii are tracked every tick, so the first Dual Tripod tick compares against the last
        // tick's radius whatever the previous mode was (AX 5.11).
        if cfg.gait.profile == GaitProfile::Seed {
            self.state.past_radius_m = self.state.radius_m;
        }
        self.state.radius_m = radii(v, &feet);

        let mut warnings = Warnings::default();
        let velocity = command.tripod_velocity(&cfg.joystick);
        let previous = self.state.mode;
        if self.state.consumed.is_some_and(|m| m != command.mode) {
            self.state.consumed = None;
        }
        // A vehicle on its side is stopped, and stays stopped: no mode walks it.
        self.state.tipped |= tipped(measured, cfg.thresholds.tip_attitude_rad);
        if self.state.tipped {
            warnings.set(Warnings::TIPPED);
        }
        let commanded = if self.state.consumed == Some(command.mode) || self.state.tipped {
            Mode::Halt
        } else {
            command.mode
        };
        let mode = sequence(previous, commanded, false);
        if mode != previous {
            self.state.modes.with(mode, |m| m.enter(&feet));
        }
        // The critical feet as they stand, for LEG MOTION's refusal (the listing feeds the last
        // Projection's set back to FetchCommand, AX 7.5).
        let critical = if mode == Mode::FootControl {
            critical_feet(
                &feet,
                measured.pitch_rad,
                measured.roll_rad,
                cfg.thresholds.static_margin_m,
            )
        } else {
            [false; LEG_COUNT]
        };
        let tick = ModeTick {
            command,
            velocity,
            radius_m: &self.state.radius_m,
            past_radius_m: &self.state.past_radius_m,
            critical: &critical,
            normalized: self.state.normalized,
        };
        let Outcome {
            mut body,
            done,
            refusal,
        } = self
            .state
            .modes
            .with(mode, |m| m.step(&tick, &mut feet, &ctx, &mut warnings));
        if mode == Mode::Normalize && done {
            self.state.normalized = true;
        }
        // UNSTABLE (CheckBodyStability) in every mode that moves the vehicle on the operator's
        // command; the N and I sequences re-stand the vehicle from whatever pose it is in.
        if !matches!(mode, Mode::Halt | Mode::Normalize | Mode::TripodInitialize) {
            check_body_stability(&mut feet, &mut body, &ctx, &mut warnings);
        }
        self.state.mode = sequence(mode, commanded, done);
        if done && mode.is_sequence() {
            self.state.consumed = Some(mode);
        }
        let step_height_m = match cfg.gait.profile {
            GaitProfile::Governed => ctx.step_height_m,
            GaitProfile::Seed => 0.0,
        };
        // A plan moved at a stroke (a foot set down where it touched) has not moved: the next
        // tick's "moving outward" (L4868) compares against the plan as this tick left it.
        if cfg.gait.profile == GaitProfile::Governed {
            self.state.past_radius_m = radii(v, &feet);
        }
        foot::mix(&mut feet, &body, dt_s);
        self.integrate_odometry(&body, dt_s);
        self.state.feet = Some(feet);
        self.state.tick += 1;

        let v = paced(&self.vehicle, self.rough.as_ref(), on_rough);
        let cfg = v.config();
        let stability = stability_of(&feet, measured, cfg.thresholds.static_margin_m);
        Plan {
            tick: self.state.tick,
            mode,
            feet: core::array::from_fn(|i| FootPlan {
                desired_pos_body_m: feet[i].desired_pos_body_m,
                // Sent led by the drives' lag where the vehicle asks it.
                desired_rate_body_m_s: crate::drive_lead::led_rate(
                    &v.legs()[i],
                    cfg,
                    &feet[i].desired_pos_body_m,
                    feet[i].desired_rate_body_m_s,
                    rate_before[i],
                    dt_s,
                ),
                phase: feet[i].phase,
                transfer: feet[i].transfer,
                contact: contact[i],
            }),
            body,
            // The tripod modes report the stick's (u, v, r), in Dual Tripod as the velocity
            // governor passes it (what the body is asked to do under "LIMITED n%"); the others
            // the body's commanded planar rates after the safeguards (the stick means foot or
            // body rates there).
            command: if mode == Mode::DualTripod {
                crate::velocity_governor::scaled(&velocity, self.state.modes.dual.speed_factor)
            } else if mode == Mode::ManualTripod {
                velocity
            } else {
                PlanarVelocity {
                    u_m_s: body.linear_m_s.x,
                    v_m_s: body.linear_m_s.y,
                    r_rad_s: body.angular_rad_s.z,
                }
            },
            static_margin_m: stability.static_margin_m,
            esm_m: stability.esm_m,
            support_boundary: stability.boundary,
            critical_feet: stability.critical,
            warnings,
            normalized: self.state.normalized,
            // Dual Tripod's own state: one left behind when the operator leaves D mid-way is
            // dropped when D is entered again, and is not shown meanwhile.
            special_section: mode == Mode::DualTripod && self.state.modes.dual.special.is_some(),
            special_count: self.state.modes.dual.special_count,
            speed_factor: if mode == Mode::DualTripod {
                // On rough ground the full stick itself is slower: the stick is held back by
                // that as well.
                let pace = if on_rough.is_some() {
                    cfg.joystick.tripod_linear_m_s
                        / self.vehicle.config().joystick.tripod_linear_m_s
                } else {
                    1.0
                };
                self.state.modes.dual.speed_factor * pace
            } else {
                1.0
            },
            rough_ground: on_rough,
            interchange_count: self.state.modes.dual.interchange_count
                + self.state.modes.manual.interchange_count,
            step_height_m,
            lost_foot_count: self.state.modes.dual.lost_foot_count(),
            refusal,
            selected_leg: (mode == Mode::FootControl).then_some(command.leg).flatten(),
            odometry: self.state.odometry,
            osp: self
                .state
                .modes
                .stabilize
                .osp_ab_m
                .map(|o| (o, self.state.modes.stabilize.present_ab_m)),
        }
    }

    /// Whether the vehicle stands on rough ground this tick, for a vehicle with a rough-ground
    /// pace: last tick's stance at this tick's measured attitude ([`crate::rough_ground`]).
    /// Every mode then moves at that pace (a Tripod Initialize on an incline places its feet
    /// as slowly as the Dual Tripod's).
    fn on_rough_ground(&self, measured: &Measured, step_height_m: f64) -> Option<Rough> {
        self.rough.as_ref()?;
        let feet = self.state.feet.as_ref()?;
        let measures_attitude =
            measured.status_flags & hexapod_vehicle::data_link::STATUS_NO_ATTITUDE_SENSOR == 0;
        let up = crate::context::up_in_body(measured.roll_rad, measured.pitch_rad);
        rough_ground::underfoot(
            feet,
            measures_attitude.then_some(&up),
            step_height_m,
            self.vehicle.config().gait.rough_slope_rad,
        )
    }

    fn integrate_odometry(&mut self, body: &BodyRates, dt_s: f64) {
        let o = &mut self.state.odometry;
        let (s, c) = o.yaw_rad.sin_cos();
        o.x_m += (c * body.linear_m_s.x - s * body.linear_m_s.y) * dt_s;
        o.y_m += (s * body.linear_m_s.x + c * body.linear_m_s.y) * dt_s;
        o.yaw_rad += body.angular_rad_s.z * dt_s;
    }
}

/// The vehicle at the pace of the ground: `rough`, its rough-ground pace, where
/// [`Planner::on_rough_ground`] said so (it says so only for a vehicle with one).
fn paced<'a>(
    vehicle: &'a Vehicle,
    rough: Option<&'a Vehicle>,
    on_rough: Option<Rough>,
) -> &'a Vehicle {
    match (rough, on_rough) {
        (Some(rough), Some(_)) => rough,
        _ => vehicle,
    }
}

/// The first feedback's feet: loaded feet support, the others are in transfer (Return).
fn initial_feet(
    actual: &[Point3<f64>; LEG_COUNT],
    load_n: &[f64; LEG_COUNT],
    threshold_n: f64,
) -> [Foot; LEG_COUNT] {
    core::array::from_fn(|i| {
        let mut f = Foot::standing(actual[i]);
        if load_n[i] < threshold_n {
            f.phase = FootPhase::Transfer;
            f.transfer = TransferState::Return;
            f.force_tare_n = load_n[i];
        }
        f
    })
}

/// One edge of the support boundary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoundaryEdge {
    /// The leg (index 0-5) the edge starts at, counter-clockwise.
    pub from_leg: usize,
    /// The leg it ends at.
    pub to_leg: usize,
    /// Its Energy Stability Level (eq. 5.21), m.
    pub energy_level_m: f64,
}

/// The support boundary's edges, counter-clockwise (at most one per leg; fixed-size, so a
/// [`Plan`] stays `Copy`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoundaryEdges {
    edges: [BoundaryEdge; LEG_COUNT],
    len: usize,
}

impl BoundaryEdges {
    /// The edges.
    pub fn as_slice(&self) -> &[BoundaryEdge] {
        &self.edges[..self.len]
    }
}

impl FromIterator<BoundaryEdge> for BoundaryEdges {
    /// The first six edges of `iter` (a boundary of six feet has six).
    fn from_iter<I: IntoIterator<Item = BoundaryEdge>>(iter: I) -> BoundaryEdges {
        let mut out = BoundaryEdges::default();
        for e in iter.into_iter().take(LEG_COUNT) {
            out.edges[out.len] = e;
            out.len += 1;
        }
        out
    }
}

/// What the plan says about stability.
struct Stability {
    static_margin_m: Option<f64>,
    esm_m: Option<f64>,
    boundary: BoundaryEdges,
    critical: [bool; LEG_COUNT],
}

/// Static and energy stability of the desired support feet at the measured attitude, the
/// support boundary with its levels, and the critical feet.
fn stability_of(feet: &[Foot; LEG_COUNT], measured: &Measured, threshold_m: f64) -> Stability {
    let critical = critical_feet(feet, measured.pitch_rad, measured.roll_rad, threshold_m);
    match foot::support_boundary(feet, measured.pitch_rad, measured.roll_rad) {
        Ok(b) => {
            // The boundary numbers the support feet in leg order. Both margins are the minima
            // of the per-edge values (one pass over the edges, not three).
            let legs: hexapod_vehicle::few::Few<usize> = (0..LEG_COUNT)
                .filter(|&i| feet[i].phase == FootPhase::Support)
                .collect();
            let levels = b.levels(&Vector2::zeros());
            let min = |f: fn(&EdgeLevel) -> f64| levels.iter().map(f).fold(f64::INFINITY, f64::min);
            Stability {
                static_margin_m: Some(min(|e| e.static_margin_m)),
                esm_m: Some(min(|e| e.energy_level_m)),
                boundary: levels
                    .iter()
                    .map(|e| BoundaryEdge {
                        from_leg: legs[e.from],
                        to_leg: legs[e.to],
                        energy_level_m: e.energy_level_m,
                    })
                    .collect(),
                critical,
            }
        }
        Err(_) => Stability {
            static_margin_m: None,
            esm_m: None,
            boundary: BoundaryEdges::default(),
            critical,
        },
    }
}
