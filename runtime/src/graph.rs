//! Ports of the process graph over iceoryx2: for every topic one publish-subscribe service and
//! one event service of the same name (`hexapod/<topic>`), so a subscriber sleeps until a sample
//! is there instead of polling. Every run uses its own iceoryx2 prefix (the `HEXAPOD_IOX_PREFIX`
//! environment variable, set by the launcher), so parallel runs and tests never share memory.
//!
//! Only the service binaries and the launcher open ports; the libraries take plain values.
//!
//! How a sleeping subscriber is woken is the run's [`Wakeup`] (`[ipc] wakeup` in the graph
//! file): each is an iceoryx2 service variant, so [`Graph`], [`Pub`] and [`Sub`] hold the ports
//! of the variant the run uses and pass every call on to them.

mod ports;
pub mod transfer;
pub mod wakeup;

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::node::NodeWaitFailure;
use iceoryx2::prelude::*;
use iceoryx2_bb_system_types::file_name::FileName;

pub use hexapod_futex_event::{set_spin_budget, spin_budget};
use hexapod_ipc_types::topics::Topic;
use ports::{Ports, PubPorts, SubPorts};
pub use wakeup::{
    FutexService, SPIN_ENV, SemaphoreService, UnknownWakeup, WAKEUP_ENV, Wakeup, spin_from_env,
};

/// The environment variable holding the run's iceoryx2 prefix.
pub const PREFIX_ENV: &str = "HEXAPOD_IOX_PREFIX";

/// The environment variable holding the launcher's process id: a service started by it exits
/// when it dies (docs/architecture.md, "Supervision"), so no orphan keeps driving motors.
pub const PARENT_ENV: &str = "HEXAPOD_PARENT_PID";

/// Asks the kernel for SIGTERM when the launcher of [`PARENT_ENV`] dies (PR_SET_PDEATHSIG; the
/// node turns it into a termination request, and the service stops as on Ctrl-C), and fails if
/// it is already gone. Without the variable (a service started by hand) nothing is asked.
pub fn exit_with_parent() -> Result<(), GraphError> {
    let Some(parent) = std::env::var(PARENT_ENV)
        .ok()
        .and_then(|p| p.parse::<i32>().ok())
    else {
        return Ok(());
    };
    nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)
        .map_err(GraphError::ParentDeathSignal)?;
    // The launcher may have died before the request was made.
    if nix::unistd::getppid().as_raw() != parent {
        return Err(GraphError::ParentGone { parent });
    }
    Ok(())
}

/// Makes SIGTERM and SIGINT termination requests from now on, before the node creates anything
/// in shared memory. iceoryx2 installs its handler only at a node's first wait; a service told to
/// stop while it was still creating its ports died half-way, and left a segment never sized
/// ([`remove_interrupted_segments`]). Now it finishes creating them, and its loop's first
/// [`Graph::wait`] ends it. A request captured before (by an earlier node of the process) is kept.
fn capture_termination_requests() {
    if iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
        let _ = nix::sys::signal::raise(nix::sys::signal::Signal::SIGTERM);
    }
}

/// Cleans what a dead run left under `prefix`: the stale resources of its dead iceoryx2 nodes
/// (a SIGKILLed launcher or service), then its files in `/dev/shm`. Refuses while a node of the
/// prefix is still alive (another run uses it). Returns the dead nodes cleaned.
pub fn clean_stale_prefix(prefix: &str, wakeup: Wakeup) -> Result<usize, GraphError> {
    let (alive, cleaned) = remove_dead_nodes(prefix, wakeup)?;
    if alive > 0 {
        return Err(GraphError::PrefixInUse {
            prefix: prefix.to_owned(),
            alive,
        });
    }
    remove_prefix_leftovers(prefix).map_err(GraphError::Cleanup)?;
    Ok(cleaned)
}

