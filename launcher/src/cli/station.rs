//! `hexapod station`: drive a robot from another computer (the console, a gamepad or a
//! script, and the bridge; nothing of the control path), or list the robots that answer.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use hexapod_bridge::{BridgeConfig, Side};
use hexapod_launcher::station::{StationOptions, list, run};

use super::bin_dir;

/// The vehicle the console draws when none is given.
const DEFAULT_VEHICLE: &str = "configs/vehicles/osu-hexapod.toml";

#[derive(Args)]
pub struct StationArgs {
    /// The robot's address: tcp/HOST:PORT (its `hexapod run --listen`).
    #[arg(long, value_name = "tcp/HOST:PORT", required = true)]
    connect: Vec<String>,
    /// The robot to drive, by name (`hexapod run --robot-name`; default hexapod).
    #[arg(long, default_value = "hexapod")]
    robot: String,
    /// This station's name, as the robot's console and recording show it.
    #[arg(long, default_value = "station")]
    name: String,
    /// The credentials file: a `user:password` line the robot accepts.
    #[arg(long, value_name = "FILE")]
    credentials: Option<PathBuf>,
    /// Read this laptop's first gamepad: hold its deadman to drive.
    #[arg(long)]
    gamepad: bool,
    /// The operator file (the gamepad's mapping).
    #[arg(long)]
    operator: Option<PathBuf>,
    /// A scripted operator instead of a person (times from the robot's first answer).
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// No console (a scripted operator, or a gamepad alone).
    #[arg(long)]
    headless: bool,
    /// The vehicle file the console draws (the robot's; default the OSU Hexapod's).
    #[arg(long)]
    vehicle: Option<PathBuf>,
    /// How long to wait for the robot's first answer, s.
    #[arg(long, value_name = "S", default_value_t = 15.0)]
    connect_timeout: f64,
    /// List the robots that answer at --connect, and exit.
    #[arg(long)]
    list: bool,
    /// Record the station's side to this new file: what the robot sent, the keys, the link.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// The station's iceoryx2 prefix (default: unique).
    #[arg(long)]
    prefix: Option<String>,
    /// The services' log filter (default: RUST_LOG, else info).
    #[arg(long, value_name = "FILTER")]
    log_level: Option<String>,
}

pub fn execute(a: StationArgs) -> anyhow::Result<()> {
    let bridge = BridgeConfig {
        credentials: a.credentials.clone(),
        operator: a.operator.clone(),
        gamepad: a.gamepad,
        script: a.script.clone(),
        contact_timeout_s: a.connect_timeout,
        ..BridgeConfig::new(Side::Station, &a.robot, &a.name, a.connect.clone())
    };
    if a.list {
        let names = list(&bridge, Duration::from_secs(3))?;
        if names.is_empty() {
            anyhow::bail!("no robot answers at {}", a.connect.join(", "));
        }
        for n in names {
            println!("{n}");
        }
        return Ok(());
    }
    let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let console = !a.headless && terminal;
    if !console && a.script.is_none() && !a.gamepad {
        anyhow::bail!("a station without a console needs an operator: --gamepad or --script FILE");
    }
    let log_level = a
        .log_level
        .clone()
        .or_else(|| std::env::var("RUST_LOG").ok())
        .unwrap_or_else(|| "info".to_owned());
    hexapod_runtime::log::check_filter(&log_level)?;
    run(&StationOptions {
        bridge,
        console,
        vehicle: a.vehicle.unwrap_or_else(|| PathBuf::from(DEFAULT_VEHICLE)),
        bin_dir: bin_dir()?,
        prefix: a.prefix,
        log_level,
        record: a.record,
    })
}
