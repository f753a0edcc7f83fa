//! A loaded vehicle: its configuration plus the six leg models and reach cylinders built from it.

use std::path::Path;

use nalgebra::{Point2, Point3};

use crate::config::{ConfigError, FullStick, GaitProfile, InvalidValue, LegConfig, VehicleConfig};
use crate::frames::{LEG_COUNT, LegId};
use crate::kinematics::{ArthropodLeg, JointLimits, Leg, LegKinematics, PantographLeg};
use crate::reach::ReachCylinder;
use crate::walk_limits;

/// The grid (rings, spokes, levels) over which a reach cylinder is checked at load, and over
/// which [`walk_limits`] finds the legs' speeds.
pub(crate) const REACH_GRID: (usize, usize, usize) = (4, 16, 5);

/// Standard gravity.
pub const GRAVITY_M_S2: f64 = 9.80665;

/// A vehicle ready for the planner, servo and simulator.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    config: VehicleConfig,
    legs: [Leg; LEG_COUNT],
    reach: [ReachCylinder; LEG_COUNT],
}

impl Vehicle {
    /// Build from a validated configuration. Fails when any leg cannot reach a point of its own
    /// reach cylinder within its joint limits (sampled on a coarse grid; the tests use a dense one).
    pub fn from_config(config: VehicleConfig) -> Result<Vehicle, ConfigError> {
        let problems = config.validate();
        if !problems.is_empty() {
            return Err(ConfigError::Invalid {
                origin: config.vehicle.name.clone(),
                problems,
            });
        }
        let g = &config.geometry;
        let reach = LegId::ALL.map(|leg| {
            let [x, y] = g.equilibrium_xy_m[leg.index()];
            ReachCylinder {
                centre_xy_m: Point2::new(x, y),
                radius_m: g.reach_radius_m,
                z_min_m: g.foot_z_min_m,
                z_max_m: g.foot_z_max_m,
            }
        });
        let legs = LegId::ALL.map(|leg| build_leg(&config.leg, leg));
        let problems: Vec<InvalidValue> = LegId::ALL
            .iter()
            .filter_map(|leg| {
                let cyl = &reach[leg.index()];
                cyl.grid(REACH_GRID.0, REACH_GRID.1, REACH_GRID.2)
                    .into_iter()
                    .find_map(|p| {
                        legs[leg.index()].inverse(&p).err().map(|e| InvalidValue {
                            key: format!("leg ({leg})"),
                            value: format!("[{:.4}, {:.4}, {:.4}]", p.x, p.y, p.z),
                            problem: format!("reach cylinder point not reachable: {e}"),
                        })
                    })
            })
            .collect();
        if !problems.is_empty() {
            return Err(ConfigError::Invalid {
                origin: config.vehicle.name.clone(),
                problems,
            });
        }
        // The default profile's rates from what the legs allow, where the file asks for it.
        let config = match (config.gait.profile, config.gait.full_stick) {
            (GaitProfile::Governed, FullStick::Derived) => {
                walk_limits::derive(&config, &legs, &reach)
                    .map_err(|e| ConfigError::Invalid {
                        origin: config.vehicle.name.clone(),
                        problems: vec![InvalidValue {
                            key: "gait.full_stick".into(),
                            value: "\"derived\"".into(),
                            problem: e.to_string(),
                        }],
                    })?
                    .applied_to(config)
            }
            _ => config,
        };
        Ok(Vehicle {
            config,
            legs,
            reach,
        })
    }

    /// Parse, validate and build from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Vehicle, ConfigError> {
        let config = VehicleConfig::from_toml_str(text, origin)?;
        Vehicle::from_config(config).map_err(|e| match e {
            ConfigError::Invalid { problems, .. } => ConfigError::Invalid {
                origin: origin.to_owned(),
                problems,
            },
            other => other,
        })
    }

    /// Read, validate and build from a vehicle file.
    pub fn load(path: impl AsRef<Path>) -> Result<Vehicle, ConfigError> {
        let path = path.as_ref();
        let text = crate::config_file::read_text(path).map_err(|source| ConfigError::Io {
            path: path.to_owned(),
            source,
        })?;
        Vehicle::from_toml_str(&text, &path.display().to_string())
    }

    /// The configuration this vehicle was built from.
    pub fn config(&self) -> &VehicleConfig {
        &self.config
    }

    /// The kinematic model of one leg.
    pub fn leg(&self, leg: LegId) -> &Leg {
        &self.legs[leg.index()]
    }

    /// All six leg models, by leg index.
    pub fn legs(&self) -> &[Leg; LEG_COUNT] {
        &self.legs
    }

    /// The reach cylinder of one foot.
    pub fn reach(&self, leg: LegId) -> &ReachCylinder {
        &self.reach[leg.index()]
    }

    /// The equilibrium foot position at the normalized body height: where Normalize Body puts
    /// each foot (seed L2519-2525 use the transfer height for the place points; this is the
    /// stance point under a normalized body).
    pub fn stance_foot_body_m(&self, leg: LegId) -> Point3<f64> {
        let c = self.reach[leg.index()].centre_xy_m;
        Point3::new(c.x, c.y, -self.config.geometry.normalized_body_height_m)
    }

    /// The vehicle as it walks on rough ground (`[gait] rough_joint_rate_share`): its Dual
    /// Tripod rates and full stick derived again from its legs at that share. `None` where the
    /// file asks for one pace only (or lists its rates).
    pub fn on_rough_ground(&self) -> Option<Vehicle> {
        let share = self.config.gait.rough_joint_rate_share?;
        if self.config.gait.profile != GaitProfile::Governed
            || self.config.gait.full_stick != FullStick::Derived
        {
            return None;
        }
        let mut config = self.config.clone();
        config.gait.joint_rate_share = share;
        // The same legs and reach as the derivation at the other share: it cannot fail here.
        let limits = walk_limits::derive(&config, &self.legs, &self.reach).ok()?;
        Some(Vehicle {
            config: limits.applied_to(config),
            legs: self.legs,
            reach: self.reach,
        })
    }

    /// The vehicle's weight m·g.
    pub fn weight_n(&self) -> f64 {
        self.config.vehicle.mass_kg * GRAVITY_M_S2
    }
}

fn build_leg(config: &LegConfig, leg: LegId) -> Leg {
    match config {
        LegConfig::Arthropod(a) => {
            let [x, y] = a.hip_xy_m[leg.index()];
            Leg::Arthropod(ArthropodLeg::new(
                leg,
                Point2::new(x, y),
                a.coxa_m,
                a.femur_m,
                a.tibia_m,
                JointLimits {
                    min: a.joint_min,
                    max: a.joint_max,
                    rate: a.joint_rate_limit,
                    names: ArthropodLeg::JOINT_NAMES,
                },
            ))
        }
        LegConfig::Pantograph(p) => {
            let [x, y] = p.hip_xy_m[leg.index()];
            Leg::Pantograph(PantographLeg::new(
                leg,
                Point2::new(x, y),
                p.pantograph_ratio,
                p.neutral_reach_m,
                p.neutral_z_m,
                JointLimits {
                    min: p.joint_min,
                    max: p.joint_max,
                    rate: p.joint_rate_limit,
                    names: PantographLeg::JOINT_NAMES,
                },
            ))
        }
    }
}
