//! A futex event trigger for iceoryx2: the listener sleeps in the kernel on one 32-bit word of
//! its event's shared memory, and a notifier wakes it with `FUTEX_WAKE`, only when it sleeps.
//!
//! Why a trigger of our own: iceoryx2 0.10 ships two for inter-process events. The default, a
//! unix datagram socket, costs a `sendto` to notify and, for each timed wait, a `setsockopt`,
//! two `fcntl`, a blocking and a non-blocking `recvfrom`. Its semaphore trigger waits with a
//! timeout by polling (`AdaptiveWait`: up to 10 000 `sched_yield`, then 100 us and 10 ms
//! sleeps), so a waiting service never sleeps at 1 kHz and burns its CPU. A futex is the
//! kernel's own primitive under both: one system call to sleep (with a relative
//! `CLOCK_MONOTONIC` timeout), one to wake, and none at all when the listener is busy.
//! `hexapod bench` measures the three side by side (`[ipc] wakeup` in the graph file);
//! `hexapod_ipc_types::graph::FutexService` is the iceoryx2 service variant built on it.
//!
//! A listener can also yield-spin for a while before it sleeps ([`set_spin_budget`]): the
//! "bounded spin before blocking" for a core that is given to the control path.
//!
//! The protocol (one listener, any number of notifiers; iceoryx2's `EventImpl` keeps the event
//! ids and coalesces notifications, this only sleeps and wakes):
//! * notify: `pending += 1`, then `FUTEX_WAKE` if `sleeping` is set;
//! * wait: take `pending`; if it was 0, set `sleeping`, look at `pending` again and sleep in
//!   `FUTEX_WAIT(pending, 0)` only if it is still 0.
//!
//! Both sides store, then load, sequentially consistent: if the notifier read `sleeping == 0`,
//! its increment came before the listener's second look, which therefore sees it; and
//! `FUTEX_WAIT` itself refuses to sleep once `pending` is no longer 0. No wake-up is lost.

use core::marker::PhantomData;
use core::mem::MaybeUninit;
use core::ptr::NonNull;
use core::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use core::time::Duration;
use std::time::Instant;

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_system_types::file_name::FileName;
use iceoryx2_bb_system_types::path::Path;
use iceoryx2_cal::dynamic_storage::DynamicStorage;
use iceoryx2_cal::event::common::EventImpl;
use iceoryx2_cal::event::event_state::EventState;
use iceoryx2_cal::event::trigger::{Configuration, HandlerInterface, State, WaiterInterface};
use iceoryx2_cal::event::{
    ListenerCreateError, ListenerWaitError, NotifierNotifyError, NotifierOpenError,
};
use iceoryx2_cal::named_concept::{NamedConceptPathHintRemoveError, NamedConceptRemoveError};

/// The two words of one listener, inside its event's shared memory.
#[derive(Debug)]
#[repr(C)]
pub struct FutexMgmt {
    /// Notifications the listener has not taken yet; it sleeps only while this is 0.
    pending: AtomicU32,
    /// 1 while the listener is in (or about to enter) `FUTEX_WAIT`.
    sleeping: AtomicU32,
}

// SAFETY: two plain 32-bit atomics, no pointers, the same layout in every process (repr(C)).
unsafe impl ZeroCopySend for FutexMgmt {}

/// The futex trigger as an iceoryx2 event concept (`Service::Event`).
pub type FutexTrigger<E, Storage> =
    EventImpl<E, FutexMgmt, Storage, FutexNotifier<E, Storage>, FutexWaiter<E, Storage>>;

/// The notifying side: a pointer to the listener's words (the storage that holds them lives as
/// long as the notifier, which owns it beside this handler).
#[derive(Debug)]
pub struct FutexNotifier<E, Storage> {
    mgmt: NonNull<FutexMgmt>,
    _types: PhantomData<(E, Storage)>,
}

/// The listening side.
#[derive(Debug)]
pub struct FutexWaiter<E, Storage> {
    mgmt: NonNull<FutexMgmt>,
    _types: PhantomData<(E, Storage)>,
}

