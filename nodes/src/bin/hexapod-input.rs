//! `hexapod-input`: the operator's Command of every tick, from the console's keys (the `key`
//! topic), a gamepad (with `--gamepad`) and the scenario's script, as a task of the graph
//! (`hexapod_input::task` steps; `hexapod_runtime::executor` runs it).

use hexapod_input::task::{InputConfig, InputTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-input", run)
}

fn run() -> anyhow::Result<()> {
    let (config, clock) =
        hexapod_nodes::task_config::parse::<InputConfig>(std::env::args().skip(1))?;
    let mut task = InputTask::from_config(&config, &clock)?;
    Ok(hexapod_runtime::executor::run(&mut task, clock)?)
}
