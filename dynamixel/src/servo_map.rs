//! A robot's servo map (`configs/robots/<robot>/servos.toml`): which servo moves which joint,
//! and how a joint angle becomes a position tick:
//!
//! ```text
//! tick = centre tick + zero_offset_ticks + sign * ticks_per_rad * joint angle
//! ```
//!
//! The map is checked on load, and against the vehicle's joint limits: every angle the planner
//! may ask of a joint must land inside that servo's tick limits. Errors name the key.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::control_table::Model;
use crate::packet::{MAX_SERVO_ID, Protocol};

/// Legs and joints per leg.
const LEGS: usize = 6;
const JOINTS: usize = 3;

/// One joint's servo, as written in the file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointServo {
    /// The leg, 1-6 (1 LF, 2 RF, 3 LM, 4 RM, 5 LR, 6 RR).
    pub leg: u8,
    /// The joint, by the vehicle's joint name ("hip yaw", "femur", "knee").
    pub joint: String,
    /// The servo's ID on the bus.
    pub id: u8,
    /// +1 when the servo's positive direction is the joint's, -1 when it is the opposite.
    pub sign: i8,
    /// The tick of joint angle zero, from the servo's centre tick.
    pub zero_offset_ticks: i32,
    /// Ticks per radian (default: the model's).
    pub ticks_per_rad: Option<f64>,
    /// The lowest tick the servo may be sent.
    pub min_tick: i32,
    /// The highest tick the servo may be sent.
    pub max_tick: i32,
    /// The servo's model (default: the map's).
    pub model: Option<String>,
}

/// A servo map, as written in the file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoMapFile {
    /// The robot's name.
    pub robot: String,
    /// The vehicle file it belongs to, relative to the map.
    pub vehicle: PathBuf,
    /// The servos' model, where a joint does not say.
    pub model: String,
    /// How far ahead of the plan the goals are sent, s: a position servo lags a moving goal by
    /// its loop's time constant, and a goal led by the rate it moves at that long is reached
    /// when the plan is there (a velocity feed-forward; 0, the default: none).
    #[serde(default)]
    pub goal_lead_s: f64,
    /// Every joint's servo: 18 of them.
    pub joint: Vec<JointServo>,
}

/// The longest goal lead a map may ask, s.
pub const MAX_GOAL_LEAD_S: f64 = 0.5;

/// One joint's servo, checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappedServo {
    /// Its ID.
    pub id: u8,
    /// Its model.
    pub model: Model,
    /// +1 or -1.
    pub sign: f64,
    /// The tick of joint angle zero.
    pub zero_tick: f64,
    /// Ticks per radian.
    pub ticks_per_rad: f64,
    /// The lowest tick it may be sent.
    pub min_tick: i32,
    /// The highest.
    pub max_tick: i32,
}

impl MappedServo {
    /// The tick of a joint angle, within the servo's limits.
    pub fn tick(&self, joint_rad: f64) -> i32 {
        let t = (self.zero_tick + self.sign * self.ticks_per_rad * joint_rad).round();
        if t.is_nan() {
            self.zero_tick.round() as i32
        } else {
            t.clamp(f64::from(self.min_tick), f64::from(self.max_tick)) as i32
        }
    }

    /// The joint angle of a tick.
    pub fn angle_rad(&self, tick: i32) -> f64 {
        (f64::from(tick) - self.zero_tick) * self.sign / self.ticks_per_rad
    }

    /// A joint rate as the servo's (unsigned) rate, rad/s of its horn.
    pub fn servo_rate(&self, joint_rate_rad_s: f64) -> f64 {
        joint_rate_rad_s.abs() * self.ticks_per_rad / self.model.spec().ticks_per_rad
    }
}

/// A servo map, checked: `servo[leg][joint]`, legs and joints in the vehicle's order.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoMap {
    /// The robot's name.
    pub robot: String,
    /// The vehicle file, resolved against the map's directory.
    pub vehicle: PathBuf,
    /// The bus protocol (every model on one map speaks one).
    pub protocol: Protocol,
    /// How far ahead of the plan the goals are sent, s ([`ServoMapFile::goal_lead_s`]).
    pub goal_lead_s: f64,
    /// The servos.
    pub servo: [[MappedServo; JOINTS]; LEGS],
}

