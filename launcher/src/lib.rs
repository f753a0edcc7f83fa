//! The `hexapod` command's library: each subcommand's logic, so `main.rs` stays a thin shell.
//!
//! * [`graph_config`]: the graph file of `hexapod run` (tick, link device, supervision).
//! * [`graph_spec`]: the graph's services and topics, written once.
//! * [`run`]: `hexapod run`, the process graph with recording.
//! * [`replay`], [`replay_graph`]: `hexapod replay`, a recording as a regression test.
//! * [`playback`]: a recording published on a graph.
//! * [`recording_file`]: where a run's recording is written, never lost.
//! * [`bench`]: `hexapod bench`, the graph against the raw iceoryx2 hop.
//! * [`supervisor`]: the launcher's children (spawn, reap, restart, stop).
//! * [`service_log`]: the services' logs, collected for the screen and the recording.
//! * [`servos`]: `hexapod servos`, bring-up of a robot's servo bus.

pub mod bench;
pub mod checkpoint;
pub mod deploy;
pub mod doctor;
mod drain;
mod events;
pub mod fault;
pub mod graph_config;
pub mod graph_spec;
pub mod playback;
mod record;
pub mod recording_file;
pub mod replay;
pub mod replay_console;
pub mod replay_graph;
pub mod run;
pub mod service_log;
pub mod servos;
pub mod snapshot;
pub mod station;
pub mod supervisor;
pub mod work_dir;
