//! The futex wake-up with a spin budget (its own test binary: the budget is per process).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use core::time::Duration;
use std::time::Instant;

use hexapod_ipc_types::{Key, Stamp, topics};
use hexapod_runtime::graph::{Graph, Wakeup, set_spin_budget, spin_budget};

/// A spinning listener still takes every sample, still sleeps after its budget (a sample that
/// comes later wakes it from the futex), and a wait shorter than the budget still times out.
#[test]
fn a_spinning_listener_misses_nothing_and_still_sleeps_and_times_out() {
    set_spin_budget(Duration::from_millis(20));
    assert_eq!(spin_budget(), Duration::from_millis(20));
    let prefix = format!("hxtest_spin_{}_", std::process::id());
    let graph = Graph::join_with("listener", Some(&prefix), Wakeup::Futex).unwrap();
    let sub = graph.subscriber(topics::KEY).unwrap();
    let prefix_t = prefix.clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let t = std::thread::spawn(move || {
        let graph = Graph::join_with("talker", Some(&prefix_t), Wakeup::Futex).unwrap();
        let publ = graph.publisher(topics::KEY).unwrap();
        ready_tx.send(()).unwrap();
        for (k, pause_ms) in [(0u64, 5u64), (1, 0), (2, 80), (3, 1)] {
            std::thread::sleep(Duration::from_millis(pause_ms));
            publ.send(Key {
                stamp: Stamp {
                    tick: k,
                    ..Stamp::default()
                },
                code: 1,
            })
            .unwrap();
        }
        std::thread::sleep(Duration::from_millis(300));
    });
    ready_rx.recv().unwrap();
    let mut got = Vec::new();
    let started = Instant::now();
    while got.len() < 4 && started.elapsed() < Duration::from_secs(5) {
        sub.wait(Duration::from_secs(1)).unwrap();
        while let Some(k) = sub.try_recv().unwrap() {
            got.push(k.stamp.tick);
        }
    }
    // Sample 2 came 80 ms after 1, long after the 20 ms budget: it woke a sleeping listener.
    assert_eq!(got, [0, 1, 2, 3]);
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "{:?}",
        started.elapsed()
    );
    let waited = Instant::now();
    assert!(!sub.wait(Duration::from_millis(5)).unwrap());
    let waited = waited.elapsed();
    assert!(
        waited >= Duration::from_millis(5) && waited < Duration::from_millis(500),
        "a 5 ms wait with a 20 ms budget took {waited:?}"
    );
    t.join().unwrap();
    set_spin_budget(Duration::ZERO);
    drop((sub, graph));
    hexapod_runtime::graph::remove_prefix_leftovers(&prefix).unwrap();
}
