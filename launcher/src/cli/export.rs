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
use hexapod_recording::recover::{AddedChannel, Copied, copy_adding};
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
    let index = |topic: &str| added.iter().position(|c| c.topic == topic).unwrap_or(0);
    let drop: Vec<&str> = added.iter().map(|c| c.topic).collect();
    let mut view: Option<View3d> = None;
    // A scenario attached before the vehicle: its terrain waits for the view.
    let mut pending_terrain: Option<hexapod_sim::Terrain> = None;
    let mut frames = 0u64;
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
        |copied| {
            Ok(match copied {
                Copied::Attachment("vehicle.toml", data, log_time) => {
                    let vehicle = Vehicle::from_toml_str(
                        &String::from_utf8_lossy(data),
                        "recorded vehicle.toml",
                    )
                    .map_err(|e| e.to_string())?;
                    let mut v = View3d::new(vehicle, simulated);
                    let mut out = vec![(index(ROBOT_DESCRIPTION), log_time, v.robot_description())];
                    if let Some(t) = pending_terrain.take() {
                        v = v.with_terrain(t);
                        out.extend(v.terrain(log_time).map(|m| (index(TERRAIN), log_time, m)));
                    }
                    view = Some(v);
                    out
                }
                Copied::Attachment("scenario.toml", data, log_time) => {
                    // The simulator's terrain, drawn once (a file that does not parse as a
                    // scenario has none to draw).
                    let file: Option<hexapod_sim::scenario::ScenarioFile> =
                        toml::from_str(&String::from_utf8_lossy(data)).ok();
                    let terrain = file
                        .filter(|_| simulated)
                        .and_then(|f| hexapod_sim::Terrain::new(f.terrain).ok());
                    match (terrain, view.take()) {
                        (Some(t), Some(v)) => {
                            let v = v.with_terrain(t);
                            let out = v
                                .terrain(log_time)
                                .map(|m| vec![(index(TERRAIN), log_time, m)])
                                .unwrap_or_default();
                            view = Some(v);
                            out
                        }
                        (t, v) => {
                            pending_terrain = t;
                            view = v;
                            Vec::new()
                        }
                    }
                }
                Copied::Attachment(..) => Vec::new(),
                Copied::Dropped(topic, log_time, data) if topic == LOG_TOPIC => {
                    // A line that does not read is left out, as the recorder leaves it out.
                    hexapod_foxglove::ros_std::read_log(data)
                        .map(|l| {
                            let line = hexapod_foxglove::ros_std::log(
                                log_time, l.level, &l.name, &l.msg, "", 0,
                            );
                            vec![(index(LOG_TOPIC), log_time, line)]
                        })
                        .unwrap_or_default()
                }
                Copied::Dropped(..) => Vec::new(),
                Copied::Sample(log_time, sample) => {
                    let Some(v) = view.as_mut() else {
                        return Ok(Vec::new());
                    };
                    match sample {
                        Sample::Plan(p) => v.plan(*p),
                        Sample::Feedback(f) => v.feedback(*f),
                        Sample::Truth(t) => v.truth(*t),
                        _ => {}
                    }
                    v.take_all(log_time, |_| true)
                        .into_iter()
                        .flat_map(|(_, messages)| {
                            frames += 1;
                            messages.map(|(topic, data)| (index(topic), log_time, data))
                        })
                        .collect()
                }
            })
        },
    )
    .with_context(|| format!("exporting {}", a.input.display()))?;
    if view.is_none() {
        let _ = std::fs::remove_file(&a.output);
        anyhow::bail!(
            "{} has no vehicle.toml attachment: the 3D view cannot be drawn",
            a.input.display()
        );
    }
    println!(
        "{}: {} messages copied, {frames} 3D frames added",
        a.output.display(),
        scan.total()
    );
    Ok(())
}
