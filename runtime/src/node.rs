//! The Node layer: how a service joins the graph, publishes, reads, and loops.
//!
//! Every service main is the same shell around a plain struct of its library (the tick logic):
//!
//! ```text
//! let node = Node::join("servo", Source::Servo)?;
//! let plans = node.subscriber(topics::PLAN)?;
//! let joints = node.publisher(topics::JOINTS)?;
//! node.spin(Trigger::on(&plans, timeout).refreshing(&[&joints]), |_woken| {
//!     while let Some(plan) = plans.try_recv()? { /* the library decides */ }
//!     Ok(Next::Wait)
//! })?;
//! ```
//!
//! What is written once here, and nowhere else:
//! * a [`Publisher`] owns its sequence number and source, and stamps the send time right before
//!   the send (the stage boundary `hexapod profile` measures); the caller gives tick and flags;
//! * a [`Subscriber`] can be waited on; a [`Reader`] is only read, so no publisher spends a
//!   wake-up on it (the display, the recorder, the input in real time);
//! * [`Node::spin`] checks for termination (SIGTERM, SIGINT, the launcher's death) every pass,
//!   waits on its trigger with a timeout, and refreshes the idle publishers when nothing came
//!   (a restarted service then finds the last samples of its inputs).

use core::fmt::Debug;
use core::time::Duration;
use std::cell::Cell;

use hexapod_ipc_types::topics::Topic;
use hexapod_ipc_types::{Source, Stamp, Stamped, ZeroCopySend};

use crate::clock::monotonic_ns;
use crate::graph::{Graph, GraphError, Pub, Sub};

/// What a topic's message must be to travel the graph (`Default`: a loaned sample starts as
/// the zero message, which its publisher then fills in).
pub trait Message: Stamped + Copy + Default + Debug + ZeroCopySend + 'static {}

impl<T: Stamped + Copy + Default + Debug + ZeroCopySend + 'static> Message for T {}

/// One service's membership of the graph.
pub struct Node {
    graph: Graph,
    source: Source,
}

impl Node {
    /// Joins the run's graph (its prefix, wake-up and CPU placement from the environment the
    /// launcher set; death with the launcher) as node `name`, publishing as `source`.
    pub fn join(name: &str, source: Source) -> Result<Node, GraphError> {
        Ok(Node {
            graph: Graph::join(name)?,
            source,
        })
    }

    /// A node on a graph joined otherwise (an explicit prefix or wake-up: tests, the launcher).
    pub fn with_graph(graph: Graph, source: Source) -> Node {
        Node { graph, source }
    }

    /// The graph underneath (the launcher counts subscribers on it).
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Whether the process may go on: false once it was asked to terminate.
    pub fn running(&self) -> bool {
        self.graph.wait(Duration::ZERO).is_ok()
    }

    /// A publisher for `topic` that stamps every sample as this node's.
    pub fn publisher<T: Message>(&self, topic: Topic<T>) -> Result<Publisher<T>, GraphError> {
        Ok(Publisher {
            port: self.graph.publisher(topic)?,
            source: self.source,
            seq: Cell::new(0),
        })
    }

    /// A subscriber for `topic` that can be waited on.
    pub fn subscriber<T: Message>(&self, topic: Topic<T>) -> Result<Subscriber<T>, GraphError> {
        Ok(Subscriber {
            port: self.graph.subscriber(topic)?,
        })
    }

    /// A reader for `topic`: read, never waited on.
    pub fn reader<T: Message>(&self, topic: Topic<T>) -> Result<Reader<T>, GraphError> {
        Ok(Reader {
            port: self.graph.reader(topic)?,
        })
    }

    /// The service's main loop: until the process is asked to terminate (or `step` says
    /// [`Next::Stop`]), wait as the trigger says, refresh its idle publishers when the wait
    /// brought nothing (or `step` says [`Next::Idle`]), and call `step` with whether a sample
    /// woke it.
    pub fn spin<E: From<GraphError>>(
        &self,
        trigger: Trigger<'_>,
        step: impl FnMut(bool) -> Result<Next, E>,
    ) -> Result<(), E> {
        self.spin_while(trigger, step, true)
    }

