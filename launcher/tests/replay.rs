//! `hexapod replay --check`: a lockstep recording replays bit for bit through today's planner
//! and servo; one flipped bit in one recorded Plan is found and named (tick and field).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command as Process;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Plan, RosMessage};

fn hexapod(args: &[&str], dir: &Path) -> std::process::Output {
    Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// A copy of `src` with the payload of the recorded Plan of `tick` changed by `edit`.
fn copy_with_edited_plan(src: &Path, dst: &Path, tick: u64, edit: impl Fn(&mut Vec<u8>)) {
    let bytes = std::fs::read(src).unwrap();
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(dst).unwrap())).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    for a in &summary.attachment_indexes {
        w.attach(&mcap::read::attachment(&bytes, a).unwrap())
            .unwrap();
    }
    for m in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(&bytes, m).unwrap())
            .unwrap();
    }
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let id = *channels.entry(m.channel.id).or_insert_with(|| {
            let s = m.channel.schema.as_ref().unwrap();
            let schema = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
            w.add_channel(
                schema,
                &m.channel.topic,
                &m.channel.message_encoding,
                &m.channel.metadata,
            )
            .unwrap()
        });
        let mut data = m.data.to_vec();
        if hexapod_ipc_types::topics::graph_name(&m.channel.topic) == "plan"
            && Plan::from_cdr(&data).unwrap().stamp.tick == tick
        {
            edit(&mut data);
        }
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_recording_replays_bit_for_bit_and_a_flipped_bit_is_named() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap");
    let out = hexapod(
        &[
            "run",
            "--lockstep",
            "--scenario",
            "configs/scenarios/walk-short.toml",
            "--record",
            rec.to_str().unwrap(),
        ],
        &workspace,
    );
    common::assert_success(&out);

    let out = hexapod(
        &["replay", rec.to_str().unwrap(), "--check", "--json"],
        &workspace,
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(out.status.success(), "{r}");
    assert_eq!(r["identical"], true);
    assert_eq!(
        (r["ticks"].as_u64(), r["joints"].as_u64()),
        (Some(3000), Some(3000))
    );

    // Flip the lowest bit of the ESM of the Plan of tick 2100 (its offset from the message end:
    // esm_m is followed by five u64/f64 groups and the OSP fields; find it by decoding instead).
    let bad = dir.join("flipped.mcap");
    copy_with_edited_plan(&rec, &bad, 2100, |data| {
        let original = Plan::from_cdr(data).unwrap();
        let mut changed = original;
        changed.esm_m = f64::from_bits(original.esm_m.to_bits() ^ 1);
        let re = changed.to_cdr();
        let at = (0..data.len()).find(|&i| data[i] != re[i]).unwrap();
        data[at] = re[at];
        assert_eq!(
            Plan::from_cdr(data).unwrap(),
            changed,
            "exactly one bit differs"
        );
    });
    let out = hexapod(
        &["replay", bad.to_str().unwrap(), "--check", "--json"],
        &workspace,
    );
    assert!(!out.status.success(), "a flipped bit must fail the check");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["identical"], false);
    assert_eq!(r["divergence"]["tick"], 2100, "{r}");
    assert_eq!(r["divergence"]["topic"], "plan");
    assert_eq!(r["divergence"]["field"], "esm_m");
    // The real processes find it as well.
    let out = hexapod(
        &[
            "replay",
            bad.to_str().unwrap(),
            "--graph",
            "--record",
            dir.join("flipped-replay.mcap").to_str().unwrap(),
            "--json",
        ],
        &workspace,
    );
    assert!(
        !out.status.success(),
        "a flipped bit must fail the graph replay"
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (&r["divergence"]["tick"], &r["divergence"]["field"]),
        (&serde_json::json!(2100), &serde_json::json!("esm_m")),
        "{r}"
    );
    // The text form names them too.
    let out = hexapod(&["replay", bad.to_str().unwrap(), "--check"], &workspace);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("diverged at tick 2100, topic plan, field esm_m"),
        "{text}"
    );

    // A truncated recording is a clear error, not a panic.
    let bytes = std::fs::read(&rec).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = hexapod(&["replay", cut.to_str().unwrap(), "--check"], &workspace);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("cut.mcap") && !err.contains("panicked"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The golden recordings (recordings/golden/, one per mode family; `make golden` regenerates
/// them after a deliberate change, whose commit says why) replay bit for bit through today's
/// planner and servo.
#[test]
fn the_golden_recordings_replay_bit_for_bit() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let golden = workspace.join("recordings/golden");
    let mut names: Vec<_> = std::fs::read_dir(&golden)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    // Both gait profiles are guarded, and a recording made before the [gait] table existed.
    let profile_of = |path: &Path| {
        let run = hexapod_recording::RecordedRun::load(path).unwrap();
        let text = run.attachment_text("vehicle.toml").unwrap();
        let v = hexapod_vehicle::VehicleConfig::from_toml_str(&text, "recorded").unwrap();
        (text.contains("[gait]"), v.gait.profile)
    };
    let profiles: Vec<_> = names.iter().map(|p| profile_of(p)).collect();
    use hexapod_vehicle::GaitProfile::{Governed, Seed};
    assert!(profiles.contains(&(true, Governed)), "{profiles:?}");
    assert!(profiles.contains(&(true, Seed)), "{profiles:?}");
    assert!(profiles.contains(&(false, Seed)), "{profiles:?}");
    for path in names {
        let out = hexapod(
            &["replay", path.to_str().unwrap(), "--check", "--json"],
            &workspace,
        );
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(
            out.status.success() && r["identical"] == true,
            "{}: {r}",
            path.display()
        );
        assert!(
            r["ticks"].as_u64().unwrap() >= 1500,
            "{}: {r}",
            path.display()
        );
        // And through the real planner and servo processes, recording what they made.
        let replayed = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
            "graph-replay-{}-{}",
            std::process::id(),
            path.file_name().unwrap().to_string_lossy()
        ));
        let out = hexapod(
            &[
                "replay",
                path.to_str().unwrap(),
                "--graph",
                "--record",
                replayed.to_str().unwrap(),
                "--json",
            ],
            &workspace,
        );
        let g: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|_| {
            panic!("{}", String::from_utf8_lossy(&out.stderr));
        });
        assert!(
            out.status.success() && g["identical"] == true && g["how"] == "graph",
            "{}: {g}",
            path.display()
        );
        assert_eq!(g["ticks"], r["ticks"], "{g}");
        assert_eq!(g["joints"], r["joints"], "{g}");
        // The replayed run is a recording in its own right: it replays bit for bit again.
        let out = hexapod(
            &["replay", replayed.to_str().unwrap(), "--check", "--json"],
            &workspace,
        );
        let again: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(
            out.status.success() && again["ticks"] == r["ticks"],
            "{again}"
        );
        std::fs::remove_file(&replayed).unwrap();
    }
}

