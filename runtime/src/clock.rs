//! The one clock of the graph: CLOCK_MONOTONIC, for `Stamp::t_pub_ns`, recording log times and
//! the real-time waits of the service shells. It lives here, not with the messages, so that no
//! service library can read it: algorithms get time as tick counts and values passed in.

/// CLOCK_MONOTONIC in ns.
pub fn monotonic_ns() -> u64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64)
        .unwrap_or(0)
}
