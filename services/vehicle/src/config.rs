//! The vehicle file: every constant of docs/decisions.md, "Vehicle models", read from TOML and validated.
//!
//! Structure errors (a missing key, an unknown key, a wrong type) come from the TOML reader and
//! name the key; value errors (a negative length, limits in the wrong order, a reach volume the
//! leg cannot reach) come from [`VehicleConfig::validate`] and name the key path and the value.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::frames::{LEG_COUNT, LegId};

/// A whole vehicle file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Name and mass.
    pub vehicle: VehicleInfo,
    /// Foot equilibrium positions, reach volumes and body height.
    pub geometry: Geometry,
    /// Leg mechanism and joint limits.
    pub leg: LegConfig,
    /// Foot rates of the swing sequences.
    pub rates: Rates,
    /// Full-stick scales of the joystick in each mode.
    pub joystick: JoystickScale,
    /// Contact and stability thresholds.
    pub thresholds: Thresholds,
    /// Normalize Body parameters.
    pub normalize: Normalize,
    /// Body Stabilization and Optimally Stable Position search parameters.
    pub stabilization: Stabilization,
    /// Dual Tripod switch points.
    pub dual_tripod: DualTripodSwitches,
    /// Scales of the sensor feedback words.
    pub sensors: Sensors,
    /// The walking gait's profile and step height (absent: the seed's gait, so a vehicle file
    /// written before the table existed, as in an older recording, walks as it did).
    #[serde(default)]
    pub gait: Gait,
    /// The shapes the simulator checks for collision with obstacles (absent: none checked).
    #[serde(default)]
    pub collision: Option<CollisionShape>,
}

/// `[collision]`: the body and every leg link as capsules, for the simulator's collision check
/// against obstacles (Chapter 3's courses). The body is the segment between the foremost and
/// the rearmost hip on the long axis, `body_radius_m` round it; each link is the segment between
/// two joints of the leg's chain, `link_radius_m` round it (the last one stops two radii short
/// of the foot, so a foot standing on an obstacle does not count).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CollisionShape {
    /// The body capsule's radius, m.
    pub body_radius_m: f64,
    /// Each leg link capsule's radius, m.
    pub link_radius_m: f64,
}

/// Which gait Dual Tripod walks.
#[derive(serde::Serialize, Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
pub enum GaitProfile {
    /// The listing's: the transfer tripod rises to `geometry.transfer_height_m`, SpecialSection
    /// at the sequence rates, no velocity governor.
    #[default]
    #[serde(rename = "seed")]
    Seed,
    /// Ours: the foot rises `gait.step_height_m` above the ground point it left, SpecialSection
    /// at the Dual Tripod rates and that height, and the velocity governor keeps the stick
    /// within what the transfer tripod can follow.
    #[serde(rename = "default")]
    Governed,
}

impl GaitProfile {
    /// Both, the seed's first.
    pub const ALL: [GaitProfile; 2] = [GaitProfile::Seed, GaitProfile::Governed];

    /// Its name in the vehicle file.
    pub fn name(self) -> &'static str {
        match self {
            GaitProfile::Seed => "seed",
            GaitProfile::Governed => "default",
        }
    }

    /// The profile named `name`.
    pub fn from_name(name: &str) -> Option<GaitProfile> {
        GaitProfile::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Where SpecialSection's ReturnTripod takes the lifted tripod (`[gait] special_section`; seed
/// L1303-1306: the seed's own design comparison).
#[derive(serde::Serialize, Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum SpecialSectionRule {
    /// The revised subroutine: to the foothold of the present command, so a tripod forced down
    /// early still has its full stride (the listing's, L5092-5382).
    #[default]
    Revised,
    /// The original: to the equilibrium position (the reach circle's centre), which the seed
    /// found to fall back into SpecialSection "for several consecutive cycles".
    Original,
}

/// Where a transfer foot is placed (`[gait] foothold`; seed section 4.5, L961).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FootholdRule {
    /// On the reach circle where the arc about the turning centre through the equilibrium
    /// point meets it (eqs. 4.83-4.90): the full stride.
    #[default]
    Arc,
    /// At the centre of the reach area: "very little calculation", but "the stride length is
    /// limited to half of the maximum possible".
    ReachCentre,
}

