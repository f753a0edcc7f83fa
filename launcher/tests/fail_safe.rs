//! The fault suite: each case a hostile but fair user found, rerun through the real process
//! graph, and the behaviour it must have now (README, "Reliability").
//!
//! * A starved recorder (the launcher stopped for longer than the subscribers' buffers hold)
//!   loses samples with a trace: a RecordingGap event per topic, a fault, a non-zero exit;
//!   `info` lists the gaps and `replay --check` reports the gap, not a divergence.
//! * A silent servo bus: the Feedback is flagged stale, the planner holds (Halt, no new foot
//!   motion), and after the stale limit the drives go torque-off and the run fails, saying so.
//! * A servo missing at start, under the default restart policy: named once, not restarted,
//!   a RunFailed event in the recording, a non-zero exit.
//! * A planner that never comes back (stopped for good): the run ended early, and says so.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::{hexapod, workspace};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use hexapod_ipc_types::{EventKind, StampFlags};
use hexapod_recording::recording::RecordedRun;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

fn dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("fail-safe-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn summary(out: &Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or_default();
    serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {}", text(out)))
}

fn signal(pid: i32, s: Signal) {
    kill(Pid::from_raw(pid), s).unwrap();
}

/// Waits until the run's Feedback has been flowing for `after` (its partial recording grows).
fn running_for(record: &Path, after: Duration) {
    let partial = hexapod_launcher::recording_file::partial_of(record);
    let until = Instant::now() + Duration::from_secs(30);
    while std::fs::metadata(&partial).map_or(0, |m| m.len()) < 200_000 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(after);
}

/// The events of `kind` in a recording.
fn events_of(rec: &RecordedRun, kind: EventKind) -> Vec<String> {
    rec.events()
        .filter(|e| e.kind == kind as u32)
        .map(|e| e.text())
        .collect()
}

/// A scenario of `vehicle` that walks forward at full stick from the start for `duration_s`.
fn walking(d: &Path, vehicle: &str, duration_s: f64) -> PathBuf {
    walking_on(d, vehicle, duration_s, "")
}

/// [`walking`] on the ground `terrain` (scenario TOML).
fn walking_on(d: &Path, vehicle: &str, duration_s: f64, terrain: &str) -> PathBuf {
    let path = d.join("walk.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"walk\"\nvehicle = {:?}\nduration_s = {duration_s}\n{terrain}\n[[inputs]]\nat_s = 0.0\nmode = \"D\"\naxes = [0.0, 1.0, 0.0]\n",
            workspace().join("configs/vehicles").join(vehicle)
        ),
    )
    .unwrap();
    path
}

/// A graph file at 100 Hz on a servo bus of `protocol` with the servo map of `robot`, and
/// `extra` lines of `[link]`.
fn bus_graph(d: &Path, protocol: &str, robot: &str, extra: &str) -> PathBuf {
    let path = d.join("graph.toml");
    std::fs::write(
        &path,
        format!(
            "tick_hz = 100.0\n[link]\nprotocol = {protocol:?}\nrobot = {:?}\n{extra}",
            workspace()
                .join("configs/robots")
                .join(robot)
                .join("servos.toml")
        ),
    )
    .unwrap();
    path
}

