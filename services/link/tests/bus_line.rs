//! The link's side of a servo bus against the virtual bus: a servo that begins to fail is one
//! change however long it stays silent (the counts grow every read), a servo that answers well
//! again is another, and the Stop policy turns any fault into the link's error.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::{Path, PathBuf};
use std::time::Duration;

use hexapod_dynamixel::{BusFaults, Loopback, ServoMap, VirtualBus, VirtualServo};
use hexapod_ipc_types as msg;
use hexapod_link::bus_line::{BusLine, FaultPolicy, ServoChange};
use hexapod_vehicle::{LegKinematics as _, Vehicle};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The PhantomX's XL430 map (Protocol 2.0: one sync read answers every servo in map order) on
/// a loopback bus with `faults`.
fn bus(policy: FaultPolicy, faults: BusFaults) -> (BusLine, Loopback, [u8; 18]) {
    let vehicle = Vehicle::load(configs().join("vehicles/phantomx.toml")).unwrap();
    let names = vehicle.legs()[0].limits().names;
    let map = ServoMap::load(&configs().join("robots/phantomx-xl430/servos.toml"), names).unwrap();
    let ids = map.ids();
    let servos = map
        .servo
        .iter()
        .flatten()
        .zip(ids)
        .map(|(s, id)| VirtualServo::new(s.model, id))
        .collect();
    let wire = Loopback::new(VirtualBus::new(map.protocol, servos, faults).unwrap());
    (
        BusLine::new(map, vehicle, policy, Duration::from_millis(1)),
        wire,
        ids,
    )
}

/// A bus on which servo `id` is not there.
fn missing(id: u8) -> BusFaults {
    BusFaults {
        missing: vec![id],
        ..BusFaults::default()
    }
}

fn read(line: &mut BusLine, wire: &mut Loopback) -> Result<usize, usize> {
    let mut fb = msg::Feedback::default();
    line.feedback(wire, &mut fb)
        .unwrap()
        .map(|f| f.len())
        .map_err(|f| f.len())
}

#[test]
fn a_silent_servo_is_one_change_and_counted_every_read() {
    let (mut line, mut wire, _) = bus(FaultPolicy::Hold, missing(7));
    assert_eq!(read(&mut line, &mut wire), Ok(1));
    let changes = line.take_changes();
    assert_eq!(changes.len(), 1, "{changes:?}");
    assert_eq!(changes[0].id(), 7);
    assert_eq!(changes[0].to_string(), "servo 7 (leg 3 hip yaw): no answer");
    for _ in 0..4 {
        assert_eq!(read(&mut line, &mut wire), Ok(1));
    }
    assert_eq!(
        line.take_changes(),
        Vec::new(),
        "still silent: no new change"
    );
    assert_eq!(line.counts().timeouts, 5, "each read counts");
}

#[test]
fn a_corrupted_answer_fails_once_and_the_servo_recovers_on_the_next_read() {
    // Every 20th answer corrupted: the first read's 18 are good, the second read's 2nd answer
    // is the 20th, the third read's 4th the 40th.
    let (mut line, mut wire, ids) = bus(
        FaultPolicy::Hold,
        BusFaults {
            corrupt_every: Some(20),
            ..BusFaults::default()
        },
    );
    assert_eq!(read(&mut line, &mut wire), Ok(0));
    assert_eq!(line.take_changes(), Vec::new());
    assert_eq!(read(&mut line, &mut wire), Ok(1));
    let second = line.take_changes();
    assert!(
        matches!(&second[..], [ServoChange::Failed(f)] if f.id == ids[1] && f.fault == "a corrupted answer"),
        "{second:?}"
    );
    assert_eq!(read(&mut line, &mut wire), Ok(1));
    let third = line.take_changes();
    assert!(
        matches!(&third[..], [ServoChange::Recovered { id, .. }, ServoChange::Failed(f)] if *id == ids[1] && f.id == ids[3]),
        "{third:?}"
    );
    assert!(
        third[0].to_string().ends_with("answers again"),
        "{}",
        third[0]
    );
    assert_eq!(line.counts().bad_checksums, 2);
}

#[test]
fn under_the_stop_policy_a_fault_is_the_links_error() {
    let (mut line, mut wire, _) = bus(FaultPolicy::Stop, missing(12));
    assert_eq!(read(&mut line, &mut wire), Err(1));
    assert_eq!(line.take_changes()[0].id(), 12);
}