/// The vehicle file `text` with its `[gait] profile` set to `profile` (the file's other
/// settings as they are; its comments are not kept).
pub fn with_gait_profile(text: &str, profile: GaitProfile) -> Result<String, GaitProfileEdit> {
    let mut table: toml::Table = toml::from_str(text)?;
    let gait = table
        .entry("gait")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(gait) = gait {
        gait.insert("profile".into(), toml::Value::String(profile.name().into()));
    }
    Ok(toml::to_string(&table)?)
}

/// Why a vehicle file's gait profile could not be set ([`with_gait_profile`]).
#[derive(Debug, thiserror::Error)]
pub enum GaitProfileEdit {
    /// The file is not TOML.
    #[error(transparent)]
    Parse(#[from] toml::de::Error),
    /// The edited table could not be written back.
    #[error(transparent)]
    Write(#[from] toml::ser::Error),
}

/// `[gait]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gait {
    /// Which gait.
    #[serde(default)]
    pub profile: GaitProfile,
    /// The default profile's foot clearance above the ground point it lifted from, m.
    #[serde(default = "default_step_height")]
    pub step_height_m: f64,
    /// The lowest step height the operator can choose at run time, m (default: half of
    /// `step_height_m`).
    #[serde(default)]
    pub step_height_min_m: Option<f64>,
    /// The highest, m (default: twice `step_height_m`, within the leg's vertical reach).
    #[serde(default)]
    pub step_height_max_m: Option<f64>,
    /// One press of the operator's raise or lower key, m (default: a quarter of
    /// `step_height_m`).
    #[serde(default)]
    pub step_height_increment_m: Option<f64>,
    /// The governor's reserve: the transfer tripod must be able to touch down this long before
    /// a support foot reaches its safety circle, s.
    #[serde(default = "default_governor_margin")]
    pub governor_margin_s: f64,
    /// The default profile's footholds lie on this fraction of R_A (the seed's on R_A itself,
    /// beyond its own safety circle): a foot that lands there has room when the stick turns.
    #[serde(default = "default_place_fraction")]
    pub place_fraction: f64,
    /// Dual Tripod's SpecialSection: the revised one or the seed's original.
    #[serde(default)]
    pub special_section: SpecialSectionRule,
    /// Where transfer feet are placed: the arc foothold or the reach area's centre.
    #[serde(default)]
    pub foothold: FootholdRule,
    /// The default profile's Dual Tripod transfer rates and full stick: as `[rates]` and
    /// `[joystick]` list them, or derived from the legs ([`crate::walk_limits`]).
    #[serde(default)]
    pub full_stick: FullStick,
    /// With `full_stick = "derived"`: the share of the slowest foot speed the joints' rate
    /// limits allow that a transfer uses (the servo's correction and the body's motion need
    /// the rest).
    #[serde(default = "default_joint_rate_share")]
    pub joint_rate_share: f64,
    /// The rate drives' lag the planner leads a foot's rate change by, s: the default
    /// profile's feet sent to the servo with `lead x (change of rate) / tick` on top, within the
    /// joints' rate limits, so that a foot whose rate steps (a swing's end, a touchdown) is
    /// where it was planned once its drives have caught up. 0, the default: not led (the
    /// listed rates change slowly enough). At most [`MAX_DRIVE_LEAD_S`].
    #[serde(default)]
    pub drive_lead_s: f64,
    /// With `full_stick = "derived"`: the share of the joints' rate limits the gait uses on
    /// rough ground instead of `joint_rate_share` (the ground under the stance sloping
    /// `rough_slope_rad` or more, or a swing that met a face or found no ground where it left
    /// it), every transfer rate and the full stick derived again from it. None, the default:
    /// one pace on any ground.
    #[serde(default)]
    pub rough_joint_rate_share: Option<f64>,
    /// The slope of the ground under the stance from which it is rough, rad.
    #[serde(default = "default_rough_slope")]
    pub rough_slope_rad: f64,
}

/// The longest drive lead a vehicle file may ask, s.
pub const MAX_DRIVE_LEAD_S: f64 = 0.5;

/// Where the default profile's Dual Tripod rates come from (`[gait] full_stick`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FullStick {
    /// `[rates]` and `[joystick]` as the vehicle file lists them (the seed's rates for the OSU
    /// Hexapod and the ASV).
    #[default]
    Listed,
    /// From the joints' rate limits, the reach and the step height ([`crate::walk_limits`]);
    /// the seed profile still walks at the listed rates.
    Derived,
}