/// Removes the stale resources of the dead iceoryx2 nodes of `prefix` (a service killed mid-run:
/// its ports would otherwise stay connected, and its queues fill), with the run's wake-up.
/// Returns (alive, cleaned).
pub fn remove_dead_nodes(prefix: &str, wakeup: Wakeup) -> Result<(usize, usize), GraphError> {
    set_log_level_from_env_or(LogLevel::Error);
    // iceoryx2 opens a dead node's services to unregister it, and waits without end on a
    // segment that was never sized.
    remove_interrupted_segments(prefix, INTERRUPTED_AFTER).map_err(GraphError::Cleanup)?;
    let config = prefixed_config(Some(prefix))?;
    match wakeup {
        Wakeup::Futex => ports::remove_dead_nodes::<FutexService>(&config),
        Wakeup::Semaphore => ports::remove_dead_nodes::<SemaphoreService>(&config),
        Wakeup::Socket => ports::remove_dead_nodes::<ipc::Service>(&config),
    }
}

/// The global iceoryx2 configuration with the run's prefix.
fn prefixed_config(prefix: Option<&str>) -> Result<Config, GraphError> {
    let mut config = Config::global_config().clone();
    if let Some(p) = prefix {
        config.global.prefix = FileName::new(p.as_bytes()).map_err(err("prefix"))?;
    }
    Ok(config)
}

/// The environment variable naming the CPUs a service's threads may run on (`"1"`, `"0,1"`),
/// set by the launcher from the graph file's `[scheduling]`. Every thread that joins the graph
/// applies it to itself, so a service's later threads are pinned as well.
pub const CPUS_ENV: &str = "HEXAPOD_CPUS";

/// Pins the calling thread to the CPUs of [`CPUS_ENV`], for good, if set.
pub fn pin_thread_from_env() -> Result<(), GraphError> {
    if let Ok(list) = std::env::var(CPUS_ENV) {
        pin_thread(&list)?.keep();
    }
    Ok(())
}

/// The CPUs the machine has online (`/sys/devices/system/cpu/online`, whatever this thread's
/// affinity; the thread's available parallelism where that file is missing).
pub fn online_cpus() -> usize {
    let parsed = std::fs::read_to_string("/sys/devices/system/cpu/online")
        .ok()
        .and_then(|text| {
            text.trim()
                .split(',')
                .map(|range| {
                    let mut ends = range.split('-').map(|n| n.parse::<usize>().ok());
                    match (ends.next().flatten(), ends.next()) {
                        (Some(a), None) => Some(a + 1),
                        (Some(_), Some(Some(b))) => Some(b + 1),
                        _ => None,
                    }
                })
                .try_fold(0, |max, n| n.map(|n| max.max(n)))
        });
    parsed.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// A thread pinned by [`pin_thread`]: dropping it restores the affinity it had before.
#[must_use = "dropping it restores the previous affinity at once; call keep() to stay pinned"]
pub struct Pinned(Option<nix::sched::CpuSet>);

impl Pinned {
    /// Stays pinned.
    pub fn keep(mut self) {
        self.0 = None;
    }
}

impl Drop for Pinned {
    fn drop(&mut self) {
        if let Some(previous) = self.0.take() {
            let _ = nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &previous);
        }
    }
}

/// Pins the calling thread to a CPU list (`"1"`, `"0,1"`); CPUs the machine does not have are
/// an error that names them.
pub fn pin_thread(list: &str) -> Result<Pinned, GraphError> {
    let bad = |problem: CpuListProblem| GraphError::CpuList {
        list: list.to_owned(),
        problem,
    };
    let mut set = nix::sched::CpuSet::new();
    let online = online_cpus();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let cpu: usize = item
            .parse()
            .map_err(|_| bad(CpuListProblem::NotANumber(item.to_owned())))?;
        if cpu >= online {
            return Err(bad(CpuListProblem::Missing { cpu, online }));
        }
        set.set(cpu).map_err(|e| bad(CpuListProblem::Os(e)))?;
    }
    let me = nix::unistd::Pid::from_raw(0);
    let previous = nix::sched::sched_getaffinity(me).ok();
    nix::sched::sched_setaffinity(me, &set).map_err(|e| bad(CpuListProblem::Os(e)))?;
    Ok(Pinned(previous))
}

