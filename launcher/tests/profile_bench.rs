//! `hexapod profile` reads a recording's stamps back into per-stage latency and deadline
//! misses; `hexapod bench` runs its measurements, every wake-up side by side, and reports them (the numbers are
//! benchmarks, reported in the closing note, not asserted here).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;
use std::process::Command as Process;

fn hexapod(args: &[&str]) -> (std::process::ExitStatus, String, String) {
    let out = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(args)
        .output()
        .unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn profile_of_a_golden_recording_and_its_histograms() {
    let tmp =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("profile-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let png = tmp.join("profile.png");
    let (ok, out, err) = hexapod(&[
        "profile",
        "recordings/golden/walk-short.mcap",
        "--json",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(ok.success(), "{err}");
    let p: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(p["ticks"], 3000);
    assert_eq!(p["mode"], "lockstep");
    assert_eq!(p["dt_s"], 0.01);
    // Lockstep at 100 Hz: every tick's drives were at the link long before the next period.
    assert_eq!(p["deadline_misses"], 0, "{p}");
    for stage in [
        "feedback_to_plan",
        "plan_to_joints",
        "joints_to_link",
        "feedback_to_joints",
        "period_jitter",
    ] {
        let s = &p["stages"][stage];
        let q = |k: &str| s[k].as_f64().unwrap();
        assert!(s["count"].as_u64().unwrap() >= 2999, "{stage}: {s}");
        assert!(
            0.0 <= q("p50") && q("p50") <= q("p90") && q("p90") <= q("p99"),
            "{stage}: {s}"
        );
        assert!(
            q("p99") <= q("p999") && q("p999") <= q("max"),
            "{stage}: {s}"
        );
    }
    // The whole path is at least as long as each of its stages.
    let p50 = |stage: &str| p["stages"][stage]["p50"].as_f64().unwrap();
    assert!(p50("feedback_to_joints") >= p50("feedback_to_plan"));
    assert!(p50("feedback_to_joints") >= p50("joints_to_link"));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // The text form.
    let (ok, out, _) = hexapod(&["profile", "recordings/golden/walk-short.mcap"]);
    assert!(
        ok.success() && out.contains("feedback_to_joints") && out.contains("deadline misses 0")
    );
    // Truncated, missing, or a bad plot name: clear errors.
    let full = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../recordings/golden/walk-short.mcap"),
    )
    .unwrap();
    let cut = tmp.join("cut.mcap");
    std::fs::write(&cut, &full[..full.len() / 3]).unwrap();
    for (args, expect) in [
        (vec!["profile", cut.to_str().unwrap()], "cut.mcap"),
        (vec!["profile", "no/such.mcap"], "no/such.mcap"),
        (
            vec![
                "profile",
                "recordings/golden/walk-short.mcap",
                "--plot",
                "x.gif",
            ],
            "x.gif",
        ),
    ] {
        let (ok, _, err) = hexapod(&args);
        assert!(
            !ok.success() && err.contains(expect) && !err.contains("panicked"),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn bench_reports_the_floor_and_the_graph() {
    let record =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bench-{}.mcap", std::process::id()));
    let (ok, out, err) = hexapod(&[
        "bench",
        "--rate",
        "500",
        "--ticks",
        "300",
        "--record",
        record.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok.success(), "{err}");
    let r: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(r["ticks"], 300);
    for key in [
        "raw_hop_p50_us",
        "raw_hop_p99_us",
        "e2e_p50_us",
        "e2e_p99_us",
        "ratio_p50",
        "ratio_p99",
        "e2e_unrecorded_p50_us",
        "e2e_unpinned_p50_us",
    ] {
        let v = r[key].as_f64().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v > 0.0, "{key}: {r}");
    }
    assert!(r["deadline_misses"].is_u64(), "{r}");
    // Every miss is the machine's or the stack's, and the probe's stalls are counted.
    let misses = r["deadline_misses"].as_u64().unwrap();
    assert!(r["machine_stalls"].is_u64(), "{r}");
    assert!(r["stack_misses"].as_u64().unwrap() <= misses, "{r}");
    let unprobed = r["e2e_unprobed_p50_us"].as_f64().unwrap_or(f64::NAN);
    assert!(unprobed.is_finite() && unprobed > 0.0, "{r}");
    // The path stage by stage, in path order; each step inside its process is shorter than
    // the hop-and-step it ends.
    let stages: Vec<&str> = r["breakdown"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["stage"].as_str().unwrap())
        .collect();
    assert_eq!(
        stages,
        [
            "feedback_to_plan",
            "planner_step",
            "plan_to_joints",
            "servo_step",
            "joints_to_link"
        ]
    );
    let b = |i: usize, k: &str| r["breakdown"][i][k].as_f64().unwrap();
    for i in 0..5 {
        assert!(
            b(i, "p50_us") > 0.0 && b(i, "p50_us") <= b(i, "p99_us"),
            "{r}"
        );
    }
    assert!(
        b(1, "p50_us") < b(0, "p50_us"),
        "planner step within its stage: {r}"
    );
    assert!(
        b(3, "p50_us") < b(2, "p50_us"),
        "servo step within its stage: {r}"
    );
    // The recorded run's own steps, replayed warm in one process: every planned tick (a
    // real-time planner on a loaded machine skips a backlog, so not quite every tick), each
    // ratio the graph's step over the replayed one.
    let replayed = &r["steps_replayed"];
    let count = replayed["count"].as_u64().unwrap();
    assert!((150..=300).contains(&count), "{replayed}");
    for (step, stage) in [("planner", 1), ("servo", 3)] {
        let warm = replayed[format!("{step}_p50_us")].as_f64().unwrap();
        let ratio = replayed[format!("{step}_graph_ratio_p50")]
            .as_f64()
            .unwrap();
        assert!(warm > 0.0 && warm <= replayed[format!("{step}_p99_us")].as_f64().unwrap());
        assert!(
            (ratio - b(stage, "p50_us") / warm).abs() < 1e-9,
            "{replayed}"
        );
    }
    // The in-process driver's line: the same tasks' path of a tick in one process, beside the
    // graph's from the same run; the difference is what the process boundary costs.
    let path = |k: &str| replayed[k].as_f64().unwrap();
    assert!(
        path("in_process_path_p50_us") > 0.0
            && path("in_process_path_p50_us") <= path("in_process_path_p99_us"),
        "{replayed}"
    );
    assert!(
        path("in_process_path_p50_us") >= 0.9 * (replayed["planner_p50_us"].as_f64().unwrap()),
        "the path holds the planner's step: {replayed}"
    );
    assert_eq!(path("graph_path_p50_us"), r["e2e_p50_us"].as_f64().unwrap());
    assert!(
        (path("process_boundary_p50_us")
            - (path("graph_path_p50_us") - path("in_process_path_p50_us")))
        .abs()
            < 1e-9
    );
    let ratio = r["e2e_p50_us"].as_f64().unwrap() / r["raw_hop_p50_us"].as_f64().unwrap();
    assert!((ratio - r["ratio_p50"].as_f64().unwrap()).abs() < 1e-9);
    // The wake-ups side by side, the measured one first (by default the futex with the idle
    // poller), each against its own floor; the spin is of two 2 ms periods.
    assert_eq!(r["label"], "futex+idle poll", "{r}");
    let labels: Vec<&str> = r["wakeups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        [
            "futex+idle poll",
            "futex",
            "futex+spin 4000 us",
            "semaphore",
            "socket"
        ]
    );
    for w in r["wakeups"].as_array().unwrap() {
        for key in ["raw_hop_p50_us", "e2e_p50_us", "ratio_p50", "ratio_p99"] {
            let v = w[key].as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v > 0.0, "{key}: {w}");
        }
        let ratio = w["e2e_p50_us"].as_f64().unwrap() / w["raw_hop_p50_us"].as_f64().unwrap();
        assert!(
            (ratio - w["ratio_p50"].as_f64().unwrap()).abs() < 1e-9,
            "{w}"
        );
    }
    assert_eq!(r["wakeups"][0]["e2e_p50_us"], r["e2e_p50_us"]);
    let socket_floor = r["wakeups"][4]["raw_hop_p50_us"].as_f64().unwrap();
    let vs_socket = r["e2e_p50_us"].as_f64().unwrap() / socket_floor;
    assert!((vs_socket - r["ratio_p50_socket_floor"].as_f64().unwrap()).abs() < 1e-9);
    // The recorded run is a recording profile can read.
    let (ok, out, err) = hexapod(&["profile", record.to_str().unwrap(), "--json"]);
    assert!(ok.success(), "{err}");
    let p: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(p["mode"], "real-time");
    assert_eq!(p["ticks"], 300);
    // The recording has the probe's events: the misses divide the same way read back.
    assert_eq!(p["probed"], true, "{p}");
    assert_eq!(
        p["stack_misses"].as_u64().unwrap() + p["stalled_misses"].as_u64().unwrap(),
        p["deadline_misses"].as_u64().unwrap(),
        "{p}"
    );
    // Every plan carries the planner's step time, every Joints the servo's.
    let count = |stage: &str| p["stages"][stage]["count"].as_u64().unwrap();
    assert!(count("planner_step") > 0, "{p}");
    assert_eq!(count("planner_step"), count("feedback_to_plan"), "{p}");
    assert_eq!(count("servo_step"), count("plan_to_joints"), "{p}");
    std::fs::remove_file(&record).unwrap();
    for bad in [["--rate", "0"], ["--ticks", "5"]] {
        let (ok, _, err) = hexapod(&["bench", bad[0], bad[1]]);
        assert!(!ok.success() && err.contains(bad[0]), "{err}");
    }
    let (ok, _, err) = hexapod(&["bench", "--wakeup", "socket", "--spin-us", "10"]);
    assert!(!ok.success() && err.contains("futex"), "{err}");
    let (ok, _, err) = hexapod(&["bench", "--wakeup", "spin"]);
    assert!(
        !ok.success() && err.contains("futex, semaphore, socket"),
        "{err}"
    );
}
