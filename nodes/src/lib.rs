//! The service processes of the graph, one binary each under `src/bin/`. Each is a shell: it
//! parses its flags, joins the graph with a [`hexapod_runtime::Node`], and moves samples between
//! the graph and its library's tick struct (the logic, unit-tested there and replayed by
//! `hexapod replay --check`). Nothing here decides anything a test would want to check.

pub mod bus_link;
pub mod clock_args;
pub mod serial;
pub mod task_config;
pub mod terminal;