fn default_joint_rate_share() -> f64 {
    0.5
}

fn default_rough_slope() -> f64 {
    3f64.to_radians()
}

fn default_place_fraction() -> f64 {
    0.8
}

fn default_step_height() -> f64 {
    0.0508
}

fn default_governor_margin() -> f64 {
    0.3
}

/// The step heights an operator may choose at run time (`[gait]`, default profile).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepHeightRange {
    /// The vehicle file's step height: where a run starts.
    pub default_m: f64,
    /// Lowest.
    pub min_m: f64,
    /// Highest.
    pub max_m: f64,
    /// One key press.
    pub increment_m: f64,
}

impl StepHeightRange {
    /// `requested_m` kept within the range; a value that is not a finite positive number
    /// (an absent request is 0) is the default.
    pub fn clamp(&self, requested_m: f64) -> f64 {
        if requested_m.is_finite() && requested_m > 0.0 {
            requested_m.clamp(self.min_m, self.max_m)
        } else {
            self.default_m
        }
    }

    /// `from_m` raised (`steps` > 0) or lowered by whole increments, within the range.
    pub fn stepped(&self, from_m: f64, steps: i32) -> f64 {
        self.clamp(self.clamp(from_m) + f64::from(steps) * self.increment_m)
    }
}

impl Gait {
    /// The run-time step heights, with the defaults filled in for `geometry`'s vertical reach.
    pub fn step_height_range(&self, geometry: &Geometry) -> StepHeightRange {
        let reach = geometry.foot_z_max_m - geometry.foot_z_min_m;
        StepHeightRange {
            default_m: self.step_height_m,
            min_m: self.step_height_min_m.unwrap_or(self.step_height_m / 2.0),
            max_m: self
                .step_height_max_m
                .unwrap_or((2.0 * self.step_height_m).min(reach)),
            increment_m: self
                .step_height_increment_m
                .unwrap_or(self.step_height_m / 4.0),
        }
    }
}

impl Default for Gait {
    fn default() -> Gait {
        Gait {
            profile: GaitProfile::default(),
            step_height_m: default_step_height(),
            step_height_min_m: None,
            step_height_max_m: None,
            step_height_increment_m: None,
            governor_margin_s: default_governor_margin(),
            place_fraction: default_place_fraction(),
            special_section: SpecialSectionRule::default(),
            foothold: FootholdRule::default(),
            full_stick: FullStick::default(),
            joint_rate_share: default_joint_rate_share(),
            drive_lead_s: 0.0,
            rough_joint_rate_share: None,
            rough_slope_rad: default_rough_slope(),
        }
    }
}

/// `[vehicle]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VehicleInfo {
    /// Human-readable vehicle name.
    pub name: String,
    /// Total mass, used for energy in joules and the simulator's weight.
    pub mass_kg: f64,
}

/// `[geometry]`: body-frame geometry shared by both leg kinds.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Equilibrium foot XY per leg (centre of each reach circle, seed L2512).
    pub equilibrium_xy_m: [[f64; 2]; LEG_COUNT],
    /// Radius R_A of the reach circle (seed L2511).
    pub reach_radius_m: f64,
    /// Body-frame foot z at the top of the swing (seed L2509).
    pub transfer_height_m: f64,
    /// Lowest allowed body-frame foot z (seed L3424).
    pub foot_z_min_m: f64,
    /// Highest allowed body-frame foot z (seed L3424).
    pub foot_z_max_m: f64,
    /// Body height above the feet after Normalize Body (seed L4387).
    pub normalized_body_height_m: f64,
}

/// `[leg]`: the mechanism, tagged by `kind`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum LegConfig {
    /// Three revolute joints: hip yaw, femur pitch, knee pitch (knee up).
    Arthropod(ArthropodConfig),
    /// Hip yaw and a planar pantograph driven by two decoupled strokes.
    Pantograph(PantographConfig),
}

impl LegConfig {
    /// The hip (yaw axis) XY of each leg, body frame.
    pub fn hip_xy_m(&self) -> &[[f64; 2]; LEG_COUNT] {
        match self {
            LegConfig::Arthropod(a) => &a.hip_xy_m,
            LegConfig::Pantograph(p) => &p.hip_xy_m,
        }
    }
}