// SAFETY: the words are atomics in shared memory, made to be used from any thread or process.
unsafe impl<E, Storage> Send for FutexNotifier<E, Storage> {}
// SAFETY: as above.
unsafe impl<E, Storage> Sync for FutexNotifier<E, Storage> {}
// SAFETY: as above.
unsafe impl<E, Storage> Send for FutexWaiter<E, Storage> {}
// SAFETY: as above.
unsafe impl<E, Storage> Sync for FutexWaiter<E, Storage> {}

impl<E, Storage> Abandonable for FutexNotifier<E, Storage> {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl<E, Storage> Abandonable for FutexWaiter<E, Storage> {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl<E: EventState, Storage: DynamicStorage<State<E, FutexMgmt>>>
    HandlerInterface<E, FutexMgmt, Storage> for FutexNotifier<E, Storage>
{
    fn open(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &FutexMgmt,
    ) -> Result<Self, NotifierOpenError> {
        Ok(FutexNotifier {
            mgmt: NonNull::from(mgmt),
            _types: PhantomData,
        })
    }

    fn notify(&self) -> Result<(), NotifierNotifyError> {
        // SAFETY: the storage holding the words outlives this handler (see the type).
        let mgmt = unsafe { self.mgmt.as_ref() };
        // Saturating: a listener that never waits must not wrap the count back to "nothing".
        let _ = mgmt
            .pending
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |p| {
                Some(p.saturating_add(1))
            });
        if mgmt.sleeping.load(Ordering::SeqCst) != 0 {
            futex_wake(&mgmt.pending);
        }
        Ok(())
    }
}

impl<E, Storage> FutexWaiter<E, Storage> {
    fn mgmt(&self) -> &FutexMgmt {
        // SAFETY: the storage holding the words outlives this waiter (it owns both).
        unsafe { self.mgmt.as_ref() }
    }

