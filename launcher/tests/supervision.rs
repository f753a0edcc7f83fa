//! Supervision in real time: a control service killed with SIGKILL mid-run is reaped,
//! restarted with backoff, and the run finishes; the exit and the restart are Events in the
//! recording.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use common::find_service;

use hexapod_ipc_types::{Event, EventKind, Joints, Plan, RosMessage, Truth};

/// Starts a real-time run of `scenario` and waits for its planner: (the launcher, the planner).
fn start_run(
    workspace: &Path,
    scenario: &str,
    prefix: &str,
    record: &Path,
) -> (std::process::Child, i32) {
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace)
        .args([
            "run",
            "--json",
            "--config",
            "configs/graph.toml",
            "--scenario",
            scenario,
            "--prefix",
            prefix,
            "--record",
        ])
        .arg(record)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = child;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(p) = find_service("hexapod-planner", prefix) {
            return (child, p);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("no planner appeared");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_planner_is_restarted_and_the_run_finishes() {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("supervision-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxsup_{}_", std::process::id());
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (child, pid) = start_run(
        &workspace,
        "configs/scenarios/stand-4s.toml",
        &prefix,
        &record,
    );
    std::thread::sleep(Duration::from_millis(1500));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(summary["faults"], serde_json::json!([]), "{summary}");
    assert_eq!(
        summary["restarts"],
        serde_json::json!([["hexapod-planner", 1]]),
        "{summary}"
    );

    // The recording: the exit and the restart are events, and plans run on to the end.
    let bytes = std::fs::read(&record).unwrap();
    let mut events = Vec::new();
    let mut last_plan_tick = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match hexapod_ipc_types::topics::graph_name(&m.channel.topic) {
            "event" => events.push(Event::from_cdr(&m.data).unwrap()),
            "plan" => {
                last_plan_tick = last_plan_tick.max(Plan::from_cdr(&m.data).unwrap().stamp.tick)
            }
            _ => {}
        }
    }
    // (A restart may leave the control path late for a moment: kinds 5 and 6 may come too.)
    events.retain(|e| e.kind <= 4);
    let kinds: Vec<u32> = events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        vec![1, 2, 3, 4],
        "started, planner exited, restarted, stopped"
    );
    assert_eq!(events[1].service, hexapod_ipc_types::Source::Planner as u32);
    assert_eq!(events[1].value, -9, "killed by SIGKILL");
    let restart_ms = (events[2].stamp.t_pub_ns - events[1].stamp.t_pub_ns) as f64 / 1e6;
    println!("planner restarted {restart_ms:.1} ms after its exit was seen");
    assert!(restart_ms < 200.0, "{restart_ms} ms");
    assert!(
        last_plan_tick >= 390,
        "plans stopped at tick {last_plan_tick}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
}

/// A hung planner (SIGSTOP) while walking: the link's watchdog zeroes the drives, the vehicle
/// stands still on its feet, the launcher records the control path as late; after SIGCONT the
/// planner skips the backlog and the graph walks on to the end.
#[test]
fn a_stopped_planner_leaves_the_vehicle_standing_and_the_graph_recovers() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hung-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxhung_{}_", std::process::id());
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (child, pid) = start_run(
        &workspace,
        "configs/scenarios/walk-short.toml",
        &prefix,
        &record,
    );
    // Walking starts at 21 s; stop the planner at 24 s for one second.
    std::thread::sleep(Duration::from_secs(24));
    let planner = nix::unistd::Pid::from_raw(pid);
    nix::sys::signal::kill(planner, nix::sys::signal::Signal::SIGSTOP).unwrap();
    std::thread::sleep(Duration::from_secs(1));
    nix::sys::signal::kill(planner, nix::sys::signal::Signal::SIGCONT).unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(summary["faults"], serde_json::json!([]), "{summary}");
    assert_eq!(summary["tipped_over"], false, "{summary}");
    assert_eq!(summary["late_episodes"], 1, "{summary}");

    let bytes = std::fs::read(&record).unwrap();
    let (mut events, mut truth, mut joints) = (Vec::new(), Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match hexapod_ipc_types::topics::graph_name(&m.channel.topic) {
            "event" => events.push(Event::from_cdr(&m.data).unwrap()),
            "truth" => truth.push(Truth::from_cdr(&m.data).unwrap()),
            "joints" => joints.push(Joints::from_cdr(&m.data).unwrap()),
            _ => {}
        }
    }
    let late = events
        .iter()
        .find(|e| e.kind == EventKind::ServiceLate as u32)
        .expect("a late event");
    let back = events
        .iter()
        .find(|e| e.kind == EventKind::ServiceRecovered as u32)
        .expect("a recovered event");
    assert_eq!(late.service, hexapod_ipc_types::Source::Planner as u32);
    // The last Joints before the stall, the first after it.
    let stalled_after = late.stamp.tick;
    let resumed_at = joints
        .iter()
        .map(|j| j.stamp.tick)
        .find(|&t| t > stalled_after + 50)
        .expect("joints after the stall");
    assert!(back.stamp.tick >= resumed_at, "{back:?}");
    // Standing still: from 0.15 s after the last Joints (the link's 0.1 s watchdog and the
    // actuators' lag) until the first new ones, neither the body nor a loaded foot moves.
    let window: Vec<&Truth> = truth
        .iter()
        .filter(|t| t.stamp.tick >= stalled_after + 15 && t.stamp.tick < resumed_at)
        .collect();
    assert!(window.len() >= 50, "{} ticks of standing", window.len());
    let (first, last) = (window[0], window[window.len() - 1]);
    let d = |a: &hexapod_ipc_types::Vec3, b: &hexapod_ipc_types::Vec3| {
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
    };
    assert!(
        d(&first.position_world_m, &last.position_world_m) < 1e-3,
        "the body moved {} m while the planner was stopped",
        d(&first.position_world_m, &last.position_world_m)
    );
    for leg in 0..6 {
        if first.contact[leg] != 0 && last.contact[leg] != 0 {
            let moved = d(&first.feet_world_m[leg], &last.feet_world_m[leg]);
            assert!(moved < 1e-3, "support foot {} moved {moved} m", leg + 1);
        }
    }
    // And it walked on afterwards.
    let end = truth.last().unwrap();
    assert!(
        end.position_world_m.x - last.position_world_m.x > 0.05,
        "walked {} m after the stall",
        end.position_world_m.x - last.position_world_m.x
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
}
