//! The recorder's drain: a thread of its own that does nothing but move every sample the
//! launcher reads out of the graph's shared memory into a queue in memory, so that what the
//! recorder's loop does (writing to disk, drawing the 3D view, supervising) never lets a
//! subscriber's buffer overflow. The queue holds [`QUEUE_S`] of the graph at its rate; past
//! that the drain waits, the subscribers' buffers take the rest, and anything lost after
//! them is found by its sequence number ([`hexapod_recording::gaps`]), never silently. The
//! drain is a task ([`DrainTask`]) on the executor, like every service.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use hexapod_clock::Clock;
use hexapod_ipc_types::Source;
use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_recording::Sample;
use hexapod_runtime::executor;
use hexapod_runtime::graph::{Graph, Wakeup, pin_thread};
use hexapod_runtime::node::Node;
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

/// Seconds of the graph the queue holds.
pub const QUEUE_S: f64 = 30.0;

/// Samples a tick brings, at most, on every topic together (its Command, Feedback, Plan,
/// Joints, Status and Truth, and room for events, keys and teleop).
const SAMPLES_PER_TICK: f64 = 8.0;

/// How the drain is set up.
pub(crate) struct DrainOptions {
    pub prefix: String,
    pub wakeup: Wakeup,
    /// The topics it reads: every one of the graph's when recording, or only the summary's.
    pub reads: &'static [AnyTopic],
    /// The run's clock (its period sizes the queue and the drain's sleep when idle).
    pub clock: Clock,
    /// The CPUs the drain runs on (the recorder's, off the control path).
    pub cpus: Option<String>,
}

/// The drain's queue, read by the recorder's loop.
pub(crate) struct Drain {
    rx: Receiver<Sample>,
    queued: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
    /// A sample taken while waiting, handed out first.
    pending: Option<Sample>,
}

/// The drain as a task: a reader of every topic the launcher reads (no wake-ups are sent to
/// it), run by the executor on the recorder's own node. Each pass moves what the topics hold
/// into the queue, up to its room; with nothing to move it sleeps a little; it ends when the
/// launcher stops it, after a last pass, and not on the process's Ctrl-C (the launcher stops
/// the services first, and what they published last is still drained).
struct DrainTask {
    reads: &'static [AnyTopic],
    tx: Sender<Sample>,
    queued: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    /// Samples the queue holds at most.
    capacity: usize,
    /// The sleep of a pass that found nothing.
    idle: Duration,
}

impl DrainTask {
    /// Moves what every topic holds into the queue, up to `room` samples. Returns how many.
    fn pass(&self, ctx: &Context<'_>, room: usize) -> Result<usize, TaskError> {
        let mut n = 0;
        macro_rules! take {
            ($topic:expr, $variant:ident) => {
                if self.reads.contains(&$topic.erased()) {
                    while n < room
                        && let Some(m) = ctx.try_recv($topic)?
                    {
                        n += 1;
                        if self.tx.send(Sample::$variant(m)).is_err() {
                            return Ok(n);
                        }
                    }
                }
            };
        }
        take!(topics::COMMAND, Command);
        take!(topics::FEEDBACK, Feedback);
        take!(topics::PLAN, Plan);
        take!(topics::JOINTS, Joints);
        take!(topics::KEY, Key);
        take!(topics::TELEOP, Teleop);
        take!(topics::EVENT, Event);
        take!(topics::STATUS, Status);
        take!(topics::TRUTH, Truth);
        take!(topics::REMOTE, Remote);
        take!(topics::LINK, Link);
        Ok(n)
    }
}

impl Task for DrainTask {
    fn wiring(&self) -> Wiring {
        Wiring {
            name: "recorder-drain",
            source: Source::Launcher,
            subscribes: &[],
            triggered: false,
            idle: Idle::After(self.idle),
            reads: self.reads,
            publishes: &[],
        }
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        let stopping = self.stop.load(Ordering::Acquire);
        let room = self
            .capacity
            .saturating_sub(self.queued.load(Ordering::Acquire));
        let n = self.pass(ctx, room)?;
        self.queued.fetch_add(n, Ordering::AcqRel);
        Ok(match (stopping, n) {
            (true, _) => Next::Stop,
            // Nothing, or no room: the loop is behind by the whole queue, and the subscribers'
            // buffers hold what comes meanwhile.
            (false, 0) => Next::Sleep(self.idle),
            (false, _) => Next::Wait,
        })
    }
}

impl Drain {
    /// Starts the drain; returns once its subscriptions exist (before any publisher, so that
    /// nothing is missed).
    pub(crate) fn start(o: DrainOptions) -> anyhow::Result<Drain> {
        let capacity = ((QUEUE_S / o.clock.period_s()) * SAMPLES_PER_TICK).ceil() as usize;
        let (tx, rx) = channel();
        let queued = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = channel::<anyhow::Result<()>>();
        let task = DrainTask {
            reads: o.reads,
            tx,
            queued: queued.clone(),
            stop: stop.clone(),
            capacity,
            idle: Duration::from_secs_f64(o.clock.period_s().min(0.005)),
        };
        let thread = std::thread::Builder::new()
            .name("recorder-drain".into())
            .spawn(move || {
                let mut task = task;
                let opened = (|| {
                    let pinned = o.cpus.as_deref().map(pin_thread).transpose()?;
                    let graph = Graph::join_with("recorder-drain", Some(&o.prefix), o.wakeup)?;
                    let node = Node::with_graph(graph, Source::Launcher);
                    let joined = executor::join_on(node, &task.wiring())?;
                    anyhow::Ok((pinned, joined))
                })();
                let (_pinned, joined) = match opened {
                    Ok(x) => {
                        let _ = ready_tx.send(Ok(()));
                        x
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(anyhow::anyhow!("{e}")));
                        return Err(e);
                    }
                };
                Ok(joined.run_to_stop(&mut task, o.clock)?)
            })?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(e),
            Err(_) => anyhow::bail!("the recorder's drain ended before it subscribed"),
        }
        Ok(Drain {
            rx,
            queued,
            stop,
            thread: Some(thread),
            pending: None,
        })
    }

    /// The next sample, if one is queued.
    pub(crate) fn next(&mut self) -> Option<Sample> {
        let s = self.pending.take().or_else(|| self.rx.try_recv().ok())?;
        self.queued.fetch_sub(1, Ordering::AcqRel);
        Some(s)
    }

    /// Waits up to `timeout` for a sample (kept for [`Drain::next`]). An error if the drain
    /// thread failed.
    pub(crate) fn wait(&mut self, timeout: Duration) -> anyhow::Result<()> {
        if self.pending.is_some() {
            return Ok(());
        }
        match self.rx.recv_timeout(timeout) {
            Ok(s) => self.pending = Some(s),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Err(self.failure()),
        }
        Ok(())
    }

    /// Whether the drain thread ended (it never does before it is stopped, but on an error).
    pub(crate) fn failed(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Why the drain thread ended.
    pub(crate) fn failure(&mut self) -> anyhow::Error {
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(Err(e))) => e.context("the recorder's drain failed"),
            Some(Err(_)) => anyhow::anyhow!("the recorder's drain panicked"),
            _ => anyhow::anyhow!("the recorder's drain ended"),
        }
    }

    /// Stops the drain after a last pass over every topic; what it took stays queued.
    pub(crate) fn stop(&mut self) -> anyhow::Result<()> {
        self.stop.store(true, Ordering::Release);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => anyhow::bail!("the recorder's drain panicked"),
            None => Ok(()),
        }
    }
}

impl Drop for Drain {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
