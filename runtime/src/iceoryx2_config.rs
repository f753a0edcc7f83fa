//! The iceoryx2 configuration file of a deployment (`hexapod deploy`). iceoryx2 reads
//! `$PWD/config/iceoryx2.toml`, then `~/.config/iceoryx2/iceoryx2.toml`, then
//! `/etc/iceoryx2/iceoryx2.toml`; without one every process logs "No config file was loaded".
//! The file is iceoryx2's own defaults written out by its own serializer, so it is complete
//! for this version; every port's sizes are set in code ([`crate::graph`]), so nothing in it
//! changes what the graph does. It makes the settings visible and pinned on the robot.

use std::path::Path;

use iceoryx2::config::Config;
use iceoryx2_bb_system_types::file_path::FilePath;

/// The file's text.
pub fn deployment_config_toml() -> Result<String, toml::ser::Error> {
    let text = toml::to_string(&Config::default())?;
    Ok(format!(
        "# The iceoryx2 configuration of the hexapod graph (hexapod deploy). Install it as\n# /etc/iceoryx2/iceoryx2.toml. These are iceoryx2's defaults: the graph sets every port's sizes\n# in code, and a unique prefix per run.\n\n{text}"
    ))
}

/// Reads a configuration file with iceoryx2's own reader: whether iceoryx2 accepts it.
pub fn check_config_file(path: &Path) -> Result<(), ConfigFileError> {
    let shown = || path.display().to_string();
    let path_text = path
        .to_str()
        .ok_or_else(|| ConfigFileError::NotUtf8(shown()))?;
    let file: FilePath = path_text
        .try_into()
        .map_err(|e| ConfigFileError::Path(shown(), Box::new(e)))?;
    Config::from_file(&file)
        .map(|_| ())
        .map_err(|e| ConfigFileError::Refused(shown(), Box::new(e)))
}

/// Why iceoryx2 would not take a configuration file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigFileError {
    /// iceoryx2 takes UTF-8 paths only.
    #[error("{0}: the path is not UTF-8")]
    NotUtf8(String),
    /// Not a path iceoryx2 takes.
    #[error("{0}: {1}")]
    Path(String, #[source] Box<dyn std::error::Error + Send + Sync>),
    /// iceoryx2's reader refused the file.
    #[error("{0}: {1}")]
    Refused(String, #[source] Box<dyn std::error::Error + Send + Sync>),
}
