//! The process driver of [`hexapod_task`]: a task as a process of the graph. It joins the
//! graph as the task's node, opens exactly the ports its [`Wiring`] declares (a subscriber for
//! its trigger and each topic it waits on, a reader for each it only reads, a publisher for
//! each it publishes), and steps it on [`Node::spin`]: on each sample of its trigger, or when
//! its idle time passes (then its publishers are refreshed for late joiners). The context's
//! clock is the run's; "now" is CLOCK_MONOTONIC.

use core::any::Any;
use core::time::Duration;
use std::collections::BTreeMap;

use hexapod_ipc_types::topics;
use hexapod_task::{Clock, Context, Declared, Erased, Ports, Task, TaskError, Wiring};

use crate::node::{Message, Publisher, Reader, Refresh, Subscriber, Trigger, Wait};
use crate::{GraphError, Node, monotonic_ns};

/// Why a task could not run as a process.
#[derive(Debug, thiserror::Error)]
pub enum ExecutorError {
    /// The graph refused a port or the node.
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// The wiring names a topic the graph does not have.
    #[error("{task}'s wiring names {topic:?}, which is no topic of the graph")]
    UnknownTopic {
        /// The task.
        task: &'static str,
        /// The topic.
        topic: &'static str,
    },
    /// The task is not wired as the graph file declares its process.
    #[error(transparent)]
    Wiring(#[from] hexapod_task::WiringMismatch),
    /// A step failed.
    #[error("{task}: {source}")]
    Step {
        /// The task.
        task: &'static str,
        /// Its error.
        #[source]
        source: TaskError,
    },
}

/// Runs `task` as this process's node of the graph on `clock`, until the process is asked to
/// stop or the task says it is done.
pub fn run(task: &mut dyn Task, clock: Clock) -> Result<(), ExecutorError> {
    join(&task.wiring())?.run(task, clock)
}

/// [`run`], once `task`'s wiring is found to be what the graph file `declared` for its process
/// (none: a process started by hand, wired as its task is).
pub fn run_declared(
    task: &mut dyn Task,
    clock: Clock,
    declared: Option<&Declared>,
) -> Result<(), ExecutorError> {
    join_declared(&task.wiring(), declared)?.run(task, clock)
}

/// [`join`], once `wiring` is found to be what the graph file `declared` for its process.
pub fn join_declared(
    wiring: &Wiring,
    declared: Option<&Declared>,
) -> Result<Joined, ExecutorError> {
    if let Some(d) = declared {
        hexapod_task::conforms(&[*wiring], d)?;
    }
    join(wiring)
}

/// Joins the graph as the node of `wiring`, its ports open: a process that must be in the
/// graph before it can run its task (the simulator, whose line starts after the start
/// barrier) joins first and [`Joined::run`]s later.
pub fn join(wiring: &Wiring) -> Result<Joined, ExecutorError> {
    let node = Node::join(wiring.name, wiring.source)?;
    Ok(Joined {
        ports: ProcessPorts::open(node, wiring)?,
        wiring: *wiring,
    })
}

/// Joins the graph as the node of `wiring` on `node` (a graph joined otherwise: an explicit
/// prefix and wake-up, inside the launcher).
pub fn join_on(node: Node, wiring: &Wiring) -> Result<Joined, ExecutorError> {
    Ok(Joined {
        ports: ProcessPorts::open(node, wiring)?,
        wiring: *wiring,
    })
}

/// A task's process in the graph, its ports open, its task not yet stepped.
pub struct Joined {
    ports: ProcessPorts,
    wiring: Wiring,
}

impl Joined {
    /// Whether the process may go on (false once it was asked to stop).
    pub fn running(&self) -> bool {
        self.ports.node.running()
    }

    /// Steps `task` (wired as this was joined) on `clock` until the process is asked to stop
    /// or the task says it is done.
    pub fn run(self, task: &mut dyn Task, clock: Clock) -> Result<(), ExecutorError> {
        let Joined { ports, wiring } = self;
        spin(&ports, wiring, task, clock, Until::Terminated)
    }

