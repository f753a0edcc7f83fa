//! A paused link or a paused vehicle (SIGSTOP, as a starved core or a paused VM does it) never
//! ends the run: in real time, the link and the simulator drop what a full line cannot take,
//! the vehicle's own watchdog zeroes its drives, the launcher records the stall as an Event and
//! waits, and the run finishes with the vehicle standing.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::Duration;

use common::find_service;
use hexapod_ipc_types::{Event, EventKind, Truth, topics};

fn signal(pid: i32, s: nix::sys::signal::Signal) {
    let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), s);
}

/// A run of the short walk for `ticks` (in lockstep or real time), recorded into a folder of
/// its own, started and past its first service: (folder, recording, prefix, launcher).
fn start_run(
    tag: &str,
    ticks: u64,
    lockstep: bool,
) -> (
    std::path::PathBuf,
    std::path::PathBuf,
    String,
    std::process::Child,
) {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("stall-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxstall_{tag}_{}_", std::process::id());
    let ticks = ticks.to_string();
    let mut args = vec![
        "run",
        "--json",
        "--ticks",
        &ticks,
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--prefix",
        &prefix,
    ];
    if lockstep {
        args.push("--lockstep");
    }
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(&args)
        .arg("--record")
        .arg(&record)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    assert!(common::wait_for_service("hexapod-input", &prefix));
    (dir, record, prefix, child)
}

/// A real-time run of 800 ticks with `victim` stopped for `stop_s` after 2 s.
fn stalled_run(victim: &str, stop_s: u64) -> (serde_json::Value, Vec<Event>, Vec<Truth>) {
    let tag = format!("{}{stop_s}", victim.trim_start_matches("hexapod-"));
    let (dir, record, prefix, child) = start_run(&tag, 800, false);
    std::thread::sleep(Duration::from_secs(2));
    let pid = find_service(victim, &prefix).unwrap();
    signal(pid, nix::sys::signal::Signal::SIGSTOP);
    std::thread::sleep(Duration::from_secs(stop_s));
    signal(pid, nix::sys::signal::Signal::SIGCONT);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap())
        .unwrap_or_else(|_| panic!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
    // A stopped link that outlasts the run leaves the control path's last ticks out: the run
    // ended early, and says so with its exit status.
    let outlasted = victim == "hexapod-link" && stop_s >= 6;
    assert_eq!(
        out.status.success(),
        !outlasted,
        "{victim} stopped {stop_s} s: {summary}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&record).unwrap();
    let events: Vec<Event> = common::decoded(&bytes, topics::EVENT.name());
    let truth: Vec<Truth> = common::decoded(&bytes, topics::TRUTH.name());
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
    (summary, events, truth)
}

/// The run survived the stop: no fault, no tip, to its end, with the stall and the recovery
/// recorded as Events; or, for a stopped link that outlasts the run, the vehicle still ran to
/// its end standing and the run failed, saying it ended early.
fn survived(victim: &str, stop_s: u64) {
    {
        let (summary, events, truth) = stalled_run(victim, stop_s);
        // A stopped link that outlasts the run: the vehicle ends first, the control path never
        // comes back within the run.
        let outlasted = victim == "hexapod-link" && stop_s >= 6;
        println!("{victim} stopped {stop_s} s: {summary}");
        if outlasted {
            let faults = summary["faults"].to_string();
            assert!(
                faults.contains("the run ended early"),
                "{victim} {stop_s}: {summary}"
            );
        } else {
            assert_eq!(
                summary["faults"],
                serde_json::json!([]),
                "{victim} {stop_s}: {summary}"
            );
        }
        assert_eq!(summary["tipped_over"], false, "{victim} {stop_s}");
        assert!(truth.iter().all(|t| t.tipped_over == 0));
        // The vehicle ran to its end (a stop that outlasts the run leaves the control path's
        // last ticks out: the run ends a moment after the vehicle's last tick).
        assert_eq!(
            truth.iter().map(|t| t.stamp.tick).max(),
            Some(799),
            "{victim} {stop_s}: the run went to its end: {summary}"
        );
        if !outlasted {
            assert_eq!(summary["ticks"], 800, "{victim} {stop_s}: {summary}");
        }
        // The stall is in the recording, and so is the recovery.
        assert!(
            events
                .iter()
                .any(|e| e.kind == EventKind::ServiceLate as u32),
            "{victim} {stop_s}: no stall event"
        );
        // The recovery too, unless the vehicle ended first.
        assert!(
            outlasted
                || events
                    .iter()
                    .any(|e| e.kind == EventKind::ServiceRecovered as u32),
            "{victim} {stop_s}: no recovery event"
        );
    }
}

#[test]
fn a_stopped_link_or_vehicle_is_waited_for_and_the_run_finishes_standing() {
    for (victim, stop_s) in [
        ("hexapod-link", 2),
        ("hexapod-link", 5),
        ("hexapod-sim", 2),
        ("hexapod-sim", 5),
    ] {
        survived(victim, stop_s);
    }
}

/// Half a minute (a paused VM): the link and the vehicle, side by side.
#[test]
fn a_30_s_stop_of_the_link_or_the_vehicle_is_survived_too() {
    let link = std::thread::spawn(|| survived("hexapod-link", 30));
    survived("hexapod-sim", 30);
    link.join().unwrap();
}

/// In lockstep the launcher, which records every topic, is part of the loop: stopped for 2 s
/// (a starved core), the graph waits for it a few hundred ticks ahead instead of running on and
/// overflowing the recorder's subscriptions. Every sample of every tick is recorded, and the
/// recording replays bit for bit.
#[test]
fn a_stopped_recorder_holds_a_lockstep_graph_and_loses_nothing() {
    const TICKS: u64 = 5000;
    let (dir, record, prefix, child) = start_run("recorder", TICKS, true);
    std::thread::sleep(Duration::from_secs(1));
    let launcher = child.id() as i32;
    signal(launcher, nix::sys::signal::Signal::SIGSTOP);
    // Meanwhile the graph runs on to the lag and holds there.
    std::thread::sleep(Duration::from_secs(2));
    signal(launcher, nix::sys::signal::Signal::SIGCONT);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(out.status.success(), "{summary}");
    let bytes = std::fs::read(&record).unwrap();
    for topic in ["command", "feedback", "plan", "joints", "status", "truth"] {
        let n = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .filter(|m| hexapod_ipc_types::topics::graph_name(&m.channel.topic) == topic)
            .count() as u64;
        assert_eq!(n, TICKS, "{topic}: {n} of {TICKS} recorded");
    }
    let replay = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["replay", "--check", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert!(replay.status.success() && r["identical"] == true, "{r}");
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
}