/// `[leg]` with `kind = "arthropod"`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArthropodConfig {
    /// Hip yaw axis XY per leg; the femur joint is at body z = 0.
    pub hip_xy_m: [[f64; 2]; LEG_COUNT],
    /// Horizontal offset from the yaw axis to the femur joint.
    pub coxa_m: f64,
    /// Femur length.
    pub femur_m: f64,
    /// Tibia length.
    pub tibia_m: f64,
    /// Lower joint limits [hip yaw, femur, knee] in rad.
    pub joint_min: [f64; 3],
    /// Upper joint limits [hip yaw, femur, knee] in rad.
    pub joint_max: [f64; 3],
    /// Joint rate limits in rad/s.
    pub joint_rate_limit: [f64; 3],
}

/// `[leg]` with `kind = "pantograph"`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PantographConfig {
    /// Hip yaw axis XY per leg.
    pub hip_xy_m: [[f64; 2]; LEG_COUNT],
    /// Foot motion per unit actuator stroke.
    pub pantograph_ratio: f64,
    /// Horizontal distance of the foot from the yaw axis at zero stroke.
    pub neutral_reach_m: f64,
    /// Body-frame foot z at zero stroke.
    pub neutral_z_m: f64,
    /// Lower joint limits [hip yaw (rad), horizontal stroke (m), vertical stroke (m)].
    pub joint_min: [f64; 3],
    /// Upper joint limits, same units.
    pub joint_max: [f64; 3],
    /// Joint rate limits [rad/s, m/s, m/s].
    pub joint_rate_limit: [f64; 3],
}

/// `[rates]`: swing foot rates (seed L2528-2538).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Dual Tripod LiftOff rate (FastLiftRate).
    pub dual_tripod_lift_m_s: f64,
    /// Dual Tripod Return rate (FastReturnRate).
    pub dual_tripod_return_m_s: f64,
    /// Dual Tripod PlaceDown rate (FastPlaceRate).
    pub dual_tripod_place_m_s: f64,
    /// Lift rate of the other sequences (LiftRate).
    pub sequence_lift_m_s: f64,
    /// Return rate of the other sequences (ReturnRate).
    pub sequence_return_m_s: f64,
    /// Place rate of the other sequences (PlaceRate).
    pub sequence_place_m_s: f64,
    /// Place-point arrival tolerance (MaxError).
    pub arrival_tolerance_m: f64,
}

/// `[joystick]`: full-stick scales (seed L3218, L3250, L3286, L4672).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JoystickScale {
    /// Linear rate at full stick in Dual and Manual Tripod.
    pub tripod_linear_m_s: f64,
    /// Yaw rate at full twist in Dual and Manual Tripod.
    pub tripod_angular_rad_s: f64,
    /// Body linear rate at full stick (LINEAR MOTION).
    pub body_linear_m_s: f64,
    /// Body angular rate at full stick (ANGULAR MOTION).
    pub body_angular_rad_s: f64,
    /// Single-foot rate at full stick (LEG MOTION).
    pub foot_m_s: f64,
    /// Dual and Manual Tripod's envelope of the stick, for a full stick derived from the legs
    /// ([`crate::walk_limits::WalkLimits::applied_to`]; never read from the file).
    #[serde(skip)]
    pub tripod_envelope: Option<crate::stick_envelope::StickEnvelope>,
}

/// `[thresholds]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// Contact force threshold in Dual and Manual Tripod (seed L2954).
    pub contact_tripod_n: f64,
    /// Contact force threshold in the other modes (seed L2956).
    pub contact_other_n: f64,
    /// Static stability margin for UNSTABLE and critical feet (seed L6130).
    pub static_margin_m: f64,
    /// Body accommodation rate as a fraction of the commanded foot rate (seed L3825).
    pub body_accommodation_ratio: f64,
    /// An attitude sensor reading more than this |pitch| or |roll| means the vehicle has tipped
    /// over (no walking machine stands at it): the planner stops it for good (TIPPED).
    #[serde(default = "default_tip_attitude_rad")]
    pub tip_attitude_rad: f64,
    /// An Energy Stability Margin under this is a LOW ESM warning on the console, in every
    /// mode: the vehicle stands, but little energy tips it (an operator's warning, not a
    /// safeguard; the planner refuses by the static margin). 0: no warning (a vehicle file
    /// before it).
    #[serde(default)]
    pub esm_warning_m: f64,
}

