//! The console's terminal: it must die with it.

/// Unblocks SIGHUP in this thread: the launcher blocks it (it stops the graph itself when the
/// terminal goes), but the console must end with its terminal, whose reads only return
/// end-of-file from then on.
pub fn unblock_hangup() -> nix::Result<()> {
    let mut hangup = nix::sys::signal::SigSet::empty();
    hangup.add(nix::sys::signal::Signal::SIGHUP);
    hangup.thread_unblock()
}