/// Samples of every topic kept for subscribers that join late (a restarted service).
pub(crate) const HISTORY: usize = 16;

/// Samples a subscriber can hold: enough for the recorder to fall a few hundred ticks behind.
pub const SUBSCRIBER_BUFFER: usize = 1024;

/// Publishers a topic may have: one, and a restarted one while the old is cleaned up; events
/// have several (the launcher, the link, the input, the bridge), each of which may restart.
pub(crate) const MAX_PUBLISHERS: usize = 8;

/// Subscribers a topic may have.
pub(crate) const MAX_SUBSCRIBERS: usize = 8;

/// An upper bound of what the graph maps in `/dev/shm`, bytes: for every topic, each of its
/// publishers' data segments, sized for a full buffer at every subscriber plus the history
/// (`hexapod doctor` checks the free space against it).
pub fn shm_bytes_estimate() -> u64 {
    let samples = (MAX_SUBSCRIBERS * SUBSCRIBER_BUFFER + HISTORY) as u64;
    hexapod_ipc_types::topics::ALL
        .iter()
        .chain([hexapod_ipc_types::topics::RECORDED.erased()].iter())
        .map(|t| t.sample_bytes as u64 * samples * MAX_PUBLISHERS as u64)
        .sum()
}

/// Why the graph could not be joined, a port opened or used, or the process placed.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// An iceoryx2 call failed (`what`: which one).
    #[error("iceoryx2 {what}: {source}")]
    Iceoryx2 {
        /// The call.
        what: &'static str,
        /// iceoryx2's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An environment variable the launcher sets holds a value the graph does not take.
    #[error("{variable}={value:?} is not {expected}")]
    Environment {
        /// The variable.
        variable: &'static str,
        /// Its value.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// The parent-death signal could not be asked for.
    #[error("parent-death signal: {0}")]
    ParentDeathSignal(#[source] nix::Error),
    /// The launcher died before this service asked to die with it.
    #[error("parent-death signal: the launcher (pid {parent}) is already gone")]
    ParentGone {
        /// The launcher's pid.
        parent: i32,
    },
    /// The prefix belongs to a run that is still alive.
    #[error("prefix {prefix:?} is in use by {alive} live node(s) of another run")]
    PrefixInUse {
        /// The prefix.
        prefix: String,
        /// Its live nodes.
        alive: usize,
    },
    /// A dead run's shared memory could not be removed.
    #[error("shared memory cleanup: {0}")]
    Cleanup(#[source] std::io::Error),
    /// A CPU list names no CPU of this machine, or the process could not be placed on it.
    #[error("CPU list {list:?}: {problem}")]
    CpuList {
        /// The list.
        list: String,
        /// What is wrong with it.
        problem: CpuListProblem,
    },
}

/// What is wrong with a CPU list ([`GraphError::CpuList`]).
#[derive(Debug, thiserror::Error)]
pub enum CpuListProblem {
    /// An item is not a number.
    #[error("{0:?} is not a CPU number")]
    NotANumber(String),
    /// A CPU past the machine's.
    #[error("CPU {cpu} does not exist (this machine has {online})")]
    Missing {
        /// The CPU asked for.
        cpu: usize,
        /// The CPUs online.
        online: usize,
    },
    /// The operating system refused the set or the placement.
    #[error("{0}")]
    Os(#[source] nix::Error),
}

pub(crate) fn err<E: std::error::Error + Send + Sync + 'static>(
    what: &'static str,
) -> impl FnOnce(E) -> GraphError {
    move |e| GraphError::Iceoryx2 {
        what,
        source: Box::new(e),
    }
}

/// The ports of one variant, by wake-up: `dispatch!` passes a call on to whichever it is.
enum ByWakeup<F, M, S> {
    Futex(F),
    Semaphore(M),
    Socket(S),
}

/// `dispatch!(value, x => expr)` evaluates `expr` with `x` bound to the variant's ports;
/// `dispatch!(value, x => expr, wrap)` also wraps the result in the same variant.
macro_rules! dispatch {
    ($value:expr, $x:ident => $body:expr) => {
        match $value {
            ByWakeup::Futex($x) => $body,
            ByWakeup::Semaphore($x) => $body,
            ByWakeup::Socket($x) => $body,
        }
    };
    ($value:expr, $x:ident => $body:expr, wrap) => {
        match $value {
            ByWakeup::Futex($x) => ByWakeup::Futex($body),
            ByWakeup::Semaphore($x) => ByWakeup::Semaphore($body),
            ByWakeup::Socket($x) => ByWakeup::Socket($body),
        }
    };
}

/// One process's node in the graph.
pub struct Graph {
    ports: ByWakeup<Ports<FutexService>, Ports<SemaphoreService>, Ports<ipc::Service>>,
}

impl Graph {
    /// Joins the graph of the run named by `HEXAPOD_IOX_PREFIX` (the default domain if unset)
    /// with the run's wake-up ([`WAKEUP_ENV`], [`SPIN_ENV`]) as node `name`: the way a service
    /// joins, so it also asks to die with its launcher ([`exit_with_parent`]) and runs on the
    /// CPUs it was given ([`CPUS_ENV`]).
    pub fn join(name: &str) -> Result<Graph, GraphError> {
        exit_with_parent()?;
        set_spin_budget(spin_from_env()?);
        transfer::set_copying(transfer::copying_from_env()?);
        let prefix = std::env::var(PREFIX_ENV).ok();
        Graph::join_with_prefix(name, prefix.as_deref())
    }

    /// Joins the graph with an explicit prefix and the wake-up of [`WAKEUP_ENV`].
    pub fn join_with_prefix(name: &str, prefix: Option<&str>) -> Result<Graph, GraphError> {
        Graph::join_with(name, prefix, Wakeup::from_env()?)
    }

    /// Joins the graph with an explicit prefix and wake-up.
    pub fn join_with(
        name: &str,
        prefix: Option<&str>,
        wakeup: Wakeup,
    ) -> Result<Graph, GraphError> {
        // iceoryx2 warns in every process that it runs on its built-in defaults (we ship no
        // iceoryx2.toml on purpose); errors only, unless its environment variable says otherwise.
        set_log_level_from_env_or(LogLevel::Error);
        capture_termination_requests();
        pin_thread_from_env()?;
        let config = prefixed_config(prefix)?;
        let ports = match wakeup {
            Wakeup::Futex => ByWakeup::Futex(Ports::join(name, &config)?),
            Wakeup::Semaphore => ByWakeup::Semaphore(Ports::join(name, &config)?),
            Wakeup::Socket => ByWakeup::Socket(Ports::join(name, &config)?),
        };
        Ok(Graph { ports })
    }

    /// The wake-up of this node.
    pub fn wakeup(&self) -> Wakeup {
        match self.ports {
            ByWakeup::Futex(_) => Wakeup::Futex,
            ByWakeup::Semaphore(_) => Wakeup::Semaphore,
            ByWakeup::Socket(_) => Wakeup::Socket,
        }
    }

    /// Sleeps for `cycle` (not at all for zero) and fails once the process was asked to
    /// terminate (SIGTERM, SIGINT): the condition of every service's main loop.
    pub fn wait(&self, cycle: Duration) -> Result<(), NodeWaitFailure> {
        dispatch!(&self.ports, p => p.node.wait(cycle))
    }

    /// How many subscribers `topic` has now (to start a run only once every service listens).
    pub fn subscriber_count<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic<T>,
    ) -> Result<usize, GraphError> {
        dispatch!(&self.ports, p => p.subscriber_count::<T>(topic.name()))
    }

    /// A publisher for `topic`.
    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic<T>,
    ) -> Result<Pub<T>, GraphError> {
        Ok(Pub {
            ports: dispatch!(&self.ports, p => p.publisher(topic.name())?, wrap),
        })
    }

    /// A subscriber for `topic` that can sleep until a sample comes ([`Sub::wait`]).
    pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic<T>,
    ) -> Result<Sub<T>, GraphError> {
        Ok(Sub {
            ports: dispatch!(&self.ports, p => p.subscriber(topic.name(), true)?, wrap),
        })
    }

    /// A subscriber for `topic` that is only read, never waited on: it has no listener, so
    /// publishers do not spend a notification on it every sample.
    pub fn reader<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic<T>,
    ) -> Result<Sub<T>, GraphError> {
        Ok(Sub {
            ports: dispatch!(&self.ports, p => p.subscriber(topic.name(), false)?, wrap),
        })
    }
}