/// The default [`Thresholds::tip_attitude_rad`]: 43 deg, beyond the steepest incline a vehicle
/// file is walked on with its body level (20 deg) and the simulator's tipping tilt.
fn default_tip_attitude_rad() -> f64 {
    0.75
}

/// `[normalize]`: Normalize Body (seed L4164-4387).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Normalize {
    /// Erection levelling rate.
    pub erection_rate_rad_s: f64,
    /// Pitch and roll below which the body counts as level.
    pub level_tolerance_rad: f64,
    /// Elevation rate.
    pub elevation_rate_m_s: f64,
    /// Height error at which Elevation ends.
    pub height_tolerance_m: f64,
}

/// `[stabilization]`: Body Stabilization and the OSP search (seed L6414-6901).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Stabilization {
    /// Body speed while moving to the OSP.
    pub speed_m_s: f64,
    /// Distance to the OSP at which the move ends.
    pub arrival_tolerance_m: f64,
    /// Step length of the steepest-ascent search (Delta).
    pub osp_step_m: f64,
    /// Half-width of the blending band, in metres of energy level (EpsMax).
    pub osp_blend_band_m: f64,
    /// Stop when the minimum level improves by less than this over 4 steps (Change).
    pub osp_stop_change_m: f64,
    /// Pitch and roll below this are taken as zero.
    pub attitude_deadband_rad: f64,
}

/// `[dual_tripod]`: switch points as fractions of R_A.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DualTripodSwitches {
    /// Lift the transfer tripod when a support foot moving outward passes this (prose L949).
    pub switch_fraction: f64,
    /// Force a SpecialSection when a support foot moving outward passes this (seed L4885).
    pub safety_fraction: f64,
    /// Turning centre within this fraction of R_A of E uses the small-radius foothold (L4768).
    pub small_turn_fraction: f64,
}

/// `[sensors]`: full scales of the 10-bit feedback words (see [`crate::data_link`]).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sensors {
    /// Each foot-force component is quantized over +-this.
    pub foot_force_full_scale_n: f64,
    /// Pitch and roll are quantized over +-this.
    pub attitude_full_scale_rad: f64,
}

/// One value that fails validation.
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidValue {
    /// Dotted key path, e.g. `leg.femur_m` or `geometry.equilibrium_xy_m[2]`.
    pub key: String,
    /// The offending value, as written.
    pub value: String,
    /// What is wrong with it.
    pub problem: String,
}

impl core::fmt::Display for InvalidValue {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.problem)
    }
}

/// Why a vehicle file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read vehicle file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or a key is missing, unknown or of the wrong type.
    #[error("vehicle file {origin}: {message}")]
    Parse {
        /// File path or other origin of the text.
        origin: String,
        /// The reader's message, which names the key.
        message: String,
    },
    /// Values that parse but cannot describe a vehicle.
    #[error("vehicle file {origin}: invalid values:\n  {}", list(.problems))]
    Invalid {
        /// File path or other origin of the text.
        origin: String,
        /// Every problem found, in file order.
        problems: Vec<InvalidValue>,
    },
}

fn list(problems: &[InvalidValue]) -> String {
    problems
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n  ")
}