/// `--speed X` publishes every recorded sample on the graph at X times the recorded pace.
#[test]
fn playback_publishes_every_sample_at_the_asked_pace() {
    use hexapod_runtime::graph::{Graph, remove_prefix_leftovers};
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let golden = workspace.join("recordings/golden/walk-short.mcap");
    let prefix = format!("hexapod_playback_test_{}_", std::process::id());
    let speed = 4.0;
    let (plans_recorded, span_s) = {
        let run = hexapod_recording::recording::RecordedRun::load(&golden).unwrap();
        let t: Vec<u64> = run.samples.iter().map(|(t, _)| *t).collect();
        let span = (t.iter().max().unwrap() - t.iter().min().unwrap()) as f64 / 1e9;
        (run.plans().count(), span)
    };
    let graph = Graph::join_with_prefix("watcher", Some(&prefix)).unwrap();
    let plans = graph.subscriber(topics::PLAN).unwrap();
    let started = std::time::Instant::now();
    let mut child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&workspace)
        .args([
            "replay",
            golden.to_str().unwrap(),
            "--speed",
            &speed.to_string(),
            "--prefix",
            &prefix,
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut seen = Vec::new();
    let mut last_tick = None;
    while child.try_wait().unwrap().is_none() || seen.len() < plans_recorded {
        while let Some(p) = plans.try_recv().unwrap() {
            assert!(last_tick.is_none_or(|t| p.stamp.tick > t), "in order");
            last_tick = Some(p.stamp.tick);
            seen.push(p.stamp.tick);
        }
        if started.elapsed() > std::time::Duration::from_secs(60) {
            break;
        }
        plans.wait(std::time::Duration::from_millis(20)).unwrap();
    }
    let wall_s = started.elapsed().as_secs_f64();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(seen.len(), plans_recorded, "every plan, once: {r}");
    assert!(
        wall_s >= 0.9 * span_s / speed,
        "{wall_s} s for {span_s} s at {speed}x"
    );
    assert!(
        (r["wall_s"].as_f64().unwrap() - span_s / speed).abs() < 0.5,
        "{r}"
    );
    // Not a real number of times faster, and not a number at all: clear errors.
    for bad in ["0", "-1", "nan", "1e-300", "1e9"] {
        let out = hexapod(
            &["replay", golden.to_str().unwrap(), "--speed", bad],
            &workspace,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("speed"),
            "{bad}: {err}"
        );
    }
    drop(plans);
    drop(graph);
    let _ = remove_prefix_leftovers(&prefix);
}

/// `--topics plan,feedback --from 20s --loop --speed 2` plays those topics from tick 2000 (20 s
/// of the run at 100 Hz) again and again until Ctrl-C, and nothing else; `--to` ends a pass.
#[test]
fn playback_plays_the_topics_from_the_tick_asked_in_a_loop() {
    use hexapod_runtime::graph::{Graph, remove_prefix_leftovers};
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let golden = workspace.join("recordings/golden/walk-short.mcap");
    let prefix = format!("hexapod_playloop_test_{}_", std::process::id());
    let graph = Graph::join_with_prefix("watcher", Some(&prefix)).unwrap();
    let plans = graph.subscriber(topics::PLAN).unwrap();
    let feedback = graph.subscriber(topics::FEEDBACK).unwrap();
    let commands = graph.subscriber(topics::COMMAND).unwrap();
    let truth = graph.subscriber(topics::TRUTH).unwrap();
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&workspace)
        .args(["replay", golden.to_str().unwrap()])
        .args(["--topics", "plan,/feedback", "--from", "20s", "--loop"])
        .args(["--speed", "2", "--prefix", &prefix, "--json"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let (mut plan_ticks, mut feedback_n, mut others) = (Vec::new(), 0, 0);
    // Until a third pass has begun (a pass is 1000 ticks, about 0.2 s at 2x here).
    while plan_ticks.windows(2).filter(|w| w[1] < w[0]).count() < 2 {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(60),
            "{} plans",
            plan_ticks.len()
        );
        while let Some(p) = plans.try_recv().unwrap() {
            plan_ticks.push(p.stamp.tick);
        }
        while let Some(f) = feedback.try_recv().unwrap() {
            assert!(f.stamp.tick >= 2000, "{}", f.stamp.tick);
            feedback_n += 1;
        }
        while commands.try_recv().unwrap().is_some() || truth.try_recv().unwrap().is_some() {
            others += 1;
        }
        plans.wait(std::time::Duration::from_millis(10)).unwrap();
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "Ctrl-C ends a loop cleanly");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(others, 0, "only the topics asked for");
    assert!(feedback_n > 1000, "{feedback_n}");
    assert!(plan_ticks.iter().all(|&t| t >= 2000), "from 20 s");
    // Each pass: ticks 2000 to 2999 in order, then 2000 again.
    let wraps: Vec<usize> = (1..plan_ticks.len())
        .filter(|&i| plan_ticks[i] < plan_ticks[i - 1])
        .collect();
    assert_eq!(
        &plan_ticks[wraps[0]..wraps[1]],
        (2000..3000).collect::<Vec<_>>()
    );
    assert!(
        r["passes"].as_u64() >= Some(2) && r["interrupted"] == true,
        "{r}"
    );

    // What the loop sent after the last look is not the next run's.
    while plans.try_recv().unwrap().is_some() {}
    // --to: one pass of ticks 2000 to 2100 (slowly: the plans are read as they come).
    let mut child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&workspace)
        .args(["replay", golden.to_str().unwrap()])
        .args(["--topics", "plan", "--from", "2000", "--to", "21s"])
        .args(["--speed", "0.05", "--prefix", &prefix, "--json"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut ticks = Vec::new();
    while child.try_wait().unwrap().is_none() {
        while let Some(p) = plans.try_recv().unwrap() {
            ticks.push(p.stamp.tick);
        }
        plans.wait(std::time::Duration::from_millis(10)).unwrap();
    }
    while let Some(p) = plans.try_recv().unwrap() {
        ticks.push(p.stamp.tick);
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(ticks, (2000..=2100).collect::<Vec<_>>());
    // Places and topics that are none: clear errors.
    for (flag, bad, says) in [
        ("--from", "12.5", "neither a tick"),
        ("--from", "-3s", "neither a tick"),
        ("--to", "nan s", "neither a tick"),
        ("--topics", "plan,scenery", "no topic \"scenery\""),
        ("--from", "40s", "nothing to play"),
    ] {
        let out = hexapod(
            &[
                "replay",
                golden.to_str().unwrap(),
                "--speed",
                "1",
                flag,
                bad,
            ],
            &workspace,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(says),
            "{flag} {bad}: {err}"
        );
    }
    drop((plans, feedback, commands, truth));
    drop(graph);
    let _ = remove_prefix_leftovers(&prefix);
}

/// A recording without a topic replay needs (here the joints) is an error, exit 1, not an
/// "identical" with nothing compared.
#[test]
fn a_recording_missing_a_topic_replay_needs_is_an_error() {
    use hexapod_ipc_types::topics;
    use hexapod_recording::{Recorder, Sample};
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let run =
        hexapod_recording::RecordedRun::load(&workspace.join("recordings/golden/walk-short.mcap"))
            .unwrap();
    let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("no-joints-{}.mcap", std::process::id()));
    let mut rec = Recorder::create(&path).unwrap();
    rec.add_topic(topics::COMMAND).unwrap();
    rec.add_topic(topics::FEEDBACK).unwrap();
    rec.add_topic(topics::PLAN).unwrap();
    rec.metadata("run", run.header.run.clone()).unwrap();
    for (name, data) in &run.header.attachments {
        rec.attach(name, "application/toml", data, 0).unwrap();
    }
    for (t, s) in &run.samples {
        match s {
            Sample::Command(m) => rec.write(topics::COMMAND, m, *t).unwrap(),
            Sample::Feedback(m) => rec.write(topics::FEEDBACK, m, *t).unwrap(),
            Sample::Plan(m) => rec.write(topics::PLAN, m, *t).unwrap(),
            _ => {}
        }
    }
    rec.finish().unwrap();
    let out = hexapod(
        &["replay", path.to_str().unwrap(), "--check", "--json"],
        &workspace,
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no joints messages"), "{err}");
    std::fs::remove_file(&path).unwrap();
}

/// A replay saved after any tick and resumed from the saved bytes goes on exactly as the
/// replay that never stopped: every later plan and joints identical to the recording. (What a
/// flight recorder's snapshot, which begins mid-run, is checked with.)
#[test]
fn a_replay_resumed_from_a_checkpoint_replays_the_rest_identically() {
    use hexapod_launcher::checkpoint::Checkpoint;
    use hexapod_launcher::replay::{StreamedCheck, WINDOW_TICKS};
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (golden, at) in [
        ("walk-short.mcap", 1500),
        ("stabilize-incline.mcap", 1100),
        ("figure-5-30.mcap", 700),
    ] {
        let file = workspace.join("recordings/golden").join(golden);
        let run = hexapod_recording::RecordedRun::load(&file).unwrap();
        let vehicle = hexapod_vehicle::Vehicle::from_toml_str(
            &run.header.attachment_text("vehicle.toml").unwrap(),
            "vehicle",
        )
        .unwrap();
        let dt_s = run.dt_s().unwrap();
        // A short window, as the recorder's: the plans are replayed (and saved) as they come.
        let mut whole = StreamedCheck::new(vehicle.clone(), dt_s, 300);
        let mut saved = None;
        for (_, s) in &run.samples {
            whole
                .take(s, |c| {
                    if saved.is_none() && c.last_tick() == at {
                        saved = Some(c.checkpoint().encode());
                    }
                })
                .unwrap();
        }
        let whole = whole.finish().unwrap();
        let checkpoint = Checkpoint::decode(&saved.unwrap()).unwrap();
        assert_eq!(checkpoint.tick, at);
        let mut rest = StreamedCheck::resumed(vehicle, dt_s, WINDOW_TICKS, &checkpoint).unwrap();
        for (_, s) in &run.samples {
            rest.take(s, |_| {}).unwrap();
        }
        let rest = rest.finish().unwrap();
        assert_eq!(rest.divergence, None, "{golden}");
        assert_eq!(rest.resumed_after, Some(at));
        assert_eq!(
            rest.ticks,
            whole.ticks - (at + 1),
            "{golden}: every tick after it"
        );
        // A checkpoint of another layout is refused, not misread.
        let mut bad = checkpoint.clone();
        bad.planner[0] = 99;
        let err = StreamedCheck::resumed(
            hexapod_vehicle::Vehicle::from_toml_str(
                &run.header.attachment_text("vehicle.toml").unwrap(),
                "vehicle",
            )
            .unwrap(),
            dt_s,
            WINDOW_TICKS,
            &bad,
        )
        .err()
        .unwrap();
        assert!(err.to_string().contains("checkpoint format 99"), "{err}");
    }
}
