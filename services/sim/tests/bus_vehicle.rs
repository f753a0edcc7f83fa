//! The PhantomX behind its virtual Dynamixel bus, driven through the controller's own
//! transactions (`hexapod_dynamixel::Master`) in lockstep: what the servos read is the
//! simulator's joints through the servo map, a goal moves its joint at the servo's pace, every
//! write of the goals is one tick, and the support feet's servos feel the vehicle's weight.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing
#![allow(clippy::needless_range_loop)] // legs and joints index the map, the state and the reads together

use std::path::Path;
use std::time::Duration;

use hexapod_clock::{Clock, Pace};
use hexapod_dynamixel::{Answers, Goal, Loopback, Master, ServoFault, ServoMap};
use hexapod_ipc_types as msg;
use hexapod_sim::{BusVehicle, BusVehicleConfig, Scenario};
use hexapod_vehicle::LegKinematics;

/// The simulated robot behind its bus, at the far end of a wire with no delay.
struct Robot {
    vehicle: BusVehicle,
    truths: Vec<msg::Truth>,
}

impl Answers for Robot {
    fn answer(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        self.vehicle.poll(bytes, 0, out, &mut self.truths);
    }
}

type Wire = Loopback<Robot>;

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn phantomx() -> (Wire, ServoMap, Scenario) {
    let scenario =
        Scenario::load(root().join("configs/scenarios/phantomx-walk-short.toml")).unwrap();
    let names = scenario.simulator.vehicle().legs()[0].limits().names;
    let map = ServoMap::load(&root().join("configs/robots/phantomx/servos.toml"), names).unwrap();
    let config = BusVehicleConfig {
        clock: Clock::new(0.01, Pace::Lockstep),
        end_tick: None,
        faults: Default::default(),
        position_gain_per_s: hexapod_sim::bus_vehicle::POSITION_GAIN_PER_S,
        late_ns: 0,
    };
    let vehicle = BusVehicle::new(scenario.clone(), map.clone(), config).unwrap();
    let wire = Loopback::new(Robot {
        vehicle,
        truths: Vec::new(),
    });
    (wire, map, scenario)
}

fn read_all(master: &mut Master, wire: &mut Wire, map: &ServoMap) -> [[i32; 3]; 6] {
    let ids = map.ids();
    let mut out = [Err(ServoFault::Timeout); 18];
    master.read_present(wire, &ids, &mut out).unwrap();
    core::array::from_fn(|leg| core::array::from_fn(|j| out[3 * leg + j].unwrap().position_tick))
}

#[test]
fn the_servos_read_the_joints_and_a_goal_moves_its_joint() {
    let (mut wire, map, scenario) = phantomx();
    let model = map.servo[0][0].model;
    let mut master = Master::new(model, Duration::from_millis(5));
    // At rest: every servo reads its joint's angle, through the map.
    let ticks = read_all(&mut master, &mut wire, &map);
    for leg in 0..6 {
        for j in 0..3 {
            let q = scenario.initial_state.joints[leg][j].position;
            let m = &map.servo[leg][j];
            assert!(
                (m.angle_rad(ticks[leg][j]) - q).abs() <= 1.0 / m.ticks_per_rad,
                "leg {} joint {j}",
                leg + 1
            );
        }
    }
    assert!(wire.bus.truths.is_empty(), "reads are not ticks");
    // Torque on, and every servo held where it is, except leg 3's hip yaw: 0.2 rad forward,
    // at 0.5 rad/s of the servo.
    master.set_torque(&mut wire, &map.ids(), true).unwrap();
    let spec = model.spec();
    let slow = spec.rate_to_goal_velocity(0.5);
    let target = 0.2;
    let goals: Vec<Goal> = (0..18)
        .map(|k| {
            let (leg, j) = (k / 3, k % 3);
            let m = &map.servo[leg][j];
            let position_tick = if (leg, j) == (2, 0) {
                m.tick(target)
            } else {
                ticks[leg][j]
            };
            Goal {
                id: m.id,
                position_tick,
                velocity: slow,
            }
        })
        .collect();
    let m = map.servo[2][0];
    let mut angles = Vec::new();
    for _ in 0..150 {
        master.write_goals(&mut wire, &goals).unwrap();
        angles.push(m.angle_rad(read_all(&mut master, &mut wire, &map)[2][0]));
    }
    assert_eq!(
        wire.bus.truths.len(),
        150,
        "one tick per write of the goals"
    );
    assert_eq!(wire.bus.truths.last().unwrap().stamp.tick, 150);
    // It moved no faster than asked (0.5 rad/s of the servo is 0.005 rad a tick), and arrived.
    let start = scenario.initial_state.joints[2][0].position;
    let fastest = angles
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(fastest <= 0.5 * 0.01 + 2.0 / m.ticks_per_rad, "{fastest}");
    assert!(
        (angles[20] - start).abs() > 0.05,
        "it moves: {}",
        angles[20]
    );
    assert!(
        (angles.last().unwrap() - target).abs() <= 1.5 / m.ticks_per_rad,
        "{angles:?}"
    );
    // The others held.
    let now = read_all(&mut master, &mut wire, &map);
    for leg in [0, 1, 3, 4, 5] {
        for j in 0..3 {
            assert!(
                (now[leg][j] - ticks[leg][j]).abs() <= 1,
                "leg {} joint {j}",
                leg + 1
            );
        }
    }
}

