//! The simulator's part of a scenario file: the vehicle file, the terrain, the initial pose and
//! the physical parameters. Paths are relative to the scenario file.
//!
//! ```toml
//! vehicle = "../vehicles/osu-hexapod.toml"
//! [terrain.base]
//! kind = "incline"           # or "flat"
//! slope_rad = 0.3490658503988659
//! [initial]
//! height_m = 0.4572          # body origin above the ground below it (default: normalized)
//! feet = "terrain"           # "body" (default) | "terrain"; or give foot_pos_body_m
//! [sim]
//! watchdog_timeout_s = 0.25  # every [sim] key is optional
//! ```

use std::path::{Path, PathBuf};

use hexapod_vehicle::GaitProfile;
use hexapod_vehicle::{ConfigError, LEG_COUNT, LegId, Vehicle};
use nalgebra::{Point3, Vector3};
use serde::Deserialize;

use crate::body_pose::BodyPose;
use crate::sim::{SimError, SimParams, SimState, Simulator};
use crate::terrain::{Terrain, TerrainConfig};

/// The scenario file, as the simulator reads it.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name.
    #[serde(default)]
    pub name: Option<String>,
    /// What the scenario shows.
    #[serde(default)]
    pub description: Option<String>,
    /// The vehicle file, relative to the scenario file.
    pub vehicle: PathBuf,
    /// The ground.
    #[serde(default)]
    pub terrain: TerrainConfig,
    /// Where the vehicle starts.
    #[serde(default)]
    pub initial: InitialPose,
    /// Overrides of the physical parameters.
    #[serde(default)]
    pub sim: SimOverrides,
    /// How long the scenario runs (read by the input service's timeline).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// The gait profile the planner walks this scenario with ("seed" or "default"), over the
    /// vehicle file's `[gait] profile`; `hexapod run` hands the services, and records, the
    /// vehicle file with it set.
    #[serde(default)]
    pub gait_profile: Option<String>,
    /// Timed operator inputs (read and validated by the input service, never by the simulator:
    /// nothing that drives the vehicle may depend on the simulator, and the reverse is kept
    /// symmetric here).
    #[serde(default)]
    pub inputs: Option<toml::Value>,
}

/// How the initial feet are placed when `foot_pos_body_m` is not given.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FeetPlacement {
    /// Each foot at its equilibrium XY in the body frame, straight down (body -Z) to the ground.
    #[default]
    Body,
    /// Each foot at its equilibrium XY in a frame parallel to the base terrain plane, down its
    /// normal to the ground: how a vehicle stands after being set on a slope parallel to it,
    /// whatever its body attitude is now.
    Terrain,
}

/// `[initial]`: the starting pose.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialPose {
    /// World X of the body origin.
    #[serde(default)]
    pub x_m: f64,
    /// World Y of the body origin.
    #[serde(default)]
    pub y_m: f64,
    /// Heading.
    #[serde(default)]
    pub yaw_rad: f64,
    /// Pitch (positive = nose down).
    #[serde(default)]
    pub pitch_rad: f64,
    /// Roll (positive = right side down).
    #[serde(default)]
    pub roll_rad: f64,
    /// Body origin above the ground directly below it (default: the normalized body height).
    #[serde(default)]
    pub height_m: Option<f64>,
    /// Foot placement rule.
    #[serde(default)]
    pub feet: FeetPlacement,
    /// Explicit body-frame feet, legs 1..6 (overrides `feet`); feet above the ground start lifted.
    #[serde(default)]
    pub foot_pos_body_m: Option<[[f64; 3]; LEG_COUNT]>,
}

/// `[sim]`: optional overrides of [`SimParams::defaults_for`].
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimOverrides {
    /// See [`SimParams::actuator_time_constant_s`].
    pub actuator_time_constant_s: Option<f64>,
    /// See [`SimParams::foot_stiffness_n_per_m`].
    pub foot_stiffness_n_per_m: Option<f64>,
    /// See [`SimParams::watchdog_timeout_s`].
    pub watchdog_timeout_s: Option<f64>,
    /// See [`SimParams::max_tilt_rad`].
    pub max_tilt_rad: Option<f64>,
    /// See [`SimParams::max_tilt_step_rad`].
    pub max_tilt_step_rad: Option<f64>,
    /// See [`SimParams::min_support_margin_m`].
    pub min_support_margin_m: Option<f64>,
    /// See [`SimParams::slip_distance_m`].
    pub slip_distance_m: Option<f64>,
}

