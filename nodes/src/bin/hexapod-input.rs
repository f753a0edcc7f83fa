//! `hexapod-input`: the operator's Command of every tick, from the console's keys (the `key`
//! topic), a gamepad (with `--gamepad`) and the scenario's script, as a task of the graph
//! (`hexapod_input::task` steps; `hexapod_runtime::executor` runs it).

use hexapod_input::task::{InputConfig, InputTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-input", run)
}

fn run() -> anyhow::Result<()> {
    let service = hexapod_runtime::service_file::load::<InputConfig>("hexapod-input")?;
    let mut task = InputTask::from_config(&service.config, &service.clock)?;
    Ok(service.run(&mut task)?)
}