#[test]
fn a_starved_recorder_reports_its_gap_fails_the_run_and_replay_reports_the_gap() {
    let d = dir("starved");
    let record = d.join("run.mcap");
    let scenario = walking(&d, "osu-hexapod.toml", 7.0);
    // 500 Hz: a subscriber's buffer (1024 samples) holds about 2 s.
    let child = spawn(&[
        "run",
        "--scenario",
        scenario.to_str().unwrap(),
        "--dt",
        "0.002",
        "--record",
        record.to_str().unwrap(),
        "--json",
    ]);
    running_for(&record, Duration::from_millis(1000));
    // The launcher (and so its recorder) starved for 3.5 s, as a swapped or throttled process.
    let pid = child.id() as i32;
    signal(pid, Signal::SIGSTOP);
    std::thread::sleep(Duration::from_millis(3500));
    signal(pid, Signal::SIGCONT);
    let out = child.wait_with_output().unwrap();
    let s = summary(&out);
    assert!(!out.status.success(), "a run that lost data failed: {s}");
    let gaps = s["recording_gaps"].as_array().unwrap();
    assert!(!gaps.is_empty(), "{s}");
    let lost: u64 = gaps.iter().map(|g| g["lost"].as_u64().unwrap()).sum();
    assert!(lost > 200, "about 1.5 s of every topic: {lost}");
    for topic in ["feedback", "plan", "joints"] {
        assert!(gaps.iter().any(|g| g["topic"] == topic), "{topic}: {s}");
    }
    assert!(text(&out).contains("the recorder lost"), "{}", text(&out));

    // In the recording: each gap, and the run's failure.
    let rec = RecordedRun::load(&record).unwrap();
    assert_eq!(
        events_of(&rec, EventKind::RecordingGap).len(),
        gaps.len(),
        "one event per gap"
    );
    let failed = events_of(&rec, EventKind::RunFailed);
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(failed[0].contains("recorder lost"), "{failed:?}");

    // info lists the gaps (found again from the sequence numbers), --events the events.
    let info = hexapod(&["info", record.to_str().unwrap()]);
    assert!(info.status.success(), "{}", text(&info));
    let info_text = text(&info);
    assert!(
        info_text.contains("GAP: recording gap on plan at ticks"),
        "{info_text}"
    );
    let listed = text(&hexapod(&["info", record.to_str().unwrap(), "--events"]));
    assert!(
        listed.contains("RecordingGap") && listed.contains("RunFailed"),
        "{listed}"
    );

    // replay --check: identical up to the gap, then the gap named; never a divergence.
    let replay = hexapod(&["replay", record.to_str().unwrap(), "--check"]);
    let replayed = text(&replay);
    assert!(!replay.status.success(), "{replayed}");
    assert!(
        replayed.contains("recording gap at ticks") && !replayed.contains("diverged"),
        "{replayed}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_silent_servo_bus_holds_the_body_then_turns_the_torque_off_and_fails_the_run() {
    let d = dir("silent-bus");
    let scenario = walking(&d, "phantomx.toml", 12.0);
    let graph = bus_graph(
        &d,
        "dynamixel2",
        "phantomx-xl430",
        "bus_policy = \"hold\"\n",
    );
    let record = d.join("run.mcap");
    let prefix = format!("hxfssb{}_", std::process::id());
    let child = spawn(&[
        "run",
        "--config",
        graph.to_str().unwrap(),
        "--scenario",
        scenario.to_str().unwrap(),
        "--headless",
        "--prefix",
        &prefix,
        "--record",
        record.to_str().unwrap(),
        "--json",
    ]);
    running_for(&record, Duration::from_millis(1500));
    // The whole bus silent for 2 s while walking (the simulated servos stopped).
    let sim = common::find_service("hexapod-sim", &prefix).unwrap();
    signal(sim, Signal::SIGSTOP);
    std::thread::sleep(Duration::from_millis(2000));
    signal(sim, Signal::SIGCONT);
    let out = child.wait_with_output().unwrap();
    let s = summary(&out);
    assert!(!out.status.success(), "{s}");
    let faults = s["faults"].to_string();
    assert!(
        faults.contains("the servo bus has been silent") && faults.contains("torque off"),
        "{faults}"
    );
    assert_eq!(s["feedback_stale"], 1, "{s}");
    let rec = RecordedRun::load(&record).unwrap();
    assert_eq!(events_of(&rec, EventKind::FeedbackStale).len(), 1);
    assert_eq!(events_of(&rec, EventKind::RunFailed).len(), 1);
    // Every stale Feedback was planned as Halt, and no foot was given a new place on one.
    let stale: Vec<u64> = rec
        .feedback()
        .filter(|f| StampFlags(f.stamp.flags).contains(StampFlags::STALE))
        .map(|f| f.stamp.tick)
        .collect();
    assert!(stale.len() >= 3, "{stale:?}");
    let plans: Vec<_> = rec
        .plans()
        .filter(|p| stale.contains(&p.stamp.tick))
        .collect();
    assert_eq!(plans.len(), stale.len(), "each stale Feedback planned once");
    for p in &plans {
        assert!(
            StampFlags(p.stamp.flags).contains(StampFlags::STALE.with(StampFlags::HALT_FALLBACK)),
            "tick {}: flags {}",
            p.stamp.tick,
            p.stamp.flags
        );
        assert_eq!(p.mode, b'H', "tick {}", p.stamp.tick);
    }
    let log = text(&out);
    assert_eq!(
        log.matches("the servo bus is silent").count(),
        1,
        "said once: {log}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_servo_missing_at_start_fails_the_run_naming_it_once_without_restarts() {
    let d = dir("missing");
    // The shipped supervision: restarts allowed. A missing servo is not mended by one.
    let graph = bus_graph(&d, "dynamixel1", "phantomx", "");
    let record = d.join("run.mcap");
    let out = hexapod(&[
        "run",
        "--lockstep",
        "--config",
        graph.to_str().unwrap(),
        "--scenario",
        "configs/scenarios/phantomx-walk-short.toml",
        "--record",
        record.to_str().unwrap(),
        "--json",
        "--inject-missing-servo",
        "7",
    ]);
    let s = summary(&out);
    assert!(!out.status.success(), "{s}");
    let faults = s["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 1, "{s}");
    let fault = faults[0].as_str().unwrap();
    assert!(
        fault.starts_with("hexapod-link exited (exit status: 3)")
            && fault.contains("servo 7 (leg 3 hip yaw): no answer"),
        "{fault}"
    );
    assert_eq!(fault.matches("servo 7").count(), 1, "named once: {fault}");
    assert_eq!(s["restarts"], serde_json::json!([]), "{s}");
    let rec = RecordedRun::load(&record).unwrap();
    let failed = events_of(&rec, EventKind::RunFailed);
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(failed[0].starts_with("hexapod-link exited"), "{failed:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_planner_that_never_comes_back_ends_the_run_early_and_fails_it() {
    let d = dir("planner-gone");
    let scenario = walking(&d, "osu-hexapod.toml", 4.0);
    let record = d.join("run.mcap");
    let prefix = format!("hxfspg{}_", std::process::id());
    let child = spawn(&[
        "run",
        "--scenario",
        scenario.to_str().unwrap(),
        "--prefix",
        &prefix,
        "--record",
        record.to_str().unwrap(),
        "--json",
    ]);
    running_for(&record, Duration::from_millis(300));
    // Stopped for good: alive to the supervisor, silent to the graph.
    let planner = common::find_service("hexapod-planner", &prefix).unwrap();
    signal(planner, Signal::SIGSTOP);
    let out = child.wait_with_output().unwrap();
    let s = summary(&out);
    assert!(!out.status.success(), "{s}");
    assert!(
        s["faults"].to_string().contains("the run ended early"),
        "{s}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// The shared memory segments of `prefix` (its exact iceoryx2 segments).
fn segments_of(prefix: &str) -> usize {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| hexapod_runtime::graph::is_segment_of(&e.file_name().to_string_lossy(), prefix))
        .count()
}

/// A lockstep run of 50 ticks, unrecorded, with `extra` arguments.
fn fifty_ticks(extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--lockstep",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--ticks",
        "50",
        "--no-record",
    ];
    args.extend(extra);
    hexapod(&args)
}

#[test]
fn the_launcher_removes_only_what_it_proves_its_own_and_dead() {
    let pid = std::process::id();
    // A live run whose prefix begins with a planted one's name.
    let planted = format!("hxown{pid}_");
    let live_prefix = format!("{planted}live_");
    let d = dir("own");
    let record = d.join("live.mcap");
    let live = spawn(&[
        "run",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        // Ten seconds: it must outlive the three runs below, however loaded the machine.
        "--ticks",
        "1000",
        "--prefix",
        &live_prefix,
        "--record",
        record.to_str().unwrap(),
        "--json",
    ]);
    running_for(&record, Duration::from_millis(200));
    let live_segments = segments_of(&live_prefix);
    assert!(live_segments > 10, "{live_segments}");

    // The old attack: a folder in the temp dir with a dead process's launcher.pid.
    let tmp_planted = std::env::temp_dir().join(&planted);
    std::fs::create_dir_all(&tmp_planted).unwrap();
    std::fs::write(tmp_planted.join("launcher.pid"), "999999").unwrap();
    std::fs::write(tmp_planted.join("precious"), "keep me").unwrap();
    // A dead run's folder of the planted name in the runs folder (its lock free).
    let runs = hexapod_launcher::work_dir::runs_dir().unwrap();
    let dead = runs.join(&planted);
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::write(dead.join(hexapod_launcher::work_dir::LOCK_FILE), "999999").unwrap();
    // A file in /dev/shm that begins with the live prefix but is not iceoryx2's.
    let not_iox = Path::new("/dev/shm").join(format!("{live_prefix}not-iceoryx2"));
    std::fs::write(&not_iox, "x").unwrap();
    // A folder of the runs folder that no run made.
    let foreign = format!("hxforeign{pid}_");
    std::fs::create_dir_all(runs.join(&foreign)).unwrap();
    std::fs::write(runs.join(&foreign).join("precious"), "keep me").unwrap();

    // Another run starts (and sweeps) meanwhile, and one on the foreign name is refused.
    let other = fifty_ticks(&["--json"]);
    common::assert_success(&other);
    let refused = fifty_ticks(&["--prefix", &foreign]);
    assert!(!refused.status.success());
    assert!(
        text(&refused).contains("is not a run's work folder"),
        "{}",
        text(&refused)
    );
    // A live run's prefix is refused too.
    let taken = fifty_ticks(&["--prefix", &live_prefix]);
    assert!(!taken.status.success());
    assert!(
        text(&taken).contains("in use by a live run"),
        "{}",
        text(&taken)
    );
    assert_eq!(
        segments_of(&live_prefix),
        live_segments,
        "the live run is untouched"
    );

    let out = live.wait_with_output().unwrap();
    let s = summary(&out);
    assert!(out.status.success(), "{s}");
    assert_eq!(s["ticks"], 1000, "{s}");
    assert!(tmp_planted.join("precious").exists(), "not the launcher's");
    assert!(not_iox.exists(), "not iceoryx2's");
    assert!(runs.join(&foreign).join("precious").exists(), "no run's");
    assert!(!dead.exists(), "the dead run's folder was swept");
    assert_eq!(
        segments_of(&live_prefix),
        0,
        "the live run cleaned up after itself"
    );
    std::fs::remove_dir_all(&tmp_planted).unwrap();
    std::fs::remove_dir_all(runs.join(&foreign)).unwrap();
    std::fs::remove_file(&not_iox).unwrap();
    std::fs::remove_dir_all(&d).unwrap();
}

/// A short lockstep run recording to `record`, with `extra` arguments.
fn short_run(record: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--lockstep",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--ticks",
        "30",
        "--no-3d",
        "--record",
        record.to_str().unwrap(),
    ];
    args.extend(extra);
    hexapod(&args)
}

#[test]
fn no_recording_is_clobbered_and_no_symlink_is_followed() {
    let d = dir("clobber");
    // Parts of an unrelated recording: refused, kept.
    std::fs::write(d.join("foo.part001.mcap"), "one").unwrap();
    std::fs::write(d.join("foo.part002.mcap"), "two").unwrap();
    let out = short_run(&d.join("foo.mcap"), &[]);
    assert!(!out.status.success());
    assert!(
        text(&out).contains("foo.part001.mcap exists"),
        "{}",
        text(&out)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("foo.part002.mcap")).unwrap(),
        "two"
    );

    // A killed run's partial recording: refused, pointing to recover, kept.
    let partial = d.join(".bar.mcap.partial");
    std::fs::write(&partial, "salvage me").unwrap();
    let out = short_run(&d.join("bar.mcap"), &[]);
    assert!(!out.status.success());
    assert!(text(&out).contains("hexapod recover"), "{}", text(&out));
    assert_eq!(std::fs::read_to_string(&partial).unwrap(), "salvage me");

    // A real file named latest.mcap stays; the link is made only where none is.
    std::fs::write(d.join("latest.mcap"), "mine").unwrap();
    let out = short_run(&d.join("baz.mcap"), &[]);
    common::assert_success(&out);
    assert_eq!(
        std::fs::read_to_string(d.join("latest.mcap")).unwrap(),
        "mine"
    );

    // recover never replaces a file.
    std::fs::write(d.join("kept.mcap"), "kept").unwrap();
    let out = hexapod(&[
        "recover",
        d.join("baz.mcap").to_str().unwrap(),
        "-o",
        d.join("kept.mcap").to_str().unwrap(),
    ]);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("exists"), "{}", text(&out));
    assert_eq!(
        std::fs::read_to_string(d.join("kept.mcap")).unwrap(),
        "kept"
    );

    // A planted lock symlink is refused; its target is untouched.
    let target = d.join("target.txt");
    std::fs::write(&target, "precious").unwrap();
    std::os::unix::fs::symlink(&target, d.join("qux.mcap.lock")).unwrap();
    let out = short_run(&d.join("qux.mcap"), &[]);
    assert!(!out.status.success());
    assert!(text(&out).contains("symbolic link"), "{}", text(&out));
    // A planted partial symlink, even with --overwrite, is unlinked, never written through.
    std::os::unix::fs::symlink(&target, d.join(".quux.mcap.partial")).unwrap();
    let out = short_run(&d.join("quux.mcap"), &["--overwrite"]);
    common::assert_success(&out);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");

    // A directory as the recording is refused before anything runs.
    std::fs::create_dir_all(d.join("adir")).unwrap();
    let started = Instant::now();
    let out = short_run(&d.join("adir"), &["--overwrite"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("is not a file"), "{}", text(&out));
    assert!(started.elapsed() < Duration::from_secs(5));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_killed_split_series_is_reported_with_its_partial_part_and_checked_up_to_the_cut() {
    let d = dir("split");
    let record = d.join("s.mcap");
    let mut child = spawn(&[
        "run",
        "--lockstep",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--split-mb",
        "1",
        "--record",
        record.to_str().unwrap(),
    ]);
    // Killed once the second part is done and the third has bytes on disk: between a part's
    // rename and the next part's first write there is nothing partial to find.
    let writing = || {
        hexapod_recording::series::partial_tail(&record)
            .filter(|_| d.join("s.part001.mcap").exists())
            .and_then(|p| std::fs::metadata(p).ok())
            .is_some_and(|m| m.len() > 0)
    };
    let until = Instant::now() + Duration::from_secs(60);
    while !writing() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let tail = hexapod_recording::series::partial_tail(&record).expect("a partial last part");
    let info = text(&hexapod(&["info", record.to_str().unwrap()]));
    assert!(
        info.contains("truncated") && info.contains(&tail.display().to_string()),
        "{info}"
    );
    let replay = hexapod(&["replay", record.to_str().unwrap(), "--check", "--json"]);
    let r: serde_json::Value =
        serde_json::from_slice(&replay.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&replay)));
    assert!(replay.status.success() && r["identical"] == true, "{r}");
    assert!(r["ticks"].as_u64().unwrap() > 1000, "{r}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_number_has_a_range_and_every_input_is_a_regular_file() {
    let d = dir("bounds");
    let graph = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_owned()
    };
    let g_hz = graph("hz.toml", "tick_hz = 1e-300\n");
    let g_baud = graph("baud.toml", "[link]\nbaud = 0\n");
    let g_restarts = graph(
        "restarts.toml",
        "[supervision]\nmax_restarts = 4294967295\n",
    );
    let g_backoff = graph(
        "backoff.toml",
        "[supervision]\nbackoff_ms = 18446744073709551615\n",
    );
    let g_split = graph("split.toml", "[recording]\nsplit_mb = 17592186044416\n");
    let scenario = d.join("long.toml");
    std::fs::write(
        &scenario,
        format!(
            "vehicle = {:?}\nduration_s = 1e300\n",
            workspace().join("configs/vehicles/osu-hexapod.toml")
        ),
    )
    .unwrap();
    let vehicle = d.join("fast.toml");
    std::fs::write(
        &vehicle,
        std::fs::read_to_string(workspace().join("configs/vehicles/osu-hexapod.toml"))
            .unwrap()
            .replacen("tripod_linear_m_s = ", "tripod_linear_m_s = 1e12 # ", 1),
    )
    .unwrap();
    let fast = d.join("fast-scenario.toml");
    std::fs::write(&fast, format!("vehicle = {vehicle:?}\nduration_s = 1.0\n")).unwrap();
    let bad_inputs = d.join("inputs.toml");
    std::fs::write(
        &bad_inputs,
        format!(
            "vehicle = {:?}\n[[inputs]]\nat_s = 0.0\nmode = \"Z\"\n",
            workspace().join("configs/vehicles/osu-hexapod.toml")
        ),
    )
    .unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--dt", "1e300"], "must be a period in"),
        (vec!["--ticks", "0"], "--ticks 0"),
        (vec!["--split-mb", "17592186044416"], "[1, 1048576]"),
        (vec!["--spin-us", "18446744073709551615"], "[0, 10000]"),
        (vec!["--config", &g_hz], "tick_hz = 1e-300 is out of range"),
        (vec!["--config", &g_baud], "baud = 0 is out of range"),
        (
            vec!["--config", &g_restarts],
            "max_restarts = 4294967295 is out of range",
        ),
        (vec!["--config", &g_backoff], "backoff_ms"),
        (vec!["--config", &g_split], "split_mb"),
        (vec!["--config", "/dev/zero"], "not a regular file"),
        (vec!["--scenario", "/dev/zero"], "not a regular file"),
        (
            vec!["--scenario", scenario.to_str().unwrap()],
            "duration_s = 1e300",
        ),
        (
            vec!["--scenario", fast.to_str().unwrap()],
            "joystick.tripod_linear_m_s",
        ),
        (
            vec!["--scenario", bad_inputs.to_str().unwrap()],
            "inputs.toml",
        ),
    ];
    for (args, want) in cases {
        let mut all = vec!["run", "--lockstep", "--no-record"];
        if !args.contains(&"--scenario") {
            all.extend(["--scenario", "configs/scenarios/walk-short.toml"]);
        }
        all.extend(&args);
        let started = Instant::now();
        let out = hexapod(&all);
        assert!(!out.status.success(), "{args:?}");
        assert!(text(&out).contains(want), "{args:?}: {}", text(&out));
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{args:?} refused at once"
        );
    }
    // The recording tools too: a device is not a recording.
    for tool in [
        vec!["info", "/dev/zero"],
        vec!["replay", "/dev/zero", "--check"],
    ] {
        let out = hexapod(&tool);
        assert!(!out.status.success());
        assert!(
            text(&out).contains("not a regular file"),
            "{tool:?}: {}",
            text(&out)
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_vehicle_that_tips_says_tipped_stops_its_drives_and_fails_the_run() {
    let d = dir("tipped");
    // Walking at full stick in D, the ground gives way under the whole left side 3 s in (a
    // pit 1 m deep opens there): nothing the gait does can keep the vehicle up. (The README's
    // ditch, which tipped it once, is now crossed: tests/tests/rough_ground.rs.)
    let scenario = walking_on(
        &d,
        "osu-hexapod.toml",
        120.0,
        "[[terrain.ditches]]\nx_m = [-5.0, 5.0]\ny_m = [0.0, 5.0]\ndepth_m = 1.0\nopens_at_s = 3.0\n",
    );
    let record = d.join("run.mcap");
    let out = short_run_of(&scenario, &record);
    let s = summary(&out);
    assert!(!out.status.success(), "{s}");
    assert_eq!(s["tipped_over"], true, "{s}");
    let tick = s["tipped_at_tick"].as_u64().unwrap();
    // The run ends a second after the tip, not at the scenario's end.
    assert!(s["ticks"].as_u64().unwrap() < tick + 300, "{s}");
    let rec = RecordedRun::load(&record).unwrap();
    let tipped = events_of(&rec, EventKind::VehicleTipped);
    assert_eq!(tipped.len(), 1, "{tipped:?}");
    assert!(tipped[0].starts_with("TIPPED"), "{tipped:?}");
    // From the vehicle's own status on: TIPPED in every plan, Halt, and every drive stopped.
    let first = rec
        .plans()
        .find(|p| hexapod_ipc_types::Warnings(p.warnings).has(hexapod_ipc_types::Warnings::TIPPED))
        .expect("a TIPPED plan")
        .stamp
        .tick;
    for p in rec.plans().filter(|p| p.stamp.tick >= first) {
        assert!(hexapod_ipc_types::Warnings(p.warnings).has(hexapod_ipc_types::Warnings::TIPPED));
        assert_eq!(p.mode, b'H', "tick {}", p.stamp.tick);
    }
    let stopped: Vec<_> = rec.joints().filter(|j| j.stamp.tick >= first).collect();
    assert!(!stopped.is_empty());
    for j in stopped {
        assert_eq!(j.enabled, 0, "tick {}", j.stamp.tick);
        assert!(
            j.drives
                .iter()
                .all(|&c| c == hexapod_vehicle::data_link::DRIVE_STOP),
            "tick {}: {:?}",
            j.stamp.tick,
            j.drives
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A lockstep run of `scenario` recorded to `record`, its summary as JSON.
fn short_run_of(scenario: &Path, record: &Path) -> Output {
    hexapod(&[
        "run",
        "--lockstep",
        "--no-3d",
        "--scenario",
        scenario.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
        "--json",
    ])
}
