//! Ports: samples published on a topic reach a subscriber in order, with event wake-ups, inside
//! a private iceoryx2 prefix, with every wake-up.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use core::time::Duration;
use std::time::Instant;

use hexapod_ipc_types::{Key, Stamp, topics};
use hexapod_runtime::graph::{Graph, Wakeup};

fn key(k: u64) -> Key {
    Key {
        stamp: Stamp {
            tick: k,
            seq: k,
            ..Stamp::default()
        },
        code: 65,
    }
}

#[test]
fn samples_arrive_in_order_and_wake_the_subscriber_with_every_wakeup() {
    for wakeup in Wakeup::ALL {
        samples_arrive_in_order(wakeup);
    }
}

fn samples_arrive_in_order(wakeup: Wakeup) {
    let prefix = format!("hxtest_graph_{}_{wakeup}_", std::process::id());
    let prefix2 = prefix.clone();
    let consumer = Graph::join_with("consumer", Some(&prefix), wakeup).unwrap();
    assert_eq!(consumer.wakeup(), wakeup);
    let sub = consumer.subscriber(topics::KEY).unwrap();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    let t = std::thread::spawn(move || {
        // iceoryx2 ipc ports are not Send: the producer lives entirely in its thread.
        let producer = Graph::join_with("producer", Some(&prefix), wakeup).unwrap();
        let publ = producer.publisher(topics::KEY).unwrap();
        ready_tx.send(()).unwrap();
        for k in 0..200u64 {
            publ.send(key(k)).unwrap();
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
    hexapod_runtime::graph::remove_prefix_leftovers(&prefix2).unwrap();
    assert!(!std::fs::read_dir("/dev/shm").unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(&prefix2)
    }));
}

/// A sleeping subscriber is woken at once by a sample, a silent one sleeps its whole timeout,
/// and 2000 ping-pongs lose no wake-up (a lost one would sleep its 2 s timeout: a failure).
#[test]
fn wakeups_are_prompt_and_none_is_lost_with_every_wakeup() {
    for wakeup in Wakeup::ALL {
        prompt_and_none_lost(wakeup);
    }
}

fn prompt_and_none_lost(wakeup: Wakeup) {
    const ROUNDS: u64 = 2000;
    let prefix = format!("hxtest_wake_{}_{wakeup}_", std::process::id());
    let graph = Graph::join_with("ping", Some(&prefix), wakeup).unwrap();
    let ping = graph.publisher(topics::bench::PING).unwrap();
    let pong = graph.subscriber(topics::bench::PONG).unwrap();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let prefix_t = prefix.clone();
    let t = std::thread::spawn(move || {
        let graph = Graph::join_with("pong", Some(&prefix_t), wakeup).unwrap();
        let ping = graph.subscriber(topics::bench::PING).unwrap();
        let pong = graph.publisher(topics::bench::PONG).unwrap();
        ready_tx.send(()).unwrap();
        // First: the test sleeps 100 ms before its first ping, so this wait really sleeps.
        let started = Instant::now();
        assert!(
            ping.wait(Duration::from_secs(5)).unwrap(),
            "{wakeup}: not woken"
        );
        let slept = started.elapsed();
        let mut answered = 0;
        while answered <= ROUNDS {
            while let Some(k) = ping.try_recv().unwrap() {
                pong.send(k).unwrap();
                answered += 1;
            }
            if answered <= ROUNDS {
                let asleep = Instant::now();
                ping.wait(Duration::from_secs(2)).unwrap();
                assert!(
                    asleep.elapsed() < Duration::from_secs(1),
                    "{wakeup}: a ping was not noticed for {:?} ({answered} answered)",
                    asleep.elapsed()
                );
            }
        }
        slept
    });
    ready_rx.recv().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    ping.send(key(0)).unwrap();
    let started = Instant::now();
    for k in 0..=ROUNDS {
        if k > 0 {
            ping.send(key(k)).unwrap();
        }
        let back = loop {
            if let Some(b) = pong.try_recv().unwrap() {
                break b;
            }
            let asleep = Instant::now();
            pong.wait(Duration::from_secs(2)).unwrap();
            assert!(
                asleep.elapsed() < Duration::from_secs(1),
                "{wakeup}: pong {k} was not noticed for {:?}",
                asleep.elapsed()
            );
        };
        assert_eq!(back.stamp.tick, k);
    }
    let round_trips = started.elapsed();
    let slept = t.join().unwrap();
    assert!(
        slept >= Duration::from_millis(90) && slept < Duration::from_secs(2),
        "{wakeup}: the first wait returned after {slept:?}, the ping came after 100 ms"
    );
    assert!(
        round_trips < Duration::from_secs(20),
        "{wakeup}: {round_trips:?}"
    );
    // Silence: a wait sleeps its timeout, then says nothing came.
    pong.wait(Duration::from_millis(1)).unwrap();
    let started = Instant::now();
    assert!(!pong.wait(Duration::from_millis(50)).unwrap());
    let waited = started.elapsed();
    assert!(
        waited >= Duration::from_millis(50) && waited < Duration::from_secs(1),
        "{wakeup}: a 50 ms wait took {waited:?}"
    );
    drop((ping, pong, graph));
    hexapod_runtime::graph::remove_prefix_leftovers(&prefix).unwrap();
}

/// A wake-up named in the environment that does not exist is a clear error, not a default.
#[test]
fn the_wakeup_names_parse_and_a_bad_one_is_refused() {
    for w in Wakeup::ALL {
        assert_eq!(w.name().parse::<Wakeup>(), Ok(w));
    }
    assert!("Futex ".parse::<Wakeup>().is_err());
}

/// Set in the process that [`a_stop_request_while_joining_ends_the_process_at_its_first_wait`]
/// starts: the prefix it joins.
const JOINING_ENV: &str = "HEXAPOD_TEST_JOINING_PREFIX";

/// A process told to stop (SIGTERM: the launcher stopping a graph that failed to start) while it
/// joins the graph and creates its ports finishes creating them and ends at its first wait, in
/// order. Killed half-way instead, it left a segment never sized, on which the next run's
/// cleanup waited without end.
#[test]
fn a_stop_request_while_joining_ends_the_process_at_its_first_wait() {
    if let Ok(prefix) = std::env::var(JOINING_ENV) {
        let graph = Graph::join_with("joining", Some(&prefix), Wakeup::default()).unwrap();
        nix::sys::signal::raise(nix::sys::signal::Signal::SIGTERM).unwrap();
        let _publisher = graph.publisher(topics::KEY).unwrap();
        let _subscriber = graph.subscriber(topics::KEY).unwrap();
        assert!(
            graph.wait(Duration::ZERO).is_err(),
            "the stop request was lost"
        );
        return;
    }
    let prefix = format!("hxtest_joining_{}_", std::process::id());
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "a_stop_request_while_joining_ends_the_process_at_its_first_wait",
            "--exact",
            "--test-threads=1",
        ])
        .env(JOINING_ENV, &prefix)
        .output()
        .unwrap();
    hexapod_runtime::graph::remove_prefix_leftovers(&prefix).unwrap();
    assert!(
        out.status.success(),
        "{} (a signal: killed before its ports were made)\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout)
    );
}

