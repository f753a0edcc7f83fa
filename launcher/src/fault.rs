//! What ends a run with a fault: each names its cause. The run's summary lists them (as their
//! text, which is what the operator reads and `--json` reports), and the run exits non-zero.

/// The start of a recorder fault's text (`[recording] on_error = "stop"`).
pub const RECORDER_FAILED: &str = "the recorder failed";

/// A fault that stops the graph.
#[derive(Debug, thiserror::Error)]
pub enum Fault {
    /// The recorder could not write, and the graph file says a run without its recording
    /// stops.
    #[error("{RECORDER_FAILED} at tick {tick}: {why}")]
    RecorderFailed {
        /// The tick of the sample it could not write.
        tick: u64,
        /// The write's error.
        why: String,
    },
    /// A service exited and is not restarted (fatal, essential, or out of restarts).
    #[error(
        "{service} exited ({status}{}){}",
        restarts.map_or_else(String::new, |n| format!(", after {n} restarts")),
        why.as_ref().map_or_else(String::new, |w| format!(": {w}"))
    )]
    Exited {
        /// The service's binary.
        service: &'static str,
        /// How it exited.
        status: String,
        /// The restarts it was given before, when it was given up on.
        restarts: Option<u32>,
        /// Its last error line, when it wrote one.
        why: Option<String>,
    },
    /// A service to be restarted could not be started again.
    #[error("{service} could not be restarted: {source}")]
    Restart {
        /// The service's binary.
        service: &'static str,
        /// Why.
        #[source]
        source: anyhow::Error,
    },
}

impl Fault {
    /// Whether the fault is the recorder's (the run's summary then says its file is partial).
    pub fn is_recorder(text: &str) -> bool {
        text.starts_with(RECORDER_FAILED)
    }
}
