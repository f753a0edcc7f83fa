//! `hexapod-planner`: for each Feedback(n), with Command(n), one planner step -> Plan(n), as a
//! task of the graph (`hexapod_planner::task` steps; `hexapod_runtime::executor` runs it).

use hexapod_planner::task::{PlannerConfig, PlannerTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-planner", run)
}

fn run() -> anyhow::Result<()> {
    let (config, clock) =
        hexapod_nodes::task_config::parse::<PlannerConfig>(std::env::args().skip(1))?;
    let mut task = PlannerTask::from_config(&config, clock)?;
    Ok(hexapod_runtime::executor::run(&mut task, clock)?)
}
