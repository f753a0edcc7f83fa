//! Lockstep's pace: the link holds a tick's drives (and so the vehicle's next tick) while the
//! launcher, which records every topic, is more than [`RECORDER_LAG_TICKS`] ticks behind. A
//! lockstep graph runs as fast as its slowest member; without this the recorder was not a member,
//! and on a busy machine its subscriptions overflowed (0.1 % of a million-tick run was lost).
//! Pacing changes when a tick happens, never what it computes.

pub use hexapod_ipc_types::topics::RECORDER_LAG_TICKS;

/// How often a link holding drives looks at the launcher's progress again.
pub const POLL: std::time::Duration = std::time::Duration::from_micros(100);

/// Whether the drives of `tick` may go out, the launcher having drained everything up to the
/// Joints of `recorded` (`None`: nothing yet). The first ticks always may: the launcher starts
/// behind.
pub fn may_send(tick: u64, recorded: Option<u64>) -> bool {
    match recorded {
        Some(r) => tick <= r + RECORDER_LAG_TICKS,
        None => tick <= RECORDER_LAG_TICKS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_link_runs_at_most_the_lag_ahead_of_the_launcher() {
        assert!(may_send(0, None));
        assert!(may_send(RECORDER_LAG_TICKS, None));
        assert!(!may_send(RECORDER_LAG_TICKS + 1, None));
        assert!(may_send(1000 + RECORDER_LAG_TICKS, Some(1000)));
        assert!(!may_send(1001 + RECORDER_LAG_TICKS, Some(1000)));
    }
}
