//! `hexapod replay FILE [--check | --graph | --speed X [--topics a,b] [--from AT] [--to AT]
//! [--loop]]`.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::playback::PlaybackOptions;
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
    /// Play the recording into the operator console in this terminal: play and pause, step,
    /// seek to a tick or a time, faster and slower, jump from event to event.
    #[arg(long, group = "how")]
    console: bool,
    /// Play every recorded topic back on a graph at this multiple of the recorded pace.
    #[arg(long, group = "how", value_name = "X", allow_negative_numbers = true)]
    speed: Option<f64>,
    /// --speed: play only these topics (comma-separated: plan,feedback).
    #[arg(long, requires = "speed", value_name = "TOPICS")]
    topics: Option<String>,
    /// --speed: from this tick (1200) or time of the run (30s).
    #[arg(
        long,
        requires = "speed",
        value_name = "TICK|SECONDSs",
        allow_hyphen_values = true
    )]
    from: Option<hexapod_launcher::playback::At>,
    /// --speed: up to this tick or time of the run.
    #[arg(
        long,
        requires = "speed",
        value_name = "TICK|SECONDSs",
        allow_hyphen_values = true
    )]
    to: Option<hexapod_launcher::playback::At>,
    /// --speed: from the start again when done, until Ctrl-C.
    #[arg(long = "loop", requires = "speed")]
    looping: bool,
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
    if a.console {
        return hexapod_launcher::replay_console::run(&RecordedRun::load(&a.file)?);
    }
    if let Some(speed) = a.speed {
        let opts = PlaybackOptions {
            topics: a
                .topics
                .as_deref()
                .map(PlaybackOptions::parse_topics)
                .transpose()
                .map_err(anyhow::Error::msg)?,
            from: a.from,
            to: a.to,
            looping: a.looping,
            ..PlaybackOptions::at_speed(speed)
        };
        let run = RecordedRun::load(&a.file)?;
        // A prefix of its own is the playback's to clean; one it was given is a graph others
        // (a console) use, whose segments it leaves alone.
        let own_prefix = a.prefix.is_none();
        let prefix = a
            .prefix
            .unwrap_or_else(|| format!("hexapod_playback_{}_", std::process::id()));
        if !a.json {
            println!(
                "{}: playing back at {speed}x on iceoryx2 prefix {prefix}",
                a.file.display()
            );
        }
        let played = hexapod_launcher::playback::play(&run, &prefix, &opts);
        if own_prefix {
            let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
        }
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