    /// Sleeps until a notification or the deadline (`None`: no deadline); for the spin budget
    /// first ([`set_spin_budget`]) it yields the core in a loop instead of sleeping.
    fn wait_until(&self, deadline: Option<Instant>) -> Result<(), ListenerWaitError> {
        let mgmt = self.mgmt();
        let spin_until = Instant::now().checked_add(spin_budget());
        loop {
            if mgmt.pending.swap(0, Ordering::SeqCst) != 0 {
                return Ok(());
            }
            let now = Instant::now();
            let left = match deadline {
                Some(d) => match d.checked_duration_since(now) {
                    Some(left) if !left.is_zero() => Some(left),
                    _ => return Ok(()),
                },
                None => None,
            };
            if spin_until.is_some_and(|end| now < end) {
                std::thread::yield_now();
                continue;
            }
            mgmt.sleeping.store(1, Ordering::SeqCst);
            let slept = if mgmt.pending.load(Ordering::SeqCst) == 0 {
                futex_wait(&mgmt.pending, left)
            } else {
                Ok(())
            };
            mgmt.sleeping.store(0, Ordering::SeqCst);
            match slept {
                Ok(()) => {}
                Err(FutexWaitError::Interrupted) => return Err(ListenerWaitError::InterruptSignal),
                Err(FutexWaitError::Other) => return Err(ListenerWaitError::InternalFailure),
            }
        }
    }
}

impl<E: EventState, Storage: DynamicStorage<State<E, FutexMgmt>>>
    WaiterInterface<E, FutexMgmt, Storage> for FutexWaiter<E, Storage>
{
    const IS_FILE_DESCRIPTOR_BASED: bool = false;

    unsafe fn remove(
        _name: &FileName,
        _config: &Configuration,
    ) -> Result<bool, NamedConceptRemoveError> {
        // The words live in the event's storage: nothing of their own to remove.
        Ok(true)
    }

    fn remove_path_hint(_value: &Path) -> Result<(), NamedConceptPathHintRemoveError> {
        Ok(())
    }

    fn create(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &mut MaybeUninit<FutexMgmt>,
    ) -> Result<Self, ListenerCreateError> {
        let words = mgmt.write(FutexMgmt {
            pending: AtomicU32::new(0),
            sleeping: AtomicU32::new(0),
        });
        Ok(FutexWaiter {
            mgmt: NonNull::from(&*words),
            _types: PhantomData,
        })
    }

    fn try_wait(&self) -> Result<(), ListenerWaitError> {
        self.empty_buffer()
    }

    fn timed_wait(&self, timeout: Duration) -> Result<(), ListenerWaitError> {
        // A timeout too long for an Instant is no timeout.
        self.wait_until(Instant::now().checked_add(timeout))
    }

    fn blocking_wait(&self) -> Result<(), ListenerWaitError> {
        self.wait_until(None)
    }

    fn empty_buffer(&self) -> Result<(), ListenerWaitError> {
        self.mgmt().pending.store(0, Ordering::SeqCst);
        Ok(())
    }
}

/// The process's spin budget, ns ([`set_spin_budget`]).
static SPIN_BUDGET_NS: AtomicU64 = AtomicU64::new(0);

/// How long every listener of this process yields the CPU in a loop, looking for a
/// notification, before it sleeps in `FUTEX_WAIT` (zero, the default: it sleeps at once).
///
/// Why: on a core given to the control path, a listener that is still runnable when its sample
/// comes is switched to without a wake-up, and the core never goes idle, so nothing on it pays
/// for leaving idle (on a VM, tens of us, and cold caches). The price is the whole core: with a
/// budget longer than the tick period the listeners never sleep. `sched_yield` rather than a
/// pure spin, because the notifier usually runs on the same core and must get it.
///
/// Measured (`hexapod bench`): past the tick period it halves the control path's p50, and the
/// core is always busy. Off by default; a graph that runs at 1 kHz on a core of its own turns it
/// on (`[ipc] spin_us`). Nothing else may spin on that core: a busy task there is picked in
/// turn with the yielding listeners and holds the core for its whole slice.
pub fn set_spin_budget(budget: Duration) {
    let ns = u64::try_from(budget.as_nanos()).unwrap_or(u64::MAX);
    SPIN_BUDGET_NS.store(ns, Ordering::Relaxed);
}

/// The spin budget of [`set_spin_budget`].
pub fn spin_budget() -> Duration {
    Duration::from_nanos(SPIN_BUDGET_NS.load(Ordering::Relaxed))
}

enum FutexWaitError {
    /// A signal ended the sleep (SIGTERM at shutdown).
    Interrupted,
    /// Anything else (the kernel refused the call).
    Other,
}

/// `FUTEX_WAIT` on a word shared between processes (not `FUTEX_PRIVATE_FLAG`), while it holds
/// 0; a changed word, a wake-up and the timeout all return `Ok`.
fn futex_wait(word: &AtomicU32, timeout: Option<Duration>) -> Result<(), FutexWaitError> {
    let timespec = timeout.map(|t| libc::timespec {
        tv_sec: libc::time_t::try_from(t.as_secs()).unwrap_or(libc::time_t::MAX),
        tv_nsec: libc::c_long::from(t.subsec_nanos() as i32),
    });
    let timespec_ptr = timespec
        .as_ref()
        .map_or(core::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: the word is a live AtomicU32; the kernel only reads it and the timespec.
    let r = unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT,
            0u32,
            timespec_ptr,
            core::ptr::null::<u32>(),
            0u32,
        )
    };
    if r == 0 {
        return Ok(());
    }
    match std::io::Error::last_os_error().raw_os_error() {
        Some(libc::EAGAIN) | Some(libc::ETIMEDOUT) => Ok(()),
        Some(libc::EINTR) => Err(FutexWaitError::Interrupted),
        _ => Err(FutexWaitError::Other),
    }
}

/// `FUTEX_WAKE` of the one listener sleeping on `word`.
fn futex_wake(word: &AtomicU32) {
    // SAFETY: as in futex_wait; FUTEX_WAKE does not even read the word.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAKE,
            1u32,
            core::ptr::null::<libc::timespec>(),
            core::ptr::null::<u32>(),
            0u32,
        );
    }
}
