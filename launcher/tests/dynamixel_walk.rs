//! The PhantomX through the Dynamixel link and the simulator's virtual bus, in lockstep, the
//! whole graph as real processes: it walks walk-short within 5 % of the command with no tip,
//! on Protocol 2.0 (XL430-W250 map) and 1.0 (AX-12A map); it turns in place; a killed link is
//! restarted, switches the torque on again, and the run finishes; a servo missing from the
//! line is named, and stops the run; corrupted answers are recorded as servo events, and the
//! fault policy holds or stops.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::workspace;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use hexapod_ipc_types::Source;
use hexapod_recording::recording::{RecordedRun, Sample};

/// A graph file on a servo bus of `protocol` with the servo map `robot`, and `extra` lines;
/// `scenario` is a bundled one's file name, or a path.
fn graph_file(dir: &Path, scenario: &str, protocol: &str, robot: &str, extra: &str) -> PathBuf {
    let w = workspace();
    let text = format!(
        "tick_hz = 100.0\nscenario = {:?}\n[link]\nprotocol = {protocol:?}\nrobot = {:?}\n{extra}",
        w.join("configs/scenarios").join(scenario),
        w.join("configs/robots").join(robot).join("servos.toml"),
    );
    let path = dir.join("graph.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("dxl-walk-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(graph: &Path, record: &Path, prefix: &str, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--json",
            "--prefix",
            prefix,
            "--config",
        ])
        .arg(graph)
        .arg("--record")
        .arg(record)
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// A run that must fail: what it printed (stdout, then stderr).
fn failed_run(graph: &Path, record: &Path, prefix: &str, extra: &[&str]) -> String {
    let out = run(graph, record, prefix, extra)
        .wait_with_output()
        .unwrap();
    assert!(!out.status.success());
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// The recording's ground truth, tick by tick.
fn truth(record: &Path) -> Vec<hexapod_ipc_types::Truth> {
    RecordedRun::load(record)
        .unwrap()
        .topic(|x| match x {
            Sample::Truth(t) => Some(*t),
            _ => None,
        })
        .collect()
}

fn summary(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or_default();
    serde_json::from_str(last)
        .unwrap_or_else(|e| panic!("{e}: {text}\n{}", String::from_utf8_lossy(&out.stderr)))
}

/// The PhantomX's full-stick Dual Tripod speed, m/s.
fn full_stick_m_s() -> f64 {
    hexapod_vehicle::VehicleConfig::load(workspace().join("configs/vehicles/phantomx.toml"))
        .unwrap()
        .joystick
        .tripod_linear_m_s
}

/// walk-short on `protocol`: the true travel against the command (full stick from 21 s to
/// 30 s), and what the link reported of the bus.
fn walks(protocol: &str, robot: &str, tag: &str) {
    let d = dir(tag);
    let graph = graph_file(&d, "phantomx-walk-short.toml", protocol, robot, "");
    let record = d.join("run.mcap");
    let out = run(
        &graph,
        &record,
        &format!("hxdw{tag}{}_", std::process::id()),
        &[],
    )
    .wait_with_output()
    .unwrap();
    let s = summary(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(s["ticks"], 3000, "{s}");
    assert_eq!(s["tipped_over"], false, "{s}");
    assert_eq!(s["faults"], serde_json::json!([]), "{s}");
    let commanded = full_stick_m_s() * 9.0;
    let walked = s["distance_m"].as_f64().unwrap();
    assert!(
        ((walked - commanded) / commanded).abs() < 0.05,
        "{protocol}: walked {walked} m of {commanded}"
    );
    let rec = RecordedRun::load(&record).unwrap();
    // The link's Status: the bus's time each tick, and no faults.
    let status: Vec<_> = rec
        .topic(|x| match x {
            Sample::Status(st) if st.service == Source::Link as u32 => Some(*st),
            _ => None,
        })
        .collect();
    assert!(status.len() > 2900, "{}", status.len());
    assert!(
        status.iter().all(|st| st.bus_round_trip_ns > 0),
        "every tick timed"
    );
    let last = status.last().unwrap();
    assert_eq!(
        (
            last.bus_timeouts,
            last.bus_bad_checksums,
            last.bus_servo_errors
        ),
        (0, 0, 0)
    );
    assert_eq!(
        servo_events(&rec),
        (Vec::new(), 0),
        "a clean bus sends no servo events"
    );
    // `hexapod profile` shows the bus as its own stage.
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["profile", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(p["stages"]["bus"]["count"].as_u64().unwrap() > 2900, "{p}");
    assert!(p["stages"]["bus"]["p50"].as_f64().unwrap() > 0.0, "{p}");
    // The feet's forces come from the servos' loads: standing on six feet after Tripod
    // Initialize (tick 2000), they carry the weight.
    let fb = rec.feedback().find(|f| f.stamp.tick == 2000).unwrap();
    let carried: f64 = fb.foot_force_body_n.iter().map(|f| -f.z).sum();
    let weight = 2.0 * 9.80665;
    assert!(
        ((carried - weight) / weight).abs() < 0.1,
        "{protocol}: the feet carry {carried} N of {weight}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The recording's ServoFault events from the link (as (ID, text)), and how many
/// ServoRecovered.
fn servo_events(rec: &RecordedRun) -> (Vec<(i64, String)>, usize) {
    use hexapod_ipc_types::EventKind as K;
    let events: Vec<_> = rec
        .topic(|x| match x {
            Sample::Event(e) if e.stamp.source == Source::Link as u32 => Some(*e),
            _ => None,
        })
        .collect();
    let failed = events
        .iter()
        .filter(|e| e.kind == K::ServoFault as u32)
        .map(|e| (e.value, e.text()))
        .collect();
    let recovered = events
        .iter()
        .filter(|e| e.kind == K::ServoRecovered as u32)
        .count();
    (failed, recovered)
}

/// Every 400th servo answer corrupted (about one tick in 22 on Protocol 2.0's 18 answers a
/// tick), under the hold policy: each is a ServoFault event naming the servo, then a
/// ServoRecovered when it answers well on the next tick; the Status counts them; the warning
/// is logged once, not forwarded again as a Log event; and the PhantomX walks on.
#[test]
fn corrupted_answers_are_recorded_as_servo_events_and_the_hold_policy_walks_on() {
    let d = dir("corrupt");
    let graph = graph_file(
        &d,
        "phantomx-walk-short.toml",
        "dynamixel2",
        "phantomx-xl430",
        "bus_policy = \"hold\"\n",
    );
    let record = d.join("run.mcap");
    let out = run(
        &graph,
        &record,
        &format!("hxdwc{}_", std::process::id()),
        &["--inject-line-noise", "400"],
    )
    .wait_with_output()
    .unwrap();
    let s = summary(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(
        (s["ticks"].as_u64(), &s["tipped_over"]),
        (Some(3000), &serde_json::json!(false)),
        "{s}"
    );
    let commanded = full_stick_m_s() * 9.0;
    let walked = s["distance_m"].as_f64().unwrap();
    assert!(
        ((walked - commanded) / commanded).abs() < 0.05,
        "walked {walked} m of {commanded} with corrupted answers"
    );
    let rec = RecordedRun::load(&record).unwrap();
    let (failed, recovered) = servo_events(&rec);
    let counted = rec
        .topic(|x| match x {
            Sample::Status(st) if st.service == Source::Link as u32 => Some(st.bus_bad_checksums),
            _ => None,
        })
        .last()
        .unwrap();
    // 18 answers a tick for about 3000 ticks, every 400th corrupted.
    assert!(
        (120..=140).contains(&counted),
        "{counted} corrupted answers counted"
    );
    assert_eq!(
        failed.len() as u64,
        counted,
        "one event per corrupted answer"
    );
    assert!(
        recovered + 1 >= failed.len() && recovered <= failed.len(),
        "{recovered} recovered of {}",
        failed.len()
    );
    for (id, text) in &failed {
        assert!((1..=18).contains(id), "{id}");
        assert!(
            text.starts_with(&format!("servo {id} (leg "))
                && text.ends_with(": a corrupted answer"),
            "{text}"
        );
    }
    let forwarded = rec
        .topic(|x| match x {
            Sample::Event(e) if e.kind == hexapod_ipc_types::EventKind::Log as u32 => {
                Some(e.text())
            }
            _ => None,
        })
        .filter(|t| t.contains("corrupted"))
        .count();
    assert_eq!(
        forwarded, 0,
        "the link's own events are not sent again as Log events"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The stop policy: the first corrupted answer is a ServoFault event, and the link stops
/// with the servo's name; with no restarts allowed, the run stops with a fault naming it.
#[test]
fn under_the_stop_policy_a_corrupted_answer_stops_the_run_with_the_servo_named() {
    let d = dir("corrupt-stop");
    let graph = graph_file(
        &d,
        "phantomx-walk-short.toml",
        "dynamixel2",
        "phantomx-xl430",
        "bus_policy = \"stop\"\n[supervision]\nmax_restarts = 0\n",
    );
    let record = d.join("run.mcap");
    let text = failed_run(
        &graph,
        &record,
        &format!("hxdws{}_", std::process::id()),
        &["--inject-line-noise", "400"],
    );
    assert!(
        text.contains("a servo fault stops the link: servo "),
        "{text}"
    );
    let rec = RecordedRun::load(&record).unwrap();
    let (failed, recovered) = servo_events(&rec);
    assert_eq!((failed.len(), recovered), (1, 0), "{failed:?}");
    assert!(failed[0].1.ends_with("a corrupted answer"), "{failed:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_phantomx_walks_through_dynamixel_protocol_2() {
    walks("dynamixel2", "phantomx-xl430", "p2");
}

#[test]
fn the_phantomx_walks_through_dynamixel_protocol_1() {
    walks("dynamixel1", "phantomx", "p1");
}

#[test]
fn the_phantomx_turns_in_place_through_the_bus() {
    let d = dir("turn");
    let graph = graph_file(&d, "phantomx-turn.toml", "dynamixel2", "phantomx-xl430", "");
    let record = d.join("run.mcap");
    let out = run(
        &graph,
        &record,
        &format!("hxdwt{}_", std::process::id()),
        &[],
    )
    .wait_with_output()
    .unwrap();
    let s = summary(&out);
    assert!(out.status.success() && s["tipped_over"] == false, "{s}");
    let truth = truth(&record);
    let at = |tick: u64| truth.iter().find(|t| t.stamp.tick == tick).unwrap();
    let (start, end) = (at(2100), truth.last().unwrap());
    let turned = end.yaw_rad - start.yaw_rad;
    let rate =
        hexapod_vehicle::VehicleConfig::load(workspace().join("configs/vehicles/phantomx.toml"))
            .unwrap()
            .joystick
            .tripod_angular_rad_s;
    let want = rate * (end.stamp.tick - 2100) as f64 * 0.01;
    assert!(
        turned >= 0.9 * want && turned < 1.05 * want,
        "turned {turned} rad of {want}"
    );
    let moved = (end.position_world_m.x - start.position_world_m.x)
        .hypot(end.position_world_m.y - start.position_world_m.y);
    assert!(moved < 0.01, "in place: the body moved {moved} m");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_killed_link_comes_back_with_the_torque_on_and_the_run_finishes() {
    let d = dir("kill");
    let graph = graph_file(
        &d,
        "phantomx-walk-short.toml",
        "dynamixel2",
        "phantomx-xl430",
        "",
    );
    let record = d.join("run.mcap");
    let prefix = format!("hxdwk{}_", std::process::id());
    let child = run(&graph, &record, &prefix, &[]);
    assert!(
        common::wait_for_service("hexapod-link", &prefix),
        "the graph did not start"
    );
    // Well into the walk (lockstep runs at its own pace: wait for the recording to grow).
    let partial = hexapod_launcher::recording_file::partial_of(&record);
    let until = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(&partial).map_or(0, |m| m.len()) < 1_500_000 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = common::find_service("hexapod-link", &prefix).unwrap();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let s = summary(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(s["ticks"], 3000, "{s}");
    assert_eq!(
        s["restarts"],
        serde_json::json!([["hexapod-link", 1]]),
        "{s}"
    );
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        log.matches("torque on: 18 servos hold their goals").count(),
        2,
        "{log}"
    );
    assert_eq!(s["tipped_over"], false, "{s}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_missing_servo_is_named_and_stops_the_run() {
    let d = dir("missing");
    let graph = graph_file(
        &d,
        "phantomx-walk-short.toml",
        "dynamixel1",
        "phantomx",
        "[supervision]\nmax_restarts = 0\n",
    );
    let record = d.join("run.mcap");
    let text = failed_run(
        &graph,
        &record,
        &format!("hxdwm{}_", std::process::id()),
        &["--inject-missing-servo", "7"],
    );
    assert!(
        text.contains("servo 7 (leg 3 hip yaw): no answer"),
        "{text}"
    );
    assert!(
        text.contains("hexapod-link"),
        "the fault names the link: {text}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The PhantomX at its servos' speed: the bundled file with its joints at 5 rad/s (the AX-12A's
/// and the XL430's unloaded speed less a fifth) and its full stick derived from them (a share of
/// 0.8, a reserve of 0.3 s), slower on rough ground (a share of 0.36), written to `dir` with a
/// scenario that walks full stick forward from 21 s and turns in place at full twist from 30 s
/// to 40 s.
fn servo_speed_scenario(dir: &Path) -> PathBuf {
    use hexapod_closed_loop::servo_speed::{phantomx_toml, with_rough_pace};
    std::fs::write(
        dir.join("phantomx-servo-speed.toml"),
        with_rough_pace(&phantomx_toml(0.8, 0.3, 0.0).unwrap(), 0.36).unwrap(),
    )
    .unwrap();
    let scenario = dir.join("servo-speed.toml");
    std::fs::write(
        &scenario,
        "name = \"phantomx-servo-speed\"\nvehicle = \"phantomx-servo-speed.toml\"\nduration_s = 40.0\n\
         [[inputs]]\nat_s = 0.0\nmode = \"N\"\n\
         [[inputs]]\nat_s = 16.0\nmode = \"I\"\n\
         [[inputs]]\nat_s = 21.0\nmode = \"D\"\naxes = [0.0, 1.0, 0.0]\n\
         [[inputs]]\nat_s = 30.0\nmode = \"D\"\naxes = [0.0, 0.0, 1.0]\n",
    )
    .unwrap();
    scenario
}

/// Through the simulated XL430 bus (Protocol 2.0), whose servos lag a moving goal by their
/// loop's 50 ms and which the bundled map leads its goals by: the PhantomX at its servos' speed
/// walks 80 mm/s or more straight ahead and turns at 0.3 rad/s (18 deg/s) or more in place,
/// with no tip and a clean bus. Its rough-ground pace stays off on the level floor: the bus
/// measures no attitude, and the body's tilt to the floor once read as a slope (78 mm/s).
#[test]
fn the_phantomx_at_its_servos_speed_walks_and_turns_at_its_full_stick_through_the_bus() {
    let d = dir("speed");
    let scenario = servo_speed_scenario(&d);
    let graph = graph_file(
        &d,
        scenario.to_str().unwrap(),
        "dynamixel2",
        "phantomx-xl430",
        "",
    );
    let record = d.join("run.mcap");
    let out = run(
        &graph,
        &record,
        &format!("hxdws{}_", std::process::id()),
        &[],
    )
    .wait_with_output()
    .unwrap();
    let s = summary(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(s["tipped_over"], false, "{s}");
    assert_eq!(s["faults"], serde_json::json!([]), "{s}");
    let j = hexapod_vehicle::Vehicle::load(d.join("phantomx-servo-speed.toml"))
        .unwrap()
        .config()
        .joystick
        .clone();
    assert!(
        j.tripod_linear_m_s >= 0.08 && j.tripod_angular_rad_s >= 0.3,
        "{j:?}"
    );
    let truth = truth(&record);
    let at = |tick: u64| truth.iter().find(|t| t.stamp.tick == tick).unwrap();
    // Straight ahead, once under way (22-30 s), and in place (31-40 s).
    let (a, b) = (at(2200), at(3000));
    let speed = (b.position_world_m.x - a.position_world_m.x)
        .hypot(b.position_world_m.y - a.position_world_m.y)
        / 8.0;
    let (c, e) = (at(3100), truth.last().unwrap());
    let turn = (e.yaw_rad - c.yaw_rad) / ((e.stamp.tick - 3100) as f64 * 0.01);
    println!(
        "{speed} m/s of {}, {turn} rad/s of {}",
        j.tripod_linear_m_s, j.tripod_angular_rad_s
    );
    assert!(speed >= 0.08, "walked {speed} m/s");
    assert!(turn >= 18f64.to_radians(), "turned {turn} rad/s");
    std::fs::remove_dir_all(&d).unwrap();
}
