//! The closed-loop harness: the simulated vehicle and the robot's control path in one process,
//! without IPC, tick by tick in the graph's order (docs/architecture.md): the vehicle's feedback
//! for tick n, the planner's task planning it with Command(n), the servo's task turning the
//! plan and its feedback into Joints(n), and the vehicle integrating one period under their
//! drives. The planner and the servo run as the tasks the processes run
//! (`hexapod_planner::task`, `hexapod_servo::task`) on the in-process driver
//! ([`hexapod_task::InProcess`]) on a lockstep clock, so gait-bench and the closed-loop tests
//! exercise the same code as the robot: command matching, the servo's feedback window, a
//! tipped vehicle's drives stopping, each message as the graph carries it.
//!
//! Used by the closed-loop tests and reusable for replay. The control path sees only the
//! feedback words; the simulator's truth is returned beside it for judging what really happened.

pub mod course;
pub mod gait_bench;
pub mod servo_speed;

use hexapod_ipc_types::{self as msg, topics};
use hexapod_planner::task::PlannerTask;
use hexapod_planner::tick::{PlannerTick, TickConfig};
use hexapod_planner::{Command, Plan, Planner};
use hexapod_servo::task::ServoTask;
use hexapod_servo::tick::ServoTick;
use hexapod_servo::{ServoOutput, ServoParams};
use hexapod_sim::{Scenario, SimState, Simulator, Truth};
use hexapod_task::{Clock, InProcess, Pace};
use hexapod_vehicle::data_link::FeedbackWords;
use hexapod_vehicle::data_link::wire::DecodeStats;

/// One tick of the loop.
#[derive(Clone, Copy, Debug)]
pub struct Tick {
    /// The feedback the planner saw.
    pub feedback: FeedbackWords,
    /// The plan.
    pub plan: Plan,
    /// The servo's output.
    pub servo: ServoOutput,
    /// What the vehicle really did during the tick (after integrating the drives).
    pub truth: Truth,
}

/// Simulator, planner and servo wired together.
pub struct ClosedLoop {
    sim: Simulator,
    state: SimState,
    feedback: FeedbackWords,
    planner: PlannerTask,
    servo: ServoTask,
    driver: InProcess,
    /// The next tick.
    tick: u64,
    dt_s: f64,
}

impl Clone for ClosedLoop {
    /// The loop as it is between ticks (its driver holds nothing then).
    fn clone(&self) -> ClosedLoop {
        ClosedLoop {
            sim: self.sim.clone(),
            state: self.state,
            feedback: self.feedback,
            planner: self.planner.clone(),
            servo: self.servo.clone(),
            driver: self.driver.between_steps(),
            tick: self.tick,
            dt_s: self.dt_s,
        }
    }
}

/// The planner's grace (the graph's default; never reached: every tick has its Command).
const GRACE_S: f64 = 0.25;

impl ClosedLoop {
    /// A loop on a loaded scenario at tick period `dt_s`.
    pub fn new(scenario: Scenario, dt_s: f64) -> ClosedLoop {
        let planner = Planner::new(scenario.simulator.vehicle().clone());
        ClosedLoop::with_planner(scenario, planner, dt_s)
    }

    /// A loop whose planner was built apart (another gait profile of the same vehicle).
    pub fn with_planner(scenario: Scenario, planner: Planner, dt_s: f64) -> ClosedLoop {
        let feedback = scenario.simulator.sensors(&scenario.initial_state);
        let clock = Clock::new(dt_s, Pace::Lockstep);
        let servo = ServoTick::new(scenario.simulator.vehicle().clone(), ServoParams::default());
        ClosedLoop {
            planner: PlannerTask::new(PlannerTick::new(
                planner,
                TickConfig {
                    clock,
                    grace_s: GRACE_S,
                },
            )),
            servo: ServoTask::new(servo),
            driver: InProcess::new(clock),
            sim: scenario.simulator,
            state: scenario.initial_state,
            feedback,
            tick: 0,
            dt_s,
        }
    }

    /// The simulator (its vehicle, terrain and parameters).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The planner.
    pub fn planner(&self) -> &Planner {
        self.planner.tick().planner()
    }

    /// The simulator's state now.
    pub fn sim_state(&self) -> &SimState {
        &self.state
    }

    /// One tick under `command`.
    pub fn step(&mut self, command: &Command) -> Tick {
        self.step_around(command, |step| step())
    }

    /// One tick under `command`, the planner's step run inside `around` (a test measuring
    /// it, e.g. counting its allocations).
    ///
    /// The control path is the graph's: a fault in it (a task's error, a plan or joints not
    /// made) is a bug of the stack, and panics with its cause.
    pub fn step_around(
        &mut self,
        command: &Command,
        around: impl FnOnce(&mut dyn FnMut() -> Plan) -> Plan,
    ) -> Tick {
        let n = self.tick;
        let stamp = msg::Stamp {
            tick: n,
            seq: n + 1,
            ..msg::Stamp::default()
        };
        let fb = hexapod_link::ipc::feedback(
            &self.feedback,
            self.sim.scales(),
            stamp,
            &DecodeStats::default(),
        );
        let mut cmd = hexapod_planner::ipc::command_message(command, n);
        cmd.stamp.seq = n + 1;
        let (planner, servo) = (
            hexapod_planner::task::WIRING.name,
            hexapod_servo::task::WIRING.name,
        );
        self.driver.deliver(planner, topics::COMMAND, cmd);
        self.driver.deliver(planner, topics::FEEDBACK, fb);
        self.driver.deliver(servo, topics::FEEDBACK, fb);
        let (driver, task) = (&self.driver, &mut self.planner);
        let plan = around(&mut || {
            if let Err(e) = driver.step(task, true) {
                panic!("the planner's task at tick {n}: {e}");
            }
            match task.tick().last_plan() {
                Some(p) => *p,
                None => panic!("the planner made no plan at tick {n}"),
            }
        });
        let Some(plan_msg) = self.driver.take(topics::PLAN) else {
            panic!("the planner published no Plan at tick {n}");
        };
        self.driver.deliver(servo, topics::PLAN, plan_msg);
        if let Err(e) = self.driver.step(&mut self.servo, true) {
            panic!("the servo's task at tick {n}: {e}");
        }
        let Some(joints) = self.driver.take(topics::JOINTS) else {
            panic!("the servo published no Joints at tick {n}");
        };
        let Some(out) = self.servo.tick().last_output() else {
            panic!("the servo made no output at tick {n}");
        };
        let drives = hexapod_link::ipc::drives(&joints);
        let seen = self.feedback;
        let (state, feedback) = self.sim.step(&self.state, Some(&drives), self.dt_s);
        self.state = state;
        self.feedback = feedback;
        self.tick += 1;
        Tick {
            feedback: seen,
            plan,
            servo: out,
            truth: self.sim.truth(&self.state),
        }
    }
}
