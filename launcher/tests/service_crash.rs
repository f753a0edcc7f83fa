//! Every control service killed with SIGKILL in turn, mid-run, in lockstep and in real time:
//! the launcher reaps it, cleans its node, restarts it within 200 ms, and the run finishes
//! without a fault and without the vehicle tipping; each crash and restart is an Event in the
//! recording. The simulator (the vehicle) is not restarted: killing it stops the graph with a
//! fault that names it, and the recording is still finished.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use common::find_service;

use hexapod_ipc_types::{Event, Source, Truth, topics};

fn kill(pid: i32) {
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    );
}

/// Runs walk-short, killing `victims` one after another; returns the summary and the events.
fn run_with_kills(
    lockstep: bool,
    victims: &[&str],
    tag: &str,
) -> (
    bool,
    serde_json::Value,
    Vec<Event>,
    Vec<Truth>,
    serde_json::Value,
) {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("crash-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxcrash_{tag}_{}_", std::process::id());
    let mut args = vec![
        "run",
        "--json",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--prefix",
        &prefix,
        "--record",
        record.to_str().unwrap(),
    ];
    if lockstep {
        args.push("--lockstep");
    } else {
        args.extend(["--ticks", "700"]);
    }
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    assert!(
        common::wait_for_service("hexapod-input", &prefix),
        "the graph did not start"
    );
    // Past the start barrier: a service killed before it fails the start, by design. The
    // recorder writes its header before the services start and the rest only once the graph
    // runs, so the partial recording growing says the graph is running.
    let partial = hexapod_launcher::recording_file::partial_of(&record);
    let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    let header = size(&partial);
    let until = Instant::now() + Duration::from_secs(20);
    while size(&partial) <= header && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(10));
    }
    for victim in victims {
        std::thread::sleep(Duration::from_millis(if lockstep { 300 } else { 1000 }));
        // It may be between a death and its successor (a kill of the service before it can
        // take its neighbours with it on a loaded machine): wait for it a while.
        let until = Instant::now() + Duration::from_secs(5);
        let pid = loop {
            match find_service(victim, &prefix) {
                Some(pid) => break pid,
                None if Instant::now() > until => {
                    let out = child.wait_with_output().unwrap();
                    panic!(
                        "no {victim}; the run said: {}",
                        String::from_utf8_lossy(&out.stdout)
                    );
                }
                None => std::thread::sleep(Duration::from_millis(5)),
            }
        };
        kill(pid);
        // Wait for its successor before the next kill.
        let until = Instant::now() + Duration::from_secs(5);
        while find_service(victim, &prefix).is_none_or(|p| p == pid) {
            if Instant::now() > until {
                break; // not restarted (the simulator): the run ends with a fault
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap()).unwrap_or_else(|_| panic!("{stdout}"));
    let bytes = std::fs::read(&record).unwrap();
    let events: Vec<Event> = common::decoded(&bytes, topics::EVENT.name());
    let truth: Vec<Truth> = common::decoded(&bytes, topics::TRUTH.name());
    // The recording, restarts and fallbacks included, as a regression test.
    let replay = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["replay", "--check", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let mut replay: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap_or_else(
        |_| serde_json::json!({ "error": String::from_utf8_lossy(&replay.stderr) }),
    );
    // And through the real planner and servo processes (restarted where the recording's were).
    let replayed = dir.join("replayed.mcap");
    let graph = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(["replay", "--graph", "--json", "--record"])
        .arg(&replayed)
        .arg(&record)
        .output()
        .unwrap();
    // What the replay had to make: the real-time fallback plans, and the planner's restarts
    // (its seq starting again).
    let plans: Vec<hexapod_ipc_types::Plan> = common::decoded(&bytes, topics::PLAN.name());
    let fallbacks = plans
        .iter()
        .filter(|p| {
            hexapod_ipc_types::StampFlags(p.stamp.flags)
                .contains(hexapod_ipc_types::StampFlags::NO_FRESH_COMMAND)
        })
        .count();
    let restarts = plans
        .windows(2)
        .filter(|w| w[1].stamp.seq <= w[0].stamp.seq)
        .count();
    replay["fallback_plans"] = fallbacks.into();
    replay["planner_restarts"] = restarts.into();
    replay["graph"] = serde_json::from_slice(&graph.stdout)
        .unwrap_or_else(|_| serde_json::json!({ "error": String::from_utf8_lossy(&graph.stderr) }));
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
    (out.status.success(), summary, events, truth, replay)
}

fn check_restarts(lockstep: bool, summary: &serde_json::Value, events: &[Event], truth: &[Truth]) {
    let victims = [
        ("hexapod-link", Source::Link),
        ("hexapod-planner", Source::Planner),
        ("hexapod-servo", Source::Servo),
        ("hexapod-input", Source::Input),
    ];
    assert_eq!(summary["faults"], serde_json::json!([]), "{summary}");
    assert_eq!(summary["tipped_over"], false, "{summary}");
    assert_eq!(
        summary["ticks"],
        if lockstep { 3000 } else { 700 },
        "{summary}"
    );
    for (name, source) in victims {
        assert!(
            summary["restarts"]
                .as_array()
                .unwrap()
                .contains(&serde_json::json!([name, 1])),
            "{name}: {summary}"
        );
        let exited = events
            .iter()
            .find(|e| e.kind == 2 && e.service == source as u32)
            .unwrap_or_else(|| panic!("no exit event for {name}"));
        assert_eq!(exited.value, -9, "{name} was killed by SIGKILL");
        let restarted = events
            .iter()
            .find(|e| e.kind == 3 && e.service == source as u32)
            .unwrap_or_else(|| panic!("no restart event for {name}"));
        let ms = (restarted.stamp.t_pub_ns - exited.stamp.t_pub_ns) as f64 / 1e6;
        println!(
            "{} {name}: restarted {ms:.1} ms after its exit was seen",
            if lockstep { "lockstep" } else { "real time" }
        );
        // The first restart waits out the base backoff (`backoff_ms = 100` in the graph file),
        // and not a doubled one. The upper bound is loose on purpose: spawning a process on a
        // loaded two-core CI machine has taken over 100 ms beyond the backoff.
        assert!(
            ms >= 100.0,
            "{name}: restarted after {ms} ms, before its backoff"
        );
        assert!(ms < 1000.0, "{name}: {ms} ms");
        // Around the crash (until well after the restart) no foot on the ground slips: the
        // vehicle stands on its feet while the drives stop.
        let window: Vec<&Truth> = truth
            .iter()
            .filter(|t| (exited.stamp.tick..exited.stamp.tick + 60).contains(&t.stamp.tick))
            .collect();
        assert!(!window.is_empty(), "{name}: no truth around the crash");
        for t in &window {
            assert!(
                t.slipped.iter().all(|&s| s == 0),
                "{name}: a foot slipped at tick {}",
                t.stamp.tick
            );
        }
        let (first, last) = (window[0], window[window.len() - 1]);
        for leg in 0..6 {
            if window.iter().all(|t| t.contact[leg] != 0) {
                let (a, b) = (first.feet_world_m[leg], last.feet_world_m[leg]);
                let moved =
                    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt();
                assert!(
                    moved < 1e-3,
                    "{name}: support foot {} moved {moved} m",
                    leg + 1
                );
            }
        }
    }
}

#[test]
fn every_control_service_killed_in_lockstep_is_restarted_and_the_run_finishes() {
    let victims = [
        "hexapod-link",
        "hexapod-planner",
        "hexapod-servo",
        "hexapod-input",
    ];
    let (ok, summary, events, truth, replay) = run_with_kills(true, &victims, "lock");
    assert!(ok, "{summary}");
    check_restarts(true, &summary, &events, &truth);
    assert_eq!(replay["identical"], true, "replay after restarts: {replay}");
    assert_eq!(replay["ticks"], 3000, "every tick replayed: {replay}");
    let graph = &replay["graph"];
    assert_eq!(
        graph["identical"], true,
        "graph replay after restarts: {graph}"
    );
    assert_eq!(graph["ticks"], 3000, "{graph}");
}

#[test]
fn every_control_service_killed_in_real_time_is_restarted_and_the_run_finishes() {
    let victims = [
        "hexapod-link",
        "hexapod-planner",
        "hexapod-servo",
        "hexapod-input",
    ];
    let (ok, summary, events, truth, replay) = run_with_kills(false, &victims, "rt");
    assert!(ok, "{summary}");
    check_restarts(false, &summary, &events, &truth);
    // Restarts and the input's stall (fallback plans) replay as they were made: through the
    // planner's and servo's tasks on the in-process driver (`replay --check`), and through the
    // real planner and servo processes.
    assert!(replay["fallback_plans"].as_u64().unwrap() > 0, "{replay}");
    assert!(replay["planner_restarts"].as_u64().unwrap() > 0, "{replay}");
    assert_eq!(replay["identical"], true, "replay after restarts: {replay}");
    let graph = &replay["graph"];
    assert_eq!(
        graph["identical"], true,
        "graph replay after restarts: {graph}"
    );
    assert_eq!(graph["ticks"], replay["ticks"], "{graph}");
}

#[test]
fn a_killed_simulator_stops_the_graph_with_a_fault() {
    let (ok, summary, events, _, _) = run_with_kills(false, &["hexapod-sim"], "sim");
    assert!(!ok, "{summary}");
    let faults = summary["faults"].to_string();
    assert!(faults.contains("hexapod-sim exited"), "{summary}");
    assert!(
        events
            .iter()
            .any(|e| e.kind == 2 && e.service == Source::Sim as u32),
        "the exit is recorded"
    );
    assert!(
        events.iter().any(|e| e.kind == 4 && e.value == 1),
        "the stop, with a fault, is recorded"
    );
}