impl VehicleConfig {
    /// Parse and validate TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<VehicleConfig, ConfigError> {
        let config: VehicleConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_owned(),
            message: e.to_string(),
        })?;
        let problems = config.validate();
        if problems.is_empty() {
            Ok(config)
        } else {
            Err(ConfigError::Invalid {
                origin: origin.to_owned(),
                problems,
            })
        }
    }

    /// Read, parse and validate a vehicle file.
    pub fn load(path: impl AsRef<Path>) -> Result<VehicleConfig, ConfigError> {
        let path = path.as_ref();
        let text = crate::config_file::read_text(path).map_err(|source| ConfigError::Io {
            path: path.to_owned(),
            source,
        })?;
        VehicleConfig::from_toml_str(&text, &path.display().to_string())
    }

    /// Every value-level problem of this configuration (empty when it is usable).
    ///
    /// Reachability of the whole reach volume by the leg is checked separately by
    /// [`crate::Vehicle::from_config`], which needs the built kinematics.
    pub fn validate(&self) -> Vec<InvalidValue> {
        let mut v = Validator::default();
        v.positive("vehicle.mass_kg", self.vehicle.mass_kg);
        if self.vehicle.name.trim().is_empty() {
            v.push("vehicle.name", "\"\"", "must not be empty");
        }

        if let Some(c) = &self.collision {
            v.positive("collision.body_radius_m", c.body_radius_m);
            v.positive("collision.link_radius_m", c.link_radius_m);
        }

        let g = &self.geometry;
        v.side_points("geometry.equilibrium_xy_m", &g.equilibrium_xy_m);
        v.positive("geometry.reach_radius_m", g.reach_radius_m);
        v.finite("geometry.foot_z_min_m", g.foot_z_min_m);
        v.finite("geometry.foot_z_max_m", g.foot_z_max_m);
        if g.foot_z_max_m >= 0.0 {
            v.push(
                "geometry.foot_z_max_m",
                g.foot_z_max_m,
                "feet must be below the body (z < 0)",
            );
        }
        if g.foot_z_min_m >= g.foot_z_max_m {
            v.push(
                "geometry.foot_z_min_m",
                g.foot_z_min_m,
                &format!("must be below geometry.foot_z_max_m = {}", g.foot_z_max_m),
            );
        }
        v.within_z(
            "geometry.transfer_height_m",
            g.transfer_height_m,
            g.foot_z_min_m,
            g.foot_z_max_m,
        );
        v.positive(
            "geometry.normalized_body_height_m",
            g.normalized_body_height_m,
        );
        v.within_z(
            "geometry.normalized_body_height_m (as foot z)",
            -g.normalized_body_height_m,
            g.foot_z_min_m,
            g.foot_z_max_m,
        );
        // Reach circles must not overlap (prose L932), or two feet could collide.
        for a in 0..LEG_COUNT {
            for b in a + 1..LEG_COUNT {
                let [ax, ay] = g.equilibrium_xy_m[a];
                let [bx, by] = g.equilibrium_xy_m[b];
                let d = (ax - bx).hypot(ay - by);
                if d < 2.0 * g.reach_radius_m {
                    v.push(
                        "geometry.reach_radius_m",
                        g.reach_radius_m,
                        &format!(
                            "reach circles of legs {} and {} overlap ({d:.4} m apart)",
                            a + 1,
                            b + 1
                        ),
                    );
                }
            }
        }

        match &self.leg {
            LegConfig::Arthropod(a) => {
                v.side_points("leg.hip_xy_m", &a.hip_xy_m);
                v.non_negative("leg.coxa_m", a.coxa_m);
                v.positive("leg.femur_m", a.femur_m);
                v.positive("leg.tibia_m", a.tibia_m);
                v.joint_table(&a.joint_min, &a.joint_max, &a.joint_rate_limit);
            }
            LegConfig::Pantograph(p) => {
                v.side_points("leg.hip_xy_m", &p.hip_xy_m);
                v.positive("leg.pantograph_ratio", p.pantograph_ratio);
                v.positive("leg.neutral_reach_m", p.neutral_reach_m);
                v.finite("leg.neutral_z_m", p.neutral_z_m);
                if p.neutral_z_m >= 0.0 {
                    v.push(
                        "leg.neutral_z_m",
                        p.neutral_z_m,
                        "must be below the hip (< 0)",
                    );
                }
                v.joint_table(&p.joint_min, &p.joint_max, &p.joint_rate_limit);
            }
        }

        let r = &self.rates;
        v.rate(
            "rates.dual_tripod_lift_m_s",
            r.dual_tripod_lift_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "rates.dual_tripod_return_m_s",
            r.dual_tripod_return_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "rates.dual_tripod_place_m_s",
            r.dual_tripod_place_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "rates.sequence_lift_m_s",
            r.sequence_lift_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "rates.sequence_return_m_s",
            r.sequence_return_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "rates.sequence_place_m_s",
            r.sequence_place_m_s,
            MAX_LINEAR_M_S,
        );
        v.positive("rates.arrival_tolerance_m", r.arrival_tolerance_m);

        let j = &self.joystick;
        v.rate(
            "joystick.tripod_linear_m_s",
            j.tripod_linear_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "joystick.tripod_angular_rad_s",
            j.tripod_angular_rad_s,
            MAX_ANGULAR_RAD_S,
        );
        v.rate(
            "joystick.body_linear_m_s",
            j.body_linear_m_s,
            MAX_LINEAR_M_S,
        );
        v.rate(
            "joystick.body_angular_rad_s",
            j.body_angular_rad_s,
            MAX_ANGULAR_RAD_S,
        );
        v.rate("joystick.foot_m_s", j.foot_m_s, MAX_LINEAR_M_S);

        let t = &self.thresholds;
        v.positive("thresholds.contact_tripod_n", t.contact_tripod_n);
        v.positive("thresholds.contact_other_n", t.contact_other_n);
        v.positive("thresholds.static_margin_m", t.static_margin_m);
        v.fraction(
            "thresholds.body_accommodation_ratio",
            t.body_accommodation_ratio,
        );
        v.rate(
            "thresholds.tip_attitude_rad",
            t.tip_attitude_rad,
            core::f64::consts::FRAC_PI_2,
        );
        v.non_negative("thresholds.esm_warning_m", t.esm_warning_m);

        let n = &self.normalize;
        v.positive("normalize.erection_rate_rad_s", n.erection_rate_rad_s);
        v.positive("normalize.level_tolerance_rad", n.level_tolerance_rad);
        v.positive("normalize.elevation_rate_m_s", n.elevation_rate_m_s);
        v.positive("normalize.height_tolerance_m", n.height_tolerance_m);

        let s = &self.stabilization;
        v.positive("stabilization.speed_m_s", s.speed_m_s);
        v.positive("stabilization.arrival_tolerance_m", s.arrival_tolerance_m);
        v.positive("stabilization.osp_step_m", s.osp_step_m);
        v.positive("stabilization.osp_blend_band_m", s.osp_blend_band_m);
        v.positive("stabilization.osp_stop_change_m", s.osp_stop_change_m);
        v.non_negative(
            "stabilization.attitude_deadband_rad",
            s.attitude_deadband_rad,
        );

        let d = &self.dual_tripod;
        v.fraction("dual_tripod.switch_fraction", d.switch_fraction);
        v.fraction("dual_tripod.safety_fraction", d.safety_fraction);
        v.fraction("dual_tripod.small_turn_fraction", d.small_turn_fraction);
        if d.switch_fraction >= d.safety_fraction {
            v.push(
                "dual_tripod.switch_fraction",
                d.switch_fraction,
                &format!(
                    "must be below dual_tripod.safety_fraction = {}",
                    d.safety_fraction
                ),
            );
        }
        let gait = &self.gait;
        v.positive("gait.step_height_m", gait.step_height_m);
        if gait.step_height_m > g.foot_z_max_m - g.foot_z_min_m {
            v.push(
                "gait.step_height_m",
                gait.step_height_m,
                "must be within the leg's vertical reach (geometry.foot_z_max_m - foot_z_min_m)",
            );
        }
        let range = gait.step_height_range(g);
        v.positive("gait.step_height_min_m", range.min_m);
        v.positive("gait.step_height_increment_m", range.increment_m);
        if !(range.min_m <= gait.step_height_m && gait.step_height_m <= range.max_m) {
            v.push(
                "gait.step_height_m",
                gait.step_height_m,
                &format!(
                    "must be within gait.step_height_min_m = {} and gait.step_height_max_m = {}",
                    range.min_m, range.max_m
                ),
            );
        }
        if range.max_m > g.foot_z_max_m - g.foot_z_min_m {
            v.push(
                "gait.step_height_max_m",
                range.max_m,
                "must be within the leg's vertical reach (geometry.foot_z_max_m - foot_z_min_m)",
            );
        }
        v.non_negative("gait.governor_margin_s", gait.governor_margin_s);
        v.fraction("gait.place_fraction", gait.place_fraction);
        v.fraction("gait.joint_rate_share", gait.joint_rate_share);
        if let Some(rough) = gait.rough_joint_rate_share {
            if gait.full_stick != FullStick::Derived {
                v.push(
                    "gait.rough_joint_rate_share",
                    rough,
                    "needs gait.full_stick = \"derived\" (listed rates have no share to slow)",
                );
            } else if !(rough > 0.0 && rough <= gait.joint_rate_share) {
                v.push(
                    "gait.rough_joint_rate_share",
                    rough,
                    &format!(
                        "must be more than 0 and at most gait.joint_rate_share = {}",
                        gait.joint_rate_share
                    ),
                );
            }
        }
        if !(gait.rough_slope_rad > 0.0 && gait.rough_slope_rad < core::f64::consts::FRAC_PI_4) {
            v.push(
                "gait.rough_slope_rad",
                gait.rough_slope_rad,
                "must be more than 0 and less than pi/4 rad",
            );
        }
        if !(0.0..=MAX_DRIVE_LEAD_S).contains(&gait.drive_lead_s) {
            v.push(
                "gait.drive_lead_s",
                gait.drive_lead_s,
                &format!("must be 0-{MAX_DRIVE_LEAD_S} s"),
            );
        }
        v.positive(
            "sensors.foot_force_full_scale_n",
            self.sensors.foot_force_full_scale_n,
        );
        v.positive(
            "sensors.attitude_full_scale_rad",
            self.sensors.attitude_full_scale_rad,
        );
        v.problems
    }
}