    /// Steps `task` on `clock` until it says it is done: a termination request of the process
    /// does not end it (a task inside a process that stops it itself, as the launcher stops
    /// its recorder's drain once the services are stopped).
    pub fn run_to_stop(self, task: &mut dyn Task, clock: Clock) -> Result<(), ExecutorError> {
        let Joined { ports, wiring } = self;
        spin(&ports, wiring, task, clock, Until::TaskStops)
    }
}

/// What ends a task's loop.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Until {
    /// A termination request of the process, or the task.
    Terminated,
    /// The task alone.
    TaskStops,
}

fn spin(
    ports: &ProcessPorts,
    wiring: Wiring,
    task: &mut dyn Task,
    clock: Clock,
    until: Until,
) -> Result<(), ExecutorError> {
    let node = &ports.node;
    let refresh: Vec<&dyn Refresh> = ports.outputs.values().map(|o| o.refresh()).collect();
    let idle = wiring.idle.on(&clock);
    let trigger = match wiring
        .trigger()
        .and_then(|t| ports.inputs.get(t.name))
        .and_then(|i| i.waitable())
    {
        Some(sub) => Trigger::on(sub, idle),
        None => Trigger::step_blocks(),
    }
    .refreshing(&refresh);
    let ctx = Context::new(ports, clock);
    let step = |woken| {
        task.step(&ctx, woken)
            .map_err(|source| ExecutorError::Step {
                task: wiring.name,
                source,
            })
    };
    match until {
        Until::Terminated => node.spin(trigger, step),
        Until::TaskStops => node.spin_to_stop(trigger, step),
    }
}

