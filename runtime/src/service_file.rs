//! A service's configuration: the one thing its process is given, the location of a TOML file
//! (`hexapod-planner FILE [SECTION]`). `hexapod run` writes one per service into the run's work
//! folder, from the graph file and the run's settings:
//!
//! ```toml
//! [clock]                 # the run's clock: the executor's, never the task's to choose
//! period_s = 0.01
//! pace = "lockstep"       # or "real-time"
//!
//! [ports]                 # what the graph file declares the process publishes and listens to
//! publishes = ["plan"]
//! listens = ["feedback", "command"]
//!
//! [planner]               # the task's own section (named after the service unless told)
//! vehicle = "configs/vehicles/osu-hexapod.toml"
//! ```
//!
//! The section is the task's typed, `serde`-checked configuration: an unknown key or a wrong
//! type is an error that names it. A file written by hand may leave out `[clock]` (real time at
//! the default period) and `[ports]` (the task's own wiring).

use std::path::{Path, PathBuf};

use hexapod_task::{Clock, Declared, Pace, Task, Wiring};

use crate::executor::{self, ExecutorError, Joined};
use serde::de::DeserializeOwned;

/// Why a service has no configuration.
#[derive(Debug, thiserror::Error)]
pub enum ServiceFileError {
    /// The command line is not `FILE [SECTION]`.
    #[error(
        "usage: {binary} FILE [SECTION] (a service's configuration file, written by `hexapod run`; got {got:?})"
    )]
    Usage {
        /// The binary.
        binary: &'static str,
        /// Its arguments.
        got: Vec<String>,
    },
    /// The file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is not TOML, or a part of it is not what it should be.
    #[error("{}: {what}: {source}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The part (`[clock]`, `[ports]`, `[planner]`, or the file).
        what: String,
        /// Why.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The file has no section for the task.
    #[error("{}: no [{section}] section", path.display())]
    NoSection {
        /// The file.
        path: PathBuf,
        /// The section.
        section: String,
    },
}

/// A service's configuration, read: its task's section, the run's clock and its declared ports.
#[derive(Debug)]
pub struct Service<C> {
    /// The task's section.
    pub config: C,
    /// The run's clock.
    pub clock: Clock,
    /// The ports the graph file declares for the process (none for a file written by hand).
    pub ports: Option<Declared>,
}

/// The configuration of this process (`binary`, e.g. `hexapod-planner`, whose section is
/// `[planner]` unless the command line names another), from its command line.
pub fn load<C: DeserializeOwned>(binary: &'static str) -> Result<Service<C>, ServiceFileError> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [file] if !file.starts_with('-') => {
            read(Path::new(file), binary.trim_start_matches("hexapod-"))
        }
        [file, section] if !file.starts_with('-') && !section.starts_with('-') => {
            read(Path::new(file), section)
        }
        _ => Err(ServiceFileError::Usage { binary, got: args }),
    }
}

/// The configuration in `path` of the task whose section is `section`.
pub fn read<C: DeserializeOwned>(
    path: &Path,
    section: &str,
) -> Result<Service<C>, ServiceFileError> {
    let read = || {
        // Looked at before it is opened: opening a pipe would wait for a writer.
        if !std::fs::metadata(path)?.is_file() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file",
            ));
        }
        std::fs::read_to_string(path)
    };
    let text = read().map_err(|source| ServiceFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse(&text, section).map_err(|e| match e {
        Parsed::Toml(what, source) => ServiceFileError::Parse {
            path: path.to_owned(),
            what,
            source,
        },
        Parsed::NoSection => ServiceFileError::NoSection {
            path: path.to_owned(),
            section: section.to_owned(),
        },
    })
}

enum Parsed {
    Toml(String, Box<toml::de::Error>),
    NoSection,
}

