//! The operator station's link across computers: a bridge on the `zenoh` crate, one on the
//! robot and one on the operator's laptop, that carries only what its table names
//! ([`config`]), our own message types checked on arrival ([`wire`]), over one TCP session with
//! a lease and, off the robot's own machine, credentials ([`session`]). The control path
//! stays on the robot, on shared memory, and never waits for the network: the safe stop when
//! the link goes is the robot's input service's (`hexapod_input::remote`), not the bridge's.
//!
//! * [`task`]: the bridge as a task, either side.
//! * [`script`]: a scripted operator for a station (the two-computer test).

pub mod config;
pub mod script;
pub mod session;
pub mod task;
pub mod wire;

pub use config::{BridgeConfig, Side};
pub use task::BridgeTask;
