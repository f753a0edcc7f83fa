//! The simulated vehicle's configuration (its section of the service file `hexapod run`
//! writes; by hand, a file of its own: `hexapod-sim sim.toml` with a `[sim]` section).

use std::path::PathBuf;

use crate::far_end::LineKind;

/// The simulator's configuration.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Where to write the pseudo-terminal's path (without it, the path is printed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pty_path_file: Option<PathBuf>,
    /// Send nothing until this file exists (the launcher creates it once every service
    /// listens).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_file: Option<PathBuf>,
    /// The scenario's end: the run covers ticks 0..end-1; the vehicle then stands idle.
    #[serde(
        default,
        with = "hexapod_clock::tick_field",
        skip_serializing_if = "Option::is_none"
    )]
    pub end_tick: Option<u64>,
    /// Answer as a Dynamixel servo bus (`"dynamixel1"`, `"dynamixel2"`) instead of the OSU
    /// data link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bus: Option<hexapod_dynamixel::Protocol>,
    /// The robot's servo map (`configs/robots/<robot>/servos.toml`), with `bus`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<PathBuf>,
    /// Test aid, on a bus: servos on the map but not on the line.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bus_missing: Vec<u8>,
    /// Test aid, on a bus: every Nth status packet goes out corrupted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bus_corrupt_every: Option<u32>,
    /// Test aid, on a bus: every Nth status packet (and what follows it) goes out 30 ms late.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bus_late_every: Option<u32>,
    /// Test aid, on the OSU data link: line noise before every Nth feedback frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_noise_every: Option<u64>,
}

/// A simulator configuration that cannot run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SimConfigError {
    /// A bus without its servo map.
    #[error("bus needs robot (the servo map)")]
    NoServoMap,
    /// A bus's test aid on the OSU data link, or the other way round.
    #[error("{0} is a test aid of the other line")]
    OtherLine(&'static str),
}

impl SimConfig {
    /// What the line is, with its faults.
    pub fn line(&self) -> Result<LineKind, SimConfigError> {
        match (self.bus, &self.robot) {
            (Some(_), _) if self.line_noise_every.is_some() => {
                Err(SimConfigError::OtherLine("line_noise_every"))
            }
            (Some(protocol), Some(robot)) => Ok(LineKind::Dynamixel {
                protocol,
                robot: robot.clone(),
                faults: hexapod_dynamixel::BusFaults {
                    missing: self.bus_missing.clone(),
                    corrupt_every: self.bus_corrupt_every,
                    late_every: self.bus_late_every,
                },
            }),
            (Some(_), None) => Err(SimConfigError::NoServoMap),
            (None, _) if !self.bus_missing.is_empty() => {
                Err(SimConfigError::OtherLine("bus_missing"))
            }
            (None, _) if self.bus_corrupt_every.is_some() || self.bus_late_every.is_some() => Err(
                SimConfigError::OtherLine("bus_corrupt_every or bus_late_every"),
            ),
            (None, _) => Ok(LineKind::Osu {
                line_noise_every: self.line_noise_every,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(text: &str) -> Result<LineKind, SimConfigError> {
        toml::from_str::<SimConfig>(&format!("scenario = \"s.toml\"\n{text}"))
            .unwrap()
            .line()
    }

    #[test]
    fn the_line_is_the_data_link_or_a_bus_with_its_map() {
        assert!(matches!(
            line("line_noise_every = 7"),
            Ok(LineKind::Osu {
                line_noise_every: Some(7)
            })
        ));
        match line("bus = \"dynamixel1\"\nrobot = \"m.toml\"\nbus_missing = [18]") {
            Ok(LineKind::Dynamixel {
                protocol, faults, ..
            }) => {
                assert_eq!(protocol, hexapod_dynamixel::Protocol::V1);
                assert_eq!(faults.missing, vec![18]);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            line("bus = \"dynamixel2\"").unwrap_err(),
            SimConfigError::NoServoMap
        );
        assert_eq!(
            line("bus_missing = [3]").unwrap_err(),
            SimConfigError::OtherLine("bus_missing")
        );
        assert!(toml::from_str::<SimConfig>("scenario = \"s\"\nbus = \"dynamixel3\"").is_err());
    }
}
