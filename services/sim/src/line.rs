//! What both simulated vehicles share about the line they sit on.

use std::time::Duration;

/// The longest a read of the line waits, so a stop request is noticed.
pub const MAX_READ_WAIT: Duration = Duration::from_millis(10);
