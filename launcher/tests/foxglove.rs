//! The live Foxglove view, checked with Foxglove's own client library and decoders
//! (`tests/foxglove-client`: `@foxglove/ws-protocol`, `@foxglove/rosmsg2-serialization`, and
//! protobufjs on the schemas the server sends) while a lockstep run goes on; and a port in use.
#![allow(clippy::unwrap_used)] // a test: a panic is the test failing

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn workspace() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// Waits up to 30 s for the Foxglove server of a run to listen on `port`.
fn wait_for_server(port: u16) {
    let until = Instant::now() + Duration::from_secs(30);
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < until, "the Foxglove server did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A port nobody listens on now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn foxglove_s_client_sees_the_plan_the_scene_and_the_true_body_pose() {
    let port = free_port();
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("foxglove-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--scenario",
            "configs/scenarios/walk-short.toml",
        ])
        .args([
            "--ticks",
            "40000",
            "--foxglove",
            &format!("127.0.0.1:{port}"),
        ])
        .args(["--prefix", &format!("hxfox_{}_", std::process::id())])
        .arg("--record")
        .arg(dir.join("run.mcap"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_server(port);
    let client = Command::new("node")
        .arg(workspace().join("tests/foxglove-client/client.mjs"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg("4")
        .output()
        .unwrap();
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(run.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    );
    let out = run.wait_with_output().unwrap();
    assert!(
        client.status.success(),
        "node: {}",
        String::from_utf8_lossy(&client.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{}", r["errors"]);
    let topics: Vec<&str> = r["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    for t in [
        "/command",
        "/feedback",
        "/plan",
        "/joints",
        "/status",
        "/truth",
        "/event",
        "/teleop",
        "/scene",
        "/terrain",
        "/tf",
        "/joint_states",
        "/robot_description",
    ] {
        assert!(topics.contains(&t), "{t} not advertised: {topics:?}");
    }
    // Plans arrive in tick order, none twice.
    let ticks: Vec<u64> = r["planTicks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    assert!(ticks.len() > 100, "{} plans", ticks.len());
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "out of order");
    // Every scene: six feet at the plan's feet, the support polygon through the plan's support
    // feet.
    let scenes = r["scenes"].as_array().unwrap();
    assert!(scenes.len() > 20, "{} scenes", scenes.len());
    for s in scenes {
        assert_eq!(s["feet"], 6, "{s}");
        assert_eq!(s["deletesFirst"], true, "{s}");
        assert_eq!(s["planSeen"], true, "{s}");
        assert_eq!(s["verticesAreSupportFeet"], true, "{s}");
        assert_eq!(s["feetArePlanFeet"], true, "{s}");
    }
    // The body's pose in /tf is the simulator's truth of the tick.
    let poses = r["poses"].as_array().unwrap();
    assert!(poses.len() > 20, "{} poses", poses.len());
    for p in poses {
        assert!(p["error_m"].as_f64().unwrap() < 1e-9, "{p}");
    }
    assert!(r["robotDescription"].as_u64().unwrap() > 1000, "a URDF");
    assert_eq!(
        r["terrain"]["frame"], "world",
        "the terrain, sent now and then: {r}"
    );
    assert_eq!(r["jointStates"], 18);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("hexapod run:"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_port_in_use_is_a_clear_error_and_the_run_goes_on_without_the_view() {
    // (Its log lines in the recording: `the_services_logs_are_recorded_with_name_level_and_tick`.)
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--scenario",
            "configs/scenarios/walk-short.toml",
        ])
        .args(["--ticks", "400", "--no-record", "--json"])
        .args(["--foxglove", &format!("127.0.0.1:{port}")])
        .args(["--prefix", &format!("hxfoxbusy_{}_", std::process::id())])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("cannot serve Foxglove on 127.0.0.1:{port}")),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(summary["ticks"], 400, "{summary}");
    assert_eq!(summary["faults"].as_array().unwrap().len(), 0, "{summary}");
    drop(taken);
}

mod common;

/// The official readers' view of a recording's 3D channels (`scripts/check_3d.py`).
fn decoded_3d(file: &Path) -> serde_json::Value {
    let py = common::python_env("pyenv-3d", &["mcap==1.6.0", "mcap-ros2-support==0.6.0"]);
    let out = Command::new(py)
        .arg(workspace().join("scripts/check_3d.py"))
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A walk's 3D view as the readers decoded it: a scene, a body transform and joint states per
/// tick, the URDF and the terrain once.
fn assert_walk_in_3d(r: &serde_json::Value, ticks: u64) {
    for topic in ["/tf", "/joint_states"] {
        assert_eq!(r["counts"][topic], ticks, "{topic}: {r}");
    }
    // A scene a tick, and the terrain once (flat ground: the base slab).
    assert_eq!(r["counts"]["/scene"], ticks, "{r}");
    assert_eq!(r["counts"]["/terrain"], 1, "{r}");
    assert_eq!(r["terrain"]["frame"], "world", "{r}");
    assert_eq!(r["terrain"]["cubes"], 1, "{r}");
    assert_eq!(r["counts"]["/robot_description"], 1, "{r}");
    assert_eq!(r["bodies"], ticks, "a body transform per tick");
    assert!(r["urdf_chars"].as_u64().unwrap() > 1000);
    assert_eq!(r["joints"], 18);
    let s = &r["last_scene"];
    assert_eq!(s["schema"], "visualization_msgs/msg/MarkerArray");
    assert_eq!(
        s["deletes_first"], true,
        "a tick's scene replaces the last: {s}"
    );
    // Every channel a ROS 2 type.
    for (topic, ty) in [
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/terrain", "visualization_msgs/msg/MarkerArray"),
        ("/joint_states", "sensor_msgs/msg/JointState"),
    ] {
        assert_eq!(r["schemas"][topic], ty, "{r}");
    }
    assert_eq!(s["tick"], ticks - 1);
    assert_eq!(s["feet"], 6, "{s}");
    // Six legs of at least a hip-to-knee and a knee-to-foot segment each.
    assert!(s["leg_segments"].as_u64() >= Some(12), "{s}");
    // As few markers as draw it: the lists keep a tick's scene small.
    assert!(s["markers"].as_u64() <= Some(16), "{s}");
    assert!(s["bytes"].as_u64() < Some(8_000), "{s}");
    assert!(s["vertices"].as_u64().unwrap() >= 3, "{s}");
    for id in [
        "body",
        "support_polygon",
        "predicted_polygon",
        "cg",
        "energy_levels",
    ] {
        assert!(
            s["ids"].as_array().unwrap().iter().any(|i| i == id),
            "{id}: {s}"
        );
    }
}

#[test]
fn a_recording_shows_the_walk_in_3d_and_an_older_one_is_exported_so() {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("foxglove-3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("walk.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--scenario",
            "configs/scenarios/walk-short.toml",
        ])
        .args([
            "--ticks",
            "600",
            "--prefix",
            &format!("hxfox3d_{}_", std::process::id()),
        ])
        .arg("--record")
        .arg(&record)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_walk_in_3d(&decoded_3d(&record), 600);
    // A recording made before the 3D view existed gains it, and still replays identically.
    let exported = dir.join("exported.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "export",
            "recordings/golden/walk-short-before-gait.mcap",
            "-o",
        ])
        .arg(&exported)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_walk_in_3d(&decoded_3d(&exported), 3000);
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .arg("replay")
        .arg("--check")
        .arg(&exported)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("identical"), "{text}");
    // It refuses to overwrite.
    let again = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "export",
            "recordings/golden/walk-short-before-gait.mcap",
            "-o",
        ])
        .arg(&exported)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Teleop: Twists on /cmd_vel, published as a Foxglove Teleop panel does, walk the vehicle; when
/// they stop, the stick is centred within the hold time (0.25 s) and the body stops.
#[test]
fn a_foxglove_teleop_panel_drives_the_vehicle_and_it_halts_when_the_twists_stop() {
    let port = free_port();
    let (out, r, record) = teleop_run(
        "teleop",
        &format!("127.0.0.1:{port}"),
        port,
        "1000",
        &["3", "2", "0.02794"],
    );
    assert!(
        r["capabilities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "clientPublish"),
        "{r}"
    );
    assert!(r["sent"].as_u64().unwrap() > 40, "{r}");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = hexapod_recording::RecordedRun::load(&record).unwrap();
    let teleop: Vec<u64> = rec
        .topic(|s| match s {
            hexapod_recording::Sample::Teleop(t) => Some(t.stamp.tick),
            _ => None,
        })
        .collect();
    assert!(teleop.len() > 40, "{} Twists recorded", teleop.len());
    let last = *teleop.iter().max().unwrap();
    let hold = 25; // 0.25 s at 100 Hz
    let commands: Vec<_> = rec.commands().collect();
    let driven: Vec<_> = commands
        .iter()
        .filter(|c| c.driver == hexapod_ipc_types::Driver::Teleop as u8)
        .collect();
    assert!(driven.len() > 200, "{} teleop commands", driven.len());
    assert!(
        driven
            .iter()
            .all(|c| c.mode == b'D' && (c.stick[1] - 1.0).abs() < 1e-9)
    );
    // Centred within the hold time after the last Twist.
    for c in commands.iter().filter(|c| c.stamp.tick > last + hold) {
        assert_eq!(
            c.stick, [0.0; 3],
            "tick {} (last Twist at {last})",
            c.stamp.tick
        );
        assert_ne!(c.driver, hexapod_ipc_types::Driver::Teleop as u8);
    }
    // It walked while driven, and stands after.
    let x = |tick: u64| {
        rec.topic(|s| match s {
            hexapod_recording::Sample::Truth(t) if t.stamp.tick == tick => {
                Some(t.position_world_m.x)
            }
            _ => None,
        })
        .next()
        .unwrap()
    };
    let first = driven.first().unwrap().stamp.tick;
    assert!(x(last) - x(first) > 0.04, "walked {} m", x(last) - x(first));
    let end = commands.last().unwrap().stamp.tick;
    assert!(end > last + hold + 50, "the run went on after the Twists");
    assert!(
        (x(end) - x(last + hold + 20)).abs() < 0.005,
        "the body stopped: {} m after",
        x(end) - x(last + hold + 20)
    );
    std::fs::remove_dir_all(record.parent().unwrap()).unwrap();
}

/// Every service logs through `tracing`; the launcher collects the lines into the recording's
/// `/log` (foxglove.Log, decoded by mcap-protobuf-support) with the service's name, the level
/// and the tick, forwards warnings and errors as events for the console, and `hexapod info`
/// counts them by level. `--log-level` filters what the services log.
#[test]
fn the_services_logs_are_recorded_with_name_level_and_tick() {
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("foxglove-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("log.mcap");
    let run = |level: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .current_dir(workspace())
            .args([
                "run",
                "--lockstep",
                "--scenario",
                "configs/scenarios/walk-short.toml",
            ])
            .args(["--ticks", "300", "--log-level", level, "--overwrite"])
            .args(["--foxglove", &format!("127.0.0.1:{port}")])
            .args(["--prefix", &format!("hxfoxlog_{}_", std::process::id())])
            .arg("--record")
            .arg(&record)
            .env_remove("RUST_LOG")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let shown = run("info");
    // Once, under the service's name, and in plain text: a pipe gets no colour codes.
    let line = format!("ERROR hexapod-foxglove: cannot serve Foxglove on 127.0.0.1:{port}");
    assert_eq!(shown.matches(&line).count(), 1, "{shown}");
    assert!(
        !shown.contains('\u{1b}'),
        "colour codes in a pipe: {shown:?}"
    );
    let r = decoded_3d(&record);
    assert!(
        r["log"]["hexapod-foxglove 40"].as_u64().unwrap() >= 1,
        "{r}"
    );
    assert!(
        r["log"]["hexapod 20"].as_u64().unwrap() >= 1,
        "the launcher's start: {r}"
    );
    let texts: Vec<&str> = r["log_text"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    assert!(
        texts
            .iter()
            .any(|t| t.contains("cannot serve Foxglove") && t.contains(" tick=")),
        "{texts:?}"
    );
    // The console's event pane gets it as an event.
    let rec = hexapod_recording::RecordedRun::load(&record).unwrap();
    assert!(
        rec.events()
            .any(|e| e.kind == hexapod_ipc_types::EventKind::Log as u32
                && String::from_utf8_lossy(&e.text).contains("cannot serve"))
    );
    // hexapod info counts the lines by level.
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["info", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(info["log_levels"]["ERROR"].as_u64().unwrap() >= 1, "{info}");
    assert!(info["log_levels"]["INFO"].as_u64().unwrap() >= 1, "{info}");
    // At --log-level error the service's info lines are gone, its error is not.
    let shown = run("error");
    assert!(!shown.contains("INFO hexapod-foxglove"), "{shown}");
    assert!(shown.contains("ERROR hexapod-foxglove"), "{shown}");
    assert!(
        decoded_3d(&record)["log"]
            .get("hexapod-foxglove 20")
            .is_none()
    );
    drop(taken);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The layout in docs/ names only topics a recording has (or the Teleop panel publishes, or its
/// own user script makes).
#[test]
fn the_foxglove_layout_names_the_recording_s_topics() {
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(workspace().join("docs/foxglove-layout.json")).unwrap(),
    )
    .unwrap();
    // The channels of a recording made today: the graph's topics, the 3D view and the log.
    let mut have: Vec<String> = hexapod_ipc_types::topics::ALL
        .iter()
        .map(|t| t.channel.to_owned())
        .collect();
    have.extend(
        [
            "/scene",
            "/terrain",
            "/tf",
            "/joint_states",
            "/robot_description",
            "/log",
        ]
        .map(String::from),
    );
    let mut named = Vec::new();
    let config = &layout["configById"];
    for (id, panel) in config.as_object().unwrap() {
        for key in ["topicPath", "topic", "topicToRender"] {
            if let Some(t) = panel[key].as_str() {
                named.push((id.clone(), t.split('.').next().unwrap().to_owned()));
            }
        }
        for p in panel["paths"].as_array().into_iter().flatten() {
            let t = p["value"]
                .as_str()
                .unwrap()
                .split('.')
                .next()
                .unwrap()
                .to_owned();
            named.push((id.clone(), t));
        }
        for (t, _) in panel["topics"].as_object().into_iter().flatten() {
            named.push((id.clone(), t.clone()));
        }
        for (_, l) in panel["layers"].as_object().into_iter().flatten() {
            if let Some(t) = l["topic"].as_str() {
                named.push((id.clone(), t.to_owned()));
            }
        }
    }
    assert!(named.len() >= 8, "{named:?}");
    for (panel, topic) in &named {
        let published = topic == "/cmd_vel" || topic.starts_with("/studio_script/");
        assert!(
            published || have.contains(topic),
            "{panel} names {topic}, which a recording does not have ({have:?})"
        );
    }
    // The latency script reads the feedback and the link's status.
    let script = layout["userNodes"]["control-path-latency"]["sourceCode"]
        .as_str()
        .unwrap();
    assert!(script.contains("[\"/feedback\", \"/status\"]"), "{script}");
}

/// Runs `hexapod run` on the teleop scenario for `ticks` with the view at `bind`, a Teleop
/// client sending as `client_args` say (after the URL); returns the run's output, the client's
/// report, and the recording.
fn teleop_run(
    tag: &str,
    bind: &str,
    port: u16,
    ticks: &str,
    client_args: &[&str],
) -> (Output, serde_json::Value, PathBuf) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("foxglove-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let run = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--scenario",
            "configs/scenarios/teleop.toml",
            "--ticks",
            ticks,
        ])
        .args(["--foxglove", bind])
        .args(["--prefix", &format!("hxfox{tag}_{}_", std::process::id())])
        .arg("--record")
        .arg(&record)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_server(port);
    let client = Command::new("node")
        .arg(workspace().join("tests/foxglove-client/teleop.mjs"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .args(client_args)
        .output()
        .unwrap();
    assert!(
        client.status.success(),
        "{}",
        String::from_utf8_lossy(&client.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    (run.wait_with_output().unwrap(), report, record)
}

fn teleop_ticks(record: &Path) -> usize {
    hexapod_recording::RecordedRun::load(record)
        .unwrap()
        .topic(|s| match s {
            hexapod_recording::Sample::Teleop(t) => Some(t.stamp.tick),
            _ => None,
        })
        .count()
}

fn events_listed(record: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["info", "--events"])
        .arg(record)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A /cmd_vel flood (about 30 000 Twists a second) is taken at most once a pass: what is
/// recorded is bounded by the run's ticks, and the rest is counted in the log.
#[test]
fn a_teleop_flood_is_dropped_and_counted_not_recorded_one_by_one() {
    let port = free_port();
    let (out, report, record) = teleop_run(
        "flood",
        &format!("127.0.0.1:{port}"),
        port,
        "500",
        &["2", "1", "0.02794", "1", "30"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sent = report["sent"].as_u64().unwrap();
    assert!(sent > 5_000, "a flood: {report}");
    let recorded = teleop_ticks(&record);
    assert!(
        recorded > 20 && recorded <= 500,
        "{recorded} Twists recorded of {sent} sent"
    );
    let listed = events_listed(&record);
    assert!(
        listed.contains("teleop: /cmd_vel taken at most once a pass"),
        "{listed}"
    );
}

/// A Twist advertised under another schema's name is refused, and moves nothing.
#[test]
fn a_cmd_vel_of_another_schema_is_refused() {
    let port = free_port();
    let (out, report, record) = teleop_run(
        "schema",
        &format!("127.0.0.1:{port}"),
        port,
        "300",
        &["1", "1", "0.02794", "50", "1", "std_msgs/String"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(report["sent"].as_u64().unwrap() > 10, "{report}");
    assert_eq!(teleop_ticks(&record), 0);
    let listed = events_listed(&record);
    assert!(listed.contains("was refused"), "{listed}");
    assert!(listed.contains("std_msgs/String"), "{listed}");
}

/// Served off this machine: a warning on the console and in the recording, and no teleop
/// (the server does not offer client publishing) unless network teleop is asked for.
#[test]
fn a_view_served_to_the_network_warns_and_takes_no_teleop() {
    let port = free_port();
    let (out, report, record) = teleop_run(
        "network",
        &format!("0.0.0.0:{port}"),
        port,
        "300",
        &["1", "1", "0.02794"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !report["capabilities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "clientPublish"),
        "{report}"
    );
    assert_eq!(report["sent"], 0, "{report}");
    assert_eq!(teleop_ticks(&record), 0);
    let rec = hexapod_recording::RecordedRun::load(&record).unwrap();
    let warned = rec.events().any(|e| {
        e.kind == hexapod_ipc_types::EventKind::Log as u32 && e.text().contains("off this machine")
    });
    assert!(
        warned,
        "the warning is an event (the console's, the recording's)"
    );
}
