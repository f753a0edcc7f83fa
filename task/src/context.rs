//! What a step is given: the clock, "now", and its ports, typed, over a driver's erased ones.

use core::any::Any;
use core::time::Duration;

use hexapod_clock::Clock;
use hexapod_ipc_types::topics::Topic;
use hexapod_ipc_types::{Stamp, Stamped};

use crate::TaskError;

/// A driver's ports for one task, with their message types erased (the [`Context`] puts them
/// back). Each method takes `&self`: a step may read one sample where it lies while it builds
/// another in place. A topic the task's wiring does not declare for the use is refused with
/// [`Undeclared`] ([`crate::Wiring::refuse`]).
pub trait Ports {
    /// Reads the next sample of `topic` where it lies, if one is there; whether one was.
    fn read(&self, topic: &'static str, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, TaskError>;
    /// Builds the next sample of `topic` in place (a loaned sample over iceoryx2) and
    /// publishes it, stamped (its send time `sent_at`, else now), if `build` says so; whether
    /// it was published.
    fn write(
        &self,
        topic: &'static str,
        erased: Erased,
        sent_at: Option<u64>,
        build: &mut dyn FnMut(&mut dyn Any) -> bool,
    ) -> Result<bool, TaskError>;
    /// Sleeps until a sample of `topic` comes or `timeout` passes; whether one came. A driver
    /// that cannot make one come (one process, its inputs given) says so with an error.
    fn wait(&self, topic: &'static str, timeout: Duration) -> Result<bool, TaskError>;
    /// Now, ns, on the driver's clock (CLOCK_MONOTONIC, or the driver's own in one process).
    fn now_ns(&self) -> u64;
    /// Whether the task may go on (false once its process is asked to stop).
    fn running(&self) -> bool;
}

/// What a driver that owns its samples needs of a topic's message type: a fresh sample, and
/// its stamp (an iceoryx2 port knows its type, and ignores these).
#[derive(Clone, Copy)]
pub struct Erased {
    /// A zero sample, boxed.
    pub fresh: fn() -> Box<dyn Any + Send>,
    /// Makes a sample zero again (a box reused for the next sample).
    pub reset: fn(&mut dyn Any),
    /// The sample's stamp.
    pub stamp: for<'x> fn(&'x mut dyn Any) -> Option<&'x mut Stamp>,
}

impl Erased {
    /// Of `T`.
    pub fn of<T: Default + Send + Stamped + 'static>() -> Erased {
        fn fresh<T: Default + Send + 'static>() -> Box<dyn Any + Send> {
            Box::new(T::default())
        }
        fn reset<T: Default + 'static>(any: &mut dyn Any) {
            if let Some(t) = any.downcast_mut::<T>() {
                *t = T::default();
            }
        }
        fn stamp<T: Stamped + 'static>(any: &mut dyn Any) -> Option<&mut Stamp> {
            any.downcast_mut::<T>().map(Stamped::stamp_mut)
        }
        Erased {
            fresh: fresh::<T>,
            reset: reset::<T>,
            stamp: stamp::<T>,
        }
    }
}

/// A step's view of its task's ports and the run's clock.
pub struct Context<'a> {
    ports: &'a dyn Ports,
    clock: Clock,
}

/// A task used a topic it did not declare.
#[derive(Debug, thiserror::Error)]
#[error("{task} {use_} {topic:?}, which its wiring does not declare")]
pub struct Undeclared {
    /// The task.
    pub task: &'static str,
    /// What it did.
    pub use_: &'static str,
    /// The topic.
    pub topic: &'static str,
}

