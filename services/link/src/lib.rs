//! The serial link driver between the control computer and the vehicle (simulated or real):
//! the `hexapod-link` binary moves the OSU data-link frames (`hexapod_vehicle::data_link::wire`)
//! between the serial device and the graph.
//!
//! * [`line`]: both directions as state machines (tick order, dedupe, the watchdog).
//! * [`ipc`]: frames to and from messages.
//! * [`pace`]: lockstep's pace, the launcher's recorder included.
//! * [`task`]: both directions as tasks of the graph.
//! * [`bus_line`]: the link over a Dynamixel servo bus instead.

pub mod bus_line;
pub mod bus_task;
pub mod config;
pub mod ipc;
pub mod line;
pub mod pace;
pub mod protocol;
pub mod task;

pub use line::{DriveLine, FeedbackLine};
pub use protocol::LineProtocol;
