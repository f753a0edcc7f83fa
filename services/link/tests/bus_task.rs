//! The link over a servo bus as a task, on the in-process driver against a virtual bus: what
//! only an end-to-end run tested before. A new run starts the torque and reads Feedback(0); a
//! restarted link resumes from the servo stage's last Joints instead; lockstep reads the servos
//! after each write; in real time the watchdog turns the torque off without Joints; a silent
//! bus is stale, then stops the link with its torque off; a servo missing at start is fatal
//! once the start wait is over.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::Duration;

use hexapod_dynamixel::{Answers, BusFaults, Loopback, ServoMap, VirtualBus, VirtualServo};
use hexapod_ipc_types::{self as msg, EventKind, Feedback, Joints, Stamp, Status, topics};
use hexapod_link::bus_line::{BusLine, FaultPolicy};
use hexapod_link::bus_task::{BusTask, BusTimes, RESUME_WAIT, START_WAIT};
use hexapod_task::{Clock, Fatal, InProcess, Next, Pace};
use hexapod_vehicle::{LegKinematics as _, Vehicle};

const MS: u64 = 1_000_000;
const WATCHDOG: Duration = Duration::from_millis(100);

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// A virtual bus that falls silent when told.
struct Switched {
    bus: VirtualBus,
    silent: Rc<Cell<bool>>,
}

impl Answers for Switched {
    fn answer(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        if !self.silent.get() {
            self.bus.answer(bytes, out);
        }
    }
}

/// The PhantomX's XL430 bus as a task on `pace`, with `faults`; the switch that silences it.
fn task(pace: Pace, faults: BusFaults) -> (BusTask<Loopback<Switched>>, Rc<Cell<bool>>) {
    let vehicle = Vehicle::load(configs().join("vehicles/phantomx.toml")).unwrap();
    let names = vehicle.legs()[0].limits().names;
    let map = ServoMap::load(&configs().join("robots/phantomx-xl430/servos.toml"), names).unwrap();
    let servos = map
        .servo
        .iter()
        .flatten()
        .zip(map.ids())
        .map(|(s, id)| VirtualServo::new(s.model, id))
        .collect();
    let silent = Rc::new(Cell::new(false));
    let wire = Loopback::new(Switched {
        bus: VirtualBus::new(map.protocol, servos, faults).unwrap(),
        silent: silent.clone(),
    });
    let bus = BusLine::new(map, vehicle, FaultPolicy::Hold, Duration::from_millis(1));
    let times = BusTimes {
        watchdog: WATCHDOG,
        stale_stop: Duration::from_millis(500),
    };
    let clock = Clock::new(0.01, pace);
    let paced = pace == Pace::Lockstep;
    (BusTask::new(bus, wire, clock, paced, times), silent)
}

fn joints(tick: u64) -> Joints {
    Joints {
        stamp: Stamp {
            tick,
            ..Stamp::default()
        },
        enabled: 1,
        ..Joints::default()
    }
}

fn events(driver: &InProcess) -> Vec<(EventKind, i64)> {
    std::iter::from_fn(|| driver.take(topics::EVENT))
        .map(|e: msg::Event| (EventKind::try_from(e.kind).unwrap(), e.value))
        .collect()
}

/// Started, the torque on, past the resume wait: Feedback(0) out.
fn started(driver: &InProcess, t: &mut BusTask<Loopback<Switched>>) {
    assert_eq!(driver.step(t, false).unwrap(), Next::Sleep(Duration::ZERO));
    assert_eq!(events(driver), [(EventKind::Torque, 1)]);
    assert_eq!(
        driver.step(t, false).unwrap(),
        Next::Wait,
        "waiting for a restart's Joints"
    );
    assert!(driver.take(topics::FEEDBACK).is_none());
    driver.set_now_ns(RESUME_WAIT.as_nanos() as u64 + MS);
    driver.step(t, false).unwrap();
    let fb: Feedback = driver.take(topics::FEEDBACK).unwrap();
    assert_eq!(fb.stamp.tick, 0);
}

#[test]
fn lockstep_reads_the_servos_after_each_write_and_answers_with_a_status() {
    let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
    let (mut t, _) = task(Pace::Lockstep, BusFaults::default());
    started(&driver, &mut t);
    let mut progress = Status::default();
    progress.stamp.tick = 0;
    driver.deliver("link", topics::RECORDED, progress);
    for tick in 0..5 {
        driver.deliver("link", topics::JOINTS, joints(tick));
        assert_eq!(driver.step(&mut t, true).unwrap(), Next::Wait);
        let s: Status = driver.take(topics::STATUS).unwrap();
        assert_eq!(s.stamp.tick, tick);
        let fb: Feedback = driver.take(topics::FEEDBACK).unwrap();
        assert_eq!(fb.stamp.tick, tick + 1, "the next tick's Feedback");
    }
    assert_eq!(t.bus().counts().timeouts, 0);
}

