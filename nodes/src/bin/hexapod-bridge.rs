//! `hexapod-bridge`: the link to the other computer (the robot's side or the station's), a
//! zenoh bridge that carries only what its table names (`hexapod_bridge::task`). It runs on
//! its own real-time step, not the run's tick: no control service waits for it.

use hexapod_bridge::{BridgeConfig, BridgeTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-bridge", run)
}

fn run() -> anyhow::Result<()> {
    let service = hexapod_runtime::service_file::load::<BridgeConfig>("hexapod-bridge")?;
    let mut task = BridgeTask::new(service.config.clone())?;
    let clock = hexapod_task::Clock::new(
        hexapod_bridge::task::STEP.as_secs_f64(),
        hexapod_task::Pace::RealTime,
    );
    hexapod_runtime::executor::run_declared(&mut task, clock, service.ports.as_ref())?;
    Ok(())
}
