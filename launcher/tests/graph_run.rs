//! End to end: `hexapod run --lockstep` on the default demo scenario with the real processes (sim on a pseudo-terminal, link,
//! planner, servo, input) in their own iceoryx2 prefix, recorded to MCAP and read back by the
//! official Python readers. Every topic has every tick with consecutive ticks and seqs, each
//! Plan names its Command and Feedback, each Joints its Plan, the vehicle walks and never tips,
//! and two lockstep runs give identical payloads apart from the timing fields, whatever wakes
//! the subscribers (the other tests run the default, iceoryx2's socket).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::workspace;

use common::python;

use std::path::Path;
use std::process::Command as Process;

/// The demo scenario's 90 s at 100 Hz.
const END_TICK: u64 = 9000;

fn run_once(record: &Path, extra: &[&str]) -> serde_json::Value {
    let hexapod = Path::new(env!("CARGO_BIN_EXE_hexapod"));
    let bins = hexapod.parent().unwrap();
    for s in [
        "hexapod-sim",
        "hexapod-link",
        "hexapod-planner",
        "hexapod-servo",
        "hexapod-input",
    ] {
        assert!(
            bins.join(s).exists(),
            "{s} is not built: run `cargo build --workspace --bins` (make test does)"
        );
    }
    let out = Process::new(hexapod)
        .current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--json",
            "--scenario",
            "configs/scenarios/demo.toml",
            "--record",
        ])
        .arg(record)
        .args(extra)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    common::assert_success(&out);
    serde_json::from_str(stdout.lines().last().unwrap()).unwrap()
}

fn check(py: &Path, record: &Path) -> serde_json::Value {
    let out = Process::new(py)
        .arg(workspace().join("scripts/check_run.py"))
        .arg(record)
        .arg(END_TICK.to_string())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    common::assert_success(&out);
    serde_json::from_str(&stdout).unwrap()
}

#[test]
fn the_graph_walks_in_lockstep_records_every_tick_and_is_deterministic() {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("graph-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let py = python();
    let shm = || -> std::collections::BTreeSet<String> {
        std::fs::read_dir("/dev/shm")
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("hexapod_"))
            .collect()
    };
    let before = shm();
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    let sa = run_once(&a, &["--wakeup", "futex", "--spin-us", "300"]);
    let sb = run_once(&b, &["--wakeup", "futex"]);
    for s in [&sa, &sb] {
        assert_eq!(s["faults"], serde_json::json!([]), "{s}");
        assert_eq!(s["tipped_over"], false);
        assert_eq!(s["ticks"], END_TICK);
    }
    let (ra, rb) = (check(&py, &a), check(&py, &b));
    assert_eq!(ra["problems"], serde_json::json!([]));
    for topic in ["command", "feedback", "plan", "joints", "truth", "status"] {
        assert_eq!(ra["counts"][topic], END_TICK, "{topic}: {}", ra["counts"]);
    }
    assert!(
        ra["walked_x_m"].as_f64().unwrap() > 0.1,
        "walked {}",
        ra["walked_x_m"]
    );
    assert_eq!(ra["tipped_over"], false);
    assert_eq!(
        ra["digests"], rb["digests"],
        "two lockstep runs differ (futex with a spin, futex)"
    );
    assert_eq!(
        (
            ra["link_dropped_frames"].as_u64(),
            ra["link_skipped_bytes"].as_u64()
        ),
        (Some(0), Some(0))
    );

    // Line noise on the wire before every 97th frame: each corrupted frame is dropped and
    // counted, the link resyncs on the next frame, and the run is otherwise the same (woken by
    // iceoryx2's semaphore trigger, the third wake-up).
    let c = dir.join("c.mcap");
    let sc = run_once(&c, &["--inject-line-noise", "97", "--wakeup", "semaphore"]);
    assert_eq!(sc["faults"], serde_json::json!([]), "{sc}");
    let rc = check(&py, &c);
    assert_eq!(rc["problems"], serde_json::json!([]));
    let noisy = END_TICK / 97;
    assert!(
        rc["link_dropped_frames"].as_u64().unwrap() >= noisy,
        "{rc}\n{sc}\n{}",
        c.display()
    );
    assert!(
        rc["link_skipped_bytes"].as_u64().unwrap() >= 8 * noisy,
        "{rc}"
    );
    for topic in ["command", "plan", "joints", "truth"] {
        assert_eq!(
            rc["digests"][topic], ra["digests"][topic],
            "{topic} changed under line noise"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // The runs cleaned their shared memory.
    let left: Vec<String> = shm().difference(&before).cloned().collect();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
}

/// The seed's Figure 5.30 maneuver (Individual Foot Control and Body Accommodation) through the
/// real process graph, judged from the recorded truth and plans.
#[test]
fn the_figure_5_30_maneuver_puts_both_front_feet_on_the_platform_through_the_graph() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("figure-5-30-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args([
            "run",
            "--lockstep",
            "--json",
            "--scenario",
            "configs/scenarios/figure-5-30.toml",
            "--record",
        ])
        .arg(&record)
        .output()
        .unwrap();
    common::assert_success(&out);
    let run = hexapod_recording::RecordedRun::load(&record).unwrap();
    let truth: Vec<hexapod_ipc_types::Truth> = run
        .topic(|s| match s {
            hexapod_recording::Sample::Truth(t) => Some(*t),
            _ => None,
        })
        .collect();
    assert!(truth.iter().all(|t| t.tipped_over == 0), "never tipped");
    let last = truth.last().unwrap();
    for i in [0, 1] {
        assert_eq!(last.contact[i], 1, "front foot {} stands", i + 1);
        let z = last.feet_world_m[i].z;
        assert!(
            (z - 0.1016).abs() < 0.01,
            "front foot {} on the platform: z {z}",
            i + 1
        );
        assert!(last.feet_world_m[i].x > 0.70);
    }
    for i in 2..6 {
        assert!(
            last.feet_world_m[i].z.abs() < 0.01,
            "foot {} on the ground",
            i + 1
        );
    }
    let moved = last.position_world_m.x - truth[0].position_world_m.x;
    assert!(moved > 0.15, "the body moved forward {moved} m");
    let plans: Vec<_> = run.plans().collect();
    // Body Accommodation acted while foot 1 and foot 2 were pushed past their reach circles.
    for leg in [1u8, 2] {
        let followed = plans
            .iter()
            .filter(|p| p.mode == b'F' && p.selected_leg == leg && p.body_linear_m_s.x > 0.0)
            .count();
        assert!(
            followed > 10,
            "the body followed foot {leg} ({followed} ticks)"
        );
    }
    // The body motion ended at a support foot's limit, with AT-LIMIT recorded.
    let at_limit = plans
        .iter()
        .filter(|p| {
            p.mode == b'L'
                && (0..6).any(|i| {
                    hexapod_planner::Warnings(p.warnings)
                        .has(hexapod_planner::Warnings::at_limit(i))
                })
        })
        .count();
    assert!(at_limit > 0, "AT-LIMIT was recorded");
    assert!(
        plans
            .iter()
            .all(|p| p.has_stability == 0 || p.static_margin_m > 0.0762)
    );
}