    /// As [`Node::spin`], but a termination request does not end it: only the step does
    /// ([`Next::Stop`]). For a task inside a process that handles termination itself (the
    /// launcher's recorder drain keeps draining after Ctrl-C until the services are stopped).
    pub fn spin_to_stop<E: From<GraphError>>(
        &self,
        trigger: Trigger<'_>,
        step: impl FnMut(bool) -> Result<Next, E>,
    ) -> Result<(), E> {
        self.spin_while(trigger, step, false)
    }

    fn spin_while<E: From<GraphError>>(
        &self,
        trigger: Trigger<'_>,
        mut step: impl FnMut(bool) -> Result<Next, E>,
        until_terminated: bool,
    ) -> Result<(), E> {
        let mut sleep: Option<Duration> = None;
        while !until_terminated || self.running() {
            let woken = match (sleep.take(), trigger.on) {
                (Some(d), _) => {
                    std::thread::sleep(d);
                    true
                }
                (None, Some(sub)) => sub.wait(trigger.timeout)?,
                (None, None) => true,
            };
            if !woken {
                trigger.refresh_idle()?;
            }
            match step(woken)? {
                Next::Wait => {}
                Next::Idle => trigger.refresh_idle()?,
                Next::Sleep(d) => sleep = Some(d),
                Next::Stop => break,
            }
        }
        Ok(())
    }
}

/// What a [`Node::spin`] pass waits on.
pub struct Trigger<'a> {
    on: Option<&'a dyn Wait>,
    timeout: Duration,
    idle: &'a [&'a dyn Refresh],
}

impl<'a> Trigger<'a> {
    /// Wake on a sample of `sub`, or after `timeout` without one.
    pub fn on(sub: &'a dyn Wait, timeout: Duration) -> Trigger<'a> {
        Trigger {
            on: Some(sub),
            timeout,
            idle: &[],
        }
    }

    /// No wait of the loop's own: the step blocks on something else (a serial line, a
    /// terminal) or returns [`Next::Sleep`].
    pub fn step_blocks() -> Trigger<'a> {
        Trigger {
            on: None,
            timeout: Duration::ZERO,
            idle: &[],
        }
    }

    /// Refresh these publishers whenever the loop is idle.
    pub fn refreshing(mut self, idle: &'a [&'a dyn Refresh]) -> Trigger<'a> {
        self.idle = idle;
        self
    }

    fn refresh_idle(&self) -> Result<(), GraphError> {
        self.idle.iter().try_for_each(|p| p.refresh())
    }
}

/// What the loop does after a step: a task's answer ([`hexapod_task::Next`]), one type for
/// both.
pub use hexapod_task::Next;

/// A port the loop can sleep on.
pub trait Wait {
    /// Sleeps until a sample comes or `timeout` passes; whether one came.
    fn wait(&self, timeout: Duration) -> Result<bool, GraphError>;
}

/// A publisher that connects late subscribers when idle.
pub trait Refresh {
    /// Connects subscribers that joined since the last send and hands them the history.
    fn refresh(&self) -> Result<(), GraphError>;
}

/// Publishes one topic's samples, stamped as this node's.
pub struct Publisher<T: Message> {
    port: Pub<T>,
    source: Source,
    seq: Cell<u64>,
}

impl<T: Message> Publisher<T> {
    /// Publishes `message` with the next seq, this node's source and the send time; its tick
    /// and flags are the caller's. Returns the stamp sent.
    pub fn publish(&self, message: T) -> Result<Stamp, GraphError> {
        self.publish_timed(message, None)
    }

    /// As [`Publisher::publish`], with `t_pub_ns` given: the link's Status carries the time the
    /// Joints it answers arrived, which closes the control path for profiling.
    pub fn publish_at(&self, message: T, t_pub_ns: u64) -> Result<Stamp, GraphError> {
        self.publish_timed(message, Some(t_pub_ns))
    }