#[test]
fn the_attempts_before_every_servo_answers_leave_no_change() {
    // A bus still powering up: servo 7 is not there yet at the first attempt.
    let (mut line, mut wire, _) = bus(FaultPolicy::Hold, missing(7));
    let first = line.start(&mut wire).unwrap();
    assert!(
        matches!(&first, Err(f) if f.len() == 1 && f[0].id == 7),
        "{first:?}"
    );
    assert!(!line.torque_on());
    let (_, whole, _) = bus(FaultPolicy::Hold, BusFaults::default());
    wire.bus = whole.bus;
    assert!(line.start(&mut wire).unwrap().is_ok());
    assert!(line.torque_on());
    assert_eq!(line.take_changes(), Vec::new(), "a start is not a fault");
}

/// The PhantomX's joints standing (every joint at the middle of its limits), femur 1 moved by
/// `femur_rad`, at the vehicle's rate limits.
fn standing_joints(vehicle: &Vehicle, femur_rad: f64) -> msg::Joints {
    let limits = vehicle.legs()[0].limits();
    let middle = nalgebra::Vector3::from_fn(|j, _| 0.5 * (limits.min[j] + limits.max[j]));
    let mut joints = msg::Joints {
        enabled: 1,
        goal_position: [middle.into(); 6],
        goal_rate: [nalgebra::Vector3::from(limits.rate).into(); 6],
        ..msg::Joints::default()
    };
    joints.goal_position[0].q1 += femur_rad;
    joints
}

/// A goal moving at a steady rate goes out the map's lead ahead of the plan (a velocity
/// feed-forward for the servo's lag); a goal standing still, the first one and the first after
/// a hold go out as planned, and a lead never passes the joint's limits.
#[test]
fn goals_go_out_the_maps_lead_ahead_of_a_moving_plan() {
    let vehicle = Vehicle::load(configs().join("vehicles/phantomx.toml")).unwrap();
    let names = vehicle.legs()[0].limits().names;
    let map = ServoMap::load(&configs().join("robots/phantomx-xl430/servos.toml"), names).unwrap();
    let femur = map.servo[0][1];
    let lead_s = map.goal_lead_s;
    assert!(lead_s > 0.0, "the bundled map leads its goals");
    let (line, mut wire, _) = bus(FaultPolicy::Hold, BusFaults::default());
    let period_s = 0.01;
    let mut line = line.tick_period(period_s);
    // The servo's goal, as the joint angle it stands for.
    let sent = |wire: &Loopback| {
        let goal = wire.bus.servo(femur.id).unwrap().goal().unwrap();
        let tick = femur.model.spec().rad_to_tick(goal.goal_rad);
        femur.angle_rad(tick)
    };
    let tick_rad = 1.0 / femur.ticks_per_rad;
    let planned = |q: f64| femur.angle_rad(femur.tick(q));
    let base = standing_joints(&vehicle, 0.0).goal_position[0].q1;
    line.goals(&mut wire, &standing_joints(&vehicle, 0.0))
        .unwrap();
    assert!(
        (sent(&wire) - planned(base)).abs() <= tick_rad,
        "the first goal is the plan"
    );
    let step = 0.01; // rad a tick: 1 rad/s
    line.goals(&mut wire, &standing_joints(&vehicle, step))
        .unwrap();
    let want = base + step + lead_s / period_s * step;
    assert!(
        (sent(&wire) - planned(want)).abs() <= tick_rad,
        "led: {} rad, want {want}",
        sent(&wire)
    );
    // Standing still again: the plan itself.
    line.goals(&mut wire, &standing_joints(&vehicle, step))
        .unwrap();
    assert!((sent(&wire) - planned(base + step)).abs() <= tick_rad);
    // After a hold (the servo stage stopped), the first goal is the plan again.
    let mut stopped = standing_joints(&vehicle, step);
    stopped.enabled = 0;
    line.goals(&mut wire, &stopped).unwrap();
    line.goals(&mut wire, &standing_joints(&vehicle, 3.0 * step))
        .unwrap();
    assert!((sent(&wire) - planned(base + 3.0 * step)).abs() <= tick_rad);
    // Never past the joint's limit.
    let max = vehicle.legs()[0].limits().max[1];
    line.goals(&mut wire, &standing_joints(&vehicle, max - base - 0.001))
        .unwrap();
    assert!(
        sent(&wire) <= planned(max) + tick_rad,
        "{} of {max}",
        sent(&wire)
    );
}
