//! The launcher killed with SIGKILL mid-run: every service exits by itself within a second
//! (parent-death signal), the next run on the same prefix starts cleanly (stale iceoryx2 nodes
//! and shared memory cleaned), and `hexapod recover` salvages the partial recording up to its
//! last flush, which the official reader then opens. A run whose every process was killed at
//! once, with segments whose creation was cut short, is swept by the next run all the same.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::{Duration, Instant};

fn hexapod(args: &[&str]) -> std::process::Output {
    Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(args)
        .output()
        .unwrap()
}

/// The processes started by launcher `pid` (they carry its pid in their environment).
fn children_of(pid: u32) -> Vec<u32> {
    let needle = format!("{}={pid}", hexapod_runtime::graph::PARENT_ENV);
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<u32>().ok())
        .filter(|p| {
            std::fs::read(format!("/proc/{p}/environ"))
                .is_ok_and(|env| env.split(|&b| b == 0).any(|kv| kv == needle.as_bytes()))
        })
        .collect()
}

/// The files in `/dev/shm` whose names begin with `prefix`.
fn shm_files_of(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(prefix))
        .collect()
}

/// Leaves every service segment (`.dynamic`) of `prefix` as a creation cut short leaves it:
/// of length zero and writable only (iceoryx2 makes a segment readable once it is set up).
/// Returns how many.
fn cut_short_dynamic_segments(prefix: &str) -> usize {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            hexapod_runtime::graph::is_segment_of(&name, prefix) && name.ends_with(".dynamic")
        })
        .map(|e| {
            std::fs::OpenOptions::new()
                .write(true)
                .open(e.path())
                .unwrap()
                .set_len(0)
                .unwrap();
            std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o200)).unwrap();
        })
        .count()
}

/// `hexapod run` of the demo scenario in real time on `prefix` with `extra` arguments, once its
/// five services run: the launcher and their process ids.
fn demo_running(prefix: &str, extra: &[&str]) -> (std::process::Child, Vec<u32>) {
    let launcher = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(["run", "--scenario", "configs/scenarios/demo.toml"])
        .args(["--prefix", prefix])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    while children_of(launcher.id()).len() < 5 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(50));
    }
    let children = children_of(launcher.id());
    assert_eq!(children.len(), 5, "sim, link, planner, servo, input");
    (launcher, children)
}

