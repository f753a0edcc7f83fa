//! The service processes of the graph, one binary each under `src/bin/`, each a few lines: it
//! reads its configuration from the one file its command line names ([`hexapod_runtime::service_file`]), builds
//! its task, and hands it to the executor ([`hexapod_runtime::executor`]), which opens the
//! ports the graph file declares for it. What a process needs besides (the simulator's
//! pseudo-terminal, the link's two directions on one line, the Foxglove view's server) is here,
//! one module each; the logic is in the service libraries, unit-tested there and replayed by
//! `hexapod replay --check`.

pub mod bus_link;
pub mod foxglove;
pub mod link;
pub mod serial;
pub mod sim;
pub mod terminal;
