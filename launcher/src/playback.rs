//! `hexapod replay FILE --speed X`: a recording played back on a graph at X times the recorded
//! pace, for a display or any other subscriber to watch, as rosbag2 users play a bag: every
//! topic or those `--topics` names, from and to a tick or a time of the run (`--from 30s`,
//! `--to 4500`), once or in a `--loop`. Nothing is recomputed: the samples are published as
//! recorded, in file order, spaced by their recorded publication times divided by X. A time of
//! the run is its ticks' time (tick x dt), the same in a lockstep recording as in a real-time one.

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
    /// Passes through the samples played to their end (more than one in a loop).
    pub passes: u64,
    /// Ctrl-C ended it (a loop's only end).
    pub interrupted: bool,
    /// The graph's iceoryx2 prefix.
    pub prefix: String,
}

impl std::fmt::Display for PlaybackSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  {} samples, {:.2} s recorded in {:.2} s{}",
            self.published,
            self.recorded_s,
            self.wall_s,
            match (self.passes, self.interrupted) {
                (0 | 1, false) => String::new(),
                (n, false) => format!(", {n} passes"),
                (n, true) => format!(", {n} passes played to their end, then interrupted"),
            }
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
    remote: Pub<hexapod_ipc_types::Remote>,
    link: Pub<hexapod_ipc_types::Link>,
}

/// The slowest playback, times the recorded pace (a 90 s run then takes a day).
pub const MIN_SPEED: f64 = 0.001;
/// The fastest (a 90 s run in under a second).
pub const MAX_SPEED: f64 = 1000.0;

/// A place in a run: a tick, or seconds of the run's time (`30s`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    /// A tick.
    Tick(u64),
    /// Seconds from the run's start (tick 0).
    Seconds(f64),
}

/// A `--topics` item that is no topic of the graph.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "--topics: no topic {0:?} (topics: {known})",
    known = topics::ALL.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")
)]
pub struct UnknownTopic(pub String);

/// A `--from`/`--to` value that is neither a tick nor a time of the run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0:?} is neither a tick (1200) nor a time of the run (30s, 2.5s)")]
pub struct BadAt(pub String);

impl std::str::FromStr for At {
    type Err = BadAt;
    fn from_str(s: &str) -> Result<At, BadAt> {
        let bad = || BadAt(s.to_owned());
        match s.strip_suffix('s') {
            Some(secs) => match secs.parse::<f64>() {
                Ok(v) if v.is_finite() && v >= 0.0 => Ok(At::Seconds(v)),
                _ => Err(bad()),
            },
            None => s.parse().map(At::Tick).map_err(|_| bad()),
        }
    }
}

impl At {
    /// The tick, with `dt_s` per tick.
    pub fn tick(self, dt_s: f64) -> u64 {
        match self {
            At::Tick(t) => t,
            At::Seconds(s) => (s / dt_s).round() as u64,
        }
    }
}

/// How to play a recording back.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaybackOptions {
    /// Times the recorded pace.
    pub speed: f64,
    /// The topics to play (by their graph names); `None`: every one.
    pub topics: Option<Vec<&'static str>>,
    /// The first tick played (by its samples' ticks).
    pub from: Option<At>,
    /// The last.
    pub to: Option<At>,
    /// Again from the start when done, until interrupted.
    pub looping: bool,
}

impl PlaybackOptions {
    /// Every topic once at `speed`.
    pub fn at_speed(speed: f64) -> PlaybackOptions {
        PlaybackOptions {
            speed,
            topics: None,
            from: None,
            to: None,
            looping: false,
        }
    }

    /// `--topics a,b`: each a topic of the graph (`plan`, or as recorded, `/plan`).
    pub fn parse_topics(list: &str) -> Result<Vec<&'static str>, UnknownTopic> {
        list.split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(|t| {
                let name = topics::graph_name(t).trim_start_matches('/');
                topics::ALL
                    .iter()
                    .find(|a| a.name == name)
                    .map(|a| a.name)
                    .ok_or_else(|| UnknownTopic(t.to_owned()))
            })
            .collect()
    }
}

/// Plays `run` back on the graph of `prefix` as `opts` say.
pub fn play(
    run: &RecordedRun,
    prefix: &str,
    opts: &PlaybackOptions,
) -> anyhow::Result<PlaybackSummary> {
    let speed = opts.speed;
    if !(MIN_SPEED..=MAX_SPEED).contains(&speed) {
        bail!("--speed must be in [{MIN_SPEED}, {MAX_SPEED}], not {speed}");
    }
    let dt_s = run.dt_s()?;
    let from = opts.from.map_or(0, |a| a.tick(dt_s));
    let to = opts.to.map_or(u64::MAX, |a| a.tick(dt_s));
    if from > to {
        bail!("--from (tick {from}) is after --to (tick {to})");
    }
    let chosen: Vec<&(u64, Sample)> = run
        .samples
        .iter()
        .filter(|(_, s)| {
            let (topic, stamp) = s.topic_and_stamp();
            (from..=to).contains(&stamp.tick)
                && opts.topics.as_ref().is_none_or(|t| t.contains(&topic))
        })
        .collect();
    if chosen.is_empty() {
        bail!(
            "nothing to play: no sample of {} between ticks {from} and {}",
            opts.topics
                .as_ref()
                .map_or_else(|| "any topic".to_owned(), |t| t.join(", ")),
            if to == u64::MAX {
                "the end".to_owned()
            } else {
                to.to_string()
            }
        );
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
        remote: graph.publisher(topics::REMOTE)?,
        link: graph.publisher(topics::LINK)?,
    };
    let first = chosen.iter().map(|(t, _)| *t).min().unwrap_or(0);
    let last = chosen.iter().map(|(t, _)| *t).max().unwrap_or(0);
    let started = Instant::now();
    let mut summary = PlaybackSummary {
        recorded_s: (last - first) as f64 / 1e9,
        prefix: prefix.to_owned(),
        ..PlaybackSummary::default()
    };
    // A loop's passes follow each other at the recorded pace, the next a frame after the
    // last sample of the one before.
    let pass_s = (last - first) as f64 / 1e9 / speed + dt_s / speed;
    'passes: loop {
        let pass_start = started + Duration::from_secs_f64(pass_s * summary.passes as f64);
        for (t_pub, sample) in &chosen {
            let due = pass_start
                + Duration::from_secs_f64(t_pub.saturating_sub(first) as f64 / 1e9 / speed);
            // Sleep in short steps so Ctrl-C (the node's termination request) ends it
            // promptly.
            while let Some(wait) = due.checked_duration_since(Instant::now()) {
                if graph.wait(wait.min(Duration::from_millis(100))).is_err() {
                    summary.interrupted = true;
                    break 'passes;
                }
            }
            publish(&p, sample)?;
            summary.published += 1;
        }
        summary.passes += 1;
        if !opts.looping {
            break;
        }
    }
    summary.wall_s = started.elapsed().as_secs_f64();
    Ok(summary)
}

fn publish(p: &Publishers, sample: &Sample) -> anyhow::Result<()> {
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
        Sample::Remote(m) => p.remote.send(m)?,
        Sample::Link(m) => p.link.send(m)?,
    }
    Ok(())
}