/// Set in the child of
/// [`two_threads_each_cleaning_a_dead_run_of_their_own_both_succeed`]: the prefixes it joins
/// (comma-separated) before it is killed.
const DYING_ENV: &str = "HEXAPOD_TEST_DYING_PREFIXES";

/// The nodes the dying child leaves in each prefix.
const DEAD_NODES_PER_PREFIX: usize = 6;

/// Two threads of one process, each cleaning the dead nodes of a run of its own (the launcher's
/// tests make work folders at once), both succeed and leave nothing dead. iceoryx2 lets one
/// thread of a process clean a dead node at a time and answers the other "another instance is
/// cleaning up", which the cleanup took for a failure: the second run refused to start with its
/// prefix "in use".
#[test]
fn two_threads_each_cleaning_a_dead_run_of_their_own_both_succeed() {
    if let Ok(prefixes) = std::env::var(DYING_ENV) {
        let mut graphs = Vec::new();
        for prefix in prefixes.split(',') {
            for n in 0..DEAD_NODES_PER_PREFIX {
                let graph = Graph::join_with(&format!("dying{n}"), Some(prefix), Wakeup::default())
                    .unwrap();
                let publisher = graph.publisher(topics::KEY).unwrap();
                let subscriber = graph.subscriber(topics::KEY).unwrap();
                graphs.push((graph, publisher, subscriber));
            }
        }
        nix::sys::signal::raise(nix::sys::signal::Signal::SIGKILL).unwrap();
        unreachable!("SIGKILL returned");
    }
    let prefixes: Vec<String> = ["a", "b"]
        .iter()
        .map(|side| format!("hxtest_dying{side}_{}_", std::process::id()))
        .collect();
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "two_threads_each_cleaning_a_dead_run_of_their_own_both_succeed",
            "--exact",
            "--test-threads=1",
        ])
        .env(DYING_ENV, prefixes.join(","))
        .output()
        .unwrap();
    assert_eq!(
        std::os::unix::process::ExitStatusExt::signal(&out.status),
        Some(nix::sys::signal::Signal::SIGKILL as i32),
        "the child did not die as planned: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let start = std::sync::Barrier::new(prefixes.len());
    let results: Vec<_> = std::thread::scope(|s| {
        let cleaners: Vec<_> = prefixes
            .iter()
            .map(|prefix| {
                let start = &start;
                s.spawn(move || {
                    start.wait();
                    hexapod_runtime::graph::clean_stale_prefix(prefix, Wakeup::default())
                })
            })
            .collect();
        cleaners.into_iter().map(|c| c.join().unwrap()).collect()
    });
    for (prefix, result) in prefixes.iter().zip(results) {
        let left = hexapod_runtime::graph::remove_dead_nodes(prefix, Wakeup::default());
        hexapod_runtime::graph::remove_prefix_leftovers(prefix).unwrap();
        assert_eq!(
            result.map_err(|e| e.to_string()),
            Ok(DEAD_NODES_PER_PREFIX),
            "{prefix}"
        );
        assert_eq!(left.map_err(|e| e.to_string()), Ok((0, 0)), "{prefix}");
    }
}
