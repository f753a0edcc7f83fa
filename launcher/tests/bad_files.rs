//! Broken inputs give errors, never panics: every config loader (vehicle, scenario, timeline,
//! graph file) and every recording reader (replay, profile, info, recover) is fed truncated and
//! corrupted versions of good files. A recording that still decodes is even replayed: corrupted
//! numbers (NaN, infinities) reach the planner and servo, which must not panic either. (This test
//! found that a flipped length field made the MCAP readers try to allocate exabytes and abort:
//! `recording::read_records` bounds every record and checks chunk CRCs first.)
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::workspace;

use std::path::Path;
use std::sync::OnceLock;

use hexapod_launcher::graph_config::GraphConfig;
use hexapod_launcher::replay::Recording;
use hexapod_recording::recording::RecordedRun;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Fixed, so CI runs the same cases every time (change it to explore others).
const SEED: u64 = 1985;

/// A way of breaking a file.
#[derive(Clone, Debug)]
enum Damage {
    /// Keep this fraction of it.
    Truncate(f64),
    /// XOR these bytes at these fractions of its length.
    Flip(Vec<(f64, u8)>),
    /// Replace the n-th number with this text.
    Number(usize, &'static str),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (0.0..1.0f64).prop_map(Damage::Truncate),
        prop::collection::vec((0.0..1.0f64, 1..=255u8), 1..8).prop_map(Damage::Flip),
        (
            0..200usize,
            prop::sample::select(vec!["nan", "inf", "-inf", "1e400", "-0", "\"x\"", "", "[]"])
        )
            .prop_map(|(n, t)| Damage::Number(n, t)),
    ]
}

fn apply(bytes: &[u8], d: &Damage) -> Vec<u8> {
    let at = |f: f64| ((bytes.len() as f64 * f) as usize).min(bytes.len().saturating_sub(1));
    match d {
        Damage::Truncate(f) => bytes[..at(*f)].to_vec(),
        Damage::Flip(flips) => {
            let mut b = bytes.to_vec();
            for (f, x) in flips {
                if !b.is_empty() {
                    let i = at(*f);
                    b[i] ^= x;
                }
            }
            b
        }
        Damage::Number(n, text) => {
            // The n-th run of digits (wrapping), replaced.
            let s = String::from_utf8_lossy(bytes).into_owned();
            let runs: Vec<(usize, usize)> = {
                let mut v = Vec::new();
                let mut start = None;
                for (i, c) in s.char_indices() {
                    match (c.is_ascii_digit() || c == '.', start) {
                        (true, None) => start = Some(i),
                        (false, Some(a)) => {
                            v.push((a, i));
                            start = None;
                        }
                        _ => {}
                    }
                }
                v
            };
            if runs.is_empty() {
                return bytes.to_vec();
            }
            let (a, b) = runs[n % runs.len()];
            format!("{}{}{}", &s[..a], text, &s[b..]).into_bytes()
        }
    }
}

