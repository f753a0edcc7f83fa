//! `hexapod servos` against the simulated PhantomX's virtual bus (`hexapod-sim --bus
//! dynamixel1`, real time): the scan finds the servos that are on the line and not the one
//! that is missing, a move turns one joint to its angle at its pace, an angle beyond the
//! vehicle's limits is refused, a calibration writes the offsets the robot was built with,
//! and a device another process holds (a running graph's link) is refused with the reason.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::{hexapod, workspace};

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

struct Sim {
    child: Child,
    path: String,
    dir: PathBuf,
    prefix: String,
}

impl Drop for Sim {
    fn drop(&mut self) {
        common::stop_and_clean(&mut self.child, &self.prefix);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn sim(name: &str, missing: &[&str]) -> Sim {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("servos-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pty = dir.join("pty");
    let bin = Path::new(env!("CARGO_BIN_EXE_hexapod")).with_file_name("hexapod-sim");
    let prefix = format!("hxsv{name}{}_", std::process::id());
    assert!(
        bin.exists(),
        "hexapod-sim is not built: run `cargo build --workspace --bins`"
    );
    // Run by hand, on a file of its own (real time at the default period).
    let config = dir.join("sim.toml");
    std::fs::write(
        &config,
        format!(
            "[sim]\nscenario = \"configs/scenarios/phantomx-walk-short.toml\"\nbus = \"dynamixel1\"\nrobot = \"configs/robots/phantomx/servos.toml\"\npty_path_file = {:?}\nbus_missing = [{}]\n",
            pty.display().to_string(),
            missing.join(", ")
        ),
    )
    .unwrap();
    let child = Command::new(bin)
        .current_dir(workspace())
        .env("HEXAPOD_IOX_PREFIX", &prefix)
        .arg(&config)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    while !pty.exists() {
        assert!(Instant::now() < until, "hexapod-sim gave no line");
        std::thread::sleep(Duration::from_millis(20));
    }
    let path = std::fs::read_to_string(&pty).unwrap();
    Sim {
        child,
        path,
        dir,
        prefix,
    }
}

/// The angle and the time of a move's report line (`... at A rad (...) after S s`).
fn report(text: &str) -> (f64, f64) {
    let angle = text
        .split(": at ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    let seconds = text
        .split("after ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    (angle.parse().unwrap(), seconds.parse().unwrap())
}

#[test]
fn scan_lists_the_servos_on_the_line() {
    let s = sim("scan", &["7"]);
    let out = hexapod(&[
        "servos",
        "scan",
        "--device",
        &s.path,
        "--protocol",
        "dynamixel1",
        "--timeout-ms",
        "10",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let found: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ids: Vec<u64> = found
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["id"].as_u64().unwrap())
        .collect();
    let expected: Vec<u64> = (1..=18).filter(|&i| i != 7).collect();
    assert_eq!(ids, expected, "{found}");
    assert!(
        found
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["model"] == "AX-12A" && f["model_number"] == 12)
    );
}

#[test]
fn move_turns_one_joint_and_refuses_beyond_its_limits() {
    let s = sim("move", &["7"]);
    let robot = "configs/robots/phantomx/servos.toml";
    let out = hexapod(&[
        "servos", "move", "--robot", robot, "--joint", "1.femur", "--rad", "0.3", "--rate", "0.5",
        "--device", &s.path,
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.starts_with("1.femur (ID 2): at 0.3"), "{text}");
    // The missing servo is named.
    let out = hexapod(&[
        "servos",
        "move",
        "--robot",
        robot,
        "--joint",
        "LM.hip_yaw",
        "--rad",
        "0.1",
        "--device",
        &s.path,
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("servo 7 (goal velocity): Timeout"), "{err}");
    // Its femur well up, the foot is clear of the ground: its hip yaw swings through 1 rad
    // at 0.5 rad/s, no sooner than 2 s (less the last 2 ticks), once it is at one end.
    let out = hexapod(&[
        "servos", "move", "--robot", robot, "--joint", "1.femur", "--rad", "0.8", "--rate", "0.5",
        "--device", &s.path,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    for (rad, at_least) in [(0.5, 0.0), (-0.5, 1.9)] {
        let out = hexapod(&[
            "servos",
            "move",
            "--robot",
            robot,
            "--joint",
            "LF.hip_yaw",
            "--rad",
            &rad.to_string(),
            "--rate",
            "0.5",
            "--device",
            &s.path,
        ]);
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{text}");
        let (angle, seconds) = report(&text);
        assert!(text.starts_with("LF.hip_yaw (ID 1): at "), "{text}");
        assert!((angle - rad).abs() < 0.011, "{text}");
        assert!(seconds >= at_least && seconds < 5.0, "{text}");
    }
    let out = hexapod(&[
        "servos",
        "move",
        "--robot",
        robot,
        "--joint",
        "LF.hip_yaw",
        "--rad",
        "0.9",
        "--device",
        &s.path,
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--rad 0.9: leg 1 hip yaw moves within -0.6109..0.6109 rad"),
        "{err}"
    );
    let out = hexapod(&[
        "servos", "move", "--robot", robot, "--joint", "7.femur", "--rad", "0", "--device", &s.path,
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("legs are 1-6"));
}

#[test]
fn a_device_in_use_is_refused() {
    let s = sim("busy", &[]);
    // Another process's exclusive hold, as the link driver's.
    let _held = serialport::new(&s.path, 1_000_000).open_native().unwrap();
    let out = hexapod(&[
        "servos",
        "scan",
        "--device",
        &s.path,
        "--protocol",
        "dynamixel1",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot open") && err.contains("a graph is running"),
        "{err}"
    );
}

/// A map whose offsets are all wrong, the simulated robot standing in its initial pose (every
/// leg alike): calibrating with that pose writes the offsets of the map the robot was built
/// with, within a tick, and keeps every comment of the file.
#[test]
fn calibrate_writes_the_offsets_into_the_map() {
    let s = sim("calibrate", &[]);
    let truth_map = workspace().join("configs/robots/phantomx/servos.toml");
    let text = std::fs::read_to_string(&truth_map).unwrap();
    let vehicle = workspace().join("configs/vehicles/phantomx.toml");
    let wrong: String = text
        .lines()
        .map(|l| {
            if l.starts_with("zero_offset_ticks") {
                "zero_offset_ticks = 0".to_owned()
            } else if l.starts_with("vehicle = ") {
                format!("vehicle = {:?}", vehicle.display().to_string())
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let copy = s.dir.join("servos.toml");
    std::fs::write(&copy, wrong).unwrap();
    let scenario =
        hexapod_sim::Scenario::load(workspace().join("configs/scenarios/phantomx-walk-short.toml"))
            .unwrap();
    let q = scenario.initial_state.joints[0].map(|j| j.position);
    let pose = format!("{},{},{}", q[0], q[1], q[2]);
    let out = hexapod(&[
        "servos",
        "calibrate",
        "--robot",
        copy.to_str().unwrap(),
        "--device",
        &s.path,
        "--yes",
        "--pose",
        &pose,
    ]);
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let names = ["hip yaw", "femur", "knee"];
    let got = hexapod_dynamixel::ServoMap::load(&copy, names).unwrap();
    let want = hexapod_dynamixel::ServoMap::load(&truth_map, names).unwrap();
    for (leg, (g, w)) in got.servo.iter().zip(&want.servo).enumerate() {
        for (j, name) in names.iter().enumerate() {
            let (g, w) = (g[j].zero_tick, w[j].zero_tick);
            assert!((g - w).abs() <= 1.0, "leg {} {name}: {g} vs {w}", leg + 1);
        }
    }
    let written = std::fs::read_to_string(&copy).unwrap();
    assert!(
        written.starts_with("# The PhantomX's servo map"),
        "the header comment is kept"
    );
    assert_eq!(
        written.matches("# LF").count(),
        3,
        "each entry's comment is kept"
    );
}
