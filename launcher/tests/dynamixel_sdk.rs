//! ROBOTIS's own `dynamixel-sdk` (PyPI, pinned) as the controller of our virtual servo bus,
//! over a real pseudo-terminal: it pings every servo (and one on the map but not on the
//! line), reads positions one by one and by sync read, switches torque on, sync-writes goals,
//! and is refused a goal beyond the position limit, in Protocol 2.0 (XL430-W250) and 1.0
//! (AX-12A). What it reads must be what the servos hold, and what it writes must arrive.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::io::{Read as _, Write as _};
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use hexapod_dynamixel::error::{v1, v2};
use hexapod_dynamixel::{BusFaults, Model, Protocol, VirtualBus, VirtualServo};
use serialport::SerialPort as _;

/// The ROBOTIS SDK's words for a good transfer and for no answer.
const SUCCESS: &str = "[TxRxResult] Communication success!";
const TIMEOUT: &str = "[TxRxResult] There is no status packet!";

/// Serves `bus` on a fresh pseudo-terminal while the SDK script runs; returns its JSON and
/// the bus as it ended.
fn run_sdk(
    mut bus: VirtualBus,
    ids: &[u8],
    goals: &[i32],
    missing: u8,
) -> (serde_json::Value, VirtualBus) {
    let protocol = bus.protocol();
    let (mut line, device) = serialport::TTYPort::pair().unwrap();
    let path = device.name().unwrap();
    line.set_timeout(Duration::from_millis(5)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let server = {
        let done = Arc::clone(&done);
        std::thread::spawn(move || {
            let mut buf = [0u8; 512];
            let mut out = Vec::new();
            while !done.load(Ordering::Relaxed) {
                match line.read(&mut buf) {
                    Ok(0) => {}
                    Ok(n) => {
                        out.clear();
                        bus.receive(&buf[..n], &mut out);
                        line.write_all(&out).unwrap();
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                    Err(e) => panic!("the line: {e}"),
                }
            }
            bus
        })
    };
    let out = sdk(&path, protocol, ids, goals, missing);
    done.store(true, Ordering::Relaxed);
    let bus = server.join().unwrap();
    drop(device);
    (out, bus)
}

/// Runs the SDK script against the line at `path`; its JSON.
fn sdk(
    path: &str,
    protocol: Protocol,
    ids: &[u8],
    goals: &[i32],
    missing: u8,
) -> serde_json::Value {
    let py = common::python_env("pyenv-dynamixel", &["dynamixel-sdk==4.1.0"]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_dynamixel.py");
    let join = |v: &mut dyn Iterator<Item = String>| v.collect::<Vec<_>>().join(",");
    let out = Command::new(&py)
        .arg(script)
        .arg(path)
        .arg(match protocol {
            Protocol::V1 => "1",
            Protocol::V2 => "2",
        })
        .arg(join(&mut ids.iter().map(u8::to_string)))
        .arg(join(&mut goals.iter().map(i32::to_string)))
        .arg(missing.to_string())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the SDK script: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Six servos of `model`, IDs 1-6, each at its own angle; ID 6 is on the map but not on the
/// line.
fn bus(model: Model) -> (VirtualBus, Vec<u8>, Vec<i32>) {
    let s = model.spec();
    let servos: Vec<VirtualServo> = (1..=6)
        .map(|id| {
            let mut v = VirtualServo::new(model, id);
            v.set_present(0.05 * f64::from(id) - 0.2, 0.0, 0.0);
            v
        })
        .collect();
    let faults = BusFaults {
        missing: vec![6],
        ..BusFaults::default()
    };
    let bus = VirtualBus::new(s.protocol, servos, faults).unwrap();
    let ids = vec![1, 2, 3, 4, 5];
    let goals = ids
        .iter()
        .map(|&id| s.center_tick + 40 * i32::from(id) - 100)
        .collect();
    (bus, ids, goals)
}

fn check(model: Model) {
    let s = model.spec();
    let (bus, ids, goals) = bus(model);
    let (got, bus) = run_sdk(bus, &ids, &goals, 6);
    for &id in &ids {
        let key = id.to_string();
        let ping = &got["ping"][&key];
        assert_eq!(ping["result"], SUCCESS, "{}: ping {id}: {got}", s.name);
        assert_eq!(ping["model"], u64::from(s.model_number), "{got}");
        let present = &got["present"][&key];
        assert_eq!(present["result"], SUCCESS, "{got}");
        let tick = s.rad_to_tick(0.05 * f64::from(id) - 0.2);
        assert_eq!(
            present["value"], tick,
            "{}: ID {id}'s position: {got}",
            s.name
        );
        if s.protocol == Protocol::V2 {
            assert_eq!(got["sync_read"]["values"][&key], tick, "{got}");
        }
        assert_eq!(got["torque"][&key]["result"], SUCCESS, "{got}");
        let servo = bus.servo(id).unwrap();
        assert!(servo.torque_enabled(), "ID {id}");
    }
    assert_eq!(got["ping_missing"], TIMEOUT, "{got}");
    if s.protocol == Protocol::V2 {
        assert_eq!(got["sync_read"]["result"], SUCCESS, "{got}");
        assert_eq!(
            got["broadcast_ping"]["ids"],
            serde_json::json!([1, 2, 3, 4, 5])
        );
    }
    assert_eq!(got["sync_write"], SUCCESS, "{got}");
    // The goals arrived; the one beyond the limit did not, and the servo said why.
    for (&id, &goal) in ids.iter().zip(&goals) {
        assert_eq!(bus.servo(id).unwrap().get(s.goal_position), goal as u32);
    }
    assert_eq!(got["goal_after_refusal"], goals[0], "{got}");
    let refused = &got["beyond_limit"];
    assert_eq!(refused["limit"], s.max_tick, "{got}");
    let expected = match s.protocol {
        Protocol::V1 => v1::ANGLE_LIMIT,
        Protocol::V2 => v2::DATA_LIMIT,
    };
    assert_eq!(refused["error"], expected, "{got}");
    assert_eq!(bus.stats().bad_instructions, 0);
}

#[test]
fn robotis_sdk_drives_the_virtual_bus_in_protocol_2() {
    check(Model::Xl430W250);
}

#[test]
fn robotis_sdk_drives_the_virtual_bus_in_protocol_1() {
    check(Model::Ax12a);
}

/// The simulator's own virtual bus: `hexapod-sim` with `bus = "dynamixel1"` and the PhantomX's servo
/// map, a servo left off the line. The SDK finds the 17 that are there, reads each joint's
/// angle through the map, and its goals arrive (each write of them is a lockstep tick).
#[test]
fn robotis_sdk_drives_the_simulated_phantomx() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("dxl-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sim_bin = Path::new(env!("CARGO_BIN_EXE_hexapod")).with_file_name("hexapod-sim");
    let prefix = format!("hxdxl{}_", std::process::id());
    assert!(
        sim_bin.exists(),
        "hexapod-sim is not built: run `cargo build --workspace --bins`"
    );
    let scenario = workspace.join("configs/scenarios/phantomx-walk-short.toml");
    let robot = workspace.join("configs/robots/phantomx/servos.toml");
    // Run by hand on a file of its own: lockstep, each write of the goals a tick.
    let config = dir.join("sim.toml");
    std::fs::write(
        &config,
        format!(
            "[clock]\nperiod_s = 0.01\npace = \"lockstep\"\n\n[sim]\nscenario = {:?}\nbus = \"dynamixel1\"\nbus_missing = [18]\nrobot = {:?}\n",
            scenario.display().to_string(),
            robot.display().to_string()
        ),
    )
    .unwrap();
    let mut child = Command::new(&sim_bin)
        .env("HEXAPOD_IOX_PREFIX", &prefix)
        .arg(&config)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Run by hand (no pty_path_file), it prints its line's path for outside tools.
    let mut printed = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.take().unwrap()),
        &mut printed,
    )
    .unwrap();
    let path = printed.trim().to_owned();
    assert!(path.starts_with("/dev/pts/"), "{printed:?}");
    // What each servo should read: the scenario's joints through the map.
    let s = hexapod_sim::Scenario::load(&scenario).unwrap();
    let names = {
        use hexapod_vehicle::LegKinematics as _;
        s.simulator.vehicle().legs()[0].limits().names
    };
    let map = hexapod_dynamixel::ServoMap::load(&robot, names).unwrap();
    let ticks: Vec<i32> = (0..17)
        .map(|k| map.servo[k / 3][k % 3].tick(s.initial_state.joints[k / 3][k % 3].position))
        .collect();
    let ids: Vec<u8> = (1..=17).collect();
    let goals: Vec<i32> = ticks.iter().map(|t| t + 3).collect();
    let got = sdk(&path, Protocol::V1, &ids, &goals, 18);
    for (k, &id) in ids.iter().enumerate() {
        let key = id.to_string();
        assert_eq!(got["ping"][&key]["result"], SUCCESS, "{got}");
        assert_eq!(got["ping"][&key]["model"], 12, "AX-12A: {got}");
        assert_eq!(got["present"][&key]["value"], ticks[k], "ID {id}: {got}");
        assert_eq!(got["torque"][&key]["result"], SUCCESS, "{got}");
    }
    assert_eq!(got["ping_missing"], TIMEOUT, "{got}");
    assert_eq!(got["sync_write"], SUCCESS, "{got}");
    assert_eq!(
        got["goal_after_refusal"], goals[0],
        "the goal arrived: {got}"
    );
    assert_eq!(got["beyond_limit"]["error"], v1::ANGLE_LIMIT, "{got}");
    // It is still running, and stops cleanly when asked.
    assert!(
        child.try_wait().unwrap().is_none(),
        "hexapod-sim is still up"
    );
    let status = common::stop_and_clean(&mut child, &prefix);
    assert!(status.success(), "hexapod-sim: {status}");
    std::fs::remove_dir_all(&dir).unwrap();
}
