//! `hexapod-sim`: the simulated vehicle at the far end of the serial link. It answers drive
//! frames with feedback frames (`hexapod_sim::serial_vehicle`) or, with `bus`, answers as the
//! robot's Dynamixel servos (`hexapod_sim::bus_vehicle`), publishing the ground truth of every
//! tick (`hexapod_nodes::sim` runs it).

use hexapod_sim::config::SimConfig;

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-sim", run)
}

fn run() -> anyhow::Result<()> {
    hexapod_nodes::sim::run(&hexapod_runtime::service_file::load::<SimConfig>(
        "hexapod-sim",
    )?)
}
