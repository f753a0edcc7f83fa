//! The runtime of the hexapod process graph (docs/architecture.md): everything that touches
//! iceoryx2 or the operating system on behalf of a service, so that the service libraries stay
//! plain, deterministic values (they depend on `hexapod-ipc-types` only).
//!
//! * [`node`]: the [`Node`] a service joins the graph with: typed [`Publisher`]s that own the
//!   sequence number, source and send time of every sample, waiting [`Subscriber`]s and
//!   non-waiting [`Reader`]s, and [`Node::spin`], the one main loop (termination, timeout, idle
//!   refresh).
//! * [`graph`]: the iceoryx2 ports underneath (one publish-subscribe and one event service per
//!   topic), the wake-up variants, CPU placement, the parent-death signal and cleanup.
//! * [`executor`]: a [`hexapod_task::Task`] as a process of the graph (its declared ports,
//!   stepped on its trigger).
//! * [`clock`]: CLOCK_MONOTONIC, for stamps and the shells' real-time waits only.
//! * [`idle_poll`]: the control CPUs kept awake at `SCHED_IDLE` while the services sleep.
//! * [`report`]: the one-line error a process ends with.

pub mod clock;
pub mod executor;
pub mod graph;
pub mod iceoryx2_config;
pub mod idle_poll;
pub mod log;
pub mod node;
pub mod realtime;
pub mod report;
pub mod service_file;
pub mod stall_probe;

pub use clock::monotonic_ns;
pub use graph::GraphError;
pub use node::{
    Message, Next, Node, Publisher, Reader, Receive, Refresh, Subscriber, Trigger, Wait,
};
pub use report::{FATAL_EXIT, Fatal, error_text, main_of};