    fn publish_timed(&self, mut message: T, t_pub_ns: Option<u64>) -> Result<Stamp, GraphError> {
        let seq = self.seq.get() + 1;
        self.seq.set(seq);
        let stamp = message.stamp_mut();
        stamp.seq = seq;
        stamp.source = self.source as u32;
        // Stamped as late as possible: conversions before this are the publisher's stage.
        stamp.t_pub_ns = t_pub_ns.unwrap_or_else(monotonic_ns);
        let sent = *stamp;
        self.port.send(message)?;
        Ok(sent)
    }

    /// Builds the next sample in place, in a sample loaned from the topic's shared memory
    /// (zero-copy; `hexapod_runtime::graph::transfer`), and publishes it stamped as
    /// [`Publisher::publish`] does, if `build` returns `Some`. `build` sets the tick and flags
    /// of the stamp with the rest of the message; `None` publishes nothing.
    pub fn publish_with<R>(
        &self,
        build: impl FnOnce(&mut T) -> Option<R>,
    ) -> Result<Option<(Stamp, R)>, GraphError> {
        self.port.send_with(|message| {
            let r = build(message)?;
            let seq = self.seq.get() + 1;
            self.seq.set(seq);
            let stamp = message.stamp_mut();
            stamp.seq = seq;
            stamp.source = self.source as u32;
            stamp.t_pub_ns = monotonic_ns();
            Some((*stamp, r))
        })
    }

    /// Publishes `message` exactly as it is, stamp included (a recording played back).
    pub fn forward(&self, message: &T) -> Result<(), GraphError> {
        self.port.send(*message)
    }

    /// Samples published so far.
    pub fn published(&self) -> u64 {
        self.seq.get()
    }
}

impl<T: Message> Refresh for Publisher<T> {
    fn refresh(&self) -> Result<(), GraphError> {
        self.port.refresh()
    }
}

/// A subscriber that can be waited on.
pub struct Subscriber<T: Message> {
    port: Sub<T>,
}

impl<T: Message> Subscriber<T> {
    /// The next sample, if any, copied out.
    pub fn try_recv(&self) -> Result<Option<T>, GraphError> {
        self.port.try_recv()
    }

    /// Reads the next sample, if any, by reference where it lies in shared memory (zero-copy);
    /// `read` copies out what it keeps.
    pub fn recv_with<R>(&self, read: impl FnOnce(&T) -> R) -> Result<Option<R>, GraphError> {
        self.port.recv_with(read)
    }
}

impl<T: Message> Wait for Subscriber<T> {
    fn wait(&self, timeout: Duration) -> Result<bool, GraphError> {
        self.port.wait(timeout)
    }
}

/// A subscriber that is only read: it has no listener, so no publisher wakes it.
pub struct Reader<T: Message> {
    port: Sub<T>,
}

impl<T: Message> Reader<T> {
    /// The next sample, if any, copied out.
    pub fn try_recv(&self) -> Result<Option<T>, GraphError> {
        self.port.try_recv()
    }

    /// Reads the next sample, if any, by reference (see [`Subscriber::recv_with`]).
    pub fn recv_with<R>(&self, read: impl FnOnce(&T) -> R) -> Result<Option<R>, GraphError> {
        self.port.recv_with(read)
    }
}

/// Either port, read alike (a service that waits on a topic in lockstep and only reads it in
/// real time).
pub trait Receive<T> {
    /// The next sample, if any.
    fn try_recv(&self) -> Result<Option<T>, GraphError>;

    /// Every sample waiting, oldest first, each handed to `each`; returns how many.
    fn drain(&self, mut each: impl FnMut(T)) -> Result<usize, GraphError>
    where
        Self: Sized,
    {
        let mut n = 0;
        while let Some(m) = self.try_recv()? {
            each(m);
            n += 1;
        }
        Ok(n)
    }
}

impl<T: Message> Receive<T> for Subscriber<T> {
    fn try_recv(&self) -> Result<Option<T>, GraphError> {
        self.port.try_recv()
    }
}

impl<T: Message> Receive<T> for Reader<T> {
    fn try_recv(&self) -> Result<Option<T>, GraphError> {
        self.port.try_recv()
    }
}
