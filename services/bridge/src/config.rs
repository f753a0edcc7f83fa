//! The bridge's configuration: which side it is, where it listens or connects, its
//! credentials, and the table of what crosses (the graph file's `[bridge]`).

use std::path::{Path, PathBuf};

use hexapod_ipc_types::topics::{self, AnyTopic};

/// Which computer the bridge runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The robot: it listens, sends what the operator sees, and passes the operator's input to
    /// the input service.
    Robot,
    /// The operator's station: it connects, shows what the robot sends, and sends the
    /// operator's input.
    Station,
}

impl Side {
    /// Its code in `Link::side`.
    pub fn code(self) -> u8 {
        match self {
            Side::Robot => 1,
            Side::Station => 2,
        }
    }

    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Robot => Side::Station,
            Side::Station => Side::Robot,
        }
    }
}

/// One row of the table: a topic that crosses, toward which side, how often.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossingRow {
    /// The topic (`plan`).
    pub topic: String,
    /// The side it goes to.
    pub to: Side,
    /// At most this many samples a second, the newest each time (0: every sample, as events
    /// must).
    #[serde(default)]
    pub rate_hz: f64,
}

/// The topics that may cross toward the station: what the console and the operator's view show.
pub const TO_STATION: [AnyTopic; 6] = [
    topics::PLAN.erased(),
    topics::FEEDBACK.erased(),
    topics::COMMAND.erased(),
    topics::STATUS.erased(),
    topics::EVENT.erased(),
    topics::LINK.erased(),
];

/// The topic that may cross toward the robot: the operator's input, and nothing else.
pub const TO_ROBOT: [AnyTopic; 1] = [topics::REMOTE.erased()];

/// The default table: the console's topics at its rate (25 Hz), every event, and the operator's
/// input at 100 Hz (its heartbeat: a 200 ms deadline is twenty samples).
pub fn default_table() -> Vec<CrossingRow> {
    let row = |t: AnyTopic, to, rate_hz| CrossingRow {
        topic: t.name.to_owned(),
        to,
        rate_hz,
    };
    vec![
        row(topics::PLAN.erased(), Side::Station, 25.0),
        row(topics::FEEDBACK.erased(), Side::Station, 25.0),
        row(topics::COMMAND.erased(), Side::Station, 25.0),
        row(topics::STATUS.erased(), Side::Station, 5.0),
        row(topics::EVENT.erased(), Side::Station, 0.0),
        row(topics::LINK.erased(), Side::Station, 0.0),
        row(topics::REMOTE.erased(), Side::Robot, 100.0),
    ]
}

/// Why a table or a configuration cannot run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A row names a topic that may not cross that way.
    #[error(
        "[bridge] topic {topic:?} may not cross to the {to:?}: toward the station {}, toward the robot {}",
        names(&TO_STATION), names(&TO_ROBOT)
    )]
    NotCrossing {
        /// The row's topic.
        topic: String,
        /// Its side.
        to: Side,
    },
    /// A rate that is negative or not a number.
    #[error("[bridge] topic {0:?}: rate_hz must be 0 (every sample) or more")]
    Rate(String),
    /// A topic listed twice.
    #[error("[bridge] topic {0:?} is listed twice")]
    Twice(String),
    /// Listening off this machine without credentials.
    #[error(
        "the bridge listens on {0}, off this machine, without credentials: give a credentials file ([bridge] credentials, --credentials), or say --insecure"
    )]
    NoCredentials(String),
    /// No endpoint.
    #[error("the {0:?} side's bridge needs an endpoint (tcp/HOST:PORT)")]
    NoEndpoint(Side),
    /// An endpoint that is not TCP.
    #[error("endpoint {0:?}: the bridge speaks TCP only (tcp/HOST:PORT)")]
    Endpoint(String),
}

fn names(topics: &[AnyTopic]) -> String {
    topics.iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
}

/// Checks a table: each topic may cross its way, once, at a rate.
pub fn check_table(rows: &[CrossingRow]) -> Result<(), ConfigError> {
    for (i, r) in rows.iter().enumerate() {
        let allowed = match r.to {
            Side::Station => &TO_STATION[..],
            Side::Robot => &TO_ROBOT[..],
        };
        if !allowed.iter().any(|t| t.name == r.topic) {
            return Err(ConfigError::NotCrossing {
                topic: r.topic.clone(),
                to: r.to,
            });
        }
        if r.rate_hz.is_nan() || r.rate_hz < 0.0 {
            return Err(ConfigError::Rate(r.topic.clone()));
        }
        if rows[..i].iter().any(|o| o.topic == r.topic) {
            return Err(ConfigError::Twice(r.topic.clone()));
        }
    }
    Ok(())
}