fn parse<C: DeserializeOwned>(text: &str, section: &str) -> Result<Service<C>, Parsed> {
    let mut file: toml::Table = toml::from_str(text)
        .map_err(|e| Parsed::Toml("not a service file".to_owned(), Box::new(e)))?;
    fn part<T: DeserializeOwned>(value: toml::Value, name: &str) -> Result<T, Parsed> {
        value
            .try_into()
            .map_err(|e| Parsed::Toml(format!("[{name}]"), Box::new(e)))
    }
    let clock = match file.remove("clock") {
        Some(v) => part(v, "clock")?,
        None => Clock::new(hexapod_task::DEFAULT_PERIOD_S, Pace::RealTime),
    };
    let ports = file.remove("ports").map(|v| part(v, "ports")).transpose()?;
    let config = part(file.remove(section).ok_or(Parsed::NoSection)?, section)?;
    Ok(Service {
        config,
        clock,
        ports,
    })
}

impl<C> Service<C> {
    /// Runs `task` as this process's node of the graph on the run's clock, once its wiring is
    /// found to be what the graph file declares.
    pub fn run(&self, task: &mut dyn Task) -> Result<(), ExecutorError> {
        executor::run_declared(task, self.clock, self.ports.as_ref())
    }

    /// Joins the graph as the node of `wiring`, once it is found to be what the graph file
    /// declares ([`Joined::run`] steps the task later).
    pub fn join(&self, wiring: &Wiring) -> Result<Joined, ExecutorError> {
        executor::join_declared(wiring, self.ports.as_ref())
    }
}

/// A service's file as `hexapod run` writes it: the run's clock, the declared ports and the
/// task's section.
pub fn write_text<C: serde::Serialize>(
    clock: &Clock,
    ports: &Declared,
    section: &str,
    config: &C,
) -> Result<String, toml::ser::Error> {
    #[derive(serde::Serialize)]
    struct File<'a> {
        clock: &'a Clock,
        ports: &'a Declared,
    }
    let mut text = toml::to_string(&File { clock, ports })?;
    let mut table = toml::Table::new();
    table.insert(section.to_owned(), toml::Value::try_from(config)?);
    text.push('\n');
    text.push_str(&toml::to_string(&table)?);
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Config {
        vehicle: PathBuf,
        #[serde(default)]
        grace_s: f64,
        #[serde(
            default,
            with = "hexapod_task::tick_field",
            skip_serializing_if = "Option::is_none"
        )]
        end_tick: Option<u64>,
    }

    #[test]
    fn what_the_launcher_writes_a_service_reads_back() {
        let clock = Clock::new(0.001, Pace::Lockstep);
        let ports = Declared {
            publishes: vec!["plan".into()],
            listens: vec!["feedback".into(), "command".into()],
        };
        let config = Config {
            vehicle: "v.toml".into(),
            grace_s: 0.5,
            end_tick: Some(u64::MAX),
        };
        let text = write_text(&clock, &ports, "planner", &config).unwrap();
        let s: Service<Config> = parse(&text, "planner").ok().unwrap();
        assert_eq!((s.config, s.clock, s.ports), (config, clock, Some(ports)));
    }

    #[test]
    fn a_file_by_hand_runs_in_real_time_wired_as_its_task() {
        let s: Service<Config> = parse("[sim]\nvehicle = \"v.toml\"\n", "sim").ok().unwrap();
        assert_eq!(
            s.clock,
            Clock::new(hexapod_task::DEFAULT_PERIOD_S, Pace::RealTime)
        );
        assert!(s.ports.is_none());
        assert_eq!(s.config.end_tick, None);
    }

    #[test]
    fn a_bad_file_is_an_error_that_names_its_part() {
        let err = |text: &str| match parse::<Config>(text, "planner") {
            Err(Parsed::Toml(what, e)) => format!("{what}: {e}"),
            Err(Parsed::NoSection) => "no section".to_owned(),
            Ok(_) => "read".to_owned(),
        };
        assert!(err("[planner]\nvehicle = 1\n").starts_with("[planner]"));
        let e = err("[planner]\nvehicle = \"v\"\ngrace = 1.0\n");
        assert!(e.contains("unknown field `grace`"), "{e}");
        let e = err("[clock]\nperiod_s = -1.0\npace = \"lockstep\"\n[planner]\nvehicle = \"v\"\n");
        assert!(
            e.starts_with("[clock]") && e.contains("not a tick period"),
            "{e}"
        );
        assert_eq!(err("[servo]\nvehicle = \"v\"\n"), "no section");
        assert!(err("not toml").starts_with("not a service file"));
    }
}
