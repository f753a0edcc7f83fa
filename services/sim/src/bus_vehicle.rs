//! The simulated vehicle behind a virtual Dynamixel bus: each joint is one virtual servo of
//! the robot's servo map, answering the link as the real servo would, and the servos' own
//! position loops drive the simulator's joints.
//!
//! * A servo with torque on turns towards its goal at `gain (goal - position)`, no faster than
//!   its goal velocity and the motor allow (the goal velocity is the profile velocity in 2.0,
//!   the moving speed in 1.0); the joint follows with the actuators' lag, as every simulated
//!   joint does. A servo with torque off is not driven (its gearbox holds the joint: ASSUMED).
//! * What each servo reads (position, velocity, load) comes from its joint, through the servo
//!   map; its load is `J^T F` of the foot's force on the ground.
//! * Lockstep: every write of the goals is one tick, stepped before the next instruction is
//!   executed, so the reads that follow see the tick the goals were for. Real time: a tick every
//!   period, with the goals the servos hold.
//! * There is no tick number on a Dynamixel bus, and nothing is sent unasked.

use std::time::Duration;

use hexapod_dynamixel::{BusFaults, Protocol, ServoMap, VirtualBus, VirtualServo};
use hexapod_ipc_types as msg;
use hexapod_vehicle::{LEG_COUNT, LegKinematics};

use crate::actuator::position_servo_rate;
use crate::line::MAX_READ_WAIT;
use crate::sim::{Actuation, truth_message};
use crate::{Scenario, SimState, Simulator};
use hexapod_clock::{Clock, StepSchedule};

/// How the vehicle runs.
#[derive(Clone, Debug, PartialEq)]
pub struct BusVehicleConfig {
    /// The run's clock: a tick per period, or per write of the goals.
    pub clock: Clock,
    /// The first tick not run.
    pub end_tick: Option<u64>,
    /// Faults to inject on the bus.
    pub faults: BusFaults,
    /// The servos' position-loop gain, /s (ASSUMED: 20 /s, a 50 ms time constant).
    pub position_gain_per_s: f64,
    /// How late a late answer is (`faults.late_every`), ns.
    pub late_ns: u64,
}

/// The default position-loop gain of the virtual servos, /s.
pub const POSITION_GAIN_PER_S: f64 = 20.0;

