//! `hexapod-servo`: for each Plan(n), with the Feedback it was made from, the Jacobian servo ->
//! Joints(n), as a task of the graph (`hexapod_servo::task` steps;
//! `hexapod_runtime::executor` runs it).

use hexapod_servo::task::{ServoConfig, ServoTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-servo", run)
}

fn run() -> anyhow::Result<()> {
    let (config, clock) =
        hexapod_nodes::task_config::parse::<ServoConfig>(std::env::args().skip(1))?;
    let mut task = ServoTask::from_config(&config)?;
    Ok(hexapod_runtime::executor::run(&mut task, clock)?)
}
