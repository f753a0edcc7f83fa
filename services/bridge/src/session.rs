//! The zenoh session of a bridge: TCP only, no scouting (the station names the robot's
//! address), a lease, and the credentials. Key expressions: each crossing topic is
//! `hexapod/<robot>/<topic>`; the robot's liveliness token `hexapod/robots/<robot>` (what
//! `hexapod station --list` finds) and a station's `hexapod/stations/<robot>/<station>`.

use std::time::Duration;

use anyhow::Context as _;
use zenoh::Wait as _;

use crate::config::{BridgeConfig, Side, first_credentials};

/// The key of `topic` for `robot`.
pub fn topic_key(robot: &str, topic: &str) -> String {
    format!("hexapod/{robot}/{topic}")
}

/// The liveliness token of a robot.
pub fn robot_token(robot: &str) -> String {
    format!("hexapod/robots/{robot}")
}

/// The liveliness token of a station of `robot`.
pub fn station_token(robot: &str, station: &str) -> String {
    format!("hexapod/stations/{robot}/{station}")
}

/// Every robot's token.
pub const ROBOTS: &str = "hexapod/robots/*";

/// Whether a name may be part of a key expression (no `/`, `*`, `$`, `?`, `#`, and not empty).
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("{e:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// The zenoh configuration of `config`'s side.
pub fn zenoh_config(config: &BridgeConfig) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("zenoh configuration {key} = {value}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    set("scouting/multicast/enabled", "false".into())?;
    set("transport/link/tx/lease", config.lease_ms.to_string())?;
    set("transport/shared_memory/enabled", "false".into())?;
    match config.side {
        Side::Robot => {
            set("listen/endpoints", json_list(&config.endpoints))?;
            if let Some(path) = &config.credentials {
                // Checked readable here: zenoh would only say it later, vaguely.
                first_credentials(path)?;
                set(
                    "transport/auth/usrpwd/dictionary_file",
                    format!("{:?}", path.display().to_string()),
                )?;
            }
        }
        Side::Station => {
            set("connect/endpoints", json_list(&config.endpoints))?;
            // A station opens no port of its own.
            set("listen/endpoints", "[]".into())?;
            // Keep trying, quickly: a link that comes back is found within half a second.
            set(
                "connect/retry",
                "{ period_init_ms: 250, period_max_ms: 500, period_increase_factor: 1.0 }".into(),
            )?;
            if let Some(path) = &config.credentials {
                let (user, password) = first_credentials(path)?;
                set("transport/auth/usrpwd/user", format!("{user:?}"))?;
                set("transport/auth/usrpwd/password", format!("{password:?}"))?;
            }
        }
    }
    Ok(c)
}

/// Opens the session of `config`'s side.
pub fn open(config: &BridgeConfig) -> anyhow::Result<zenoh::Session> {
    let c = zenoh_config(config)?;
    zenoh::open(c)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| {
            format!(
                "opening the bridge's network session on {}",
                config.endpoints.join(", ")
            )
        })
}

/// The robots whose tokens answer within `timeout` on `session`, by name.
pub fn list_robots(session: &zenoh::Session, timeout: Duration) -> anyhow::Result<Vec<String>> {
    let replies = session
        .liveliness()
        .get(ROBOTS)
        .timeout(timeout)
        .wait()
        .map_err(|e| anyhow::anyhow!("asking for robots: {e}"))?;
    let mut names = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Some(name) = sample.key_expr().as_str().strip_prefix("hexapod/robots/")
        {
            names.push(name.to_owned());
        }
    }
    names.sort();
    names.dedup();
    Ok(names)
}