const CONFIGS: [&str; 5] = [
    "configs/vehicles/osu-hexapod.toml",
    "configs/vehicles/asv.toml",
    "configs/scenarios/walk-short.toml",
    "configs/scenarios/rocks.toml",
    "configs/graph.toml",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, rng_seed: RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    #[test]
    fn config_loaders_never_panic(which in 0..CONFIGS.len(), d in damage()) {
        let path = workspace().join(CONFIGS[which]);
        let good = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&apply(&good, &d)).into_owned();
        let base = path.parent().unwrap();
        match which {
            0 | 1 => {
                if let Ok(v) = hexapod_vehicle::Vehicle::from_toml_str(&text, "damaged") {
                    // Whatever is accepted is a vehicle a controller can use.
                    let _ = format!("{v:?}");
                }
            }
            2 | 3 => {
                let _ = hexapod_sim::Scenario::from_toml_str(&text, "damaged", base);
                let _ = hexapod_input::Timeline::parse(&text, 0.01);
            }
            _ => {
                let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
                    .join(format!("bad-graph-{}", std::process::id()));
                std::fs::create_dir_all(&dir).unwrap();
                let p = dir.join("graph.toml");
                std::fs::write(&p, &text).unwrap();
                let _ = GraphConfig::load(&p);
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
    }
}

/// A short lockstep recording to break (made once).
fn small_recording() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("bad-files-{}.mcap", std::process::id()));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .current_dir(workspace())
            .args([
                "run",
                "--lockstep",
                "--scenario",
                "configs/scenarios/walk-short.toml",
                "--ticks",
                "120",
                "--record",
                path.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        common::assert_success(&out);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        bytes
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, rng_seed: RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    #[test]
    fn recording_readers_never_panic(d in damage()) {
        let bytes = apply(small_recording(), &d);
        // info and recover read record by record.
        let scan = hexapod_recording::recover::scan_bytes(&bytes);
        prop_assert!(scan.total() <= 10_000);
        // replay and profile stream it; the graph replay holds it in memory.
        let _ = hexapod_analysis::profile::profile_stream(&bytes[..], "damaged");
        let _ = hexapod_launcher::replay::check_stream(&bytes[..], "damaged");
        if let Ok(run) = RecordedRun::from_bytes(&bytes, "damaged")
            && let Ok(rec) = Recording::from_run(&run)
        {
            let _ = rec.check();
        }
    }
}

#[test]
fn the_undamaged_recording_passes_every_reader() {
    let bytes = small_recording();
    let scan = hexapod_recording::recover::scan_bytes(bytes);
    assert!(scan.complete && scan.messages["plan"] == 120, "{scan:?}");
    let run = RecordedRun::from_bytes(bytes, "small").unwrap();
    let p = hexapod_analysis::profile::profile_stream(bytes, "small").unwrap();
    assert_eq!(p.ticks, 120);
    let report = Recording::from_run(&run).unwrap().check().unwrap();
    assert!(report.divergence.is_none() && report.ticks == 120);
    let streamed = hexapod_launcher::replay::check_stream(bytes, "small").unwrap();
    assert_eq!(streamed, report, "the streamed check is the in-memory one");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, rng_seed: RngSeed::Fixed(SEED), ..ProptestConfig::default() })]

    /// Feedback that decodes but holds nonsense (a broken sensor, a corrupted frame that
    /// passed its CRC): the planner and servo run on, no panic.
    #[test]
    fn nonsense_feedback_never_panics_the_planner_or_servo(
        at in 0..120usize,
        field in 0..4usize,
        value in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 0.0]),
    ) {
        let mut run = RecordedRun::from_bytes(small_recording(), "small").unwrap();
        let mut seen = 0;
        for (_, s) in &mut run.samples {
            if let hexapod_recording::recording::Sample::Feedback(f) = s {
                if seen == at {
                    match field {
                        0 => f.joint_position[at % 6].q1 = value,
                        1 => f.joint_rate[at % 6].q2 = value,
                        2 => f.foot_force_body_n[at % 6].z = value,
                        _ => f.pitch_rad = value,
                    }
                }
                seen += 1;
            }
        }
        // Every tick from the damaged one on runs through a planner and the servo.
        let rec = Recording::from_run(&run).unwrap();
        let mut planner = hexapod_planner::Planner::new(rec.vehicle().clone());
        let params = hexapod_servo::ServoParams::default();
        for p in rec.plans() {
            let fb = rec.inputs().feedback(p.feedback_seq, p.stamp.tick).unwrap();
            let cmd = rec.inputs().command(p.command_seq, p.stamp.tick).unwrap();
            let plan = planner.step(
                &hexapod_planner::ipc::measured(fb),
                &hexapod_planner::ipc::command(cmd),
                rec.dt_s(),
            );
            let msg = hexapod_planner::ipc::plan(&plan, p.stamp, p.command_seq, p.feedback_seq);
            let out = hexapod_servo::servo(
                rec.vehicle(),
                &params,
                &hexapod_servo::ipc::joint_positions(fb),
                &hexapod_servo::ipc::targets(&msg),
                true,
            );
            let joints = hexapod_servo::ipc::joints(&out, p.stamp, p.stamp.seq, p.feedback_seq, true);
            // What goes to the wire is a drive code, and the rates behind it are numbers.
            for leg in joints.joint_rate {
                prop_assert!(leg.q0.is_finite() && leg.q1.is_finite() && leg.q2.is_finite(), "{joints:?}");
            }
        }
    }
}

