//! `hexapod replay FILE --speed X`: a recording played back on a graph, every topic, at X times
//! the recorded pace, for a display or any other subscriber to watch. Nothing is recomputed:
//! the samples are published as recorded, in file order, spaced by their recorded publication
//! times divided by X.

use std::time::{Duration, Instant};

use anyhow::bail;
use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Command, Event, Feedback, Joints, Key, Plan, Status, Truth};
use hexapod_runtime::graph::{Graph, Pub};

use hexapod_recording::recording::{RecordedRun, Sample};

/// What a playback did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct PlaybackSummary {
    /// Samples published.
    pub published: u64,
    /// Recorded span, s.
    pub recorded_s: f64,
    /// Wall time taken, s.
    pub wall_s: f64,
    /// The graph's iceoryx2 prefix.
    pub prefix: String,
}

impl std::fmt::Display for PlaybackSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  {} samples, {:.2} s recorded in {:.2} s",
            self.published, self.recorded_s, self.wall_s
        )
    }
}

struct Publishers {
    command: Pub<Command>,
    feedback: Pub<Feedback>,
    plan: Pub<Plan>,
    joints: Pub<Joints>,
    key: Pub<Key>,
    event: Pub<Event>,
    status: Pub<Status>,
    truth: Pub<Truth>,
    teleop: Pub<hexapod_ipc_types::Teleop>,
}

/// The slowest playback, times the recorded pace (a 90 s run then takes a day).
pub const MIN_SPEED: f64 = 0.001;
/// The fastest (a 90 s run in under a second).
pub const MAX_SPEED: f64 = 1000.0;

/// Plays `run` back on the graph of `prefix` at `speed` times the recorded pace.
pub fn play(run: &RecordedRun, prefix: &str, speed: f64) -> anyhow::Result<PlaybackSummary> {
    if !(MIN_SPEED..=MAX_SPEED).contains(&speed) {
        bail!("--speed must be in [{MIN_SPEED}, {MAX_SPEED}], not {speed}");
    }
    let graph = Graph::join_with_prefix("playback", Some(prefix))?;
    let p = Publishers {
        command: graph.publisher(topics::COMMAND)?,
        feedback: graph.publisher(topics::FEEDBACK)?,
        plan: graph.publisher(topics::PLAN)?,
        joints: graph.publisher(topics::JOINTS)?,
        key: graph.publisher(topics::KEY)?,
        event: graph.publisher(topics::EVENT)?,
        status: graph.publisher(topics::STATUS)?,
        truth: graph.publisher(topics::TRUTH)?,
        teleop: graph.publisher(topics::TELEOP)?,
    };
    let first = run.samples.iter().map(|(t, _)| *t).min().unwrap_or(0);
    let last = run.samples.iter().map(|(t, _)| *t).max().unwrap_or(0);
    let started = Instant::now();
    let mut summary = PlaybackSummary {
        recorded_s: (last - first) as f64 / 1e9,
        prefix: prefix.to_owned(),
        ..PlaybackSummary::default()
    };
    for (t_pub, sample) in &run.samples {
        let due = Duration::from_secs_f64(t_pub.saturating_sub(first) as f64 / 1e9 / speed);
        // Sleep in short steps so Ctrl-C (the node's termination request) ends it promptly.
        let mut interrupted = false;
        while let Some(wait) = due.checked_sub(started.elapsed()) {
            if graph.wait(wait.min(Duration::from_millis(100))).is_err() {
                interrupted = true;
                break;
            }
        }
        if interrupted {
            break;
        }
        match *sample {
            Sample::Command(m) => p.command.send(m)?,
            Sample::Feedback(m) => p.feedback.send(m)?,
            Sample::Plan(m) => p.plan.send(m)?,
            Sample::Joints(m) => p.joints.send(m)?,
            Sample::Key(m) => p.key.send(m)?,
            Sample::Event(m) => p.event.send(m)?,
            Sample::Status(m) => p.status.send(m)?,
            Sample::Truth(m) => p.truth.send(m)?,
            Sample::Teleop(m) => p.teleop.send(m)?,
        }
        summary.published += 1;
    }
    summary.wall_s = started.elapsed().as_secs_f64();
    Ok(summary)
}
