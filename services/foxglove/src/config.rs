//! The Foxglove view's configuration (its section of the service file `hexapod run` writes,
//! from the graph file's `[foxglove]`).

use std::path::PathBuf;

/// Where the view serves unless told: this machine only, so no port is open to the network
/// without the user asking.
pub const DEFAULT_BIND: &str = "127.0.0.1:8765";

/// The view's configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewConfig {
    /// The vehicle file.
    pub vehicle: PathBuf,
    /// Where to serve, HOST:PORT.
    #[serde(default = "default_bind")]
    pub bind: String,
    /// The simulator runs (each tick is drawn with its truth).
    #[serde(default)]
    pub simulated: bool,
    /// The simulator's scenario (its terrain is drawn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// Take teleop (`/cmd_vel`) even when served off this machine.
    #[serde(default)]
    pub network_teleop: bool,
}

fn default_bind() -> String {
    DEFAULT_BIND.to_owned()
}

/// `bind` is not HOST:PORT.
#[derive(Debug, PartialEq, thiserror::Error)]
#[error("bind = {0:?} is not HOST:PORT")]
pub struct BadBind(pub String);

impl ViewConfig {
    /// The host and port to serve on.
    pub fn host_port(&self) -> Result<(String, u16), BadBind> {
        self.bind
            .rsplit_once(':')
            .and_then(|(h, p)| Some((h.to_owned(), p.parse::<u16>().ok()?)))
            .ok_or_else(|| BadBind(self.bind.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_serves_on_host_and_port() {
        let mut c = ViewConfig {
            vehicle: "v.toml".into(),
            bind: default_bind(),
            simulated: false,
            scenario: None,
            network_teleop: false,
        };
        assert_eq!(c.host_port(), Ok(("127.0.0.1".to_owned(), 8765)));
        c.bind = "[::1]:9000".into();
        assert_eq!(c.host_port(), Ok(("[::1]".to_owned(), 9000)));
        for bad in ["localhost", "h:port", "h:70000"] {
            c.bind = bad.into();
            assert_eq!(c.host_port(), Err(BadBind(bad.to_owned())));
        }
    }
}
