//! The `hexapod` command's library: each subcommand's logic, so `main.rs` stays a thin shell.
//!
//! * [`closed_loop`]: simulator + planner + servo in one process (tests, replay).
//! * [`esm`]: `hexapod esm`, the stability of a foot configuration (seed section 5.4.2).
//! * [`esm_plot`]: its figure (the seed's Figures 5.14-5.25) as SVG or PNG.
//! * [`graph_config`]: the graph file of `hexapod run` (tick, link device, supervision).
//! * [`run`]: `hexapod run`, the process graph with recording.
//! * [`replay`]: `hexapod replay FILE --check`, a recording as a regression test.
//! * [`recorder`]: the MCAP recorder (ros2msg schemas, CDR messages).
//! * [`recording`]: a recording read back (shared by replay and profile).
//! * [`profile`]: `hexapod profile`, per-stage latency, jitter, deadline misses.
//! * [`bench`]: `hexapod bench`, the graph against the raw iceoryx2 hop.
//! * [`supervisor`]: the launcher's children (spawn, reap, restart, stop).

pub mod bench;
pub mod graph_config;
pub mod graph_spec;
pub mod playback;
pub mod recording_file;
pub mod replay;
pub mod replay_graph;
pub mod run;
pub mod supervisor;