/// Why a scenario cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or a key is missing, unknown or of the wrong type.
    #[error("scenario {origin}: {message}")]
    Parse {
        /// Where the text came from.
        origin: String,
        /// The reader's message, which names the key.
        message: String,
    },
    /// The vehicle file named by the scenario is broken.
    #[error("scenario {origin}: {source}")]
    Vehicle {
        /// Where the scenario came from.
        origin: String,
        /// The vehicle file's error.
        source: ConfigError,
    },
    /// Values that parse but cannot be simulated.
    #[error("scenario {origin}: invalid values:\n  {}", .problems.iter().map(|(k, m)| format!("{k}: {m}")).collect::<Vec<_>>().join("\n  "))]
    Invalid {
        /// Where the scenario came from.
        origin: String,
        /// `(key, problem)` pairs.
        problems: Vec<(String, String)>,
    },
    /// The initial stance cannot be simulated.
    #[error("scenario {origin}: {source}")]
    Stance {
        /// Where the scenario came from.
        origin: String,
        /// Why.
        source: SimError,
    },
}

/// A loaded scenario: the simulator and its settled initial state.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file as read.
    pub file: ScenarioFile,
    /// The simulated vehicle on its terrain.
    pub simulator: Simulator,
    /// The settled initial state.
    pub initial_state: SimState,
}

impl Scenario {
    /// Read a scenario file (and the vehicle file it names).
    pub fn load(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
        let path = path.as_ref();
        let text =
            hexapod_vehicle::config_file::read_text(path).map_err(|source| ScenarioError::Io {
                path: path.to_owned(),
                source,
            })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Scenario::from_toml_str(&text, &path.display().to_string(), base)
    }

    /// Parse scenario text; relative paths resolve against `base_dir`.
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        base_dir: &Path,
    ) -> Result<Scenario, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let vehicle = Vehicle::load(base_dir.join(&file.vehicle)).map_err(|source| {
            ScenarioError::Vehicle {
                origin: origin.to_owned(),
                source,
            }
        })?;
        let invalid = |problems| ScenarioError::Invalid {
            origin: origin.to_owned(),
            problems,
        };
        if let Some(name) = &file.gait_profile
            && GaitProfile::from_name(name).is_none()
        {
            return Err(invalid(vec![(
                "gait_profile".to_owned(),
                format!("{name:?} is not a gait profile (seed or default)"),
            )]));
        }
        let terrain = Terrain::new(file.terrain.clone()).map_err(invalid)?;
        let params = resolve_params(&vehicle, &terrain, &file.sim).map_err(invalid)?;
        let simulator = Simulator::new(vehicle, terrain, params);
        let initial_state = initial_state(&simulator, &file.initial).map_err(|e| match e {
            InitialError::Invalid(p) => invalid(p),
            InitialError::Sim(source) => ScenarioError::Stance {
                origin: origin.to_owned(),
                source,
            },
        })?;
        Ok(Scenario {
            file,
            simulator,
            initial_state,
        })
    }
}

/// Defaults for the vehicle and terrain, then the file's overrides, validated.
fn resolve_params(
    vehicle: &Vehicle,
    terrain: &Terrain,
    o: &SimOverrides,
) -> Result<SimParams, Vec<(String, String)>> {
    let d = SimParams::defaults_for(vehicle, terrain);
    let p = SimParams {
        actuator_time_constant_s: o
            .actuator_time_constant_s
            .unwrap_or(d.actuator_time_constant_s),
        foot_stiffness_n_per_m: o.foot_stiffness_n_per_m.unwrap_or(d.foot_stiffness_n_per_m),
        watchdog_timeout_s: o.watchdog_timeout_s.unwrap_or(d.watchdog_timeout_s),
        max_tilt_rad: o.max_tilt_rad.unwrap_or(d.max_tilt_rad),
        max_tilt_step_rad: o.max_tilt_step_rad.unwrap_or(d.max_tilt_step_rad),
        min_support_margin_m: o.min_support_margin_m.unwrap_or(d.min_support_margin_m),
        slip_distance_m: o.slip_distance_m.unwrap_or(d.slip_distance_m),
    };
    let mut problems = Vec::new();
    for (key, value, ok) in [
        (
            "sim.actuator_time_constant_s",
            p.actuator_time_constant_s,
            p.actuator_time_constant_s >= 0.0,
        ),
        (
            "sim.foot_stiffness_n_per_m",
            p.foot_stiffness_n_per_m,
            p.foot_stiffness_n_per_m > 0.0,
        ),
        (
            "sim.watchdog_timeout_s",
            p.watchdog_timeout_s,
            p.watchdog_timeout_s > 0.0,
        ),
        (
            "sim.max_tilt_rad",
            p.max_tilt_rad,
            p.max_tilt_rad > 0.0 && p.max_tilt_rad < 1.5,
        ),
        (
            "sim.max_tilt_step_rad",
            p.max_tilt_step_rad,
            p.max_tilt_step_rad > 0.0,
        ),
        (
            "sim.min_support_margin_m",
            p.min_support_margin_m,
            p.min_support_margin_m >= 0.0,
        ),
        (
            "sim.slip_distance_m",
            p.slip_distance_m,
            p.slip_distance_m > 0.0,
        ),
    ] {
        if !(value.is_finite() && ok) {
            problems.push((key.to_owned(), format!("{value} is out of range")));
        }
    }
    if problems.is_empty() {
        Ok(p)
    } else {
        Err(problems)
    }
}