/// Publishes samples of one topic and wakes its subscribers.
pub struct Pub<T: Debug + ZeroCopySend + 'static> {
    ports: ByWakeup<
        PubPorts<FutexService, T>,
        PubPorts<SemaphoreService, T>,
        PubPorts<ipc::Service, T>,
    >,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Pub<T> {
    /// Connects subscribers that joined since the last send and hands them the history (a
    /// restarted service's inputs). Call when idle: sending does it as well.
    pub fn refresh(&self) -> Result<(), GraphError> {
        dispatch!(&self.ports, p => p.refresh())
    }

    /// Sends a copy of `value` (made elsewhere: a recording played back, a forwarded sample)
    /// and notifies the listeners.
    pub fn send(&self, value: T) -> Result<(), GraphError> {
        dispatch!(&self.ports, p => p.send(value))
    }

    /// Builds a sample with `build` in place, in a loaned sample of the topic's shared memory
    /// (on the stack, then copied, in [`transfer`]'s copy mode), and sends it if `build` says
    /// so (`Some`); `None` hands the loan back unsent.
    pub fn send_with<R>(
        &self,
        build: impl FnOnce(&mut T) -> Option<R>,
    ) -> Result<Option<R>, GraphError>
    where
        T: Default,
    {
        dispatch!(&self.ports, p => p.send_with(build))
    }
}

