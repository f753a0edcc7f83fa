//! The ports of one iceoryx2 service variant: for every topic a publish-subscribe service and an
//! event service of the same name. [`super::Graph`], [`super::Pub`] and [`super::Sub`] hold
//! these for the variant of the run's wake-up.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::Service;

use super::{GraphError, HISTORY, MAX_PUBLISHERS, MAX_SUBSCRIBERS, SUBSCRIBER_BUFFER, err};
use hexapod_ipc_types::topics::service_name;

/// The pub-sub and event service factories of one topic.
type Services<S, T> = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>,
    iceoryx2::service::port_factory::event::PortFactory<S>,
);

/// One process's node, of variant `S`.
pub(super) struct Ports<S: Service> {
    pub(super) node: Node<S>,
}

/// How long a dead node's cleanup waits for another cleaner of it to finish. iceoryx2 lets one
/// thread of a process clean at a time (two runs' work folders made at once in one process) and
/// answers the others "another instance is cleaning up"; only a cleaner that hangs or died
/// mid-way takes longer.
const ANOTHER_CLEANER_WAIT: Duration = Duration::from_secs(10);

/// Removes the stale resources of the dead nodes of variant `S`, waiting for another cleaner of
/// the same node rather than failing on it, and counting a node the other cleaner removed as
/// cleaned (as iceoryx2's own blocking cleanup does). Returns (alive, cleaned).
pub(super) fn remove_dead_nodes<S: Service>(config: &Config) -> Result<(usize, usize), GraphError> {
    let (mut alive, mut dead) = (0usize, Vec::new());
    Node::<S>::list(config, |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(d) => dead.push(d),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(err("node list"))?;
    let cleaned = dead.len();
    for d in dead {
        d.blocking_remove_stale_resources(ANOTHER_CLEANER_WAIT)
            .map_err(err("stale node cleanup"))?;
    }
    Ok((alive, cleaned))
}

impl<S: Service> Ports<S> {
    pub(super) fn join(name: &str, config: &Config) -> Result<Ports<S>, GraphError> {
        let node_name: NodeName = name.try_into().map_err(err("node name"))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(config)
            .create::<S>()
            .map_err(err("node"))?;
        Ok(Ports { node })
    }

    fn services<T: Debug + ZeroCopySend + 'static>(
        &self,
        topic: &str,
    ) -> Result<Services<S, T>, GraphError> {
        let name: ServiceName = service_name(topic)
            .as_str()
            .try_into()
            .map_err(err("service name"))?;
        let ps = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            // A service restarted mid-run finds the last few samples of its inputs waiting
            // (in lockstep each sample is published once: without them it would wait forever).
            .history_size(HISTORY)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(err("publish-subscribe service"))?;
        let ev = self
            .node
            .service_builder(&name)
            .event()
            .open_or_create()
            .map_err(err("event service"))?;
        Ok((ps, ev))
    }

    pub(super) fn subscriber_count<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<usize, GraphError> {
        let (ps, _) = self.services::<T>(topic)?;
        Ok(ps.dynamic_config().number_of_subscribers())
    }

    pub(super) fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: &str,
    ) -> Result<PubPorts<S, T>, GraphError> {
        let (ps, ev) = self.services::<T>(topic)?;
        Ok(PubPorts {
            publisher: ps.publisher_builder().create().map_err(err("publisher"))?,
            notifier: ev.notifier_builder().create().map_err(err("notifier"))?,
        })
    }

    pub(super) fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: &str,
        listen: bool,
    ) -> Result<SubPorts<S, T>, GraphError> {
        let (ps, ev) = self.services::<T>(topic)?;
        Ok(SubPorts {
            subscriber: ps
                .subscriber_builder()
                .buffer_size(SUBSCRIBER_BUFFER)
                .create()
                .map_err(err("subscriber"))?,
            listener: if listen {
                Some(ev.listener_builder().create().map_err(err("listener"))?)
            } else {
                None
            },
        })
    }
}

/// A publisher and the notifier that wakes its subscribers.
pub(super) struct PubPorts<S: Service, T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<S, T, ()>,
    notifier: Notifier<S>,
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> PubPorts<S, T> {
    pub(super) fn refresh(&self) -> Result<(), GraphError> {
        use iceoryx2::port::update_connections::UpdateConnections as _;
        self.publisher
            .update_connections()
            .map_err(err("update connections"))
    }

    pub(super) fn send(&self, value: T) -> Result<(), GraphError> {
        self.publisher.send_copy(value).map_err(err("send"))?;
        self.notifier.notify().map_err(err("notify"))?;
        Ok(())
    }

    pub(super) fn send_with<R>(
        &self,
        build: impl FnOnce(&mut T) -> Option<R>,
    ) -> Result<Option<R>, GraphError>
    where
        T: Default,
    {
        let built = if super::transfer::copying() {
            let mut value = T::default();
            let Some(r) = build(&mut value) else {
                return Ok(None);
            };
            self.publisher.send_copy(value).map_err(err("send"))?;
            r
        } else {
            let mut sample = self.publisher.loan().map_err(err("loan"))?;
            let Some(r) = build(sample.payload_mut()) else {
                return Ok(None);
            };
            sample.send().map_err(err("send"))?;
            r
        };
        self.notifier.notify().map_err(err("notify"))?;
        Ok(Some(built))
    }
}

/// A subscriber and, unless it is only read, the listener it sleeps on.
pub(super) struct SubPorts<S: Service, T: Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<S, T, ()>,
    listener: Option<Listener<S>>,
}

impl<S: Service, T: Debug + ZeroCopySend + Copy + 'static> SubPorts<S, T> {
    pub(super) fn recv_with<R>(&self, read: impl FnOnce(&T) -> R) -> Result<Option<R>, GraphError> {
        let Some(sample) = self.subscriber.receive().map_err(err("receive"))? else {
            return Ok(None);
        };
        Ok(Some(if super::transfer::copying() {
            let value: T = *sample;
            drop(sample);
            read(&value)
        } else {
            read(sample.payload())
        }))
    }

    pub(super) fn try_recv(&self) -> Result<Option<T>, GraphError> {
        Ok(self
            .subscriber
            .receive()
            .map_err(err("receive"))?
            .map(|s| *s))
    }

    pub(super) fn wait(&self, timeout: Duration) -> Result<bool, GraphError> {
        let Some(listener) = &self.listener else {
            std::thread::sleep(timeout);
            return Ok(false);
        };
        let mut woken = false;
        match listener.timed_wait(|_| woken = true, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(err("wait")(e)),
        }
        Ok(woken)
    }
}
