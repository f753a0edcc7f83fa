//! How samples cross the graph: zero-copy (the default) or copied (`hexapod bench --copy`,
//! kept only to measure the difference).
//!
//! Zero-copy: a publisher loans a sample in the topic's shared memory and the message is built
//! there, in place; a subscriber reads the sample where it lies, by reference, and copies out
//! only what it keeps. Copied, as before: the message is built on the stack and copied into a
//! sample (`send_copy`), and each received sample is copied out before it is read.
//!
//! The mode is the process's, from [`COPY_ENV`] (the launcher sets it for every service of a
//! run), so one run is all one way.

use std::sync::atomic::{AtomicBool, Ordering};

/// The environment variable that makes a process copy its samples (`1`); unset or `0`:
/// zero-copy.
pub const COPY_ENV: &str = "HEXAPOD_IOX_COPY";

static COPY: AtomicBool = AtomicBool::new(false);

/// Whether this process copies its samples.
pub fn copying() -> bool {
    COPY.load(Ordering::Relaxed)
}

/// Makes this process copy its samples, or not.
pub fn set_copying(copy: bool) {
    COPY.store(copy, Ordering::Relaxed);
}

/// The mode of [`COPY_ENV`]; a value other than `0` or `1` is an error that names it.
pub fn copying_from_env() -> Result<bool, super::GraphError> {
    parse(std::env::var(COPY_ENV).ok().as_deref())
}

/// The mode of a value of [`COPY_ENV`] (`None`: unset).
pub fn parse(value: Option<&str>) -> Result<bool, super::GraphError> {
    match value {
        None | Some("0") => Ok(false),
        Some("1") => Ok(true),
        Some(other) => Err(super::GraphError::Environment {
            variable: COPY_ENV,
            value: other.to_owned(),
            expected: "0 (zero-copy) or 1 (copy)",
        }),
    }
}
