//! `hexapod-link`: the serial link driver. Feedback frames from the vehicle become Feedback(n);
//! Joints(n) become drive frames, each answered by a Status(n) stamped with the time the Joints
//! arrived (the control path's last hop). The same driver serves the simulator's pseudo-terminal
//! and a real `/dev/tty*` device, on the OSU data link or a Dynamixel bus
//! (`hexapod_nodes::link` runs its tasks; `hexapod_link` holds the rules).

use hexapod_link::config::LinkConfig;

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-link", run)
}

fn run() -> anyhow::Result<()> {
    hexapod_nodes::link::run(&hexapod_runtime::service_file::load::<LinkConfig>(
        "hexapod-link",
    )?)
}
