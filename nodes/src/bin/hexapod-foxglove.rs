//! `hexapod-foxglove`: the live view in Foxglove, a reader of every graph topic served on a
//! Foxglove WebSocket server, with the 3D scene built from them (`hexapod_nodes::foxglove`
//! serves it; `hexapod_foxglove` builds it).

use hexapod_foxglove::config::ViewConfig;

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-foxglove", run)
}

fn run() -> anyhow::Result<()> {
    hexapod_nodes::foxglove::run(&hexapod_runtime::service_file::load::<ViewConfig>(
        "hexapod-foxglove",
    )?)
}
