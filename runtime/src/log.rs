//! Structured logs (`tracing`): every service and the launcher log events with fields, not
//! formatted strings. The level filter comes from `RUST_LOG`, else from the launcher's
//! `--log-level` (handed to the services as [`LOG_LEVEL_ENV`]), else `info`.
//!
//! Under the launcher ([`LOG_FORMAT_ENV`] = `json`) a service writes one JSON object a line to
//! its stderr, which the launcher reads, records as `/log` with the service's name and the tick,
//! and shows; run by hand it writes readable lines.

use tracing_subscriber::EnvFilter;

/// The level filter the launcher hands its services (`--log-level`).
pub const LOG_LEVEL_ENV: &str = "HEXAPOD_LOG_LEVEL";
/// `json`: one JSON object a line, for the launcher to collect.
pub const LOG_FORMAT_ENV: &str = "HEXAPOD_LOG_FORMAT";

/// The filter in force: `RUST_LOG`, else [`LOG_LEVEL_ENV`], else `info`. A filter that does not
/// parse falls back to `info`, and says so.
fn filter() -> (EnvFilter, Option<String>) {
    let wanted = std::env::var("RUST_LOG")
        .ok()
        .or_else(|| std::env::var(LOG_LEVEL_ENV).ok())
        .filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "info".to_owned());
    // The network engine's own notes (its id, its addresses) are not the operator's business
    // unless asked for by name.
    let with_zenoh = if wanted.contains("zenoh") {
        wanted.clone()
    } else {
        format!("{wanted},zenoh=warn")
    };
    match EnvFilter::try_new(&with_zenoh) {
        Ok(f) => (f, None),
        Err(e) => (
            EnvFilter::new("info"),
            Some(format!("log filter {wanted:?}: {e}; logging at info")),
        ),
    }
}

/// Installs the process's subscriber (once; a second call does nothing).
pub fn init() {
    let (filter, bad) = filter();
    let json = std::env::var(LOG_FORMAT_ENV).is_ok_and(|f| f == "json");
    let installed = if json {
        tracing_subscriber::fmt()
            .json()
            .flatten_event(true)
            .with_current_span(false)
            .with_file(true)
            .with_line_number(true)
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .try_init()
    } else {
        // Colour only for a person at a terminal: a pipe or a file gets plain text.
        tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_target(false)
            .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
            .with_writer(std::io::stderr)
            .try_init()
    };
    if installed.is_ok()
        && let Some(why) = bad
    {
        tracing::warn!(why, "bad log filter");
    }
}

/// Whether a `--log-level` value is a filter the services will accept.
pub fn check_filter(level: &str) -> Result<(), LogFilterError> {
    EnvFilter::try_new(level)
        .map(|_| ())
        .map_err(|source| LogFilterError {
            level: level.to_owned(),
            source,
        })
}

/// A `--log-level` value the services would not accept.
#[derive(Debug, thiserror::Error)]
#[error("--log-level {level:?}: {source}")]
pub struct LogFilterError {
    /// The value.
    pub level: String,
    /// Why `tracing` refuses it.
    #[source]
    pub source: tracing_subscriber::filter::ParseError,
}
