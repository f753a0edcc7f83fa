//! The serial link between the control computer and the vehicle (simulated or real).
//!
//! * [`wire`]: the frames of the OSU data link (18 drive words, 72 feedback words) with CRC,
//!   a streaming decoder that resynchronizes after garbage, and drop counters.
//! * [`crc16`]: the frame check.

pub mod crc16;
pub mod wire;

pub use wire::{DecodeStats, Decoder, Frame, Payload};
