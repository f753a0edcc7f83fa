//! The flight recorder (`hexapod run --snapshot`): a run keeps its last seconds in memory and
//! writes them as a recording of their own when a fault, the operator's key or `hexapod
//! snapshot` asks; the snapshot replays identically from its first replayable tick, and is read
//! whole by `rosbags`.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{
    assert_success, find_service, fresh_dir, hexapod, lockstep_walk, rosbags, wait_for_service,
};
use hexapod_ipc_types::topics;
use hexapod_runtime::graph::Graph;

/// A lockstep walk of `ticks` as a flight recorder, its snapshots beside `record`.
fn start(prefix: &str, ticks: u64, record: &Path, extra: &[&str]) -> Child {
    let child = lockstep_walk(ticks)
        .args(["--prefix", prefix, "--json"])
        .args(extra)
        .arg("--record")
        .arg(record)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(wait_for_service("hexapod-planner", prefix), "no planner");
    child
}

fn summary(child: Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.lines().last().unwrap()).unwrap()
}

/// Waits until the run's plans reach `tick` (read on its graph as a console would).
fn wait_for_tick(prefix: &str, tick: u64) {
    let graph = Graph::join_with_prefix("watcher", Some(prefix)).unwrap();
    let plans = graph.subscriber(topics::PLAN).unwrap();
    let until = Instant::now() + Duration::from_secs(120);
    loop {
        assert!(Instant::now() < until, "the run never reached tick {tick}");
        while let Some(p) = plans.try_recv().unwrap() {
            if p.stamp.tick >= tick {
                return;
            }
        }
        plans.wait(Duration::from_millis(5)).unwrap();
    }
}

