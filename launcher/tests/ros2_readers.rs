//! Every kind of recording the stack writes is a ROS 2 recording, read by code we did not write:
//! `rosbags` (PyPI, the ROS 2 bag library) lists every channel and deserializes every message,
//! the standard types also with its own ROS 2 Humble type store; the official Python readers
//! (`mcap`, `mcap-ros2-support`) decode every message too; the official `mcap` crate finds
//! nothing in the file but ROS 2 channels under the `ros2` profile. And a series kept within a
//! disk budget stays within it, saying what it rotated away.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::{Path, PathBuf};

use common::{assert_success, fresh_dir, hexapod, lockstep_walk, workspace};

/// rosbags' view of the files, with the official readers' count of decoded messages beside.
fn rosbags(files: &[PathBuf]) -> serde_json::Value {
    let mut r = common::rosbags(files);
    r["official_decoded"] = official_decoded(files).into();
    r
}

/// A lockstep walk of `ticks`, recorded to `record`, with `extra` flags.
fn walk(tag: &str, ticks: u64, record: &Path, extra: &[&str]) {
    let out = lockstep_walk(ticks)
        .args(["--prefix", &format!("hxros2{tag}_{}_", std::process::id())])
        .args(extra)
        .arg("--record")
        .arg(record)
        .output()
        .unwrap();
    assert_success(&out);
}

/// Messages in a recording (its whole series), as `hexapod info` counts them.
fn total(file: &Path) -> u64 {
    let out = hexapod(&["info", "--json", file.to_str().unwrap()]);
    assert_success(&out);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    info["total"].as_u64().unwrap()
}

/// The official `mcap` crate's view: profile `ros2`, and every channel a ROS 2 one.
fn assert_only_ros2_channels(file: &Path) {
    let bytes = std::fs::read(file).unwrap();
    let header = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Header(h) => Some(h),
            _ => None,
        })
        .unwrap();
    assert_eq!(header.profile, "ros2", "{}", file.display());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.channels.len() >= 10, "{}", summary.channels.len());
    for c in summary.channels.values() {
        let s = c.schema.as_ref().unwrap();
        let named = c.topic.starts_with('/') && s.name.contains("/msg/");
        assert!(named, "{} is {}: not a ROS 2 name", c.topic, s.name);
        assert_eq!(
            (s.encoding.as_str(), c.message_encoding.as_str()),
            ("ros2msg", "cdr"),
            "{}",
            c.topic
        );
    }
}

