//! How a subscriber is woken when a sample is published: the event trigger under every topic's
//! event service, one per iceoryx2 service variant. Every process of a run must use the same
//! one (the launcher hands its choice to every service in [`WAKEUP_ENV`]).

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_lock_free::mpmc::counting_bit_set::RelocatableCountingBitSet;
use iceoryx2_cal::event::trigger::State;
use iceoryx2_cal::shm_allocator::{bump_allocator::BumpAllocator, pool_allocator::PoolAllocator};
use iceoryx2_cal::{
    arc_sync_policy, bag, dynamic_storage, hash, monitoring, reactor, resizable_shared_memory,
    serialize, shared_memory, static_storage, zero_copy_connection,
};

use super::GraphError;
use hexapod_futex_event::{FutexMgmt, FutexTrigger};

/// The environment variable naming the run's wake-up (`futex`, `semaphore`, `socket`).
pub const WAKEUP_ENV: &str = "HEXAPOD_IOX_WAKEUP";

/// The environment variable holding the futex wake-up's spin budget, us
/// ([`hexapod_futex_event::set_spin_budget`]; unset: 0, no spin).
pub const SPIN_ENV: &str = "HEXAPOD_IOX_SPIN_US";

/// The spin budget of [`SPIN_ENV`]; a value that is not a whole number of us is an error.
pub fn spin_from_env() -> Result<Duration, GraphError> {
    match std::env::var(SPIN_ENV) {
        Ok(us) => us
            .trim()
            .parse::<u64>()
            .map(Duration::from_micros)
            .map_err(|_| GraphError::Environment {
                variable: SPIN_ENV,
                value: us.clone(),
                expected: "a whole number of microseconds",
            }),
        Err(_) => Ok(Duration::ZERO),
    }
}

/// A wake-up's name that is none of [`Wakeup::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown wake-up {0:?}: expected one of futex, semaphore, socket")]
pub struct UnknownWakeup(pub String);

/// The event trigger of the graph's topics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Wakeup {
    /// iceoryx2's default (`ipc::Service`): a unix datagram socket per listener. The default
    /// here too: its raw hop is slower, but in the graph it measured as fast as the futex
    /// (`hexapod bench`: the cost of a hop is the wake-up itself, not the system calls), and
    /// it is iceoryx2's own, tested mechanism.
    #[default]
    Socket,
    /// A futex in the event's shared memory ([`hexapod_futex_event`]): one system call to sleep
    /// and one to wake (a quarter faster raw hop), and the only one with a spin budget.
    Futex,
    /// iceoryx2's semaphore trigger: waits with a timeout by polling with `sched_yield`.
    Semaphore,
}

impl Wakeup {
    /// Every wake-up, the default first.
    pub const ALL: [Wakeup; 3] = [Wakeup::Socket, Wakeup::Futex, Wakeup::Semaphore];

    /// Its name in graph files, flags and [`WAKEUP_ENV`].
    pub fn name(self) -> &'static str {
        match self {
            Wakeup::Socket => "socket",
            Wakeup::Futex => "futex",
            Wakeup::Semaphore => "semaphore",
        }
    }

    /// The wake-up of a name; an unknown name is an error that lists the known ones.
    pub fn parse(name: &str) -> Result<Wakeup, UnknownWakeup> {
        Wakeup::ALL
            .into_iter()
            .find(|w| w.name() == name.trim())
            .ok_or_else(|| UnknownWakeup(name.to_owned()))
    }

    /// The wake-up of [`WAKEUP_ENV`], the default when unset.
    pub fn from_env() -> Result<Wakeup, GraphError> {
        match std::env::var(WAKEUP_ENV) {
            Ok(name) => Wakeup::parse(&name).map_err(|_| GraphError::Environment {
                variable: WAKEUP_ENV,
                value: name,
                expected: "one of futex, semaphore, socket",
            }),
            Err(_) => Ok(Wakeup::default()),
        }
    }
}

impl core::fmt::Display for Wakeup {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

impl core::str::FromStr for Wakeup {
    type Err = UnknownWakeup;
    fn from_str(s: &str) -> Result<Wakeup, UnknownWakeup> {
        Wakeup::parse(s)
    }
}

/// An iceoryx2 service variant that is `ipc::Service` in every concept but its event trigger.
macro_rules! ipc_service_with_event {
    ($(#[$doc:meta])* $name:ident, $event:ty) => {
        $(#[$doc])*
        #[derive(Debug, Clone)]
        pub struct $name {}

        impl iceoryx2::service::Service for $name {
            type StaticStorage = static_storage::recommended::Ipc;
            type ConfigSerializer = serialize::recommended::Recommended;
            type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
                dynamic_storage::recommended::PersistentIpc<T>;
            type Bag = bag::recommended::Recommended;
            type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
                dynamic_storage::recommended::Ipc<T>;
            type ServiceNameHasher = hash::recommended::Recommended;
            type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
            type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
            type Connection = zero_copy_connection::recommended::Ipc;
            type Event = $event;
            type Monitoring = monitoring::recommended::Ipc;
            type Reactor = reactor::recommended::Ipc;
            type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
                arc_sync_policy::single_threaded::SingleThreaded<T>;
            type BlackboardMgmt<K: Send + Sync + Debug + ZeroCopySend + 'static> =
                dynamic_storage::recommended::Ipc<K>;
            type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
            type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
        }

        impl iceoryx2::service::internal::ServiceInternal<$name> for $name {}
    };
}

ipc_service_with_event!(
    /// `ipc::Service` woken by [`Wakeup::Futex`].
    FutexService,
    FutexTrigger<
        RelocatableCountingBitSet,
        dynamic_storage::posix_shared_memory::Storage<State<RelocatableCountingBitSet, FutexMgmt>>,
    >
);

ipc_service_with_event!(
    /// `ipc::Service` woken by [`Wakeup::Semaphore`].
    SemaphoreService,
    iceoryx2_cal::event::SemaphoreShmCountingBitSet
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_clear_errors() {
        for w in Wakeup::ALL {
            assert_eq!(Wakeup::parse(w.name()), Ok(w));
            assert_eq!(w.to_string(), w.name());
        }
        let e = Wakeup::parse("spin").unwrap_err().to_string();
        assert!(
            e.contains("\"spin\"") && e.contains("futex, semaphore, socket"),
            "{e}"
        );
        assert_eq!(Wakeup::default(), Wakeup::Socket);
    }
}
