//! Supervision in real time: a control service killed with SIGKILL mid-run is reaped,
//! restarted with backoff, and the run finishes; the exit and the restart are Events in the
//! recording.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use hexapod_ipc_types::{Event, Plan, RosMessage};

/// The pid of this run's `name` process, found by its iceoryx2 prefix in its environment.
fn find(name: &str, prefix: &str) -> Option<i32> {
    let needle = format!("HEXAPOD_IOX_PREFIX={prefix}");
    std::fs::read_dir("/proc")
        .ok()?
        .filter_map(Result::ok)
        .find_map(|e| {
            let pid: i32 = e.file_name().to_str()?.parse().ok()?;
            let comm = std::fs::read_to_string(e.path().join("comm")).ok()?;
            let env = std::fs::read(e.path().join("environ")).ok()?;
            let has = env.split(|&b| b == 0).any(|kv| kv == needle.as_bytes());
            (comm.trim() == name && has).then_some(pid)
        })
}

#[test]
fn a_killed_planner_is_restarted_and_the_run_finishes() {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("supervision-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxsup_{}_", std::process::id());
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&workspace)
        .args([
            "run",
            "--json",
            "--config",
            "configs/graph.toml",
            "--scenario",
            "configs/scenarios/stand-4s.toml",
            "--prefix",
            &prefix,
            "--record",
        ])
        .arg(&record)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Kill the planner once the run is going.
    let deadline = Instant::now() + Duration::from_secs(10);
    let pid = loop {
        if let Some(p) = find("hexapod-planner", &prefix) {
            break p;
        }
        assert!(Instant::now() < deadline, "no planner appeared");
        std::thread::sleep(Duration::from_millis(20));
    };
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
        match m.channel.topic.as_str() {
            "event" => events.push(Event::from_cdr(&m.data).unwrap()),
            "plan" => {
                last_plan_tick = last_plan_tick.max(Plan::from_cdr(&m.data).unwrap().stamp.tick)
            }
            _ => {}
        }
    }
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
    let _ = hexapod_ipc_types::graph::remove_prefix_leftovers(&prefix);
}
