//! The message types shared by every process of the hexapod graph (docs/architecture.md):
//! `#[repr(C)]`, `Copy`, fixed-size, zero-copy over iceoryx2 with stable type names, each with
//! its ROS 2 `.msg` definition and CDR encoding so MCAP recordings open in Foxglove and the
//! official readers.
//!
//! This crate is plain data: it knows nothing of iceoryx2's runtime (only its zero-copy marker
//! trait and derive), so every service library can depend on it and stay free of the IPC layer
//! (`hexapod-runtime` holds that).
//!
//! * [`messages`]: the topic types, all starting with a [`messages::Stamp`].
//! * [`ros`]: `.msg` definitions and CDR, generated from the field lists.
//! * [`cdr`]: the CDR writer and reader.
//! * [`topics`]: the graph's topics, typed by their messages.
//! * [`wire`]: the codes inside messages (mode, phase, event kind, ...) as enums.
//! * [`warnings`]: the Plan's warning bits and their operator texts.
//! * [`key_codes`]: the `key` topic's codes for the arrow keys.

pub mod cdr;
pub mod key_codes;
pub mod messages;
pub mod ros;
pub mod topics;
pub mod warnings;
pub mod wire;

/// The zero-copy marker of iceoryx2 (trait and derive, both named `ZeroCopySend`), re-exported
/// for [`ros_message!`]: the only part of iceoryx2 a message needs.
pub use iceoryx2_bb_derive_macros::ZeroCopySend;
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
pub use messages::*;
pub use ros::{RosField, RosMessage};
pub use warnings::Warnings;
pub use wire::{
    Driver, EventKind, ModeKey, Phase, RefusalCode, ServiceState, StampFlags, StopReason,
    TransferStage,
};

/// A topic message: it begins with a [`Stamp`].
pub trait Stamped: RosMessage {
    /// The header.
    fn stamp(&self) -> &Stamp;
    /// The header, to fill in.
    fn stamp_mut(&mut self) -> &mut Stamp;
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn stamp(&self) -> &Stamp { &self.stamp }
            fn stamp_mut(&mut self) -> &mut Stamp { &mut self.stamp }
        }
    )*};
}

stamped!(
    Command, Feedback, Plan, Joints, Key, Event, Status, Truth, Teleop, Remote, Link
);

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
    /// The Foxglove live view.
    Foxglove = 7,
    /// The bridge to the operator station on another computer.
    Bridge = 8,
}

impl Driver {
    /// The driver of a `Command::driver` code (an unknown code: [`Driver::Unknown`]).
    pub fn from_code(code: u8) -> Driver {
        Driver::try_from(code).unwrap_or(Driver::Unknown)
    }

    /// Its name on the console.
    pub fn name(self) -> &'static str {
        match self {
            Driver::Unknown => "-",
            Driver::Script => "script",
            Driver::Keys => "keys",
            Driver::Gamepad => "gamepad",
            Driver::Teleop => "foxglove teleop",
            Driver::Remote => "station",
        }
    }
}

impl Source {
    /// Every source, by code.
    pub const ALL: [Source; 9] = [
        Source::Launcher,
        Source::Input,
        Source::Planner,
        Source::Servo,
        Source::Link,
        Source::Sim,
        Source::Display,
        Source::Foxglove,
        Source::Bridge,
    ];
}
