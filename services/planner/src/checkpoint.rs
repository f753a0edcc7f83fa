//! A planner's service tick saved between two ticks, and resumed: what lets `hexapod replay
//! --check` start in the middle of a run (a flight recorder's snapshot holds the last seconds
//! only, not the run's start that today's state grew from).
//!
//! The saved state is everything the tick keeps: the planner's [`crate::PlannerState`], the
//! Commands waiting for their Feedback and the last one received. Not the vehicle or the tick's
//! configuration, which the recording carries. It is `postcard` (compact, every `f64` bit for
//! bit), behind a version byte: a checkpoint of another build's state layout is refused with
//! a reason, never misread.

use hexapod_ipc_types::{self as msg, RosMessage as _};
use hexapod_vehicle::Vehicle;

use crate::PlannerState;
use crate::tick::{PlannerTick, TickConfig};

/// The layout of the saved state: bumped whenever a type of the planner's state changes.
pub const FORMAT: u8 = 1;

/// Why a checkpoint cannot be resumed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CheckpointError {
    /// Another build's layout.
    #[error(
        "checkpoint format {found} (this build reads {FORMAT}): resume it with the build that wrote it"
    )]
    Format {
        /// The format byte found.
        found: u8,
    },
    /// The bytes do not decode.
    #[error("checkpoint unreadable: {0}")]
    Decode(String),
}

/// The tick's state as saved: Commands as their CDR bytes (the graph's own encoding).
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    state: PlannerState,
    queue: Vec<Vec<u8>>,
    last: Option<(Vec<u8>, u64)>,
    last_planned: Option<u64>,
}

/// The parts of a [`PlannerTick`] a checkpoint holds.
pub(crate) struct Parts<'a> {
    pub state: &'a PlannerState,
    pub queue: &'a std::collections::VecDeque<msg::Command>,
    pub last: Option<(msg::Command, u64)>,
    pub last_planned: Option<u64>,
}

/// Saves the tick.
pub(crate) fn save(p: Parts<'_>) -> Vec<u8> {
    let saved = Saved {
        state: p.state.clone(),
        queue: p.queue.iter().map(|c| c.to_cdr()).collect(),
        last: p.last.map(|(c, t)| (c.to_cdr(), t)),
        last_planned: p.last_planned,
    };
    let mut out = vec![FORMAT];
    // Encoding plain data into a growable buffer cannot fail.
    out.extend(postcard::to_allocvec(&saved).unwrap_or_default());
    out
}

/// A saved tick, resumed for `vehicle` with `config`.
pub fn restore(
    vehicle: Vehicle,
    config: TickConfig,
    bytes: &[u8],
) -> Result<PlannerTick, CheckpointError> {
    let (&format, body) = bytes
        .split_first()
        .ok_or_else(|| CheckpointError::Decode("empty".into()))?;
    if format != FORMAT {
        return Err(CheckpointError::Format { found: format });
    }
    let saved: Saved =
        postcard::from_bytes(body).map_err(|e| CheckpointError::Decode(e.to_string()))?;
    let command = |b: &[u8]| {
        msg::Command::from_cdr(b).map_err(|e| CheckpointError::Decode(format!("a command: {e}")))
    };
    let queue = saved
        .queue
        .iter()
        .map(|b| command(b))
        .collect::<Result<_, _>>()?;
    let last = match saved.last {
        Some((b, t)) => Some((command(&b)?, t)),
        None => None,
    };
    Ok(PlannerTick::resumed(
        crate::Planner::with_state(vehicle, saved.state),
        config,
        queue,
        last,
        saved.last_planned,
    ))
}
