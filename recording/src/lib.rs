//! Recordings of the process graph, with `mcap` as the only outside dependency.
//!
//! * [`recorder`]: writes the graph's topics as ros2msg schemas and CDR messages.
//! * [`recording`]: reads a recording back, streamed sample by sample (replay --check, profile,
//!   info) or into memory (playback, render, the graph replay).
//! * [`recover`]: scans a damaged or truncated file and salvages what it can.
//! * [`gaps`]: samples lost on the way to the recorder, found by their sequence numbers.
//! * [`series`]: a recording split into parts, read as one.

pub mod gaps;
pub mod recorder;
pub mod recording;
pub mod recover;
pub mod series;

pub use recorder::{Recorder, RecorderError};
pub use recording::{RecordedRun, RecordingError, RunHeader, Sample};
