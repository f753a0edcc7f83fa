//! `hexapod-servo`: for each Plan(n), with the Feedback it was made from, the Jacobian servo ->
//! Joints(n), as a task of the graph (`hexapod_servo::task` steps;
//! `hexapod_runtime::executor` runs it).

use hexapod_servo::task::{ServoConfig, ServoTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-servo", run)
}

fn run() -> anyhow::Result<()> {
    let service = hexapod_runtime::service_file::load::<ServoConfig>("hexapod-servo")?;
    let mut task = ServoTask::from_config(&service.config)?;
    Ok(service.run(&mut task)?)
}