/// Collects problems with their key paths.
#[derive(Default)]
struct Validator {
    problems: Vec<InvalidValue>,
}

/// The fastest linear rate a vehicle file may give, m/s (the ASV walked at 2.3 m/s; a body or a
/// foot faster than this is a typing error, not a vehicle).
pub const MAX_LINEAR_M_S: f64 = 10.0;
/// The fastest angular rate, rad/s.
pub const MAX_ANGULAR_RAD_S: f64 = 10.0;

impl Validator {
    fn push(&mut self, key: &str, value: impl core::fmt::Display, problem: &str) {
        self.problems.push(InvalidValue {
            key: key.to_owned(),
            value: value.to_string(),
            problem: problem.to_owned(),
        });
    }

    fn finite(&mut self, key: &str, x: f64) -> bool {
        if x.is_finite() {
            true
        } else {
            self.push(key, x, "must be a finite number");
            false
        }
    }

    fn positive(&mut self, key: &str, x: f64) {
        if self.finite(key, x) && x <= 0.0 {
            self.push(key, x, "must be positive");
        }
    }

    /// Positive and at most `max`: a rate beyond any walking machine's is a typing error.
    fn rate(&mut self, key: &str, x: f64, max: f64) {
        if self.finite(key, x) && !(x > 0.0 && x <= max) {
            self.push(key, x, &format!("must be in (0, {max}]"));
        }
    }

