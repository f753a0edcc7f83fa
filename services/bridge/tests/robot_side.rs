//! The robot's bridge as a task on the in-process driver, against a raw zenoh peer on loopback
//! that plays a station (or a stranger): a well-formed sample of the operator's input reaches
//! the input service once; a malformed, non-finite, out-of-range or late one never does, and is
//! counted; a topic the table does not name never crosses.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use hexapod_bridge::config::{CrossingRow, Side, default_table};
use hexapod_bridge::session::topic_key;
use hexapod_bridge::{BridgeConfig, BridgeTask, wire};
use hexapod_ipc_types::{Plan, Remote, Stamp, Status, topics};
use hexapod_task::{Clock, InProcess, Pace};
use zenoh::Wait as _;

fn robot(port: u16, table: Vec<CrossingRow>) -> BridgeConfig {
    BridgeConfig {
        table,
        ..BridgeConfig::new(
            Side::Robot,
            "testbot",
            "testbot",
            vec![format!("tcp/127.0.0.1:{port}")],
        )
    }
}

/// A raw zenoh peer connected to the robot's bridge.
fn peer(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]"))
        .unwrap();
    zenoh::open(c).wait().unwrap()
}

fn port(n: u16) -> u16 {
    20_000 + (std::process::id() % 20_000) as u16 + n
}

/// The driver's "now", ns: real time, as the bridge's clock is.
fn now_ns() -> u64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    (START.get_or_init(Instant::now).elapsed() + Duration::from_secs(1)).as_nanos() as u64
}

/// Steps `task` for `d` of real time.
fn run_for(task: &mut BridgeTask, driver: &InProcess, d: Duration) {
    let until = Instant::now() + d;
    while Instant::now() < until {
        driver.set_now_ns(now_ns());
        driver.step(task, false).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn remote(seq: u64, stick_y: f64) -> Remote {
    Remote {
        station_seq: seq,
        station_sent_ns: 1_000 + seq,
        stick: [0.0, stick_y, 0.0],
        deadman: 1,
        ..Remote::default()
    }
}

#[test]
fn only_a_well_formed_fresh_sample_reaches_the_input_and_the_rest_are_counted() {
    let p = port(1);
    let driver = InProcess::new(Clock::new(0.002, Pace::RealTime));
    let mut task = BridgeTask::new(robot(p, default_table())).unwrap();
    let stranger = peer(p);
    run_for(&mut task, &driver, Duration::from_millis(700)); // connected
    let key = topic_key("testbot", "remote");
    let publisher = stranger.declare_publisher(key).wait().unwrap();
    let mut nan = remote(2, 0.0);
    nan.stick[1] = f64::NAN;
    let mut keys = remote(3, 0.0);
    keys.key_count = 1;
    keys.newest_key = 1;
    keys.keys[0] = 7; // a control code: no key of the console
    let sent: Vec<Vec<u8>> = vec![
        b"not a sample".to_vec(),
        wire::encode(&nan),
        wire::encode(&remote(4, 1.5)), // the stick out of range
        wire::encode(&keys),
        wire::encode(&remote(9, 0.5)), // the good one
        wire::encode(&remote(8, 0.5)), // older than it: late
    ];
    for bytes in sent {
        publisher.put(bytes).wait().unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    run_for(&mut task, &driver, Duration::from_millis(500));
    let mut passed = Vec::new();
    while let Some(r) = driver.take(topics::REMOTE) {
        passed.push(r);
    }
    assert_eq!(passed.len(), 1, "{passed:?}");
    assert_eq!((passed[0].station_seq, passed[0].stick[1]), (9, 0.5));
    let c = task.counters();
    assert_eq!((c.received, c.malformed, c.late), (1, 4, 1), "{c:?}");
    let mut last = None;
    while let Some(l) = driver.take(topics::LINK) {
        last = Some(l);
    }
    let l = last.expect("the bridge publishes its link state");
    assert_eq!((l.dropped_malformed, l.dropped_late), (4, 1), "{l:?}");
}

#[test]
fn a_topic_the_table_does_not_name_never_crosses() {
    let p = port(2);
    let driver = InProcess::new(Clock::new(0.002, Pace::RealTime));
    let table: Vec<CrossingRow> = default_table()
        .into_iter()
        .filter(|r| r.topic != "status")
        .collect();
    let mut task = BridgeTask::new(robot(p, table)).unwrap();
    let station = peer(p);
    let seen = station
        .declare_subscriber("hexapod/testbot/**")
        .with(zenoh::handlers::FifoChannel::new(1024))
        .wait()
        .unwrap();
    run_for(&mut task, &driver, Duration::from_millis(700));
    for tick in 0..50 {
        let stamp = Stamp {
            tick,
            ..Stamp::default()
        };
        driver.deliver(
            "bridge",
            topics::PLAN,
            Plan {
                stamp,
                ..Plan::default()
            },
        );
        driver.deliver(
            "bridge",
            topics::STATUS,
            Status {
                stamp,
                ..Status::default()
            },
        );
        driver.set_now_ns(now_ns());
        driver.step(&mut task, false).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    run_for(&mut task, &driver, Duration::from_millis(300));
    let mut keys = Vec::new();
    while let Ok(Some(s)) = seen.try_recv() {
        keys.push(s.key_expr().as_str().to_owned());
    }
    let plans = keys.iter().filter(|k| k.ends_with("/plan")).count();
    assert!(plans >= 5, "plans cross, at most 25 a second: {keys:?}");
    assert!(
        plans <= 20,
        "at the table's rate, not every sample: {plans}"
    );
    assert!(
        !keys.iter().any(|k| k.ends_with("/status")),
        "status is not in the table: {keys:?}"
    );
}