/// Receives samples of one topic.
pub struct Sub<T: Debug + ZeroCopySend + 'static> {
    ports: ByWakeup<
        SubPorts<FutexService, T>,
        SubPorts<SemaphoreService, T>,
        SubPorts<ipc::Service, T>,
    >,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sub<T> {
    /// The next sample, if any, copied out.
    pub fn try_recv(&self) -> Result<Option<T>, GraphError> {
        dispatch!(&self.ports, p => p.try_recv())
    }

    /// Reads the next sample, if any, with `read`: by reference where it lies in shared
    /// memory (copied out first in [`transfer`]'s copy mode). The sample goes back when
    /// `read` returns.
    pub fn recv_with<R>(&self, read: impl FnOnce(&T) -> R) -> Result<Option<R>, GraphError> {
        dispatch!(&self.ports, p => p.recv_with(read))
    }

    /// Sleeps until a publisher notifies or `timeout` passes; consumes every notification
    /// there is (iceoryx2 drains the listener's buffer after the wake-up, so a WaitSet-like
    /// spin on stale notifications cannot happen). Returns whether a notification came.
    /// A signal (SIGTERM at shutdown) ends the wait early without an error; the caller's loop
    /// sees the termination request through [`Graph::wait`]. A [`Graph::reader`] cannot wait:
    /// it sleeps for `timeout` and reports no notification.
    pub fn wait(&self, timeout: Duration) -> Result<bool, GraphError> {
        dispatch!(&self.ports, p => p.wait(timeout))
    }
}