/// The official Python readers (`mcap` with `mcap-ros2-support`) decode every message of the
/// files, with the schemas they carry: how many.
fn official_decoded(files: &[PathBuf]) -> u64 {
    let out = std::process::Command::new(common::python())
        .args([
            "-c",
            "import sys\n\
             from mcap.reader import make_reader\n\
             from mcap_ros2.decoder import DecoderFactory\n\
             n = 0\n\
             for path in sys.argv[1:]:\n\
             \x20   r = make_reader(open(path, 'rb'), decoder_factories=[DecoderFactory()])\n\
             \x20   for s, c, m, d in r.iter_decoded_messages(log_time_order=False):\n\
             \x20       n += 1\n\
             print(n)",
        ])
        .args(files)
        .output()
        .unwrap();
    assert_success(&out);
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

/// rosbags read every message of the recording, and every topic of the control loop has some.
fn assert_read_whole(name: &str, r: &serde_json::Value, messages: u64, with_3d: bool) {
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{name}: {r}");
    assert_eq!(
        r["official_decoded"].as_u64(),
        Some(messages),
        "{name}: the official readers decode every message"
    );
    assert_eq!(r["messages"].as_u64(), Some(messages), "{name}: {r}");
    let mut topics = vec![
        ("/command", "hexapod_msgs/msg/Command"),
        ("/feedback", "hexapod_msgs/msg/Feedback"),
        ("/plan", "hexapod_msgs/msg/Plan"),
        ("/joints", "hexapod_msgs/msg/Joints"),
        ("/status", "hexapod_msgs/msg/Status"),
        ("/truth", "hexapod_msgs/msg/Truth"),
        ("/event", "hexapod_msgs/msg/Event"),
        ("/log", "rcl_interfaces/msg/Log"),
        ("/robot_description", "std_msgs/msg/String"),
        ("/terrain", "visualization_msgs/msg/MarkerArray"),
    ];
    if with_3d {
        topics.extend([
            ("/scene", "visualization_msgs/msg/MarkerArray"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            ("/joint_states", "sensor_msgs/msg/JointState"),
        ]);
    }
    for (topic, ty) in topics {
        let t = &r["topics"][topic];
        assert_eq!(t["type"], ty, "{name} {topic}: {r}");
        // A recording from before the log has its channel, empty.
        let may_be_empty = topic == "/log" && name.ends_with("-old");
        assert!(
            may_be_empty || t["count"].as_u64() > Some(0),
            "{name} {topic}: {r}"
        );
    }
    assert!(r["humble_checked"].as_u64() > Some(0), "{name}: {r}");
}

#[test]
fn every_kind_of_recording_opens_in_rosbags_and_holds_only_ros2_channels() {
    let d = fresh_dir("ros2-readers-kinds");
    let default = d.join("walk.mcap");
    walk("default", 300, &default, &[]);
    assert_only_ros2_channels(&default);
    assert_read_whole(
        "default",
        &rosbags(std::slice::from_ref(&default)),
        total(&default),
        true,
    );

    let no_3d = d.join("no3d.mcap");
    walk("no3d", 300, &no_3d, &["--no-3d"]);
    assert_only_ros2_channels(&no_3d);
    assert_read_whole(
        "--no-3d",
        &rosbags(std::slice::from_ref(&no_3d)),
        total(&no_3d),
        false,
    );

    // A series (by duration), read as one.
    let split = d.join("split.mcap");
    walk("split", 500, &split, &["--split-s", "2"]);
    let parts = hexapod_recording::series::series(&split);
    assert_eq!(parts.len(), 3, "{parts:?}");
    for p in &parts {
        assert_only_ros2_channels(p);
    }
    assert_read_whole("split", &rosbags(&parts), total(&split), true);

    // A run cut short, salvaged.
    let bytes = std::fs::read(&default).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let recovered = d.join("recovered.mcap");
    assert_success(&hexapod(&[
        "recover",
        cut.to_str().unwrap(),
        "-o",
        recovered.to_str().unwrap(),
    ]));
    assert_only_ros2_channels(&recovered);
    assert_read_whole(
        "recovered",
        &rosbags(std::slice::from_ref(&recovered)),
        total(&recovered),
        true,
    );

    // Exported: today's recording, and one from before the ROS 2 names (graph topics `plan`,
    // types `hexapod_msgs/Plan`, no 3D view) made a ROS 2 one.
    for (name, input) in [
        ("exported", default.clone()),
        (
            "exported-old",
            workspace().join("recordings/golden/walk-short-before-gait.mcap"),
        ),
    ] {
        let out_file = d.join(format!("{name}.mcap"));
        assert_success(&hexapod(&[
            "export",
            input.to_str().unwrap(),
            "-o",
            out_file.to_str().unwrap(),
        ]));
        assert_only_ros2_channels(&out_file);
        assert_read_whole(
            name,
            &rosbags(std::slice::from_ref(&out_file)),
            total(&out_file),
            true,
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_series_under_a_disk_budget_stays_within_it_and_says_what_it_rotated_away() {
    let d = fresh_dir("ros2-readers-budget");
    let record = d.join("run.mcap");
    // 30 s of walking in parts of 3 s (each about half a megabyte), within 2 MB.
    walk(
        "budget",
        3000,
        &record,
        &["--split-s", "3", "--max-total-mb", "2"],
    );
    let files: Vec<PathBuf> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap") && !p.is_symlink())
        .collect();
    let bytes: u64 = files
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert!(bytes <= 2 << 20, "{bytes} bytes in {files:?}");
    assert!(files.len() >= 2, "{files:?}");
    assert!(!record.exists(), "the first part went first");
    // latest.mcap opens the series at its oldest kept part.
    let latest = d.join("latest.mcap");
    let kept = hexapod_recording::series::series(&record);
    assert_eq!(std::fs::canonicalize(&latest).unwrap(), kept[0]);
    let out = hexapod(&["info", "--json", record.to_str().unwrap()]);
    assert_success(&out);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["kept"].as_array().unwrap().len(), kept.len(), "{info}");
    let rotated = info["rotated_away"].as_array().unwrap();
    assert_eq!(rotated[0][0], "run.mcap", "{info}");
    assert_eq!(rotated.len() + kept.len(), 10, "ten parts of 3 s: {info}");
    assert!(
        rotated.iter().any(|r| r[1].as_u64() > Some(100_000)),
        "a kept part's event says what a deletion freed: {info}"
    );
    assert_eq!(
        info["gaps"].as_array().unwrap().len(),
        0,
        "a series kept from mid-run lost nothing: {info}"
    );
    // A budget with nothing to rotate is refused before the run starts.
    let out = lockstep_walk(10)
        .args(["--max-total-mb", "5"])
        .arg("--record")
        .arg(d.join("unsplit.mcap"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("max_total_mb needs a series"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!d.join("unsplit.mcap").exists());
    std::fs::remove_dir_all(&d).unwrap();
}
