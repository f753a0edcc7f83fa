//! The recorder's drain: a thread of its own that does nothing but move every sample the
//! launcher reads out of the graph's shared memory into a queue in memory, so that what the
//! recorder's loop does (writing to disk, drawing the 3D view, supervising) never lets a
//! subscriber's buffer overflow. The queue holds [`QUEUE_S`] of the graph at its rate; past
//! that the drain waits, the subscribers' buffers take the rest, and anything lost after
//! them is found by its sequence number ([`hexapod_recording::gaps`]), never silently.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use hexapod_ipc_types::topics;
use hexapod_recording::Sample;
use hexapod_runtime::graph::{Graph, Sub, Wakeup, pin_thread};

/// Seconds of the graph the queue holds.
pub const QUEUE_S: f64 = 30.0;

/// Samples a tick brings, at most, on every topic together (its Command, Feedback, Plan,
/// Joints, Status and Truth, and room for events, keys and teleop).
const SAMPLES_PER_TICK: f64 = 8.0;

/// How the drain is set up.
pub(crate) struct DrainOptions {
    pub prefix: String,
    pub wakeup: Wakeup,
    /// The topics it reads: every recorded one, or only the summary's.
    pub reads: Vec<hexapod_ipc_types::topics::AnyTopic>,
    /// The tick period, s (the queue's size, and how long the drain sleeps when idle).
    pub dt_s: f64,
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

/// The topics the launcher reads, each optional (the summary's alone when not recording).
struct Readers {
    command: Option<Sub<hexapod_ipc_types::Command>>,
    feedback: Option<Sub<hexapod_ipc_types::Feedback>>,
    plan: Option<Sub<hexapod_ipc_types::Plan>>,
    joints: Sub<hexapod_ipc_types::Joints>,
    key: Option<Sub<hexapod_ipc_types::Key>>,
    event: Option<Sub<hexapod_ipc_types::Event>>,
    status: Option<Sub<hexapod_ipc_types::Status>>,
    truth: Option<Sub<hexapod_ipc_types::Truth>>,
    teleop: Option<Sub<hexapod_ipc_types::Teleop>>,
}

impl Readers {
    fn open(
        graph: &Graph,
        reads: &[hexapod_ipc_types::topics::AnyTopic],
    ) -> anyhow::Result<Readers> {
        macro_rules! reader {
            ($topic:expr) => {
                reads
                    .contains(&$topic.erased())
                    .then(|| graph.reader($topic))
                    .transpose()?
            };
        }
        Ok(Readers {
            command: reader!(topics::COMMAND),
            feedback: reader!(topics::FEEDBACK),
            plan: reader!(topics::PLAN),
            // The drain sleeps on the Joints, the last sample of each tick.
            joints: graph.reader(topics::JOINTS)?,
            key: reader!(topics::KEY),
            event: reader!(topics::EVENT),
            status: reader!(topics::STATUS),
            truth: reader!(topics::TRUTH),
            teleop: reader!(topics::TELEOP),
        })
    }

    /// Moves what every topic holds into `tx`, up to `room` samples. Returns how many.
    fn pass(&self, tx: &Sender<Sample>, room: usize) -> anyhow::Result<usize> {
        let mut n = 0;
        macro_rules! take {
            ($sub:expr, $variant:ident) => {
                if let Some(sub) = $sub {
                    while n < room
                        && let Some(m) = sub.try_recv()?
                    {
                        n += 1;
                        if tx.send(Sample::$variant(m)).is_err() {
                            return Ok(n);
                        }
                    }
                }
            };
        }
        take!(&self.command, Command);
        take!(&self.feedback, Feedback);
        take!(&self.plan, Plan);
        take!(Some(&self.joints), Joints);
        take!(&self.key, Key);
        take!(&self.teleop, Teleop);
        take!(&self.event, Event);
        take!(&self.status, Status);
        take!(&self.truth, Truth);
        Ok(n)
    }
}

impl Drain {
    /// Starts the drain; returns once its subscriptions exist (before any publisher, so that
    /// nothing is missed).
    pub(crate) fn start(o: DrainOptions) -> anyhow::Result<Drain> {
        let capacity = ((QUEUE_S / o.dt_s) * SAMPLES_PER_TICK).ceil() as usize;
        let (tx, rx) = channel();
        let queued = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = channel::<anyhow::Result<()>>();
        let thread = std::thread::Builder::new()
            .name("recorder-drain".into())
            .spawn({
                let (queued, stop) = (queued.clone(), stop.clone());
                move || {
                    let opened = (|| {
                        let pinned = o.cpus.as_deref().map(pin_thread).transpose()?;
                        let graph = Graph::join_with("recorder-drain", Some(&o.prefix), o.wakeup)?;
                        let readers = Readers::open(&graph, &o.reads)?;
                        anyhow::Ok((pinned, graph, readers))
                    })();
                    let (_pinned, _graph, readers) = match opened {
                        Ok(x) => {
                            let _ = ready_tx.send(Ok(()));
                            x
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(anyhow::anyhow!("{e}")));
                            return Err(e);
                        }
                    };
                    let idle = Duration::from_secs_f64(o.dt_s.min(0.005));
                    loop {
                        let stopping = stop.load(Ordering::Acquire);
                        let room = capacity.saturating_sub(queued.load(Ordering::Acquire));
                        let n = readers.pass(&tx, room)?;
                        queued.fetch_add(n, Ordering::AcqRel);
                        if stopping {
                            return Ok(());
                        }
                        if n == 0 {
                            if room == 0 {
                                // The queue is full: the loop is behind by the whole queue; the
                                // subscribers' buffers hold what comes meanwhile.
                                std::thread::sleep(idle);
                            } else {
                                readers.joints.wait(idle)?;
                            }
                        }
                    }
                }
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