#[test]
fn a_killed_launcher_takes_its_services_along_and_its_recording_is_salvaged() {
    // A prefix of the user's own (not the launcher's default pattern).
    let prefix = format!("hxcrash_{}_", std::process::id());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("killed.mcap");
    let (mut launcher, children) = demo_running(&prefix, &["--record", rec.to_str().unwrap()]);
    // Let it run (real time) for a few of the recorder's one-second flushes.
    std::thread::sleep(Duration::from_secs(3));
    launcher.kill().unwrap(); // SIGKILL
    let killed = Instant::now();
    launcher.wait().unwrap();
    let alive = |p: &u32| {
        Path::new(&format!("/proc/{p}")).exists() && {
            // A zombie (reaped by init soon) has exited already.
            std::fs::read_to_string(format!("/proc/{p}/stat"))
                .is_ok_and(|s| s.split_whitespace().nth(2).is_none_or(|st| st != "Z"))
        }
    };
    while children.iter().any(alive) && killed.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let gone_after = killed.elapsed();
    assert!(
        !children.iter().any(alive),
        "services still running 5 s after the launcher died"
    );
    assert!(
        gone_after < Duration::from_secs(1),
        "the services took {gone_after:?} to exit"
    );

    // The recording is cut short: it never went into place, and info says where it is; the
    // partial file is incomplete, and recover salvages it.
    let out = hexapod(&["info", rec.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("partial recording"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = hexapod_launcher::recording_file::partial_of(&rec);
    let out = hexapod(&["info", rec.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["complete"], false, "{info}");
    let salvaged = dir.join("salvaged.mcap");
    let out = hexapod(&[
        "recover",
        rec.to_str().unwrap(),
        "-o",
        salvaged.to_str().unwrap(),
        "--json",
    ]);
    common::assert_success(&out);
    let kept: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(kept["complete"], true, "{kept}");
    // Three seconds ran, the recorder flushes every second: at least 1.5 s of 100 Hz ticks.
    let plans = kept["messages"]["plan"].as_u64().unwrap();
    assert!(plans >= 150, "{kept}");
    assert!(kept["metadata"]["run"]["dt_s"] == "0.01", "{kept}");
    // The official reader opens the salvaged file, summary and all, and decodes every message of
    // every channel (all ROS 2 types: the graph's topics, the 3D view and the log).
    let py = common::python();
    let out = Process::new(&py)
        .args([
            "-c",
            "import sys, json\n\
             from mcap.reader import make_reader\n\
             from mcap_ros2.decoder import DecoderFactory\n\
             r = make_reader(open(sys.argv[1], 'rb'), decoder_factories=[DecoderFactory()])\n\
             assert r.get_summary() is not None\n\
             n = {}\n\
             graph = [c.topic for c in r.get_summary().channels.values() if c.message_encoding == 'cdr']\n\
             for s, c, m, d in r.iter_decoded_messages(topics=graph):\n\
             \x20   n[c.topic] = n.get(c.topic, 0) + 1\n\
             print(json.dumps(n))",
            salvaged.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    common::assert_success(&out);
    let counts: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(counts["/plan"].as_u64(), Some(plans), "{counts}");
    assert!(counts["/scene"].as_u64() > Some(0), "{counts}");
    // And it is still a replayable recording.
    let out = hexapod(&["replay", salvaged.to_str().unwrap(), "--check", "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(out.status.success() && r["identical"] == true, "{r}");

    // The killed run left its work folder (and shared memory); the next run, on a prefix of
    // its own, sweeps them (the folder's owner is dead), and a run on the same prefix starts
    // cleanly and leaves nothing behind.
    let work = hexapod_launcher::work_dir::runs_dir()
        .unwrap()
        .join(&prefix);
    assert!(
        work.exists(),
        "the killed run's work folder {}",
        work.display()
    );
    let other = hexapod(&[
        "run",
        "--lockstep",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--ticks",
        "50",
        "--no-record",
        "--json",
    ]);
    common::assert_success(&other);
    let leftovers = || shm_files_of(&prefix);
    assert!(
        !work.exists(),
        "another run swept the dead run's work folder"
    );
    assert!(leftovers().is_empty(), "{:?}", leftovers());
    let out = hexapod(&[
        "run",
        "--lockstep",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--prefix",
        &prefix,
        "--ticks",
        "100",
        "--no-record",
        "--json",
    ]);
    common::assert_success(&out);
    assert!(leftovers().is_empty(), "{:?}", leftovers());

    // Not a recording at all: a clear error, no panic.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    for cmd in ["recover", "info"] {
        let mut args = vec![cmd, junk.to_str().unwrap()];
        if cmd == "recover" {
            args.extend(["-o", "/tmp/never-written.mcap"]);
        }
        let out = hexapod(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            !out.status.success() || text.contains("truncated"),
            "{cmd}: {text} {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every process of a run killed at once (SIGKILL: an out-of-memory kill, a power cut of the
/// onboard computer) leaves its iceoryx2 nodes dead and their services' segments in place. One
/// killed while it created a segment leaves that segment never sized: iceoryx2 waits without end
/// to open it, and the sweep of the next run hung on it (and so did every later run on the
/// machine). The next run sweeps such a run within seconds and leaves nothing of its prefix.
#[test]
fn a_run_killed_outright_is_swept_even_where_a_segment_was_cut_short() {
    let prefix = format!("hxkilled_{}_", std::process::id());
    let (mut launcher, children) = demo_running(&prefix, &["--no-record", "--headless"]);
    std::thread::sleep(Duration::from_secs(1));
    for &p in &children {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(p as i32),
            nix::sys::signal::Signal::SIGKILL,
        );
    }
    launcher.kill().unwrap();
    launcher.wait().unwrap();
    let cut_short = cut_short_dynamic_segments(&prefix);
    assert!(cut_short > 0, "the killed run left no service segment");

    let other = common::output_within(
        common::lockstep_walk(50).args(["--no-record", "--json"]),
        Duration::from_secs(120),
    );
    common::assert_success(&other);
    let work = hexapod_launcher::work_dir::runs_dir()
        .unwrap()
        .join(&prefix);
    assert!(!work.exists(), "the killed run's work folder was swept");
    let left = shm_files_of(&prefix);
    assert!(left.is_empty(), "{left:?}");
}
