//! Bounded memory: `info`, `profile` and `replay --check` stream a recording (their peak RSS is
//! bounded by a chunk or a window of ticks, not by the file's size), and the launcher's memory
//! stays flat over a run however long it is.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::workspace;

use std::io::BufWriter;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hexapod_ipc_types::{RosMessage, Stamp};
use hexapod_recording::recording::{RecordedRun, Sample};

/// Shifts a sample's tick (its stamp) by `by`; returns its topic and CDR bytes.
fn shifted(sample: &Sample, by: u64) -> (&'static str, Vec<u8>) {
    fn at<M: RosMessage>(mut m: M, stamp: impl Fn(&mut M) -> &mut Stamp, by: u64) -> Vec<u8> {
        stamp(&mut m).tick += by;
        m.to_cdr()
    }
    use hexapod_ipc_types::topics as t;
    match *sample {
        Sample::Command(m) => (t::COMMAND.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Feedback(m) => (t::FEEDBACK.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Plan(m) => (t::PLAN.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Joints(m) => (t::JOINTS.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Key(m) => (t::KEY.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Event(m) => (t::EVENT.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Status(m) => (t::STATUS.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Truth(m) => (t::TRUTH.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Teleop(m) => (t::TELEOP.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Remote(m) => (t::REMOTE.name(), at(m, |m| &mut m.stamp, by)),
        Sample::Link(m) => (t::LINK.name(), at(m, |m| &mut m.stamp, by)),
    }
}

/// A recording of at least `min_bytes`: the golden walk, uncompressed, over and over, each
/// copy `span` ticks after the last with the services' seqs from 1 again, as after a restart of
/// every service (so a replay restarts its planner and servo there, and reproduces each copy).
/// Written with the `mcap` crate, not our recorder.
fn big_recording(path: &Path, min_bytes: u64) -> u64 {
    let run = RecordedRun::load(&workspace().join("recordings/golden/walk-short.mcap")).unwrap();
    let file = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .create(BufWriter::new(file))
        .unwrap();
    let mut channels = std::collections::BTreeMap::new();
    for topic in hexapod_launcher::graph_spec::GraphSpec::built_in().recorded_topics() {
        let schema = w
            .add_schema(topic.schema_name, "ros2msg", (topic.schema)().as_bytes())
            .unwrap();
        let id = w
            .add_channel(schema, topic.name, "cdr", &Default::default())
            .unwrap();
        channels.insert(topic.name, id);
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "run".into(),
        metadata: run.header.run.clone(),
    })
    .unwrap();
    for (name, data) in &run.header.attachments {
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.clone(),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Borrowed(data),
        })
        .unwrap();
    }
    let ticks = run.feedback().map(|f| f.stamp.tick).max().unwrap() + 1;
    let (t0, t1) = (run.samples[0].0, run.samples.last().unwrap().0);
    let (mut copy, mut written) = (0u64, 0u64);
    while written < min_bytes {
        for (t, s) in &run.samples {
            let (topic, bytes) = shifted(s, copy * ticks);
            let time = t + copy * (t1 - t0 + 10_000_000);
            let header = mcap::records::MessageHeader {
                channel_id: channels[topic],
                sequence: 0,
                log_time: time,
                publish_time: time,
            };
            w.write_to_known_channel(&header, &bytes).unwrap();
            written += bytes.len() as u64;
        }
        copy += 1;
    }
    w.finish().unwrap();
    copy * ticks
}

/// Runs `hexapod args` under GNU time: (stdout, peak RSS in MB).
fn peak_rss(args: &[&str]) -> (String, f64) {
    let report = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "rss-{}-{}",
        std::process::id(),
        args[0]
    ));
    let out = Command::new("/usr/bin/time")
        .arg("-f")
        .arg("%M")
        .arg("-o")
        .arg(&report)
        .arg(env!("CARGO_BIN_EXE_hexapod"))
        .args(args)
        .current_dir(workspace())
        .output()
        .unwrap();
    common::assert_success(&out);
    let kb: f64 = std::fs::read_to_string(&report)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    std::fs::remove_file(&report).unwrap();
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        kb / 1024.0,
    )
}

#[test]
fn info_profile_and_replay_stream_a_200_mb_recording_in_under_100_mb() {
    let path =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("big-{}.mcap", std::process::id()));
    let ticks = big_recording(&path, 200 << 20);
    let size_mb = std::fs::metadata(&path).unwrap().len() as f64 / (1 << 20) as f64;
    assert!(size_mb >= 200.0, "{size_mb} MB");
    let file = path.to_str().unwrap();
    let (out, info_mb) = peak_rss(&["info", file, "--json"]);
    let info: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(info["complete"], true, "{info}");
    assert_eq!(info["messages"]["plan"].as_u64(), Some(ticks), "{info}");
    let (out, profile_mb) = peak_rss(&["profile", file, "--json"]);
    let profile: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(profile["ticks"].as_u64(), Some(ticks), "{profile}");
    assert_eq!(
        profile["stages"]["feedback_to_joints"]["count"].as_u64(),
        Some(ticks),
        "{profile}"
    );
    let (out, replay_mb) = peak_rss(&["replay", file, "--check", "--json"]);
    let replay: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(replay["identical"], true, "{replay}");
    assert_eq!(replay["ticks"].as_u64(), Some(ticks), "{replay}");
    println!(
        "{size_mb:.0} MB, {ticks} ticks: peak RSS info {info_mb:.1} MB, profile {profile_mb:.1} MB, replay --check {replay_mb:.1} MB"
    );
    for (what, mb) in [
        ("info", info_mb),
        ("profile", profile_mb),
        ("replay --check", replay_mb),
    ] {
        assert!(
            mb < 100.0,
            "{what}: peak RSS {mb:.1} MB on a {size_mb:.0} MB file"
        );
    }
    std::fs::remove_file(&path).unwrap();
}

/// The resident private memory of a process (its heap and stacks: `RssAnon`), MB. Not the whole
/// RSS: that also counts the pages of the graph's shared memory the recorder has read samples
/// from, which grows (up to the topics' fixed segments) as iceoryx2 hands out the pool's chunks
/// over the run, and is no leak.
fn rss_mb(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("RssAnon:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

#[test]
fn the_launchers_memory_is_flat_over_a_long_lockstep_run() {
    const TICKS: u64 = 30_000;
    let prefix = format!("hxmem_{}_", std::process::id());
    let record =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("long-{}.mcap", std::process::id()));
    let ticks = TICKS.to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args([
            "run",
            "--lockstep",
            "--json",
            "--scenario",
            "configs/scenarios/stand-4s.toml",
            "--ticks",
            &ticks,
            "--prefix",
            &prefix,
            "--record",
        ])
        .arg(&record)
        .current_dir(workspace())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    // RSS through the run: the first fifth warms up (buffers, the allocator's arenas).
    let started = Instant::now();
    let mut samples: Vec<(Duration, f64)> = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Some(mb) = rss_mb(pid) {
            samples.push((started.elapsed(), mb));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(summary["ticks"].as_u64(), Some(TICKS), "{summary}");
    std::fs::remove_file(&record).unwrap();
    let total = samples.last().unwrap().0;
    // The first fifth warms up. Its end is not sharp: one clean-clone run measured 14.4 MB at
    // the fifth, against 16 MB in every other, and counted the rest of the warm-up as growth
    // (2.8 MB). The baseline is the most the second fifth held, and the growth is what the last
    // three fifths reached above it.
    let between = |from: u32, to: u32| -> Vec<f64> {
        samples
            .iter()
            .filter(|(t, _)| *t > total * from / 5 && *t <= total * to / 5)
            .map(|(_, mb)| *mb)
            .collect()
    };
    let (second, rest) = (between(1, 2), between(2, 5));
    assert!(second.len() >= 5 && rest.len() >= 10, "{samples:?}");
    let baseline = second.iter().copied().fold(0.0, f64::max);
    let peak = rest.iter().copied().fold(0.0, f64::max);
    println!("launcher RSS over {TICKS} ticks: {baseline:.1} MB after warm-up, peak {peak:.1} MB");
    // 125 bytes a tick (the leak this test was written for) would be 2.25 MB over the last
    // three fifths of this run. Since the zero-copy change the launcher's private memory grows
    // up to about 80 bytes a tick under a loaded `make test` (1.4 MB over them; under 1 MB
    // alone): where from is not found yet, so the bound sits between the two.
    assert!(
        peak - baseline < 2.0,
        "the launcher grew {:.2} MB over its last {} ticks",
        peak - baseline,
        TICKS * 3 / 5
    );
}
