//! The link's configuration. [`LineSettings`] is the graph file's `[link]`: the line and what a
//! servo bus's faults do; [`LinkConfig`] is the link service's section of the service file
//! `hexapod run` writes, those settings (the device resolved to the simulator's
//! pseudo-terminal when it runs) and what the run adds.

use std::path::PathBuf;

use crate::LineProtocol;
use crate::bus_line::{DEFAULT_STALE_AFTER_READS, FaultPolicy};

/// The `[link] device` that runs the simulator on a pseudo-terminal instead of a real line.
pub const SIMULATED_DEVICE: &str = "sim";
/// The baud rate of a line that does not say one.
pub const DEFAULT_BAUD: u32 = 1_000_000;
/// Without fresh Joints this long by default, s: zero drive.
pub const DEFAULT_WATCHDOG_S: f64 = 0.1;
/// Stale this long by default, s: torque off, and the link stops.
pub const DEFAULT_STALE_STOP_S: f64 = 0.5;

/// The line to the vehicle (the graph file's `[link]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSettings {
    /// A serial device path, or [`SIMULATED_DEVICE`] for the simulator's pseudo-terminal.
    #[serde(default = "default_device")]
    pub device: String,
    /// Baud rate of a real device (a pseudo-terminal has none).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// The line's protocol: `"osu"` (the OSU data link), or a Dynamixel servo bus,
    /// `"dynamixel1"` or `"dynamixel2"` (the simulator then answers as the robot's servos).
    #[serde(default)]
    pub protocol: LineProtocol,
    /// On a servo bus: the robot's servo map (`configs/robots/<robot>/servos.toml`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<PathBuf>,
    /// On a servo bus: what a servo that does not answer (or answers badly) does to the run:
    /// `"hold"` (count it, name it, hold its last goal, go on) or `"stop"` (stop the link).
    #[serde(default)]
    pub bus_policy: FaultPolicy,
    /// On a servo bus: reads in a row with no servo answering before the Feedback is flagged
    /// stale and the planner holds.
    #[serde(default = "default_stale_ticks")]
    pub stale_ticks: u32,
    /// On a servo bus: stale this long, s, and the drives go torque-off and the link stops.
    #[serde(default = "default_stale_stop_s")]
    pub stale_stop_s: f64,
}

/// When a silent bus's Feedback is stale, and when its drives go off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaleLimits {
    /// Silent reads before the Feedback is stale.
    pub ticks: u32,
    /// Stale this long, s: torque off, and the link stops.
    pub stop_s: f64,
}

impl Default for StaleLimits {
    fn default() -> StaleLimits {
        StaleLimits {
            ticks: DEFAULT_STALE_AFTER_READS,
            stop_s: DEFAULT_STALE_STOP_S,
        }
    }
}

impl LineSettings {
    /// The stale-feedback limits.
    pub fn stale(&self) -> StaleLimits {
        StaleLimits {
            ticks: self.stale_ticks,
            stop_s: self.stale_stop_s,
        }
    }

    /// Whether the line is the simulator's.
    pub fn simulated(&self) -> bool {
        self.device == SIMULATED_DEVICE
    }
}

impl Default for LineSettings {
    fn default() -> LineSettings {
        LineSettings {
            device: default_device(),
            baud: DEFAULT_BAUD,
            protocol: LineProtocol::Osu,
            robot: None,
            bus_policy: FaultPolicy::Hold,
            stale_ticks: DEFAULT_STALE_AFTER_READS,
            stale_stop_s: DEFAULT_STALE_STOP_S,
        }
    }
}

/// The link service's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// The vehicle file (the feedback scales; on a servo bus, the joints).
    pub vehicle: PathBuf,
    /// Lockstep: hold a tick's drives while the launcher (which records every topic) is
    /// behind ([`crate::pace`]).
    #[serde(default)]
    pub paced_by_launcher: bool,
    /// Real time: without fresh Joints for this long, s, send zero drive (on a servo bus,
    /// torque off).
    #[serde(default = "default_watchdog_s")]
    pub watchdog_s: f64,
    /// The line (its device is the one to open: a real port, or the simulator's
    /// pseudo-terminal).
    pub line: LineSettings,
}

fn default_device() -> String {
    SIMULATED_DEVICE.to_owned()
}
fn default_baud() -> u32 {
    DEFAULT_BAUD
}
fn default_watchdog_s() -> f64 {
    DEFAULT_WATCHDOG_S
}
fn default_stale_ticks() -> u32 {
    DEFAULT_STALE_AFTER_READS
}
fn default_stale_stop_s() -> f64 {
    DEFAULT_STALE_STOP_S
}

/// A link configuration that cannot run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum LinkConfigError {
    /// A servo bus without its map.
    #[error("protocol = {0:?} needs robot (the servo map)")]
    NoServoMap(&'static str),
    /// A time that is not one.
    #[error("{key} = {value} is not a time in seconds")]
    BadTime {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// Pacing by the launcher on a clock that does not wait for it.
    #[error("paced_by_launcher needs a lockstep clock")]
    PacedInRealTime,
}

impl LinkConfig {
    /// Whether the configuration can run on `clock`.
    pub fn check(&self, clock: &hexapod_clock::Clock) -> Result<(), LinkConfigError> {
        if self.line.protocol.bus().is_some() && self.line.robot.is_none() {
            return Err(LinkConfigError::NoServoMap(self.line.protocol.name()));
        }
        for (key, value) in [
            ("watchdog_s", self.watchdog_s),
            ("stale_stop_s", self.line.stale_stop_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LinkConfigError::BadTime { key, value });
            }
        }
        if self.paced_by_launcher && clock.ticks_by_time() {
            return Err(LinkConfigError::PacedInRealTime);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_clock::{Clock, Pace};

    fn config(link: &str, line: &str) -> LinkConfig {
        toml::from_str(&format!(
            "vehicle = \"v.toml\"\n{link}\n[line]\ndevice = \"/dev/pts/9\"\n{line}"
        ))
        .unwrap()
    }

    #[test]
    fn a_link_config_is_checked_before_the_line_is_opened() {
        let lockstep = Clock::new(0.01, Pace::Lockstep);
        let real_time = Clock::new(0.01, Pace::RealTime);
        let osu = config("", "");
        assert_eq!(osu.line.baud, DEFAULT_BAUD);
        assert_eq!(osu.check(&real_time), Ok(()));
        assert_eq!(
            config("", "protocol = \"dynamixel2\"").check(&lockstep),
            Err(LinkConfigError::NoServoMap("dynamixel2"))
        );
        assert_eq!(
            config("", "protocol = \"dynamixel1\"\nrobot = \"servos.toml\"").check(&lockstep),
            Ok(())
        );
        assert_eq!(
            config("paced_by_launcher = true", "").check(&real_time),
            Err(LinkConfigError::PacedInRealTime)
        );
        assert!(matches!(
            config("watchdog_s = -1.0", "").check(&lockstep),
            Err(LinkConfigError::BadTime {
                key: "watchdog_s",
                ..
            })
        ));
        assert!(toml::from_str::<LineSettings>("device = \"x\"\nbus_policy = \"retry\"").is_err());
    }

    #[test]
    fn a_graph_file_without_link_settings_runs_the_simulator_on_the_data_link() {
        let line: LineSettings = toml::from_str("").unwrap();
        assert_eq!(line, LineSettings::default());
        assert!(line.simulated());
        assert_eq!(line.stale(), StaleLimits::default());
    }
}
