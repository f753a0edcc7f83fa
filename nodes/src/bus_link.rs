//! The link process over a Dynamixel bus (`protocol = "dynamixel1"` or `"dynamixel2"`): the
//! servo map checked against the vehicle's joints, the serial line opened, and the bus task
//! ([`hexapod_link::bus_task`]) run on it; the torque goes off whatever ended it.

use std::path::Path;
use std::time::Duration;

use hexapod_clock::Clock;
use hexapod_dynamixel::{SerialLine, ServoMap};
use hexapod_link::bus_line::BusLine;
use hexapod_link::bus_task::{BusTask, BusTimes};
use hexapod_link::config::LinkConfig;
use hexapod_runtime::service_file::Service;
use hexapod_vehicle::{LegKinematics, Vehicle};

/// How long each servo's answer is waited for in real time (a USB adapter's latency timer
/// can add 16 ms: `hexapod doctor` checks it).
const ANSWER_TIMEOUT: Duration = Duration::from_millis(20);
/// A run whose ticks come from its inputs: what a tick computes may not depend on how fast the
/// machine is, so an answer that is only late is waited for; only a servo that is not there
/// times out.
const DRIVEN_ANSWER_TIMEOUT: Duration = Duration::from_secs(1);

/// Runs the link of `service` over the servo bus of the map at `robot` until the graph stops.
pub fn run(service: &Service<LinkConfig>, robot: &Path) -> anyhow::Result<()> {
    let (a, clock): (&LinkConfig, Clock) = (&service.config, service.clock);
    let vehicle = Vehicle::load(&a.vehicle)?;
    let limits = *vehicle.legs()[0].limits();
    let map = ServoMap::load(robot, limits.names)?;
    let problems = map.check_limits(limits.min, limits.max, limits.names);
    anyhow::ensure!(
        problems.is_empty(),
        "servo map {}:\n  {}",
        robot.display(),
        problems.join("\n  ")
    );
    let line = SerialLine::open(&a.line.device, a.line.baud)
        .map_err(|e| anyhow::anyhow!("serial device {}: {e}", a.line.device))?;
    let timeout = if clock.ticks_by_time() {
        ANSWER_TIMEOUT
    } else {
        DRIVEN_ANSWER_TIMEOUT
    };
    let bus = BusLine::new(map, vehicle, a.line.bus_policy, timeout)
        .stale_after(a.line.stale_ticks)
        .tick_period(clock.period_s());
    let times = BusTimes {
        watchdog: Duration::from_secs_f64(a.watchdog_s),
        stale_stop: Duration::from_secs_f64(a.line.stale_stop_s),
    };
    let mut task = BusTask::new(bus, line, clock, a.paced_by_launcher, times);
    let result = service.run(&mut task);
    // Torque off whatever ended the task.
    task.release()?;
    Ok(result?)
}