#[test]
fn the_support_feet_servos_carry_the_weight() {
    let (mut wire, map, scenario) = phantomx();
    let mut master = Master::new(map.servo[0][0].model, Duration::from_millis(5));
    let ids = map.ids();
    let mut out = [Err(ServoFault::Timeout); 18];
    master.read_present(&mut wire, &ids, &mut out).unwrap();
    // Six feet down: every femur servo holds a share of the 19.6 N weight at its lever.
    let sim = &scenario.simulator;
    let expected = sim.joint_torques(&scenario.initial_state);
    for leg in 0..6 {
        let m = &map.servo[leg][1];
        let spec = m.model.spec();
        let load = out[3 * leg + 1].unwrap().load;
        let torque = m.sign * f64::from(load) * spec.load_unit * spec.stall_torque_nm;
        let want = expected[leg][1];
        assert!(want.abs() > 0.1, "the femur holds the body: {want}");
        assert!(
            (torque - want).abs() <= spec.load_unit * spec.stall_torque_nm,
            "leg {}: {torque} vs {want}",
            leg + 1
        );
    }
}

/// Fault injection: every second answer is 30 ms late, and what follows it waits for it; the
/// controller, waiting 20 ms, calls it a timeout and the next read is clean again.
#[test]
fn late_answers_come_late_and_in_order() {
    let scenario =
        Scenario::load(root().join("configs/scenarios/phantomx-walk-short.toml")).unwrap();
    let names = scenario.simulator.vehicle().legs()[0].limits().names;
    let map = ServoMap::load(
        &root().join("configs/robots/phantomx-xl430/servos.toml"),
        names,
    )
    .unwrap();
    let config = BusVehicleConfig {
        clock: Clock::new(0.01, Pace::Lockstep),
        end_tick: None,
        faults: hexapod_dynamixel::BusFaults {
            late_every: Some(2),
            ..Default::default()
        },
        position_gain_per_s: hexapod_sim::bus_vehicle::POSITION_GAIN_PER_S,
        late_ns: 30_000_000,
    };
    let mut v = BusVehicle::new(scenario, map, config).unwrap();
    let p = hexapod_dynamixel::Protocol::V2;
    let mut ask = Vec::new();
    for id in [1, 2, 3] {
        let mut ping = Vec::new();
        p.write_instruction(id, hexapod_dynamixel::instruction::PING, &[], &mut ping);
        ask.extend_from_slice(&ping);
    }
    let ids_in = |wire: &[u8]| {
        let mut d = hexapod_dynamixel::Decoder::new(p);
        d.push(wire);
        std::iter::from_fn(|| d.next_packet().map(|r| r.unwrap().id)).collect::<Vec<u8>>()
    };
    let (mut wire, mut truths) = (Vec::new(), Vec::new());
    v.poll(&ask, 0, &mut wire, &mut truths);
    assert_eq!(
        ids_in(&wire),
        [1],
        "the second answer is late, and the third waits for it"
    );
    wire.clear();
    v.poll(&[], 29_000_000, &mut wire, &mut truths);
    assert!(wire.is_empty());
    assert_eq!(v.read_timeout(29_000_000), Duration::from_millis(1));
    v.poll(&[], 30_000_000, &mut wire, &mut truths);
    assert_eq!(ids_in(&wire), [2, 3]);
    assert_eq!(v.bus().stats().late, 1);
}