/// Whether a `tcp/HOST:PORT` endpoint is on this machine only (loopback).
pub fn is_loopback(endpoint: &str) -> bool {
    let host = endpoint
        .strip_prefix("tcp/")
        .unwrap_or(endpoint)
        .rsplit_once(':')
        .map_or(endpoint, |(h, _)| h)
        .trim_start_matches('[')
        .trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The bridge's configuration (its section of the service file).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    /// Which side this is.
    pub side: Side,
    /// The robot's name: the robot announces it, a station picks its robot by it.
    pub robot: String,
    /// This side's name, as the other side's console shows it.
    pub name: String,
    /// The robot's endpoints (`tcp/0.0.0.0:7447`) on the robot; the robot's address on a
    /// station.
    pub endpoints: Vec<String>,
    /// The credentials file: `user:password` lines. The robot accepts exactly those peers; a
    /// station presents the first line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub credentials: Option<PathBuf>,
    /// The robot listens off this machine without credentials, as the user asked.
    #[serde(default)]
    pub insecure: bool,
    /// What crosses.
    #[serde(default = "default_table")]
    pub table: Vec<CrossingRow>,
    /// The network's lease: a peer silent this long is gone, ms ([`DEFAULT_LEASE_MS`]; zenoh's
    /// default is 10 s; the safe stop does not wait for it, the input's deadline does).
    #[serde(default = "default_lease_ms")]
    pub lease_ms: u64,
    /// The station: the remote input's deadline, s, after which its console says LINK LOST
    /// (the robot halts by its own operator file's deadline).
    #[serde(default = "default_deadline_s")]
    pub deadline_s: f64,
    /// The station: the operator file (the gamepad's mapping).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<PathBuf>,
    /// The station: read the first gamepad.
    #[serde(default)]
    pub gamepad: bool,
    /// The station: a scripted operator instead of a person (`crate::script`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub script: Option<PathBuf>,
    /// The station: how long to wait for the robot's first answer, s.
    #[serde(default = "default_contact_timeout_s")]
    pub contact_timeout_s: f64,
}

fn default_contact_timeout_s() -> f64 {
    15.0
}

/// The default lease, ms: long, because the safe stop does not wait for it (the input's
/// deadline does), and a session closed by its lease must be opened again, which on a lossy
/// link waits for TCP's first SYN timeout (1 s); on a 1 s lease, 30 % loss closed both sessions
/// now and then for seconds.
pub const DEFAULT_LEASE_MS: u64 = 5000;

fn default_lease_ms() -> u64 {
    DEFAULT_LEASE_MS
}

fn default_deadline_s() -> f64 {
    0.2
}

impl BridgeConfig {
    /// The configuration of `side` for `robot` at `endpoints`, this side named `name`, with
    /// every other setting at its default (the default table, no credentials).
    pub fn new(side: Side, robot: &str, name: &str, endpoints: Vec<String>) -> BridgeConfig {
        BridgeConfig {
            side,
            robot: robot.to_owned(),
            name: name.to_owned(),
            endpoints,
            credentials: None,
            insecure: false,
            table: default_table(),
            lease_ms: DEFAULT_LEASE_MS,
            deadline_s: default_deadline_s(),
            operator: None,
            gamepad: false,
            script: None,
            contact_timeout_s: default_contact_timeout_s(),
        }
    }

    /// Checks what can be checked before the network is touched.
    pub fn check(&self) -> Result<(), ConfigError> {
        check_table(&self.table)?;
        if self.endpoints.is_empty() {
            return Err(ConfigError::NoEndpoint(self.side));
        }
        if let Some(e) = self.endpoints.iter().find(|e| !e.starts_with("tcp/")) {
            return Err(ConfigError::Endpoint(e.clone()));
        }
        if self.side == Side::Robot
            && self.credentials.is_none()
            && !self.insecure
            && let Some(e) = self.endpoints.iter().find(|e| !is_loopback(e))
        {
            return Err(ConfigError::NoCredentials(e.clone()));
        }
        Ok(())
    }

    /// The rows toward `side`.
    pub fn toward(&self, side: Side) -> impl Iterator<Item = &CrossingRow> {
        self.table.iter().filter(move |r| r.to == side)
    }
}

/// A credentials file's first `user:password` line.
pub fn first_credentials(path: &Path) -> anyhow::Result<(String, String)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("reading credentials {}: {e}", path.display()))?;
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .and_then(|l| l.split_once(':'))
        .filter(|(u, p)| !u.is_empty() && !p.is_empty())
        .map(|(u, p)| (u.to_owned(), p.to_owned()))
        .ok_or_else(|| anyhow::anyhow!("credentials {}: no `user:password` line", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(endpoint: &str) -> BridgeConfig {
        BridgeConfig::new(Side::Robot, "osu", "osu", vec![endpoint.into()])
    }

    #[test]
    fn the_default_table_crosses_only_what_may() {
        assert_eq!(check_table(&default_table()), Ok(()));
        let mut t = default_table();
        t.push(CrossingRow {
            topic: "joints".into(),
            to: Side::Station,
            rate_hz: 10.0,
        });
        assert!(matches!(
            check_table(&t),
            Err(ConfigError::NotCrossing { .. })
        ));
        let toward_robot = CrossingRow {
            topic: "command".into(),
            to: Side::Robot,
            rate_hz: 0.0,
        };
        let e = check_table(&[toward_robot]).unwrap_err();
        assert!(e.to_string().contains("toward the robot remote"), "{e}");
        let twice = [default_table()[0].clone(), default_table()[0].clone()];
        assert!(matches!(check_table(&twice), Err(ConfigError::Twice(_))));
    }

    #[test]
    fn off_this_machine_the_robot_needs_credentials_or_insecure() {
        assert_eq!(robot("tcp/127.0.0.1:7447").check(), Ok(()));
        assert_eq!(robot("tcp/[::1]:7447").check(), Ok(()));
        let open = robot("tcp/0.0.0.0:7447");
        assert!(matches!(open.check(), Err(ConfigError::NoCredentials(_))));
        let mut c = open.clone();
        c.insecure = true;
        assert_eq!(c.check(), Ok(()));
        let mut c = open;
        c.credentials = Some("creds".into());
        assert_eq!(c.check(), Ok(()));
        assert!(matches!(
            robot("udp/10.0.0.1:7447").check(),
            Err(ConfigError::Endpoint(_))
        ));
    }
}
