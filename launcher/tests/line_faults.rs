//! The serial device disappearing mid-run (a USB adapter pulled): the link notices the hang-up
//! and exits with the reason, the supervisor tries to restart it, cannot open the device, and
//! stops the graph with a fault naming the link; the recording is finished, with everything the
//! vehicle sent before. Here the vehicle is this test, at the far end of a pseudo-terminal
//! given to `hexapod run` as a real device (`[link] device`), so no simulator runs.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::io::Write;
use std::os::fd::AsRawFd as _;
use std::path::Path;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use hexapod_vehicle::data_link::wire::{Frame, Payload};
use serialport::SerialPort as _;

#[test]
fn a_vanished_device_stops_the_graph_with_a_fault_and_a_finished_recording() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("line-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut vehicle, device) = serialport::TTYPort::pair().unwrap();
    let device_path = device.name().unwrap();
    // Neither end may leak into the launcher and its services (they would keep the line up).
    for fd in [vehicle.as_raw_fd(), device.as_raw_fd()] {
        nix::fcntl::fcntl(
            fd,
            nix::fcntl::FcntlArg::F_SETFD(nix::fcntl::FdFlag::FD_CLOEXEC),
        )
        .unwrap();
    }
    let graph = dir.join("graph.toml");
    std::fs::write(
        &graph,
        format!(
            "tick_hz = 100.0\nscenario = {:?}\n[link]\ndevice = {device_path:?}\n[supervision]\nmax_restarts = 2\nbackoff_ms = 50\n",
            workspace.join("configs/scenarios/walk-short.toml")
        ),
    )
    .unwrap();
    let record = dir.join("run.mcap");
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&workspace)
        .args(["run", "--json", "--config"])
        .arg(&graph)
        .arg("--record")
        .arg(&record)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The vehicle: standing, one feedback frame per tick, for about a second.
    let scenario =
        hexapod_sim::Scenario::load(workspace.join("configs/scenarios/walk-short.toml")).unwrap();
    let words = scenario.simulator.sensors(&scenario.initial_state);
    std::thread::sleep(Duration::from_millis(500)); // the link opens the line
    let started = Instant::now();
    for tick in 0..100u64 {
        let frame = Frame {
            seq: tick as u32 + 1,
            tick,
            payload: Payload::Feedback(words),
        };
        vehicle.write_all(&frame.encode()).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    // Pulled: both ends gone, so the device node disappears.
    drop(vehicle);
    drop(device);
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stdout}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("hung up")
            || stderr.contains("Broken pipe")
            || stderr.contains("No such file"),
        "{stderr}"
    );
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(
        summary["faults"]
            .to_string()
            .contains("hexapod-link exited"),
        "{summary}"
    );
    assert_eq!(
        summary["restarts"],
        serde_json::json!([["hexapod-link", 2]]),
        "{summary}"
    );
    assert!(started.elapsed() < Duration::from_secs(10));
    // The recording is complete and holds what the vehicle sent.
    let out = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["info", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["complete"], true, "{info}");
    assert!(
        info["messages"]["feedback"].as_u64().unwrap() >= 80,
        "{info}"
    );
    assert!(info["messages"]["event"].as_u64().unwrap() >= 5, "{info}");
    std::fs::remove_dir_all(&dir).unwrap();
}