/// A sample whose type is not its topic's (a driver's bug, never a task's input).
#[derive(Debug, thiserror::Error)]
#[error("a sample of {0:?} is not of its topic's type")]
pub struct WrongType(pub &'static str);

impl<'a> Context<'a> {
    /// A context over `ports` (a task's, as its driver opened them from its wiring), on
    /// `clock`.
    pub fn new(ports: &'a dyn Ports, clock: Clock) -> Context<'a> {
        Context { ports, clock }
    }

    /// The run's clock.
    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    /// Now, ns (the driver's clock: never read by an algorithm, only passed on as a value).
    pub fn now_ns(&self) -> u64 {
        self.ports.now_ns()
    }

    /// Whether the task may go on.
    pub fn running(&self) -> bool {
        self.ports.running()
    }

    /// Reads the next sample of `topic` where it lies (zero-copy over iceoryx2); `read`
    /// copies out what it keeps.
    pub fn recv_with<T: 'static, R>(
        &self,
        topic: Topic<T>,
        read: impl FnOnce(&T) -> R,
    ) -> Result<Option<R>, TaskError> {
        let (mut read, mut out, mut typed) = (Some(read), None, true);
        self.ports
            .read(topic.name(), &mut |any| match any.downcast_ref::<T>() {
                Some(t) => out = read.take().map(|f| f(t)),
                None => typed = false,
            })?;
        if !typed {
            return Err(Box::new(WrongType(topic.name())));
        }
        Ok(out)
    }

    /// The next sample of `topic`, copied out.
    pub fn try_recv<T: Copy + 'static>(&self, topic: Topic<T>) -> Result<Option<T>, TaskError> {
        self.recv_with(topic, |t| *t)
    }

    /// Builds the next sample of `topic` in place and publishes it (stamped by the driver with
    /// its seq, source and send time; the tick and flags are `build`'s) if `build` returns
    /// `Some`.
    pub fn publish_with<T: Default + Send + Stamped + 'static, R>(
        &self,
        topic: Topic<T>,
        build: impl FnOnce(&mut T) -> Option<R>,
    ) -> Result<Option<R>, TaskError> {
        self.write(topic, None, build)
    }

    /// Publishes `sample` stamped as sent at `sent_at_ns`: the link's Status carries the time
    /// the Joints it answers arrived, which closes the control path for profiling.
    pub fn publish_at<T: Copy + Default + Send + Stamped + 'static>(
        &self,
        topic: Topic<T>,
        sample: T,
        sent_at_ns: u64,
    ) -> Result<(), TaskError> {
        self.write(topic, Some(sent_at_ns), |m| {
            *m = sample;
            Some(())
        })
        .map(drop)
    }

    fn write<T: Default + Send + Stamped + 'static, R>(
        &self,
        topic: Topic<T>,
        sent_at: Option<u64>,
        build: impl FnOnce(&mut T) -> Option<R>,
    ) -> Result<Option<R>, TaskError> {
        let name = topic.name();
        let (mut build, mut out, mut typed) = (Some(build), None, true);
        let mut each = |any: &mut dyn Any| match any.downcast_mut::<T>() {
            Some(t) => {
                out = build.take().and_then(|f| f(t));
                out.is_some()
            }
            None => {
                typed = false;
                false
            }
        };
        self.ports
            .write(name, Erased::of::<T>(), sent_at, &mut each)?;
        if !typed {
            return Err(Box::new(WrongType(name)));
        }
        Ok(out)
    }

    /// Publishes `sample` as it is but for its stamp's seq, source and send time, which are
    /// the driver's (a sample made elsewhere; [`Context::publish_with`] builds in place).
    pub fn publish<T: Copy + Default + Send + Stamped + 'static>(
        &self,
        topic: Topic<T>,
        sample: T,
    ) -> Result<(), TaskError> {
        self.publish_with(topic, |m| {
            *m = sample;
            Some(())
        })
        .map(drop)
    }

    /// Sleeps until a sample of `topic` comes, or `timeout` passes; whether one came.
    pub fn wait_for<T>(&self, topic: Topic<T>, timeout: Duration) -> Result<bool, TaskError> {
        self.ports.wait(topic.name(), timeout)
    }
}
