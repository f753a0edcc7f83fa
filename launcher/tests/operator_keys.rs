//! The console's keys reach the vehicle through the graph: a Key sample published on the run's
//! `key` topic is merged by the input service into the next Commands, and the planner follows.
//! Here the test plays the console: during a real-time run in Dual Tripod it presses H and D in
//! the same tick (contradictory: Halt wins), then N (Normalize Body).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::Duration;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Command, Key, Plan, RosMessage, Source, Stamp};
use hexapod_runtime::graph::Graph;
use hexapod_runtime::monotonic_ns;

fn key(code: char, seq: u64) -> Key {
    Key {
        stamp: Stamp {
            tick: 0,
            seq,
            t_pub_ns: monotonic_ns(),
            source: Source::Launcher as u32,
            flags: 0,
        },
        code: code as u32,
    }
}

#[test]
fn keys_published_on_the_graph_change_the_mode() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxkeys_{}_", std::process::id());
    let mut child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args([
            "run",
            "--json",
            "--scenario",
            "configs/scenarios/stand-4s.toml",
            "--prefix",
            &prefix,
            "--record",
        ])
        .arg(&record)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    if !common::wait_for_service("hexapod-input", &prefix) {
        let _ = child.kill();
        let _ = child.wait();
        panic!("the graph did not start");
    }
    let console = Graph::join_with_prefix("test-console", Some(&prefix)).unwrap();
    let keys = console.publisher(topics::KEY).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    keys.send(key('d', 1)).unwrap();
    keys.send(key('h', 2)).unwrap();
    std::thread::sleep(Duration::from_millis(800));
    keys.send(key('n', 3)).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    drop(keys);
    drop(console);

    let bytes = std::fs::read(&record).unwrap();
    let (mut commands, mut plans) = (Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
    {
        match hexapod_ipc_types::topics::graph_name(&m.channel.topic) {
            "command" => commands.push(Command::from_cdr(&m.data).unwrap()),
            "plan" => plans.push(Plan::from_cdr(&m.data).unwrap()),
            _ => {}
        }
    }
    commands.sort_by_key(|c| c.stamp.tick);
    let modes: Vec<u8> = commands.iter().map(|c| c.mode).collect();
    // The script's D, then H (Halt won over D in the same tick), then N, in that order.
    let first = |m: u8| modes.iter().position(|&x| x == m);
    let (d, h, n) = (
        first(b'D').unwrap(),
        first(b'H').unwrap(),
        first(b'N').unwrap(),
    );
    assert!(d < h && h < n, "{d} {h} {n}");
    assert!(modes[h..n].iter().all(|&m| m == b'H'), "halt holds until N");
    // The planner followed: Normalize Body ran after the key.
    assert!(
        plans
            .iter()
            .any(|p| p.mode == b'N' && p.stamp.tick >= commands[n].stamp.tick),
        "no plan in mode N"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let _ = hexapod_runtime::graph::remove_prefix_leftovers(&prefix);
}