#[test]
fn a_restarted_link_resumes_from_the_servo_stage_s_last_joints() {
    let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
    let (mut t, _) = task(Pace::Lockstep, BusFaults::default());
    driver.step(&mut t, false).unwrap();
    events(&driver);
    let mut progress = Status::default();
    progress.stamp.tick = 41;
    driver.deliver("link", topics::RECORDED, progress);
    // The stage's last Joints, handed to the new link as history.
    driver.deliver("link", topics::JOINTS, joints(41));
    driver.step(&mut t, true).unwrap();
    assert!(
        driver.take(topics::FEEDBACK).is_none(),
        "no Feedback(0) in the middle of a run"
    );
    driver.step(&mut t, false).unwrap();
    let s: Status = driver.take(topics::STATUS).unwrap();
    assert_eq!(s.stamp.tick, 41);
    let fb: Feedback = driver.take(topics::FEEDBACK).unwrap();
    assert_eq!(fb.stamp.tick, 42, "the run goes on from its tick");
}

#[test]
fn in_real_time_the_watchdog_turns_the_torque_off_without_joints() {
    let driver = InProcess::new(Clock::new(0.01, Pace::RealTime));
    let (mut t, _) = task(Pace::RealTime, BusFaults::default());
    started(&driver, &mut t);
    let resumed = RESUME_WAIT.as_nanos() as u64 + MS;
    driver.set_now_ns(resumed + 50 * MS);
    driver.step(&mut t, false).unwrap();
    assert!(events(&driver).is_empty(), "within the watchdog's time");
    assert!(t.bus().torque_on());
    driver.set_now_ns(resumed + WATCHDOG.as_nanos() as u64 + 10 * MS);
    driver.step(&mut t, false).unwrap();
    assert_eq!(events(&driver), [(EventKind::Torque, 0)]);
    assert!(!t.bus().torque_on());
    assert_eq!(t.bus().counts().watchdog_stops, 1);
    // Joints again: torque back on, the goals written.
    driver.deliver("link", topics::JOINTS, joints(30));
    driver.step(&mut t, true).unwrap();
    assert!(t.bus().torque_on());
    assert_eq!(
        driver.take::<Status>(topics::STATUS).unwrap().stamp.tick,
        30
    );
}

#[test]
fn a_silent_bus_is_stale_then_stops_the_link_with_its_torque_off() {
    let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
    let (mut t, silent) = task(Pace::Lockstep, BusFaults::default());
    started(&driver, &mut t);
    driver.deliver("link", topics::RECORDED, Status::default());
    silent.set(true);
    let mut stale_at = None;
    let mut stopped = None;
    for tick in 0..100 {
        driver.deliver("link", topics::JOINTS, joints(tick));
        match driver.step(&mut t, true) {
            Ok(_) => {}
            Err(e) => {
                stopped = Some((tick, e));
                break;
            }
        }
        if stale_at.is_none()
            && events(&driver)
                .iter()
                .any(|(k, _)| *k == EventKind::FeedbackStale)
        {
            stale_at = Some(tick);
        }
    }
    // Stale after three silent reads; stopped at the 50th, the 0.5 s of reads at 100 Hz
    // (lockstep counts reads, never time).
    assert_eq!(stale_at, Some(2));
    let (tick, e) = stopped.unwrap();
    assert!(e.is::<Fatal>(), "{e}");
    assert!(e.to_string().contains("silent for 50 reads"), "{e}");
    assert_eq!(tick, 49);
    assert!(!t.bus().torque_on());
}

#[test]
fn a_servo_missing_at_start_is_fatal_once_the_start_wait_is_over() {
    let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
    let (mut t, _) = task(
        Pace::Lockstep,
        BusFaults {
            missing: vec![7],
            ..BusFaults::default()
        },
    );
    assert_eq!(
        driver.step(&mut t, false).unwrap(),
        Next::Sleep(Duration::from_millis(50))
    );
    driver.set_now_ns(START_WAIT.as_nanos() as u64 + MS);
    let e = driver.step(&mut t, false).unwrap_err();
    assert!(e.is::<Fatal>(), "{e}");
    assert!(
        e.to_string().contains("did not answer well at start") && e.to_string().contains("7"),
        "{e}"
    );
    assert!(
        events(&driver)
            .iter()
            .any(|&(k, id)| k == EventKind::ServoFault && id == 7)
    );
}