/// What is wrong with a servo map.
#[derive(Debug, thiserror::Error)]
pub enum ServoMapError {
    /// The file could not be read.
    #[error("cannot read servo map {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Malformed TOML, or a key missing, unknown or of the wrong type.
    #[error("servo map {origin}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// The parser's words.
        message: String,
    },
    /// Values that cannot be used, each with its key.
    #[error("servo map {origin}:\n  {}", .problems.join("\n  "))]
    Invalid {
        /// The file.
        origin: String,
        /// `key = value: problem`, one per line.
        problems: Vec<String>,
    },
}

impl ServoMap {
    /// Reads and checks the map at `path` against the vehicle's joint names (in joint order).
    pub fn load(path: &Path, joint_names: [&str; JOINTS]) -> Result<ServoMap, ServoMapError> {
        let text = read_file(path).map_err(|source| ServoMapError::Io {
            path: path.to_owned(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        ServoMap::from_toml_str(&text, &path.display().to_string(), dir, joint_names)
    }

    /// The vehicle file the map at `path` names (resolved against the map's directory): load
    /// it for the joint names and limits the map is checked against.
    pub fn vehicle_path(path: &Path) -> Result<PathBuf, ServoMapError> {
        let text = read_file(path).map_err(|source| ServoMapError::Io {
            path: path.to_owned(),
            source,
        })?;
        let file: ServoMapFile = toml::from_str(&text).map_err(|e| ServoMapError::Parse {
            origin: path.display().to_string(),
            message: e.to_string(),
        })?;
        Ok(path.parent().unwrap_or(Path::new(".")).join(file.vehicle))
    }

    /// Parses and checks a map; `dir` is where its vehicle path is relative to.
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        dir: &Path,
        joint_names: [&str; JOINTS],
    ) -> Result<ServoMap, ServoMapError> {
        let file: ServoMapFile = toml::from_str(text).map_err(|e| ServoMapError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let mut problems = Vec::new();
        let default_model = Model::from_name(&file.model);
        if default_model.is_none() {
            problems.push(format!("model = {:?}: {}", file.model, unknown_model()));
        }
        if !(file.goal_lead_s.is_finite() && (0.0..=MAX_GOAL_LEAD_S).contains(&file.goal_lead_s)) {
            problems.push(format!(
                "goal_lead_s = {}: must be 0-{MAX_GOAL_LEAD_S} s",
                file.goal_lead_s
            ));
        }
        let mut slots: [[Option<MappedServo>; JOINTS]; LEGS] = [[None; JOINTS]; LEGS];
        let mut protocol = default_model.map(|m| m.spec().protocol);
        for (i, j) in file.joint.iter().enumerate() {
            let key = |k: &str| format!("joint[{i}].{k}");
            let before = problems.len();
            let model = match &j.model {
                Some(name) => Model::from_name(name).or_else(|| {
                    problems.push(format!("{} = {name:?}: {}", key("model"), unknown_model()));
                    None
                }),
                None => default_model,
            };
            if !(1..=6).contains(&j.leg) {
                problems.push(format!("{} = {}: legs are 1-6", key("leg"), j.leg));
            }
            let joint = joint_names.iter().position(|n| *n == j.joint);
            if joint.is_none() {
                problems.push(format!(
                    "{} = {:?}: the vehicle's joints are {joint_names:?}",
                    key("joint"),
                    j.joint
                ));
            }
            if j.id > MAX_SERVO_ID {
                problems.push(format!(
                    "{} = {}: IDs are 0-{MAX_SERVO_ID}",
                    key("id"),
                    j.id
                ));
            }
            if let Some(other) = file.joint[..i].iter().position(|o| o.id == j.id) {
                problems.push(format!(
                    "{} = {}: joint[{other}] has that ID",
                    key("id"),
                    j.id
                ));
            }
            if j.sign != 1 && j.sign != -1 {
                problems.push(format!("{} = {}: must be 1 or -1", key("sign"), j.sign));
            }
            if let Some(t) = j.ticks_per_rad
                && !(t.is_finite() && t > 0.0)
            {
                problems.push(format!("{} = {t}: must be positive", key("ticks_per_rad")));
            }
            if let Some(m) = model {
                let s = m.spec();
                if protocol.is_some_and(|p| p != s.protocol) {
                    problems.push(format!(
                        "{} = {:?}: one bus speaks one protocol, and this model speaks the other",
                        key("model"),
                        s.name
                    ));
                }
                protocol = protocol.or(Some(s.protocol));
                for (k, v) in [("min_tick", j.min_tick), ("max_tick", j.max_tick)] {
                    if !(0..=s.max_tick).contains(&v) {
                        problems.push(format!(
                            "{} = {v}: an {} has ticks 0-{}",
                            key(k),
                            s.name,
                            s.max_tick
                        ));
                    }
                }
                if j.min_tick >= j.max_tick {
                    problems.push(format!(
                        "{} = {}: must be below max_tick ({})",
                        key("min_tick"),
                        j.min_tick,
                        j.max_tick
                    ));
                }
            }
            if problems.len() > before {
                continue;
            }
            let (Some(model), Some(joint)) = (model, joint) else {
                continue;
            };
            let leg = usize::from(j.leg - 1);
            if slots[leg][joint].is_some() {
                problems.push(format!(
                    "joint[{i}]: leg {} {} is mapped twice",
                    j.leg, j.joint
                ));
                continue;
            }
            let s = model.spec();
            slots[leg][joint] = Some(MappedServo {
                id: j.id,
                model,
                sign: f64::from(j.sign),
                zero_tick: f64::from(s.center_tick + j.zero_offset_ticks),
                ticks_per_rad: j.ticks_per_rad.unwrap_or(s.ticks_per_rad),
                min_tick: j.min_tick,
                max_tick: j.max_tick,
            });
        }
        // A joint without a servo, unless an entry's own problem already explains it.
        let entries_clean = problems.is_empty();
        for (leg, joints) in slots.iter().enumerate() {
            for (joint, slot) in joints.iter().enumerate() {
                if slot.is_none() && entries_clean {
                    problems.push(format!(
                        "joint: leg {} {} has no servo",
                        leg + 1,
                        joint_names[joint]
                    ));
                }
            }
        }
        let filled: Option<Vec<MappedServo>> = slots.iter().flatten().copied().collect();
        match (problems.is_empty(), protocol, filled) {
            (true, Some(protocol), Some(flat)) => Ok(ServoMap {
                robot: file.robot,
                vehicle: dir.join(&file.vehicle),
                protocol,
                goal_lead_s: file.goal_lead_s,
                servo: core::array::from_fn(|l| core::array::from_fn(|j| flat[l * JOINTS + j])),
            }),
            _ => Err(ServoMapError::Invalid {
                origin: origin.to_owned(),
                problems,
            }),
        }
    }

    /// Checks that every joint angle within the vehicle's limits lands inside its servo's
    /// tick limits; one problem per joint end that does not, naming the joint's entry.
    pub fn check_limits(
        &self,
        min_rad: [f64; JOINTS],
        max_rad: [f64; JOINTS],
        joint_names: [&str; JOINTS],
    ) -> Vec<String> {
        let mut problems = Vec::new();
        for (leg, joints) in self.servo.iter().enumerate() {
            for (joint, s) in joints.iter().enumerate() {
                for (end, rad) in [("min", min_rad[joint]), ("max", max_rad[joint])] {
                    let t = s.zero_tick + s.sign * s.ticks_per_rad * rad;
                    if t < f64::from(s.min_tick) - 0.5 || t > f64::from(s.max_tick) + 0.5 {
                        problems.push(format!(
                            "leg {} {} (ID {}): the vehicle's {end} {rad:.4} rad is tick {t:.0}, outside min_tick..max_tick {}..{}",
                            leg + 1,
                            joint_names[joint],
                            s.id,
                            s.min_tick,
                            s.max_tick
                        ));
                    }
                }
            }
        }
        problems
    }

    /// Every servo ID, legs then joints.
    pub fn ids(&self) -> [u8; LEGS * JOINTS] {
        core::array::from_fn(|k| self.servo[k / JOINTS][k % JOINTS].id)
    }
}

fn unknown_model() -> String {
    let names: Vec<&str> = Model::ALL.iter().map(|m| m.spec().name).collect();
    format!("the models known are {names:?}")
}

/// A servo map's text: a regular file only (a device or a pipe would hang the read).
fn read_file(path: &Path) -> std::io::Result<String> {
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a directory, a device or a pipe)",
        ));
    }
    std::fs::read_to_string(path)
}
