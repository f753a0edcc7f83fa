//! `hexapod export IN.mcap -o OUT.mcap`: a recording with the 3D view added (`/scene`,
//! `/terrain`, `/tf`, `/joint_states`, `/robot_description`, as `hexapod run` records them
//! today), so that an older recording shows the vehicle walking in Foxglove. A 3D view the input
//! already has is drawn anew, and its log is written as `rcl_interfaces/msg/Log`; the graph's
//! topics and types take their ROS 2 names (`/plan`, `hexapod_msgs/msg/Plan`). Everything else
//! is copied as it is: the copy is a ROS 2 recording, whatever the age of the input.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use hexapod_foxglove::View3d;
use hexapod_foxglove::view3d::{ROBOT_DESCRIPTION, TERRAIN, channels};
use hexapod_launcher::service_log::{LOG_TOPIC, log_channel};
use hexapod_recording::Sample;
use hexapod_recording::recover::{Added, AddedChannel, Copied, copy_adding};
use hexapod_vehicle::Vehicle;

#[derive(Args)]
pub struct ExportArgs {
    /// The recording.
    input: PathBuf,
    /// The recording to write.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn execute(a: ExportArgs) -> anyhow::Result<()> {
    if a.output.exists() {
        anyhow::bail!("{} exists: give another output", a.output.display());
    }
    // A simulated run's truth gives the body's pose; without it, the plan's odometry.
    let simulated = hexapod_recording::recover::scan(&a.input)?
        .messages
        .get(hexapod_ipc_types::topics::TRUTH.name())
        .is_some_and(|&n| n > 0);
    let mut added = channels();
    added.push(log_channel());
    let drop: Vec<&str> = added.iter().map(|c| c.topic).collect();
    let mut export = Export {
        added: &added,
        simulated,
        view: None,
        pending_terrain: None,
        frames: 0,
    };
    let scan = copy_adding(
        &a.input,
        &a.output,
        &added
            .iter()
            .map(|c| AddedChannel {
                topic: c.topic.to_owned(),
                schema_name: c.schema_name.clone(),
                schema_encoding: c.schema_encoding.clone(),
                schema: c.schema.clone(),
                message_encoding: c.message_encoding.clone(),
            })
            .collect::<Vec<_>>(),
        &drop,
        |copied| export.copied(copied),
    )
    .with_context(|| format!("exporting {}", a.input.display()))?;
    if export.view.is_none() {
        let _ = std::fs::remove_file(&a.output);
        anyhow::bail!(
            "{} has no vehicle.toml attachment: the 3D view cannot be drawn",
            a.input.display()
        );
    }
    println!(
        "{}: {} messages copied, {} 3D frames added",
        a.output.display(),
        scan.total(),
        export.frames
    );
    Ok(())
}

/// An export under way: the 3D view drawn from what is copied.
struct Export<'a> {
    added: &'a [hexapod_foxglove::view3d::Channel3d],
    simulated: bool,
    view: Option<View3d>,
    /// A scenario attached before the vehicle: its terrain waits for the view.
    pending_terrain: Option<hexapod_sim::Terrain>,
    frames: u64,
}

impl Export<'_> {
    fn index(&self, topic: &str) -> usize {
        self.added
            .iter()
            .position(|c| c.topic == topic)
            .unwrap_or(0)
    }

    /// What goes into the copy beside a record copied.
    fn copied(
        &mut self,
        copied: Copied,
    ) -> Result<Vec<Added>, hexapod_recording::recording::StopError> {
        Ok(match copied {
            Copied::Attachment("vehicle.toml", data, log_time) => self.vehicle(data, log_time)?,
            Copied::Attachment("scenario.toml", data, log_time) => self.scenario(data, log_time),
            Copied::Attachment(..) => Vec::new(),
            Copied::Dropped(topic, log_time, data) if topic == LOG_TOPIC => {
                // A line that does not read is left out, as the recorder leaves it out.
                hexapod_foxglove::ros_std::read_log(data)
                    .map(|l| {
                        let line = hexapod_foxglove::ros_std::log(
                            log_time, l.level, &l.name, &l.msg, "", 0,
                        );
                        vec![(self.index(LOG_TOPIC), log_time, line)]
                    })
                    .unwrap_or_default()
            }
            Copied::Dropped(..) => Vec::new(),
            Copied::Sample(log_time, sample) => self.sample(log_time, sample),
        })
    }

    /// The recorded vehicle: the view, its robot description, and a terrain that waited.
    fn vehicle(
        &mut self,
        data: &[u8],
        log_time: u64,
    ) -> Result<Vec<Added>, hexapod_recording::recording::StopError> {
        let vehicle =
            Vehicle::from_toml_str(&String::from_utf8_lossy(data), "recorded vehicle.toml")?;
        let mut v = View3d::new(vehicle, self.simulated);
        let mut out = vec![(
            self.index(ROBOT_DESCRIPTION),
            log_time,
            v.robot_description(),
        )];
        if let Some(t) = self.pending_terrain.take() {
            v = v.with_terrain(t);
            let at = self.index(TERRAIN);
            out.extend(v.terrain(log_time).map(|m| (at, log_time, m)));
        }
        self.view = Some(v);
        Ok(out)
    }

    /// The simulator's terrain, drawn once (a file that does not parse as a scenario has none
    /// to draw).
    fn scenario(&mut self, data: &[u8], log_time: u64) -> Vec<Added> {
        let file: Option<hexapod_sim::scenario::ScenarioFile> =
            toml::from_str(&String::from_utf8_lossy(data)).ok();
        let terrain = file
            .filter(|_| self.simulated)
            .and_then(|f| hexapod_sim::Terrain::new(f.terrain).ok());
        match (terrain, self.view.take()) {
            (Some(t), Some(v)) => {
                let v = v.with_terrain(t);
                let at = self.index(TERRAIN);
                let out = v
                    .terrain(log_time)
                    .map(|m| vec![(at, log_time, m)])
                    .unwrap_or_default();
                self.view = Some(v);
                out
            }
            (t, v) => {
                self.pending_terrain = t;
                self.view = v;
                Vec::new()
            }
        }
    }

    /// A plan, feedback or truth into the view, and the frames it completes.
    fn sample(&mut self, log_time: u64, sample: &Sample) -> Vec<Added> {
        let added = self.added;
        let Some(v) = self.view.as_mut() else {
            return Vec::new();
        };
        match sample {
            Sample::Plan(p) => v.plan(*p),
            Sample::Feedback(f) => v.feedback(*f),
            Sample::Truth(t) => v.truth(*t),
            _ => {}
        }
        let at = |topic: &str| added.iter().position(|c| c.topic == topic).unwrap_or(0);
        let frames = &mut self.frames;
        v.take_all(log_time, |_| true)
            .into_iter()
            .flat_map(|(_, messages)| {
                *frames += 1;
                messages.map(|(topic, data)| (at(topic), log_time, data))
            })
            .collect()
    }
}
