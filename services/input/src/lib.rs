//! Operator input for the hexapod graph: every source merged into one Command per tick
//! ([`operator`]): a gamepad ([`gamepad`]), a station on another computer
//! ([`remote`]), the console's keys ([`keyboard`]), and the scenario's
//! script ([`timeline`]), through one of the seed's three joystick assignments ([`assignment`], [`vertut`]), paced
//! one period ahead of the vehicle ([`pacing`]).

pub mod assignment;
pub mod gamepad;
pub mod keyboard;
pub mod operator;
pub mod pacing;
pub mod remote;
pub mod task;
pub mod timeline;
pub mod vertut;

pub use operator::{Operator, OperatorCommand, OperatorConfig};
pub use pacing::InputTick;
pub use timeline::{Input, Timeline, TimelineError};
