//! A replay's state after one tick, carried by a recording that begins mid-run (a flight
//! recorder's snapshot): `hexapod replay --check` resumes from it instead of from the run's
//! start, which the file no longer holds.
//!
//! It is the state of the replay's planner and servo ticks (each crate saves its own:
//! [`hexapod_planner::checkpoint`], [`hexapod_servo::ServoTick::save`]) and the sequence
//! numbers the replay follows, taken by the recorder's own replay of the run as it records
//! ([`crate::snapshot`]). It travels as an MCAP attachment, [`ATTACHMENT`].

/// The attachment's name.
pub const ATTACHMENT: &str = "checkpoint.bin";
/// Its media type.
pub const MEDIA_TYPE: &str = "application/x-hexapod-checkpoint";

/// The replay after the plan of `tick`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// The last tick replayed: a resumed replay begins with the plan after it.
    pub tick: u64,
    /// That plan's seq (the replay's gap and restart detection goes on from it).
    pub last_plan_seq: u64,
    /// The last Joints' seq.
    pub last_joints_seq: u64,
    /// The planner's tick, saved.
    pub planner: Vec<u8>,
    /// The servo's tick, saved.
    pub servo: Vec<u8>,
}

impl Checkpoint {
    /// As the attachment's bytes.
    pub fn encode(&self) -> Vec<u8> {
        // Encoding plain data into a growable buffer cannot fail.
        postcard::to_allocvec(self).unwrap_or_default()
    }

    /// From the attachment's bytes.
    pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        postcard::from_bytes(bytes).map_err(CheckpointError)
    }
}

/// A recording's checkpoint attachment that does not decode.
#[derive(Debug, thiserror::Error)]
#[error("{ATTACHMENT} unreadable: {0}")]
pub struct CheckpointError(#[source] pub postcard::Error);