enum InitialError {
    Invalid(Vec<(String, String)>),
    Sim(SimError),
}

/// The settled state for an `[initial]` table.
fn initial_state(sim: &Simulator, init: &InitialPose) -> Result<SimState, InitialError> {
    let values = [
        init.x_m,
        init.y_m,
        init.yaw_rad,
        init.pitch_rad,
        init.roll_rad,
        init.height_m.unwrap_or(1.0),
    ];
    if values.iter().any(|v| !v.is_finite()) {
        return Err(InitialError::Invalid(vec![(
            "initial".into(),
            format!("non-finite pose value in {values:?}"),
        )]));
    }
    let height = init
        .height_m
        .unwrap_or(sim.vehicle().config().geometry.normalized_body_height_m);
    if height <= 0.0 {
        return Err(InitialError::Invalid(vec![(
            "initial.height_m".into(),
            format!("{height} must be positive"),
        )]));
    }
    let pose = BodyPose {
        position_world_m: Point3::new(
            init.x_m,
            init.y_m,
            sim.terrain().at(0.0).height_m(init.x_m, init.y_m) + height,
        ),
        yaw_rad: init.yaw_rad,
        pitch_rad: init.pitch_rad,
        roll_rad: init.roll_rad,
    };
    let feet = match init.foot_pos_body_m {
        Some(explicit) => {
            if explicit.iter().flatten().any(|v| !v.is_finite()) {
                return Err(InitialError::Invalid(vec![(
                    "initial.foot_pos_body_m".into(),
                    "non-finite coordinate".into(),
                )]));
            }
            explicit.map(|[x, y, z]| Point3::new(x, y, z))
        }
        None => placed_feet(sim, &pose, init.feet).map_err(|leg| {
            InitialError::Invalid(vec![(
                "initial.feet".into(),
                format!(
                    "leg {}: no ground below its reach area along the placement direction",
                    leg.number()
                ),
            )])
        })?,
    };
    sim.settle(pose, &feet).map_err(InitialError::Sim)
}

/// Feet at their equilibrium XY, brought down to the ground by the placement rule; the leg whose
/// foot finds no ground that way is the error.
fn placed_feet(
    sim: &Simulator,
    pose: &BodyPose,
    placement: FeetPlacement,
) -> Result<[Point3<f64>; LEG_COUNT], LegId> {
    let terrain = sim.terrain().at(0.0);
    let rotation = pose.rotation();
    let origin = pose.position_world_m;
    let (start, down) = match placement {
        FeetPlacement::Body => (None, rotation * -Vector3::z()),
        FeetPlacement::Terrain => {
            let n = terrain.base_normal().into_inner();
            let heading = Vector3::new(pose.yaw_rad.cos(), pose.yaw_rad.sin(), 0.0);
            let x_t = (heading - n * heading.dot(&n)).normalize();
            let y_t = n.cross(&x_t);
            (Some((x_t, y_t)), -n)
        }
    };
    let mut feet = [Point3::origin(); LEG_COUNT];
    for leg in LegId::ALL {
        let c = sim.vehicle().reach(leg).centre_xy_m;
        let above = match start {
            None => origin + rotation * Vector3::new(c.x, c.y, 0.0),
            Some((x_t, y_t)) => origin + x_t * c.x + y_t * c.y,
        };
        // Walk along `down` until the point is on the ground: Newton steps on the height above
        // the ground, with its slope along `down` measured (on an incline that slope is not
        // `down.z`; taking it for that diverges on a steep one).
        let gap = |s: f64| {
            let p = above + down * s;
            p.z - terrain.height_m(p.x, p.y)
        };
        let mut s = 0.0;
        let mut on_ground = false;
        for _ in 0..PLACEMENT_STEPS {
            let g = gap(s);
            if g.abs() < 1e-12 {
                on_ground = true;
                break;
            }
            let slope = (gap(s + SLOPE_STEP_M) - g) / SLOPE_STEP_M;
            if slope.is_nan() || slope >= 0.0 {
                break; // the ray does not go down towards the ground here
            }
            s -= g / slope;
        }
        if !on_ground || !s.is_finite() {
            return Err(leg);
        }
        let foot_world = above + down * s;
        feet[leg.index()] = Point3::from(rotation.inverse() * (foot_world - origin));
    }
    Ok(feet)
}

/// Newton steps a foot's placement may take.
const PLACEMENT_STEPS: usize = 50;
/// The step of the slope's difference quotient, m.
const SLOPE_STEP_M: f64 = 1e-6;
