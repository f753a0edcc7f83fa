//! The PhantomX at its servos' speed, for the tests that drive it: the bundled file with its
//! joints at 5 rad/s (the AX-12A's and the XL430's unloaded speed less a fifth) and its Dual
//! Tripod rates and full stick derived from them (`[gait] full_stick = "derived"`), and with
//! [`with_rough_pace`] a slower pace on rough ground. Not a bundled vehicle: the bundled
//! PhantomX keeps its listed rates until every test of it holds at that speed
//! (docs/decisions.md, "Full stick from the legs").

use hexapod_vehicle::bundled_vehicles_dir;

/// Each joint's rate limit, rad/s.
pub const JOINT_RATE_RAD_S: f64 = 5.0;

/// Why the file could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ServoSpeedError {
    /// The bundled file could not be read.
    #[error("the bundled PhantomX file: {0}")]
    Read(#[from] std::io::Error),
    /// It is not the TOML it should be.
    #[error("the bundled PhantomX file: {0}")]
    Parse(#[from] toml::de::Error),
    /// A table the file must have is missing.
    #[error("the bundled PhantomX file has no [{0}] table")]
    Missing(&'static str),
    /// It could not be written back.
    #[error("the PhantomX at its servos' speed: {0}")]
    Write(#[from] toml::ser::Error),
}

/// The bundled PhantomX file's text at its servos' speed: a transfer using `share` of what the
/// joints allow (`gait.joint_rate_share`), the governor keeping `reserve_s` in hand
/// (`gait.governor_margin_s`) and its feet's rates led by `lead_s` (`gait.drive_lead_s`).
pub fn phantomx_toml(share: f64, reserve_s: f64, lead_s: f64) -> Result<String, ServoSpeedError> {
    let text = std::fs::read_to_string(bundled_vehicles_dir().join("phantomx.toml"))?;
    let mut table: toml::Table = toml::from_str(&text)?;
    let leg = table
        .get_mut("leg")
        .and_then(toml::Value::as_table_mut)
        .ok_or(ServoSpeedError::Missing("leg"))?;
    leg.insert(
        "joint_rate_limit".into(),
        toml::Value::Array(vec![JOINT_RATE_RAD_S.into(); 3]),
    );
    let gait = table
        .get_mut("gait")
        .and_then(toml::Value::as_table_mut)
        .ok_or(ServoSpeedError::Missing("gait"))?;
    gait.insert("full_stick".into(), "derived".into());
    gait.insert("joint_rate_share".into(), share.into());
    gait.insert("governor_margin_s".into(), reserve_s.into());
    gait.insert("drive_lead_s".into(), lead_s.into());
    Ok(toml::to_string(&table)?)
}

/// `text` (a vehicle file at its servos' speed) slowing its whole gait to `rough_share` of what
/// the joints allow on rough ground (`gait.rough_joint_rate_share`).
pub fn with_rough_pace(text: &str, rough_share: f64) -> Result<String, ServoSpeedError> {
    let mut table: toml::Table = toml::from_str(text)?;
    let gait = table
        .get_mut("gait")
        .and_then(toml::Value::as_table_mut)
        .ok_or(ServoSpeedError::Missing("gait"))?;
    gait.insert("rough_joint_rate_share".into(), rough_share.into());
    Ok(toml::to_string(&table)?)
}
