//! Real-time mode (`hexapod run --rt`): the control services enter SCHED_FIFO at their
//! priorities (link above planner above servo above the simulated vehicle) with their memory
//! locked, and say so in the recorded log; without the permission the run stops before
//! anything starts, naming the capability and the limit to raise.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command;

fn repo() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_control_services_run_on_sched_fifo_in_priority_order() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("rt.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .args([
            "run",
            "--lockstep",
            "--rt",
            "--ticks",
            "200",
            "--json",
            "--log-level",
            "info",
        ])
        .args([
            "--scenario",
            "configs/scenarios/walk-short.toml",
            "--record",
        ])
        .arg(&record)
        .output()
        .unwrap();
    if !out.status.success() && String::from_utf8_lossy(&out.stderr).contains("CAP_SYS_NICE") {
        println!(
            "no real-time permission here: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return;
    }
    common::assert_success(&out);
    let mut lines = Vec::new();
    hexapod_recording::recording::each_message(
        &record,
        hexapod_launcher::service_log::LOG_TOPIC,
        |data| {
            if let Some(l) = hexapod_foxglove::ros_std::read_log(data)
                && l.msg.contains("SCHED_FIFO")
            {
                lines.push((l.name, l.msg));
            }
        },
    )
    .unwrap();
    let priority = |service: &str| {
        let (_, m) = lines
            .iter()
            .find(|(n, _)| n == service)
            .unwrap_or_else(|| panic!("{service}: {lines:?}"));
        let p: u8 = m
            .split("SCHED_FIFO ")
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(m.contains("memory locked"), "{m}");
        p
    };
    let (link, planner, servo, sim) = (
        priority("hexapod-link"),
        priority("hexapod-planner"),
        priority("hexapod-servo"),
        priority("hexapod-sim"),
    );
    assert!(
        link > planner && planner > servo && servo > sim,
        "{lines:?}"
    );
    assert!(
        !lines
            .iter()
            .any(|(n, _)| n == "hexapod-input" || n == "hexapod-display"),
        "the input and the console stay on normal scheduling: {lines:?}"
    );
}

#[test]
fn without_the_permission_the_run_stops_and_names_what_to_grant() {
    let root = nix::unistd::geteuid().is_root();
    let setpriv = Path::new("/usr/bin/setpriv");
    if !root || !setpriv.exists() {
        println!("needs root and setpriv to drop the permission: skipped");
        return;
    }
    // As nobody, with no capabilities: SCHED_FIFO is refused.
    let out = Command::new(setpriv)
        .args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            "--inh-caps=-all",
            "--bounding-set=-all",
        ])
        .arg(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .args(["run", "--lockstep", "--rt", "--ticks", "10", "--no-record"])
        .args(["--prefix", &format!("rtdeny{}", std::process::id())])
        .args(["--scenario", "configs/scenarios/walk-short.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("SCHED_FIFO") && err.contains("CAP_SYS_NICE") && err.contains("LimitRTPRIO"),
        "{err}"
    );
}

/// A spinning wake-up under SCHED_FIFO would starve the lower priorities on the control CPU:
/// refused with the setting to change.
#[test]
fn real_time_mode_refuses_a_spinning_wake_up() {
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .args(["run", "--lockstep", "--rt", "--ticks", "10", "--no-record"])
        .args(["--wakeup", "futex", "--spin-us", "2000"])
        .args(["--scenario", "configs/scenarios/walk-short.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("spin_us") && err.contains("starve"), "{err}");
}

/// `--idle-poll`: while the graph runs in real time, the launcher keeps the control CPU awake
/// with one thread there at SCHED_IDLE (none elsewhere), and the run is whole; with a spin it
/// is refused, since a spinning service never sleeps.
#[test]
fn the_idle_poller_keeps_the_control_cpu_awake_at_idle_policy() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("idle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let graph = dir.join("graph.toml");
    std::fs::write(&graph, "[scheduling]\nsplit = true\n").unwrap();
    let control = hexapod_runtime::graph::online_cpus() - 1;
    let mut child = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .arg("run")
        .arg("--config")
        .arg(&graph)
        .args(["--ticks", "1500", "--dt", "0.001", "--json", "--no-record"])
        .args(["--wakeup", "futex", "--idle-poll", "--headless"])
        .args(["--prefix", &format!("idle{}", std::process::id())])
        .args(["--scenario", "configs/scenarios/walk-short.toml"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The launcher's threads named idle-poll-N, with their policy (sched(7): SCHED_IDLE is 5).
    let pollers = |pid: u32| -> Vec<(String, String)> {
        let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
            return Vec::new();
        };
        tasks
            .filter_map(|t| {
                let dir = t.ok()?.path();
                let comm = std::fs::read_to_string(dir.join("comm")).ok()?;
                let comm = comm.trim();
                if !comm.starts_with("idle-poll") {
                    return None;
                }
                let sched = std::fs::read_to_string(dir.join("sched")).ok()?;
                let policy = sched.lines().find(|l| l.starts_with("policy"))?;
                Some((comm.to_owned(), policy.split(':').nth(1)?.trim().to_owned()))
            })
            .collect()
    };
    let mut seen = Vec::new();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    // (A poller is named as it starts and lowers its policy a moment later.)
    while !seen.iter().any(|(_, policy)| policy == "5")
        && std::time::Instant::now() < until
        && child.try_wait().unwrap().is_none()
    {
        seen = pollers(child.id());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    common::assert_success(&out);
    assert_eq!(
        seen,
        [(format!("idle-poll-{control}"), "5".to_owned())],
        "one poller, on the control CPU, at SCHED_IDLE"
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["ticks"], 1500, "{s}");
    assert!(s["faults"].as_array().unwrap().is_empty(), "{s}");
    let refused = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .args(["run", "--ticks", "10", "--no-record", "--idle-poll"])
        .args(["--wakeup", "futex", "--spin-us", "100"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{err}");
    assert!(err.contains("idle poller") && err.contains("spin"), "{err}");
    // Nor without CPUs given to the control path: there is nothing to keep awake.
    let unplaced = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(repo())
        .args(["run", "--ticks", "10", "--no-record", "--idle-poll"])
        .args(["--wakeup", "futex", "--headless"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&unplaced.stderr);
    assert!(!unplaced.status.success(), "{err}");
    assert!(err.contains("split = true"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
