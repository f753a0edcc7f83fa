//! `hexapod-planner`: for each Feedback(n), with Command(n), one planner step -> Plan(n), as a
//! task of the graph (`hexapod_planner::task` steps; `hexapod_runtime::executor` runs it).

use hexapod_planner::task::{PlannerConfig, PlannerTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-planner", run)
}

fn run() -> anyhow::Result<()> {
    let service = hexapod_runtime::service_file::load::<PlannerConfig>("hexapod-planner")?;
    let mut task = PlannerTask::from_config(&service.config, service.clock)?;
    Ok(service.run(&mut task)?)
}
