//! `hexapod-display`: the operator console, as a task of the graph (`hexapod_display::task`
//! draws and takes the keys; `hexapod_runtime::executor` runs it). Closing it (q, Esc, Ctrl-C)
//! ends the run: the launcher stops the graph.

use anyhow::Context as _;
use hexapod_display::task::{DisplayConfig, DisplayTask};

fn main() -> std::process::ExitCode {
    hexapod_runtime::main_of("hexapod-display", run)
}

fn run() -> anyhow::Result<()> {
    let (config, clock) =
        hexapod_nodes::task_config::parse::<DisplayConfig>(std::env::args().skip(1))?;
    hexapod_nodes::terminal::unblock_hangup()?;
    let terminal =
        ratatui::try_init().context("the console needs a terminal (stdin and stdout)")?;
    // SIGTERM from the launcher (or its death) ends the loop, and the terminal is restored.
    let result = DisplayTask::new(&config, &clock, terminal)
        .and_then(|mut task| Ok(hexapod_runtime::executor::run(&mut task, clock)?));
    ratatui::restore();
    result
}
