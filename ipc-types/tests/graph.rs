//! Ports: samples published on a topic reach a subscriber in order, with event wake-ups, inside
//! a private iceoryx2 prefix.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use core::time::Duration;

use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Key, Stamp};

#[test]
fn samples_arrive_in_order_and_wake_the_subscriber() {
    let prefix = format!("hxtest_graph_{}_", std::process::id());
    let prefix2 = prefix.clone();
    let consumer = Graph::join_with_prefix("consumer", Some(&prefix)).unwrap();
    let sub = consumer.subscriber::<Key>("key").unwrap();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    let t = std::thread::spawn(move || {
        // iceoryx2 ipc ports are not Send: the producer lives entirely in its thread.
        let producer = Graph::join_with_prefix("producer", Some(&prefix)).unwrap();
        let publ = producer.publisher::<Key>("key").unwrap();
        ready_tx.send(()).unwrap();
        for k in 0..200u64 {
            publ.send(Key {
                stamp: Stamp {
                    tick: k,
                    seq: k,
                    ..Stamp::default()
                },
                code: 65,
            })
            .unwrap();
            if k % 50 == 0 {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        // Keep the publisher alive until everything was received.
        let _ = done_rx.recv();
    });
    ready_rx.recv().unwrap();
    let mut got = Vec::new();
    while got.len() < 200 {
        sub.wait(Duration::from_millis(500)).unwrap();
        while let Some(k) = sub.try_recv().unwrap() {
            got.push(k.stamp.tick);
        }
    }
    assert_eq!(got, (0..200).collect::<Vec<_>>());
    done_tx.send(()).unwrap();
    t.join().unwrap();
    // Notifications may outlive the samples already read: drain them, then a wait with no
    // publisher activity times out.
    sub.wait(Duration::from_millis(1)).unwrap();
    assert!(!sub.wait(Duration::from_millis(20)).unwrap());
    assert_eq!(sub.try_recv().unwrap(), None);
    drop(sub);
    drop(consumer);
    hexapod_ipc_types::graph::remove_prefix_leftovers(&prefix2).unwrap();
    assert!(!std::fs::read_dir("/dev/shm").unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(&prefix2)
    }));
}
