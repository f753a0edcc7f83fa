//! What a run is set up from: the scenario, the vehicle, the timeline and the prefix, read and
//! checked before anything starts.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use hexapod_input::Timeline;

use hexapod_runtime::monotonic_ns;

use super::*;

/// What a run is made of before anything starts: its scenario, timeline and vehicle, its
/// iceoryx2 prefix and its work folder.
pub(crate) struct Setup {
    pub(crate) scenario_text: String,
    pub(crate) timeline: Timeline,
    pub(crate) vehicle_path: PathBuf,
    pub(crate) vehicle_text: String,
    pub(crate) prefix: String,
    pub(crate) work: PathBuf,
    /// `vehicle_path` is the vehicle file with the scenario's gait profile, to be written.
    pub(crate) vehicle_override: bool,
    /// The vehicle of `vehicle_text` (the 3D view's), and the simulator's terrain (none for a
    /// real vehicle).
    pub(crate) vehicle: hexapod_vehicle::Vehicle,
    pub(crate) terrain: Option<hexapod_sim::Terrain>,
}

impl Setup {
    pub(crate) fn prepare(opts: &RunOptions) -> anyhow::Result<Setup> {
        let scenario_text = hexapod_vehicle::config_file::read_text(opts.scenario())
            .with_context(|| format!("reading {}", opts.scenario().display()))?;
        let scenario = hexapod_sim::Scenario::load(opts.scenario())?;
        let mut timeline = Timeline::parse(&scenario_text, opts.dt_s())
            .with_context(|| format!("scenario {}", opts.scenario().display()))?;
        if let Some(n) = opts.ticks {
            if n == 0 {
                bail!("--ticks 0: a run is at least one tick");
            }
            timeline.end_tick = n;
        }
        if let Some(device) = opts.graph.device()
            && !Path::new(device).exists()
        {
            anyhow::bail!(
                "serial device {device}: no such device (the graph file's [link] device)"
            );
        }
        let base = opts.scenario().parent().unwrap_or(Path::new("."));
        let mut vehicle_path = base.join(&scenario.file.vehicle);
        let mut vehicle_text = hexapod_vehicle::config_file::read_text(&vehicle_path)
            .with_context(|| format!("reading {}", vehicle_path.display()))?;
        let prefix = opts.prefix.clone().unwrap_or_else(|| {
            format!(
                "hexapod_{}_{}_",
                std::process::id(),
                monotonic_ns() % 1_000_000_000
            )
        });
        let work = crate::work_dir::WorkDir::path_for(&prefix)?;
        // The scenario's gait profile: the services get (and the recording keeps) the vehicle
        // file with it set, written into the run's work folder.
        let vehicle_override = match scenario.file.gait_profile.as_deref() {
            Some(name) => {
                let profile = hexapod_vehicle::GaitProfile::from_name(name)
                    .with_context(|| format!("gait_profile {name:?}"))?;
                vehicle_text = hexapod_vehicle::with_gait_profile(&vehicle_text, profile)
                    .map_err(anyhow::Error::msg)
                    .with_context(|| format!("{}", vehicle_path.display()))?;
                vehicle_path = work.join("vehicle.toml");
                true
            }
            None => false,
        };
        let vehicle = hexapod_vehicle::Vehicle::from_toml_str(
            &vehicle_text,
            &vehicle_path.display().to_string(),
        )?;
        if let Some((_, robot, _)) = opts.graph.bus() {
            // A servo map is made for one vehicle's joints and limits.
            let map_vehicle = hexapod_dynamixel::ServoMap::vehicle_path(robot)?;
            let theirs = hexapod_vehicle::VehicleConfig::load(&map_vehicle)?;
            let ours = &vehicle.config().vehicle.name;
            if &theirs.vehicle.name != ours {
                bail!(
                    "servo map {} is for the vehicle {:?} ({}), but the scenario {} drives {ours:?}",
                    robot.display(),
                    theirs.vehicle.name,
                    map_vehicle.display(),
                    opts.scenario().display()
                );
            }
        }
        Ok(Setup {
            scenario_text,
            timeline,
            vehicle_path,
            vehicle_text,
            prefix,
            work,
            vehicle_override,
            vehicle,
            terrain: opts
                .graph
                .device()
                .is_none()
                .then(|| scenario.simulator.terrain().clone()),
        })
    }

    pub(crate) fn pty_file(&self) -> PathBuf {
        self.work.join("pty")
    }

    pub(crate) fn start_file(&self) -> PathBuf {
        self.work.join("start")
    }
}