/// The vehicle and its map do not go together.
#[derive(Debug, thiserror::Error)]
pub enum BusVehicleError {
    /// The map's servos cannot reach what the vehicle's joints may be asked.
    #[error("the servo map does not fit the vehicle {vehicle}:\n  {}", .problems.join("\n  "))]
    Limits {
        /// The vehicle's name.
        vehicle: String,
        /// One line per joint end.
        problems: Vec<String>,
    },
    /// The servo map could not be read.
    #[error(transparent)]
    Map(#[from] hexapod_dynamixel::ServoMapError),
    /// The map's servos speak the other protocol.
    #[error("the servos of {robot} speak {map:?}, not the bus's {bus:?}")]
    Protocol {
        /// The servo map.
        robot: std::path::PathBuf,
        /// Its protocol.
        map: Protocol,
        /// The bus's.
        bus: Protocol,
    },
    /// The bus could not be built from the map.
    #[error(transparent)]
    Bus(#[from] hexapod_dynamixel::BusError),
}

/// The vehicle's side of the bus.
pub struct BusVehicle {
    sim: Simulator,
    state: SimState,
    map: ServoMap,
    bus: VirtualBus,
    config: BusVehicleConfig,
    /// When a step by time is due.
    schedule: StepSchedule,
    /// Late answers held back: when each is due, and its bytes.
    late: Vec<(u64, Vec<u8>)>,
}

impl BusVehicle {
    /// The vehicle of `scenario` with the servos of `map`, at tick 0.
    pub fn new(
        scenario: Scenario,
        map: ServoMap,
        config: BusVehicleConfig,
    ) -> Result<BusVehicle, BusVehicleError> {
        let sim = scenario.simulator;
        let limits = sim.vehicle().legs()[0].limits();
        let problems = map.check_limits(limits.min, limits.max, limits.names);
        if !problems.is_empty() {
            return Err(BusVehicleError::Limits {
                vehicle: sim.vehicle().config().vehicle.name.clone(),
                problems,
            });
        }
        let servos: Vec<VirtualServo> = map
            .servo
            .iter()
            .flatten()
            .map(|s| VirtualServo::new(s.model, s.id))
            .collect();
        let bus = VirtualBus::new(map.protocol, servos, config.faults.clone())?;
        let mut vehicle = BusVehicle {
            sim,
            state: scenario.initial_state,
            map,
            bus,
            schedule: StepSchedule::new(config.clock),
            config,
            late: Vec::new(),
        };
        update_present(
            &vehicle.sim,
            &vehicle.state,
            &vehicle.map,
            vehicle.bus.servos_mut(),
        );
        Ok(vehicle)
    }

    /// The vehicle of `scenario` with the servos of the map at `robot`, on a bus of
    /// `protocol` (refused if the map's servos speak the other one).
    pub fn from_robot(
        scenario: Scenario,
        robot: &std::path::Path,
        protocol: Protocol,
        config: BusVehicleConfig,
    ) -> Result<BusVehicle, BusVehicleError> {
        let names = scenario.simulator.vehicle().legs()[0].limits().names;
        let map = ServoMap::load(robot, names)?;
        if map.protocol != protocol {
            return Err(BusVehicleError::Protocol {
                robot: robot.to_owned(),
                map: map.protocol,
                bus: protocol,
            });
        }
        BusVehicle::new(scenario, map, config)
    }

    /// Starts the clock at `now_ns`.
    pub fn start(&mut self, now_ns: u64) {
        self.schedule.start(now_ns);
    }

    /// The tick the vehicle is at.
    pub fn tick(&self) -> u64 {
        self.state.tick
    }

    /// The run is over: no more steps.
    pub fn ended(&self) -> bool {
        self.config
            .end_tick
            .is_some_and(|end| self.state.tick + 1 >= end)
    }

    /// The bus, as it stands.
    pub fn bus(&self) -> &VirtualBus {
        &self.bus
    }

    /// How long the next read of the line may wait at `now_ns`: never past a real-time step.
    pub fn read_timeout(&self, now_ns: u64) -> Duration {
        let step = self.schedule.wait_at(now_ns, MAX_READ_WAIT, !self.ended());
        match self.late.first() {
            Some((due, _)) => step.min(Duration::from_nanos(due.saturating_sub(now_ns))),
            None => step,
        }
    }

    /// The ground truth now.
    pub fn truth(&self) -> msg::Truth {
        truth_of(&self.sim, &self.state)
    }

    /// One pass at `now_ns` with the bytes read (maybe none): the servos answer into `wire`;
    /// each tick stepped pushes its truth to `truths`.
    pub fn poll(
        &mut self,
        bytes: &[u8],
        now_ns: u64,
        wire: &mut Vec<u8>,
        truths: &mut Vec<msg::Truth>,
    ) {
        let stepped_by_writes = !self.config.clock.ticks_by_time() && !self.ended();
        let (sim, state, map, config) = (&self.sim, &mut self.state, &self.map, &self.config);
        // What was held back and is due goes first; a late answer holds back what follows it.
        while self.late.first().is_some_and(|(due, _)| *due <= now_ns) {
            wire.extend_from_slice(&self.late.remove(0).1);
        }
        let start = wire.len();
        self.bus.receive_stepping(bytes, wire, |servos| {
            if stepped_by_writes {
                step(sim, state, map, config, servos);
                truths.push(truth_of(sim, state));
            }
        });
        if let Some(from) = self.bus.late_from() {
            let held = wire.split_off(start + from);
            self.late.push((now_ns + self.config.late_ns, held));
        } else if !self.late.is_empty() && wire.len() > start {
            // Answers after a late one wait for it, in order.
            let after = wire.split_off(start);
            let due = self.late.last().map_or(now_ns, |l| l.0);
            self.late.push((due, after));
        }
        if !self.ended() && self.schedule.due(now_ns) {
            step(
                &self.sim,
                &mut self.state,
                &self.map,
                &self.config,
                self.bus.servos_mut(),
            );
            truths.push(truth_of(&self.sim, &self.state));
        }
    }
}

/// The bus holds the servos in the map's order: legs, then joints.
fn slot(leg: usize, joint: usize) -> usize {
    3 * leg + joint
}

fn truth_of(sim: &Simulator, state: &SimState) -> msg::Truth {
    let stamp = msg::Stamp {
        tick: state.tick,
        ..msg::Stamp::default()
    };
    truth_message(&sim.truth(state), stamp)
}

/// One tick: each servo's loop sets its joint's rate, the simulator steps, the servos read
/// the new state.
fn step(
    sim: &Simulator,
    state: &mut SimState,
    map: &ServoMap,
    config: &BusVehicleConfig,
    servos: &mut [VirtualServo],
) {
    let rates: [[f64; 3]; LEG_COUNT] = core::array::from_fn(|leg| {
        core::array::from_fn(|j| {
            let mapped = &map.servo[leg][j];
            let servo = &servos[slot(leg, j)];
            match servo.goal() {
                Some(goal) => {
                    let spec = servo.model().spec();
                    let tick = servo.get(spec.goal_position) as i32;
                    let joint_goal = mapped.angle_rad(tick);
                    // The servo's rate limit, at the joint.
                    let max = goal.max_rate_rad_s * spec.ticks_per_rad / mapped.ticks_per_rad;
                    let q = state.joints[leg][j].position;
                    position_servo_rate(joint_goal, q, config.position_gain_per_s, max)
                }
                None => 0.0,
            }
        })
    });
    let (next, _) = sim.actuate(state, Actuation::Rates(&rates), config.clock.period_s());
    *state = next;
    update_present(sim, state, map, servos);
}

/// Sets what every servo reads from its joint.
fn update_present(sim: &Simulator, state: &SimState, map: &ServoMap, servos: &mut [VirtualServo]) {
    let torque = sim.joint_torques(state);
    for leg in 0..LEG_COUNT {
        for j in 0..3 {
            let m = &map.servo[leg][j];
            let servo = &mut servos[slot(leg, j)];
            let spec = servo.model().spec();
            let joint = state.joints[leg][j];
            // The servo's own angle: its tick (unclamped) from its centre.
            let tick = m.zero_tick + m.sign * m.ticks_per_rad * joint.position;
            let servo_rad = (tick - f64::from(spec.center_tick)) / spec.ticks_per_rad;
            let gear = m.ticks_per_rad / spec.ticks_per_rad;
            servo.set_present(
                servo_rad,
                m.sign * joint.rate * gear,
                m.sign * torque[leg][j] / gear,
            );
        }
    }
}
