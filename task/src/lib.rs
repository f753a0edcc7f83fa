//! A service as a task (docs/architecture.md, "Tasks and drivers").
//!
//! A [`Task`] declares its wiring ([`Wiring`]: the topic that wakes it, those it reads and
//! those it publishes) and does one [`Task::step`] per wake-up with a [`Context`]: the run's
//! [`Clock`], "now", and its ports, whoever drives it. The same task code runs
//! * as a process of the graph over iceoryx2 (`hexapod_runtime::executor`: the design), and
//! * in one process without IPC ([`InProcess`]: `hexapod replay --check`, the bench's
//!   in-process line, tests), where what a task publishes is handed on by the driver.
//!
//! A task asks the clock (`ctx.clock().input_wait(..)`) and its context (`ctx.wait_for`)
//! instead of knowing which driver runs it: the planner's wait for its tick's Command is the
//! same code in both.

mod context;
mod in_process;

use core::time::Duration;

pub use context::{Context, Erased, Ports, Undeclared, WrongType};
pub use hexapod_clock::{Clock, InputWait, Pace};
pub use hexapod_ipc_types::topics::AnyTopic;
pub use in_process::{InProcess, Starved};

/// A task's error: whatever its library's is.
pub type TaskError = Box<dyn std::error::Error + Send + Sync>;

/// What a task is wired to: declared once, opened by the driver, checked at each use (a task
/// that reads or publishes a topic it did not declare fails, naming it).
#[derive(Clone, Copy, Debug)]
pub struct Wiring {
    /// The task's name (its node's, its log's).
    pub name: &'static str,
    /// What its samples carry as their source.
    pub source: hexapod_ipc_types::Source,
    /// Topics it may wait on: the first wakes it ([`Wiring::trigger`]), unless it has none.
    pub subscribes: &'static [AnyTopic],
    /// Whether the first subscription wakes it (else its step blocks on something else).
    pub triggered: bool,
    /// How long it sleeps without a sample before it steps anyway.
    pub idle: Idle,
    /// Topics it only reads.
    pub reads: &'static [AnyTopic],
    /// Topics it publishes.
    pub publishes: &'static [AnyTopic],
}

impl Wiring {
    /// The topic whose samples wake it, if any.
    pub fn trigger(&self) -> Option<AnyTopic> {
        self.subscribes.first().copied().filter(|_| self.triggered)
    }

    /// Whether the task reads `topic` (a subscription or a read).
    pub fn reads(&self, topic: &str) -> bool {
        self.subscribes
            .iter()
            .chain(self.reads)
            .any(|t| t.name == topic)
    }

    /// Whether the task may wait on `topic` (a subscription: a read-only topic wakes nobody).
    pub fn waits_on(&self, topic: &str) -> bool {
        self.subscribes.iter().any(|t| t.name == topic)
    }

    /// The error of a use (`"reads"`, `"publishes"`, `"waits on"`) of `topic` that this
    /// wiring does not declare.
    pub fn refuse(&self, use_: &'static str, topic: &'static str) -> TaskError {
        Box::new(Undeclared {
            task: self.name,
            use_,
            topic,
        })
    }

    /// Whether the task publishes `topic`.
    pub fn publishes(&self, topic: &str) -> bool {
        self.publishes.iter().any(|t| t.name == topic)
    }
}

/// How long a task without a sample sleeps before it steps anyway (and its driver refreshes its
/// publishers for late joiners).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Idle {
    /// The clock's answer ([`Clock::wake_every`]): every period in real time.
    Clock,
    /// A fixed time.
    After(Duration),
}

impl Idle {
    /// The sleep on `clock`.
    pub fn on(self, clock: &Clock) -> Duration {
        match self {
            Idle::Clock => clock.wake_every(),
            Idle::After(d) => d,
        }
    }
}

/// What the driver does after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    /// Wait on the trigger again.
    Wait,
    /// Nothing came: the driver refreshes the task's publishers (a late joiner gets the last
    /// samples), then waits again.
    Idle,
    /// Sleep this long before the next step instead of waiting on the trigger.
    Sleep(Duration),
    /// The task is done.
    Stop,
}

/// A service as a task.
pub trait Task {
    /// Its wiring.
    fn wiring(&self) -> Wiring;

    /// One step: a sample of its trigger came (`woken`), or its idle time passed.
    fn step(&mut self, ctx: &Context<'_>, woken: bool) -> Result<Next, TaskError>;
}
