//! A task's configuration from its process's command line, without a parser of its own: the
//! launcher's `--key value` and `--flag` pairs become a TOML table that the task's typed,
//! `serde`-checked configuration is read from (an unknown key is an error that names it). The
//! run's clock (`--dt`, `--lockstep`) is taken out first: it is the run's, not the task's.

use hexapod_clock::{Clock, DEFAULT_PERIOD_S, Pace};
use serde::de::DeserializeOwned;

/// Why a command line is not a task's configuration.
#[derive(Debug, thiserror::Error)]
pub enum TaskConfigError {
    /// An argument that is not `--key` (or the value of one).
    #[error("unexpected argument {0:?}: a service takes --key value and --flag pairs")]
    Unexpected(String),
    /// `--dt` is not a period.
    #[error("--dt {0:?} is not a tick period in seconds")]
    Dt(String),
    /// The pairs are not the task's configuration.
    #[error("{0}")]
    Config(#[from] toml::de::Error),
}

/// The task's configuration and the run's clock from `args` (the process's arguments after
/// its name).
pub fn parse<C: DeserializeOwned>(
    args: impl IntoIterator<Item = String>,
) -> Result<(C, Clock), TaskConfigError> {
    let mut table = toml::Table::new();
    let (mut dt_s, mut pace) = (DEFAULT_PERIOD_S, Pace::RealTime);
    let mut args = args.into_iter().peekable();
    while let Some(arg) = args.next() {
        let key = arg
            .strip_prefix("--")
            .ok_or_else(|| TaskConfigError::Unexpected(arg.clone()))?
            .replace('-', "_");
        let value = match args.peek() {
            Some(v) if !v.starts_with("--") => args.next(),
            _ => None,
        };
        match (key.as_str(), value) {
            ("dt", Some(v)) => {
                dt_s = v
                    .parse::<f64>()
                    .ok()
                    .filter(|d| d.is_finite() && *d > 0.0)
                    .ok_or(TaskConfigError::Dt(v))?;
            }
            ("lockstep", None) => pace = Pace::Lockstep,
            (_, Some(v)) => {
                table.insert(key, value_of(&v));
            }
            (_, None) => {
                table.insert(key, toml::Value::Boolean(true));
            }
        }
    }
    Ok((
        toml::Value::Table(table).try_into()?,
        Clock::new(dt_s, pace),
    ))
}

/// A value as TOML reads it (a number, a boolean), else as text (a path).
fn value_of(text: &str) -> toml::Value {
    if let Ok(i) = text.parse::<i64>() {
        return toml::Value::Integer(i);
    }
    // A whole number past i64 (a tick meaning "no end") stays its digits for the field to read.
    if text.parse::<u64>().is_ok() {
        return toml::Value::String(text.to_owned());
    }
    if let Ok(f) = text.parse::<f64>() {
        return toml::Value::Float(f);
    }
    match text {
        "true" => toml::Value::Boolean(true),
        "false" => toml::Value::Boolean(false),
        _ => toml::Value::String(text.to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Config {
        vehicle: std::path::PathBuf,
        #[serde(default)]
        grace_s: f64,
        #[serde(default)]
        verbose: bool,
    }

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_owned).collect()
    }

    #[test]
    fn pairs_and_flags_are_the_tasks_config_and_the_clock_is_taken_out() {
        let (c, clock): (Config, Clock) = parse(args(
            "--vehicle v.toml --dt 0.001 --lockstep --grace-s 0.5 --verbose",
        ))
        .unwrap();
        assert_eq!(
            c,
            Config {
                vehicle: "v.toml".into(),
                grace_s: 0.5,
                verbose: true
            }
        );
        assert_eq!(clock, Clock::new(0.001, Pace::Lockstep));
        let (_, clock): (Config, Clock) = parse(args("--vehicle v.toml")).unwrap();
        assert_eq!(clock, Clock::new(DEFAULT_PERIOD_S, Pace::RealTime));
    }

    #[test]
    fn an_unknown_key_a_missing_one_and_a_stray_argument_are_named() {
        let e = parse::<Config>(args("--vehicle v.toml --speed 3")).unwrap_err();
        assert!(e.to_string().contains("speed"), "{e}");
        let e = parse::<Config>(args("--grace-s 1")).unwrap_err();
        assert!(e.to_string().contains("vehicle"), "{e}");
        let e = parse::<Config>(args("v.toml")).unwrap_err();
        assert!(e.to_string().contains("\"v.toml\""), "{e}");
        let e = parse::<Config>(args("--vehicle v.toml --dt fast")).unwrap_err();
        assert!(e.to_string().contains("--dt \"fast\""), "{e}");
    }
}
