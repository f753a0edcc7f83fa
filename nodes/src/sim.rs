//! The simulated vehicle's process: it creates a pseudo-terminal pair, hands the slave's path
//! to the link driver (through `pty_path_file`, or on stdout for an outside tool), waits at the
//! start barrier, and runs the vehicle at the master's end as a task
//! ([`hexapod_sim::task::SimTask`]).

use std::time::Duration;

use hexapod_sim::Scenario;
use hexapod_sim::config::SimConfig;
use hexapod_sim::far_end;
use hexapod_sim::task::{SimTask, WIRING};
use serialport::SerialPort as _;

use crate::serial::{PtyLine, write_whole};
use hexapod_runtime::service_file::Service;

/// How often the start file is looked for.
const START_POLL: Duration = Duration::from_millis(2);

/// Runs the simulated vehicle of `service` until its run ends or the graph stops.
pub fn run(service: &Service<SimConfig>) -> anyhow::Result<()> {
    let (config, clock) = (&service.config, service.clock);
    let line = config.line()?;
    let scenario = Scenario::load(&config.scenario)?;
    let vehicle = far_end::open(scenario, line, clock, config.end_tick)?;
    let (master, slave) = serialport::TTYPort::pair()?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no name"))?;
    // In the graph (its truth publisher open) before the start barrier, which waits for it.
    let joined = service.join(&WIRING)?;
    // The line is handed over once the vehicle is about to serve it: to the launcher through
    // the file, to a person (or an outside tool) on stdout when there is no file.
    match &config.pty_path_file {
        Some(file) => write_whole(file, &path)?,
        None => println!("{path}"),
    }
    while config.start_file.as_ref().is_some_and(|f| !f.exists()) {
        if !joined.running() {
            return Ok(());
        }
        std::thread::sleep(START_POLL);
    }
    joined.run(&mut SimTask::new(vehicle, PtyLine(master)), clock)?;
    drop(slave);
    Ok(())
}
