//! `hexapod replay FILE [--check | --graph | --speed X]`.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::replay::{How, ReplayReport, check_file};
use hexapod_launcher::replay_graph::{GraphReplayOptions, replay_on_graph};
use hexapod_recording::RecordedRun;

use super::{Format, bin_dir, emit, stem};

#[derive(Args)]
pub struct ReplayArgs {
    /// The recording.
    file: PathBuf,
    /// Replay the inputs through the planner and servo libraries in this process and compare
    /// every Plan and Joints field bit for bit (the default).
    #[arg(long, group = "how")]
    check: bool,
    /// The same through the real planner and servo processes on a fresh graph.
    #[arg(long, group = "how")]
    graph: bool,
    /// Play every recorded topic back on a graph at this multiple of the recorded pace.
    #[arg(long, group = "how", value_name = "X", allow_negative_numbers = true)]
    speed: Option<f64>,
    /// The graph's iceoryx2 prefix for --speed (default: unique, printed).
    #[arg(long, requires = "speed")]
    prefix: Option<String>,
    /// Where --graph records the replayed run, a new file (default:
    /// recordings/runs/<name>-replay-<UTC date and time>-<pid>.mcap).
    #[arg(long, requires = "graph")]
    record: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

pub fn execute(a: ReplayArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let format = Format::json(a.json, false);
    if let Some(speed) = a.speed {
        let run = RecordedRun::load(&a.file)?;
        let prefix = a
            .prefix
            .unwrap_or_else(|| format!("hexapod_playback_{}_", std::process::id()));
        if !a.json {
            println!(
                "{}: playing back at {speed}x on iceoryx2 prefix {prefix}",
                a.file.display()
            );
        }
        let played = hexapod_launcher::playback::play(&run, &prefix, speed);
        let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
        return emit(&played?, format);
    }
    let (how, check) = if a.graph {
        let record = a.record.unwrap_or_else(|| {
            PathBuf::from(format!(
                "recordings/runs/{}-replay-{}-{}.mcap",
                stem(&a.file, "run"),
                hexapod_launcher::recording_file::utc_stamp(std::time::SystemTime::now()),
                std::process::id()
            ))
        });
        let opts = GraphReplayOptions {
            bin_dir: bin_dir()?,
            record,
        };
        (
            How::Graph,
            replay_on_graph(&RecordedRun::load(&a.file)?, &opts)?,
        )
    } else {
        // Streamed: memory bounded by a window of ticks, whatever the file's size.
        (How::Check, check_file(&a.file)?)
    };
    let report = ReplayReport::new(&a.file, how, check, started.elapsed().as_secs_f64());
    emit(&report, format)?;
    if !report.identical {
        std::process::exit(1);
    }
    Ok(())
}
