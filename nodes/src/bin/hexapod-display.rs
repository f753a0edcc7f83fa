//! `hexapod-display`: the operator console, as a task of the graph (`hexapod_display::task`
//! draws and takes the keys; `hexapod_runtime::executor` runs it). Closing it (q, Esc, Ctrl-C)
//! ends the run: the launcher stops the graph.

use anyhow::Context as _;
use hexapod_display::task::{DisplayConfig, DisplayTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-display", run)
}

fn run() -> anyhow::Result<()> {
    let service = hexapod_runtime::service_file::load::<DisplayConfig>("hexapod-display")?;
    hexapod_nodes::terminal::unblock_hangup()?;
    let terminal =
        ratatui::try_init().context("the console needs a terminal (stdin and stdout)")?;
    // SIGTERM from the launcher (or its death) ends the loop, and the terminal is restored.
    let result = DisplayTask::new(&service.config, &service.clock, terminal)
        .and_then(|mut task| Ok(service.run(&mut task)?));
    ratatui::restore();
    result
}