/// A port a task reads, its type erased.
trait Input {
    fn read(&self, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, GraphError>;
    /// The port to wait on: a subscriber's; a reader has no listener, so none.
    fn waitable(&self) -> Option<&dyn Wait>;
}

impl<T: Message> Input for Subscriber<T> {
    fn read(&self, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, GraphError> {
        Ok(self.recv_with(|t| read(t))?.is_some())
    }
    fn waitable(&self) -> Option<&dyn Wait> {
        Some(self)
    }
}

impl<T: Message> Input for Reader<T> {
    fn read(&self, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, GraphError> {
        Ok(self.recv_with(|t| read(t))?.is_some())
    }
    fn waitable(&self) -> Option<&dyn Wait> {
        None
    }
}

/// A port a task publishes, its type erased.
trait Output {
    fn write(&self, build: &mut dyn FnMut(&mut dyn Any) -> bool) -> Result<bool, GraphError>;
    /// As `write`, its send time given (built on the stack and copied: a small sample).
    fn write_at(
        &self,
        build: &mut dyn FnMut(&mut dyn Any) -> bool,
        sent_at_ns: u64,
    ) -> Result<bool, GraphError>;
    fn refresh(&self) -> &dyn Refresh;
}

impl<T: Message> Output for Publisher<T> {
    fn write(&self, build: &mut dyn FnMut(&mut dyn Any) -> bool) -> Result<bool, GraphError> {
        Ok(self.publish_with(|m| build(m).then_some(()))?.is_some())
    }
    fn write_at(
        &self,
        build: &mut dyn FnMut(&mut dyn Any) -> bool,
        sent_at_ns: u64,
    ) -> Result<bool, GraphError> {
        let mut m = T::default();
        if !build(&mut m) {
            return Ok(false);
        }
        self.publish_at(m, sent_at_ns)?;
        Ok(true)
    }
    fn refresh(&self) -> &dyn Refresh {
        self
    }
}

/// The ports of one task's process.
struct ProcessPorts {
    node: Node,
    wiring: Wiring,
    inputs: BTreeMap<&'static str, Box<dyn Input>>,
    outputs: BTreeMap<&'static str, Box<dyn Output>>,
}

/// Calls `$open!(topic)` for the graph's topic named `$name`, or `$none`.
macro_rules! by_name {
    ($name:expr, $open:ident, $none:expr) => {{
        let name = $name;
        if name == topics::COMMAND.name() {
            $open!(topics::COMMAND)
        } else if name == topics::FEEDBACK.name() {
            $open!(topics::FEEDBACK)
        } else if name == topics::PLAN.name() {
            $open!(topics::PLAN)
        } else if name == topics::JOINTS.name() {
            $open!(topics::JOINTS)
        } else if name == topics::KEY.name() {
            $open!(topics::KEY)
        } else if name == topics::EVENT.name() {
            $open!(topics::EVENT)
        } else if name == topics::STATUS.name() {
            $open!(topics::STATUS)
        } else if name == topics::TRUTH.name() {
            $open!(topics::TRUTH)
        } else if name == topics::TELEOP.name() {
            $open!(topics::TELEOP)
        } else if name == topics::REMOTE.name() {
            $open!(topics::REMOTE)
        } else if name == topics::LINK.name() {
            $open!(topics::LINK)
        } else if name == topics::RECORDED.name() {
            $open!(topics::RECORDED)
        } else {
            $none
        }
    }};
}

impl ProcessPorts {
    fn open(node: Node, wiring: &Wiring) -> Result<ProcessPorts, ExecutorError> {
        let unknown = |topic| ExecutorError::UnknownTopic {
            task: wiring.name,
            topic,
        };
        let mut inputs: BTreeMap<&'static str, Box<dyn Input>> = BTreeMap::new();
        for t in wiring.subscribes {
            macro_rules! sub {
                ($topic:expr) => {
                    Ok::<Box<dyn Input>, ExecutorError>(Box::new(node.subscriber($topic)?))
                };
            }
            inputs.insert(t.name, by_name!(t.name, sub, Err(unknown(t.name)))?);
        }
        for t in wiring.reads {
            if inputs.contains_key(t.name) {
                continue;
            }
            macro_rules! reader {
                ($topic:expr) => {
                    Ok::<Box<dyn Input>, ExecutorError>(Box::new(node.reader($topic)?))
                };
            }
            inputs.insert(t.name, by_name!(t.name, reader, Err(unknown(t.name)))?);
        }
        let mut outputs: BTreeMap<&'static str, Box<dyn Output>> = BTreeMap::new();
        for t in wiring.publishes {
            macro_rules! publisher {
                ($topic:expr) => {
                    Ok::<Box<dyn Output>, ExecutorError>(Box::new(node.publisher($topic)?))
                };
            }
            outputs.insert(t.name, by_name!(t.name, publisher, Err(unknown(t.name)))?);
        }
        Ok(ProcessPorts {
            node,
            wiring: *wiring,
            inputs,
            outputs,
        })
    }
}

impl Ports for ProcessPorts {
    fn read(&self, topic: &'static str, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, TaskError> {
        // The ports are the wiring's: a topic without one was not declared.
        let port = self.inputs.get(topic);
        Ok(port
            .ok_or_else(|| self.wiring.refuse("reads", topic))?
            .read(read)?)
    }

    fn write(
        &self,
        topic: &'static str,
        _erased: Erased,
        sent_at: Option<u64>,
        build: &mut dyn FnMut(&mut dyn Any) -> bool,
    ) -> Result<bool, TaskError> {
        let port = self.outputs.get(topic);
        let port = port.ok_or_else(|| self.wiring.refuse("publishes", topic))?;
        Ok(match sent_at {
            None => port.write(build)?,
            Some(t) => port.write_at(build, t)?,
        })
    }

    fn wait(&self, topic: &'static str, timeout: Duration) -> Result<bool, TaskError> {
        let port = self.inputs.get(topic).and_then(|i| i.waitable());
        Ok(port
            .ok_or_else(|| self.wiring.refuse("waits on", topic))?
            .wait(timeout)?)
    }

    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }

    fn running(&self) -> bool {
        self.node.running()
    }
}
