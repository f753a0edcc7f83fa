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
pub use hexapod_clock::{Clock, DEFAULT_PERIOD_S, InputWait, Pace, tick_field};
pub use hexapod_ipc_types::topics::AnyTopic;
pub use in_process::{InProcess, Starved};

/// A task's error: whatever its library's is.
pub type TaskError = Box<dyn std::error::Error + Send + Sync>;

/// An error that restarting the service would only repeat (a servo missing, a silent bus with
/// its drives off): its process exits with `hexapod_runtime::FATAL_EXIT`, the supervisor does
/// not restart it, and the run fails with its text.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Fatal(pub String);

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
        self.listens().any(|t| t.name == topic)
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

/// What the graph file declares a process publishes and listens to (waits on or reads), by
/// topic name. Its tasks' [`Wiring`]s must keep to it ([`conforms`]): a task that publishes or
/// listens to a topic the file does not declare for it fails at start, naming it, and so does
/// a declared listener no task reads (it would hold up the start barrier). A declared topic
/// the process does not publish in this run is allowed (the link's events, on a servo bus
/// only).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Declared {
    /// Topics the process may publish.
    #[serde(default)]
    pub publishes: Vec<String>,
    /// Topics the process has a subscriber on (whether it waits on them is its task's).
    #[serde(default)]
    pub listens: Vec<String>,
}

/// A process whose tasks are not wired as the graph file declares it.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum WiringMismatch {
    /// A task uses a topic the file does not give its process.
    #[error("task {task} {use_} {topic:?}, which the graph file does not declare for it")]
    Undeclared {
        /// The task.
        task: &'static str,
        /// `"publishes"` or `"listens to"`.
        use_: &'static str,
        /// The topic.
        topic: &'static str,
    },
    /// The file gives the process a listener that none of its tasks has.
    #[error("the graph file declares that {tasks} listens to {topic:?}, which it does not")]
    Unused {
        /// The process's tasks.
        tasks: String,
        /// The topic, as the file names it.
        topic: String,
    },
}

impl Wiring {
    /// The wiring's topics as the graph file declares them.
    pub fn declared(&self) -> Declared {
        Declared {
            publishes: self.publishes.iter().map(|t| t.name.to_owned()).collect(),
            listens: self.listens().map(|t| t.name.to_owned()).collect(),
        }
    }

    /// The topics it has a subscriber on: those it waits on, then those it reads.
    pub fn listens(&self) -> impl Iterator<Item = &AnyTopic> {
        self.subscribes.iter().chain(self.reads)
    }
}

/// Whether the tasks of one process (`wirings`) keep to what `declared` gives it.
pub fn conforms(wirings: &[Wiring], declared: &Declared) -> Result<(), WiringMismatch> {
    fn outside<'a>(
        mut ours: impl Iterator<Item = &'a AnyTopic>,
        theirs: &[String],
    ) -> Option<&'static str> {
        ours.find(|t| !theirs.iter().any(|d| d == t.name))
            .map(|t| t.name)
    }
    for w in wirings {
        let undeclared = |use_, topic| WiringMismatch::Undeclared {
            task: w.name,
            use_,
            topic,
        };
        if let Some(t) = outside(w.publishes.iter(), &declared.publishes) {
            return Err(undeclared("publishes", t));
        }
        if let Some(t) = outside(w.listens(), &declared.listens) {
            return Err(undeclared("listens to", t));
        }
    }
    match declared.listens.iter().find(|d| {
        !wirings
            .iter()
            .flat_map(Wiring::listens)
            .any(|t| t.name == *d)
    }) {
        Some(d) => Err(WiringMismatch::Unused {
            tasks: wirings
                .iter()
                .map(|w| w.name)
                .collect::<Vec<_>>()
                .join(" and "),
            topic: d.clone(),
        }),
        None => Ok(()),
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

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_ipc_types::topics;

    const PLANNER: Wiring = Wiring {
        name: "planner",
        source: hexapod_ipc_types::Source::Planner,
        subscribes: &[topics::FEEDBACK.erased(), topics::COMMAND.erased()],
        triggered: true,
        idle: Idle::Clock,
        reads: &[],
        publishes: &[topics::PLAN.erased()],
    };

    fn declared(publishes: &[&str], listens: &[&str]) -> Declared {
        Declared {
            publishes: publishes.iter().map(|s| (*s).to_owned()).collect(),
            listens: listens.iter().map(|s| (*s).to_owned()).collect(),
        }
    }

    #[test]
    fn a_process_keeps_to_its_declaration() {
        let ok = |d: &Declared| conforms(&[PLANNER], d);
        assert_eq!(ok(&PLANNER.declared()), Ok(()));
        // In any order, and with a topic it may publish in another run.
        assert_eq!(
            ok(&declared(&["event", "plan"], &["command", "feedback"])),
            Ok(())
        );
        assert_eq!(
            ok(&declared(&[], &["command", "feedback"])),
            Err(WiringMismatch::Undeclared {
                task: "planner",
                use_: "publishes",
                topic: "plan"
            })
        );
        let e = ok(&declared(&["plan"], &["feedback"])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "task planner listens to \"command\", which the graph file does not declare for it"
        );
        // A listener nobody reads would hold up the start barrier.
        assert_eq!(
            ok(&declared(&["plan"], &["command", "feedback", "joints"])),
            Err(WiringMismatch::Unused {
                tasks: "planner".to_owned(),
                topic: "joints".to_owned()
            })
        );
    }
}
