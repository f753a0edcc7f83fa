//! No run loses another's recording, and bad run settings are refused before anything starts:
//! two runs on one explicit path (the second is refused while the first exists, and takes it
//! with --overwrite), a failed start-up (a bad operator file) that leaves the previous recording
//! at its path as it was, default names that never collide with a `latest.mcap` link to the
//! newest, `--record` onto the scenario itself, and `--dt` values that are not a tick.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::workspace;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short lockstep run of walk-short (2 s), recorded to `record` with `extra` flags.
fn run(record: Option<&Path>, extra: &[&str], cwd: &Path) -> Output {
    run_ticks(record, 200, extra, cwd)
}

/// A lockstep run of `ticks` of walk-short.
fn run_ticks(record: Option<&Path>, ticks: u64, extra: &[&str], cwd: &Path) -> Output {
    let ws = workspace();
    let mut c = Command::new(env!("CARGO_BIN_EXE_hexapod"));
    c.current_dir(cwd).args([
        "run",
        "--lockstep",
        "--json",
        "--ticks",
        &ticks.to_string(),
        "--scenario",
    ]);
    c.arg(ws.join("configs/scenarios/walk-short.toml"));
    if let Some(r) = record {
        c.arg("--record").arg(r);
    }
    c.args(extra).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn an_existing_recording_is_never_overwritten_unasked_nor_lost_by_a_failed_start() {
    let d = dir("nothing-lost");
    let path = d.join("run.mcap");
    let first = run(Some(&path), &[], &d);
    common::assert_success(&first);
    let before = std::fs::read(&path).unwrap();
    // The same path again: refused, with the reason, and the first recording untouched.
    let second = run(Some(&path), &[], &d);
    assert!(!second.status.success());
    assert!(stderr(&second).contains("exists"), "{}", stderr(&second));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    // A start-up that fails (a bad operator file) with --overwrite: the previous recording
    // stays as it was, and no partial file is left.
    let bad = d.join("operator.toml");
    std::fs::write(&bad, "assignment = 7\n").unwrap();
    let failed = run(
        Some(&path),
        &["--overwrite", "--operator", bad.to_str().unwrap()],
        &d,
    );
    assert!(!failed.status.success(), "{}", stderr(&failed));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".partial") || n.ends_with(".lock"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // With --overwrite the run replaces it, and the recording reads back.
    let third = run(Some(&path), &["--overwrite"], &d);
    common::assert_success(&third);
    assert!(hexapod_recording::RecordedRun::load(&path).is_ok());
    // The scenario itself is never a recording.
    let scenario = d.join("s.toml");
    let vehicle = workspace().join("configs/vehicles/osu-hexapod.toml");
    std::fs::write(
        &scenario,
        format!("vehicle = {:?}\n", vehicle.display().to_string()),
    )
    .unwrap();
    let onto = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--ticks",
            "10",
            "--overwrite",
            "--scenario",
        ])
        .arg(&scenario)
        .arg("--record")
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(!onto.status.success());
    assert!(
        stderr(&onto).contains("one of the run's inputs"),
        "{}",
        stderr(&onto)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn default_recordings_have_names_of_their_own_and_latest_links_the_newest() {
    let d = dir("default-names");
    let a = run(None, &[], &d);
    common::assert_success(&a);
    let b = run(None, &[], &d);
    common::assert_success(&b);
    let recorded = |out: &Output| -> PathBuf {
        let s = String::from_utf8_lossy(&out.stdout);
        let v: serde_json::Value = serde_json::from_str(s.lines().last().unwrap()).unwrap();
        d.join(v["recording"].as_str().unwrap())
    };
    let (ra, rb) = (recorded(&a), recorded(&b));
    assert_ne!(ra, rb);
    assert!(ra.exists() && rb.exists());
    assert!(
        ra.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("walk-short-lockstep-")
    );
    let latest = d.join("recordings/runs/latest.mcap");
    assert_eq!(
        std::fs::read_link(&latest).unwrap(),
        PathBuf::from(rb.file_name().unwrap())
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_tick_period_that_is_not_a_tick_is_refused() {
    for dt in ["0", "1e-9", "NaN", "inf", "-0.01"] {
        let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .current_dir(workspace())
            .args(["run", "--lockstep", "--no-record", "--scenario"])
            .arg("configs/scenarios/walk-short.toml")
            .arg(format!("--dt={dt}"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "--dt {dt}");
        assert!(stderr(&out).contains("--dt"), "{}", stderr(&out));
    }
}

/// A small file system (a tmpfs of 600 kB) that fills during the run, unmounted at the end.
struct SmallDisk(PathBuf);

impl SmallDisk {
    /// `None` where this machine cannot mount one (not root): the test says so and passes.
    fn mount(name: &str) -> Option<SmallDisk> {
        let d = dir(name);
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=600k", "tmpfs"])
            .arg(&d)
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(SmallDisk(d))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn a_full_disk_stops_the_recorder_not_the_vehicle() {
    let Some(disk) = SmallDisk::mount("full-disk") else {
        println!("skipped: cannot mount a small tmpfs here (needs root)");
        return;
    };
    let path = disk.0.join("run.mcap");
    let out = run_ticks(Some(&path), 3000, &[], &workspace());
    // A run that lost recording data is no success, though control went on.
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the recording is lost from tick"),
        "{}",
        stderr(&out)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(s.lines().last().unwrap()).unwrap();
    // Control went on to the end; the summary says from when the recording is lost.
    assert_eq!(v["ticks"], 3000, "{v}");
    assert_eq!(v["tipped_over"], false);
    let lost = v["recording_lost_from_tick"]
        .as_u64()
        .expect("the loss is reported");
    assert!(lost > 0 && lost < 3000, "{v}");
    assert!(v["messages"].as_u64().unwrap() > 0, "{v}");
    // What was written is at the path, and salvages.
    let salvaged = Path::new(env!("CARGO_TARGET_TMPDIR")).join("salvaged-full-disk.mcap");
    let _ = std::fs::remove_file(&salvaged);
    let rec = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["recover", "--json"])
        .arg(&path)
        .arg("-o")
        .arg(&salvaged)
        .output()
        .unwrap();
    common::assert_success(&rec);
    let kept: serde_json::Value = serde_json::from_slice(&rec.stdout).unwrap();
    assert!(kept["total"].as_u64().unwrap() > 1000, "{kept}");
    // With on_error = "stop" the run ends with a fault instead.
    std::fs::remove_file(&path).unwrap();
    let config = Path::new(env!("CARGO_TARGET_TMPDIR")).join("graph-stop-on-error.toml");
    std::fs::write(&config, "[recording]\non_error = \"stop\"\n").unwrap();
    let stop = run_ticks(
        Some(&path),
        3000,
        &["--config", config.to_str().unwrap()],
        &workspace(),
    );
    assert!(!stop.status.success());
    assert!(
        stderr(&stop).contains("recorder failed"),
        "{}",
        stderr(&stop)
    );
}

/// A vehicle that tips over (here at once: the simulator takes any change of tilt, as Normalize
/// Body levels the body on an incline, for a fall) is no successful run: the summary says so,
/// and the exit status is 1.
#[test]
fn a_run_whose_vehicle_tips_over_exits_1() {
    let d = dir("tipped");
    let scenario = d.join("tipped.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"tipped\"\nvehicle = \"{}\"\nduration_s = 1.0\n\
             [terrain.base]\nkind = \"incline\"\nslope_rad = 0.1\n\
             [sim]\nmax_tilt_step_rad = 1e-9\n[[inputs]]\nat_s = 0.0\nmode = \"N\"\n",
            workspace()
                .join("configs/vehicles/osu-hexapod.toml")
                .display()
        ),
    )
    .unwrap();
    let record = d.join("tipped.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["run", "--lockstep", "--json", "--scenario"])
        .arg(&scenario)
        .arg("--record")
        .arg(&record)
        .current_dir(workspace())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the vehicle tipped over (at tick"),
        "{}",
        stderr(&out)
    );
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(summary["tipped_over"], true, "{summary}");
    assert!(record.exists(), "the recording of a failed run is kept");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A serial device that is not there is named, before anything starts.
#[test]
fn a_missing_serial_device_is_named() {
    let d = dir("device");
    let graph = d.join("graph.toml");
    std::fs::write(&graph, "[link]\ndevice = \"/dev/hexapod-no-such-line\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["run", "--lockstep", "--no-record", "--config"])
        .arg(&graph)
        .args(["--scenario", "configs/scenarios/stand-4s.toml"])
        .current_dir(workspace())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("serial device /dev/hexapod-no-such-line: no such device"),
        "{}",
        stderr(&out)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// `--split-mb` (`[recording] split_mb`): the recording is a series of complete files, each
/// with the run's metadata and configs, and every tool reads the series as one recording. A run
/// that replaces it with --overwrite takes its later parts away too.
#[test]
fn a_split_recording_is_a_series_of_complete_files_read_as_one() {
    let d = dir("split");
    let record = d.join("run.mcap");
    let hexapod = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .args(args)
            .current_dir(workspace())
            .output()
            .unwrap();
        common::assert_success(&out);
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        // The whole output (info's JSON spans lines), or its last line (run's summary).
        serde_json::from_str::<serde_json::Value>(&text)
            .or_else(|_| serde_json::from_str(text.lines().last().unwrap_or_default()))
            .unwrap_or_else(|e| panic!("{e}: {text}"))
    };
    let file = record.to_str().unwrap();
    let summary = hexapod(&[
        "run",
        "--lockstep",
        "--json",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--record",
        file,
        "--split-mb",
        "1",
    ]);
    // The walk with its 3D view is about 2.5 MB: three parts of about 1 MB.
    let parts = summary["recording_parts"].as_u64().unwrap();
    assert!(parts >= 2, "{summary}");
    let second = hexapod_recording::series::part_path(&record, 1);
    let all: Vec<std::path::PathBuf> = (0..parts as u32)
        .map(|k| hexapod_recording::series::part_path(&record, k))
        .collect();
    let mut plans = 0;
    for part in &all {
        let bytes = std::fs::read(part).unwrap();
        // Each part is a complete MCAP file of its own, configs and all.
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        let names: Vec<&str> = s
            .attachment_indexes
            .iter()
            .map(|a| a.name.as_str())
            .collect();
        assert!(
            names.contains(&"vehicle.toml"),
            "{}: {names:?}",
            part.display()
        );
        plans += common::decoded::<hexapod_ipc_types::Plan>(&bytes, "plan").len();
    }
    assert_eq!(plans, 3000);
    let info = hexapod(&["info", file, "--json"]);
    assert_eq!(
        (info["parts"].as_u64(), info["complete"].as_bool()),
        (Some(parts), Some(true)),
        "{info}"
    );
    assert_eq!(info["messages"]["plan"], 3000, "{info}");
    let replay = hexapod(&["replay", file, "--check", "--json"]);
    assert_eq!(
        (replay["identical"].as_bool(), replay["ticks"].as_u64()),
        (Some(true), Some(3000)),
        "{replay}"
    );
    let profile = hexapod(&["profile", file, "--json"]);
    assert_eq!(profile["ticks"], 3000, "{profile}");
    // Replaced by a run of one file: no part of the old series is left to be read with it.
    hexapod(&[
        "run",
        "--lockstep",
        "--json",
        "--scenario",
        "configs/scenarios/walk-short.toml",
        "--ticks",
        "200",
        "--record",
        file,
        "--overwrite",
    ]);
    assert!(all[1..].iter().all(|p| !p.exists()), "no old part is left");
    assert!(!second.exists());
    let info = hexapod(&["info", file, "--json"]);
    assert_eq!(info["parts"], 1, "{info}");
    assert_eq!(info["messages"]["plan"], 200, "{info}");
    std::fs::remove_dir_all(&d).unwrap();
}