/// Something that is not an MCAP file at all is an error for `info` and `recover` (exit 1),
/// not "0 messages, truncated".
#[test]
fn a_file_that_is_not_a_recording_is_an_error() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("random-{}.mcap", std::process::id()));
    // Deterministic junk: no MCAP magic at its start.
    let junk: Vec<u8> = (0..5000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(&path, &junk).unwrap();
    for args in [
        vec!["info", path.to_str().unwrap()],
        vec!["recover", path.to_str().unwrap(), "-o", "/dev/null"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("not an MCAP recording"),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    std::fs::remove_file(&path).unwrap();
}

/// The top-level records of an MCAP file up to its data end: (opcode, offset, length).
fn top_level(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let op = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push((op, pos, len));
        if op == 0x0F {
            break;
        }
        pos += 9 + len;
    }
    out
}

/// `recover` of `bytes`: the salvaged file's plans (read by the mcap crate's own reader), its
/// attachments, and what the salvage reported.
fn salvage(bytes: &[u8], tag: &str) -> (usize, Vec<String>, serde_json::Value) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let damaged = dir.join(format!("damaged-{tag}-{}.mcap", std::process::id()));
    let salvaged = dir.join(format!("salvaged-{tag}-{}.mcap", std::process::id()));
    std::fs::write(&damaged, bytes).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .arg("recover")
        .arg(&damaged)
        .arg("-o")
        .arg(&salvaged)
        .arg("--json")
        .output()
        .unwrap();
    common::assert_success(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let kept = std::fs::read(&salvaged).unwrap();
    let plans = common::decoded::<hexapod_ipc_types::Plan>(&kept, "plan").len();
    let summary = mcap::Summary::read(&kept).unwrap().unwrap();
    let attachments = summary
        .attachment_indexes
        .iter()
        .map(|a| a.name.clone())
        .collect();
    for f in [damaged, salvaged] {
        std::fs::remove_file(f).unwrap();
    }
    (plans, attachments, report)
}

/// One flipped bit in a chunk loses that chunk's messages and no others; one in an attachment
/// loses the attachment; a damaged record header is skipped to the next good record. The
/// salvage goes on past each, and says what it skipped.
#[test]
fn recover_salvages_around_a_damaged_chunk_attachment_or_header() {
    let golden = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../recordings/golden/walk-short.mcap"),
    )
    .unwrap();
    let all = common::decoded::<hexapod_ipc_types::Plan>(&golden, "plan").len();
    let records = top_level(&golden);
    let chunks: Vec<_> = records.iter().filter(|r| r.0 == 0x06).collect();
    assert!(chunks.len() >= 6, "{} chunks", chunks.len());
    // The plans in each chunk: from the message indexes the mcap crate reads.
    let summary = mcap::Summary::read(&golden).unwrap().unwrap();
    let plan_channel = summary
        .channels
        .values()
        .find(|c| hexapod_ipc_types::topics::graph_name(&c.topic) == "plan")
        .unwrap()
        .id;
    let in_chunk = |offset: usize| -> usize {
        let index = summary
            .chunk_indexes
            .iter()
            .find(|c| c.chunk_start_offset as usize == offset)
            .unwrap();
        summary
            .read_message_indexes(&golden, index)
            .unwrap()
            .iter()
            .filter(|(c, _)| c.id == plan_channel)
            .map(|(_, m)| m.len())
            .sum()
    };
    let victim = chunks[3];
    let lost = in_chunk(victim.1);
    assert!(lost > 0);

    // A bit in the middle of a chunk's compressed data.
    let mut bytes = golden.clone();
    bytes[victim.1 + 9 + victim.2 / 2] ^= 0x10;
    let (plans, attachments, report) = salvage(&bytes, "chunk");
    assert_eq!(plans, all - lost, "{report}");
    assert!(attachments.contains(&"vehicle.toml".to_owned()));
    let damaged = report["damaged"].to_string();
    assert!(
        damaged.contains(&format!("chunk at byte {}", victim.1)),
        "{report}"
    );

    // A bit in the vehicle file's attachment.
    let attachment = records
        .iter()
        .find(|r| {
            r.0 == 0x09
                && golden[r.1..r.1 + 9 + r.2]
                    .windows(12)
                    .any(|w| w == b"vehicle.toml")
        })
        .unwrap();
    let mut bytes = golden.clone();
    bytes[attachment.1 + 9 + attachment.2 - 40] ^= 0x01;
    let (plans, attachments, report) = salvage(&bytes, "attachment");
    assert_eq!(plans, all, "{report}");
    assert!(
        !attachments.contains(&"vehicle.toml".to_owned()),
        "{attachments:?}"
    );
    assert!(
        attachments.contains(&"scenario.toml".to_owned()),
        "{attachments:?}"
    );
    assert!(
        report["damaged"].to_string().contains("attachment at byte"),
        "{report}"
    );

    // A chunk's length destroyed: the walk resynchronises at the next record.
    let mut bytes = golden.clone();
    bytes[victim.1 + 1..victim.1 + 9].copy_from_slice(&[0xEE; 8]);
    let (plans, _, report) = salvage(&bytes, "header");
    assert_eq!(plans, all - lost, "{report}");
    assert!(
        report["damaged"].to_string().contains("a damaged header"),
        "{report}"
    );
}

/// `hexapod run` with no scenario anywhere, outside the repository: the error says where it
/// looked for the default and what to give instead (it used to be a bare "No such file").
#[test]
fn a_run_without_a_scenario_outside_the_repository_says_where_it_looked() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-scenario-here");
    std::fs::create_dir_all(&dir).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(&dir)
        .args(["run", "--lockstep", "--headless"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("configs/scenarios/demo.toml is not under the current directory"),
        "{err}"
    );
    assert!(err.contains("--scenario FILE"), "{err}");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
}