fn replay_check(file: &Path) -> serde_json::Value {
    let out = hexapod(&["replay", "--check", "--json", file.to_str().unwrap()]);
    assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_fault_at_minute_seven_of_ten_leaves_the_thirty_seconds_before_it_replayable() {
    let d = fresh_dir("flight-recorder-fault");
    let record = d.join("run.mcap");
    let prefix = format!("hxflight_{}_", std::process::id());
    // Ten minutes of walking at 100 Hz, in lockstep; the planner killed at minute seven.
    let child = start(&prefix, 60_000, &record, &["--snapshot"]);
    wait_for_tick(&prefix, 42_000);
    let planner = find_service("hexapod-planner", &prefix).unwrap();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(planner),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let s = summary(child);
    assert_eq!(s["ticks"], 60_000, "the run went on after the restart: {s}");
    // One recording: the snapshot, nothing else.
    let snaps = s["snapshots"].as_array().unwrap();
    assert_eq!(snaps.len(), 1, "{s}");
    let snap = &snaps[0];
    let file = PathBuf::from(snap["path"].as_str().unwrap());
    assert_eq!(file, d.join("run.snap001.mcap"));
    let files: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(
        snap["reason"]
            .as_str()
            .unwrap()
            .starts_with("ServiceExited"),
        "{snap}"
    );
    // The launcher stamps the exit with the newest tick it has recorded, which trails the
    // plans the kill followed by up to the lockstep recorder's lag.
    let trigger = snap["trigger_tick"].as_u64().unwrap();
    assert!(
        (42_000 - topics::RECORDER_LAG_TICKS..42_500).contains(&trigger),
        "{snap}"
    );
    // The 30 s before the fault (and the second after it).
    let first = snap["first_tick"].as_u64().unwrap();
    assert!(
        first <= trigger - 3_000 && first >= trigger - 3_600,
        "{first} for a fault at {trigger}"
    );
    // It replays identically from its first replayable tick, through the restart.
    let r = replay_check(&file);
    assert_eq!(r["identical"], true, "{r}");
    let from = r["from_tick"].as_u64().unwrap();
    assert_eq!(Some(from), snap["first_replayable_tick"].as_u64(), "{r}");
    assert!(from >= first && from < first + 200, "{from} {first}");
    // At least the 29 s before the fault are replayed, every plan of them but the ones the
    // killed planner never made.
    assert!(from + 2_900 <= trigger, "{from} for a fault at {trigger}");
    assert!(r["ticks"].as_u64().unwrap() >= 2_800, "{r}");
    // Its lead-up has no gap, and its metadata says what it is.
    let out = hexapod(&["info", "--json", file.to_str().unwrap()]);
    assert_success(&out);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["gaps"].as_array().unwrap().len(), 0, "{info}");
    let meta = &info["metadata"]["snapshot"];
    assert_eq!(meta["trigger_tick"], trigger.to_string(), "{info}");
    assert_eq!(meta["first_replayable_tick"], from.to_string(), "{info}");
    assert!(info["attachments"].as_array().unwrap().len() >= 3, "{info}");
    // Memory stayed bounded by the window, not the run.
    let held = s["snapshot_held_peak_bytes"].as_u64().unwrap();
    assert!(held > 0 && held < 32 << 20, "{held} bytes held");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_operator_s_key_and_hexapod_snapshot_each_take_one() {
    let d = fresh_dir("flight-recorder-asked");
    let record = d.join("walk.mcap");
    let prefix = format!("hxflask_{}_", std::process::id());
    let child = start(&prefix, 6_000, &record, &["--snapshot-s", "5"]);
    wait_for_tick(&prefix, 1_500);
    // The console's R key, as the console publishes it.
    {
        let graph = Graph::join_with_prefix("operator", Some(&prefix)).unwrap();
        let keys = graph.publisher(topics::KEY).unwrap();
        keys.send(hexapod_ipc_types::Key {
            stamp: hexapod_ipc_types::Stamp {
                tick: 1_500,
                seq: 1,
                ..Default::default()
            },
            code: u32::from(hexapod_ipc_types::key_codes::SNAPSHOT),
        })
        .unwrap();
        wait_for_tick(&prefix, 3_500);
    }
    // And another terminal.
    let out = hexapod(&["snapshot", "--prefix", &prefix]);
    assert_success(&out);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("asked the run"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let s = summary(child);
    let snaps = s["snapshots"].as_array().unwrap();
    assert_eq!(snaps.len(), 2, "{s}");
    assert_eq!(snaps[0]["reason"], "the operator's key", "{s}");
    assert_eq!(snaps[1]["reason"], "hexapod snapshot", "{s}");
    for (n, snap) in snaps.iter().enumerate() {
        let file = PathBuf::from(snap["path"].as_str().unwrap());
        assert_eq!(file, d.join(format!("walk.snap00{}.mcap", n + 1)));
        let r = replay_check(&file);
        assert_eq!(r["identical"], true, "{r}");
        assert!(r["ticks"].as_u64().unwrap() >= 400, "5 s kept: {r}");
        // A ROS 2 recording like any other: rosbags reads every message of it.
        let rb = rosbags(std::slice::from_ref(&file));
        assert_eq!(rb["errors"].as_array().unwrap().len(), 0, "{rb}");
        assert_eq!(rb["messages"], snap["messages"], "{rb}");
    }
    // No run live: a clear error; a run that records continuously has nothing to snapshot.
    let out = hexapod(&["snapshot", "--prefix", &prefix]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no live run"));
    let prefix = format!("hxflcont_{}_", std::process::id());
    let child = start(&prefix, 3_000, &d.join("continuous.mcap"), &[]);
    let out = hexapod(&["snapshot", "--prefix", &prefix]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("records continuously"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    summary(child);
    // A flight recorder writes snapshots, not a series.
    let out = hexapod(&[
        "run",
        "--lockstep",
        "--ticks",
        "10",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--snapshot",
        "--split-s",
        "5",
        "--record",
        d.join("x.mcap").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a series"));
    std::fs::remove_dir_all(&d).unwrap();
}
