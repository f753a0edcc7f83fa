//! Operator input for the hexapod graph. Today: the scenario timeline ([`timeline`]), scripted
//! maneuvers published as one Command per tick.

pub mod timeline;

pub use timeline::{Input, Timeline, TimelineError};