    fn non_negative(&mut self, key: &str, x: f64) {
        if self.finite(key, x) && x < 0.0 {
            self.push(key, x, "must not be negative");
        }
    }

    fn fraction(&mut self, key: &str, x: f64) {
        if self.finite(key, x) && !(x > 0.0 && x <= 1.0) {
            self.push(key, x, "must be in (0, 1]");
        }
    }

    fn within_z(&mut self, key: &str, z: f64, lo: f64, hi: f64) {
        if self.finite(key, z) && !(lo..=hi).contains(&z) {
            self.push(
                key,
                z,
                &format!("must lie within the foot z limits [{lo}, {hi}]"),
            );
        }
    }

    /// Per-leg XY points: finite, and on the leg's own side (odd legs at +Y).
    fn side_points(&mut self, key: &str, points: &[[f64; 2]; LEG_COUNT]) {
        for (leg, &[x, y]) in LegId::ALL.iter().zip(points) {
            let k = format!("{key}[{}] ({leg})", leg.index());
            if self.finite(&k, x) && self.finite(&k, y) && y * leg.side().y_sign() <= 0.0 {
                self.push(
                    &k,
                    format!("[{x}, {y}]"),
                    &format!("y must be on the leg's side ({:?})", leg.side()),
                );
            }
        }
    }

    fn joint_table(&mut self, min: &[f64; 3], max: &[f64; 3], rate: &[f64; 3]) {
        for j in 0..3 {
            let (kmin, kmax) = (format!("leg.joint_min[{j}]"), format!("leg.joint_max[{j}]"));
            if self.finite(&kmin, min[j]) && self.finite(&kmax, max[j]) && min[j] >= max[j] {
                self.push(&kmin, min[j], &format!("must be below {kmax} = {}", max[j]));
            }
            self.positive(&format!("leg.joint_rate_limit[{j}]"), rate[j]);
        }
    }
}