/// Removes what a run's prefix left in `/dev/shm` (iceoryx2 keeps a small management segment
/// per prefix after the last node is gone). Call once every node of the run has ended.
///
/// Only the prefix's own iceoryx2 segments go: a name that is the prefix followed by
/// iceoryx2's 40-digit hash and `_` ([`is_segment_of`]), and a file this user owns. A segment
/// of a longer prefix that begins with this one, or anything not iceoryx2's, is left alone.
pub fn remove_prefix_leftovers(prefix: &str) -> std::io::Result<usize> {
    let segments = segments_of(prefix)?;
    for (path, _) in &segments {
        std::fs::remove_file(path)?;
    }
    Ok(segments.len())
}

/// This user's iceoryx2 segments of exactly `prefix` in `/dev/shm` ([`is_segment_of`]), each
/// with its metadata.
fn segments_of(prefix: &str) -> std::io::Result<Vec<(std::path::PathBuf, std::fs::Metadata)>> {
    use std::os::unix::fs::MetadataExt as _;
    let uid = nix::unistd::geteuid().as_raw();
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/dev/shm")? {
        let entry = entry?;
        if !is_segment_of(&entry.file_name().to_string_lossy(), prefix) {
            continue;
        }
        if let Ok(meta) = std::fs::symlink_metadata(entry.path())
            && meta.file_type().is_file()
            && meta.uid() == uid
        {
            found.push((entry.path(), meta));
        }
    }
    Ok(found)
}

/// How long a segment of length zero may stay so before it counts as never to be sized: a live
/// process sizes the segment it creates within microseconds of creating it.
pub const INTERRUPTED_AFTER: Duration = Duration::from_millis(100);

/// Removes the segments of `prefix` whose creation was cut short: of length zero now and still
/// after `grace`. iceoryx2 creates a segment, then sizes it; a process killed in between (SIGKILL,
/// or a signal before its handler was installed) leaves it at length zero. Opening such a
/// segment never ends in iceoryx2 0.10 (it waits for a size that never comes, and as root no
/// permission check stops it), so the stale-node cleanup of a later run would hang on it.
/// Only this user's segments of exactly `prefix` are looked at. Returns how many went.
pub fn remove_interrupted_segments(prefix: &str, grace: Duration) -> std::io::Result<usize> {
    use std::os::unix::fs::MetadataExt as _;
    // Identified by inode: a segment removed and created again meanwhile is another one.
    let unsized_now = || -> std::io::Result<Vec<(std::path::PathBuf, u64)>> {
        Ok(segments_of(prefix)?
            .into_iter()
            .filter(|(_, meta)| meta.len() == 0)
            .map(|(path, meta)| (path, meta.ino()))
            .collect())
    };
    let first = unsized_now()?;
    if first.is_empty() {
        return Ok(0);
    }
    std::thread::sleep(grace);
    let mut removed = 0;
    for segment in unsized_now()? {
        if first.contains(&segment) {
            tracing::warn!(segment = %segment.0.display(), "removing a segment whose creation was cut short");
            std::fs::remove_file(&segment.0)?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Whether `name` in `/dev/shm` is an iceoryx2 segment of exactly `prefix`: iceoryx2 names
/// each as the prefix, a 40-digit hex hash, `_`, and the rest.
pub fn is_segment_of(name: &str, prefix: &str) -> bool {
    name.strip_prefix(prefix).is_some_and(|rest| {
        let b = rest.as_bytes();
        b.len() > 41 && b[..40].iter().all(u8::is_ascii_hexdigit) && b[40] == b'_'
    })
}

#[cfg(test)]
mod segment_tests {
    use super::is_segment_of;

    #[test]
    fn a_segment_belongs_to_its_exact_prefix_only() {
        let seg = "hexapod_1_2_0354a209029e7d094a819e2d4030ea331e6caaf0_1584568.data";
        assert!(is_segment_of(seg, "hexapod_1_2_"));
        // A shorter prefix that the run's begins with is another prefix.
        assert!(!is_segment_of(seg, "hexapod_"));
        assert!(!is_segment_of(seg, "hexapod_1"));
        assert!(!is_segment_of("hexapod_1_2_notahash", "hexapod_1_2_"));
        assert!(!is_segment_of("other.data", "hexapod_1_2_"));
    }
}
