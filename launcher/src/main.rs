//! `hexapod`: the command-line front end of the hexapod control stack.

use std::process::ExitCode;

use clap::Parser as _;

mod cli;

fn main() -> ExitCode {
    hexapod_runtime::log::init();
    match cli::Cli::parse().execute() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hexapod: {}", hexapod_runtime::error_text(&e));
            ExitCode::FAILURE
        }
    }
}
