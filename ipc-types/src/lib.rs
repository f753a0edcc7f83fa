//! The message types shared by every process of the hexapod graph (design.md section 4):
//! `#[repr(C)]`, `Copy`, fixed-size, zero-copy over iceoryx2 with stable type names, each with
//! its ROS 2 `.msg` definition and CDR encoding so MCAP recordings open in Foxglove and the
//! official readers.
//!
//! * [`messages`]: the topic types, all starting with a [`messages::Stamp`].
//! * [`ros`]: `.msg` definitions and CDR, generated from the field lists.
//! * [`cdr`]: the CDR writer and reader.
//! * [`graph`]: iceoryx2 ports per topic, with a per-run prefix.
//! * [`warnings`]: the Plan's warning bits and their operator texts.
//! * [`key_codes`]: the `key` topic's codes for the arrow keys.

pub mod cdr;
pub mod graph;
pub mod key_codes;
pub mod messages;
pub mod ros;
pub mod warnings;

/// The zero-copy marker of iceoryx2, re-exported for [`ros_message!`].
pub use iceoryx2::prelude::ZeroCopySend;
pub use messages::*;
pub use ros::{RosField, RosMessage};
pub use warnings::Warnings;

/// A topic message: it begins with a [`Stamp`].
pub trait Stamped: RosMessage {
    /// The header.
    fn stamp(&self) -> &Stamp;
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn stamp(&self) -> &Stamp { &self.stamp }
        }
    )*};
}

stamped!(Command, Feedback, Plan, Joints, Key, Event, Status, Truth);

/// The services of the graph, as `Stamp::source` and in events and status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Source {
    /// The launcher and its recorder.
    Launcher = 0,
    /// Operator input.
    Input = 1,
    /// The planner.
    Planner = 2,
    /// The servo.
    Servo = 3,
    /// The serial link driver.
    Link = 4,
    /// The simulated vehicle.
    Sim = 5,
    /// The operator display.
    Display = 6,
}

/// The topics, each an iceoryx2 publish-subscribe service `hexapod/<topic>` (and an event
/// service of the same name for wake-ups), with its message type's schema name.
pub const TOPICS: [(&str, &str); 8] = [
    ("command", <Command as RosMessage>::NAME),
    ("feedback", <Feedback as RosMessage>::NAME),
    ("plan", <Plan as RosMessage>::NAME),
    ("joints", <Joints as RosMessage>::NAME),
    ("key", <Key as RosMessage>::NAME),
    ("event", <Event as RosMessage>::NAME),
    ("status", <Status as RosMessage>::NAME),
    ("truth", <Truth as RosMessage>::NAME),
];

/// The iceoryx2 service name of a topic.
pub fn service_name(topic: &str) -> String {
    format!("hexapod/{topic}")
}

/// CLOCK_MONOTONIC in ns: the clock of `Stamp::t_pub_ns` and of recording log times (timing
/// only; no algorithm reads it).
pub fn monotonic_ns() -> u64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64)
        .unwrap_or(0)
}
