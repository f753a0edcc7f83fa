//! The in-process driver: tasks stepped one after another on one thread, without IPC or
//! wake-ups. Its owner hands each task its inputs ([`InProcess::deliver`]) and takes what the
//! tasks published ([`InProcess::take`]); a task that would wait for an input nobody gave it
//! fails ([`Starved`]) instead of hanging. `hexapod replay --check` drives the planner's and
//! the servo's tasks so, the closed-loop harness runs the control path so, and the bench times
//! them so. Once warm it allocates nothing: a sample's box, read or taken, holds the next
//! sample of its topic (the planner's step stays allocation-free under it).

use core::any::Any;
use core::sync::atomic::{AtomicU64, Ordering::Relaxed};
use core::time::Duration;
use std::collections::{BTreeMap, VecDeque};
use std::sync::{Mutex, MutexGuard, PoisonError};

use hexapod_clock::Clock;
use hexapod_ipc_types::topics::Topic;

use crate::context::{Erased, Ports};
use crate::{Context, Next, Task, TaskError, Wiring};

/// A task waited for an input that nothing in this process will give it.
#[derive(Debug, thiserror::Error)]
#[error("{task} waits for {topic:?}, which nothing in this process gives it")]
pub struct Starved {
    /// The task.
    pub task: &'static str,
    /// The topic it waits on.
    pub topic: &'static str,
}

/// Samples by (task, topic), or by topic: each boxed with its type erased.
type Queues<K> = Mutex<BTreeMap<K, VecDeque<Box<dyn Any + Send>>>>;

/// A driver's table, locked (a step that panicked leaves it as it was).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Tasks in one process.
pub struct InProcess {
    clock: Clock,
    now_ns: AtomicU64,
    /// Samples waiting for each task, by (task, topic).
    inbox: Queues<(&'static str, &'static str)>,
    /// What the tasks published, by topic.
    outbox: Queues<&'static str>,
    /// The last seq of each (task, topic) published.
    seqs: Mutex<BTreeMap<(&'static str, &'static str), u64>>,
    /// Boxes of samples read or taken, by topic, for the topic's next samples.
    spare: Mutex<BTreeMap<&'static str, Vec<Box<dyn Any + Send>>>>,
}

impl InProcess {
    /// A driver on `clock`, at time 0.
    pub fn new(clock: Clock) -> InProcess {
        InProcess {
            clock,
            now_ns: AtomicU64::new(0),
            inbox: Mutex::new(BTreeMap::new()),
            outbox: Mutex::new(BTreeMap::new()),
            seqs: Mutex::new(BTreeMap::new()),
            spare: Mutex::new(BTreeMap::new()),
        }
    }

    /// A box for the next sample of `topic`: a spare one if there is one.
    fn boxed<T: Send + 'static>(&self, topic: &'static str, sample: T) -> Box<dyn Any + Send> {
        let spare = lock(&self.spare).get_mut(topic).and_then(Vec::pop);
        match spare {
            Some(mut b) if b.is::<T>() => {
                if let Some(slot) = b.downcast_mut::<T>() {
                    *slot = sample;
                }
                b
            }
            _ => Box::new(sample),
        }
    }

    /// Keeps `b`, whose sample of `topic` has been read, for the topic's next one.
    fn keep_spare(&self, topic: &'static str, b: Box<dyn Any + Send>) {
        lock(&self.spare).entry(topic).or_default().push(b);
    }

    /// A driver as this one is between steps: its clock, its time and the seqs its tasks
    /// have published, with nothing waiting (samples waiting for a task, or not yet taken,
    /// are not copied: copy it only when everything has been taken, as a harness does
    /// between ticks).
    pub fn between_steps(&self) -> InProcess {
        InProcess {
            clock: self.clock,
            now_ns: AtomicU64::new(self.now_ns.load(Relaxed)),
            inbox: Mutex::new(BTreeMap::new()),
            outbox: Mutex::new(BTreeMap::new()),
            seqs: Mutex::new(lock(&self.seqs).clone()),
            spare: Mutex::new(BTreeMap::new()),
        }
    }

    /// Sets the driver's "now", ns (what a task's context says and stamps carry).
    pub fn set_now_ns(&self, now_ns: u64) {
        self.now_ns.store(now_ns, Relaxed);
    }

    /// Hands `task` a sample of `topic`.
    pub fn deliver<T: Send + 'static>(&self, task: &'static str, topic: Topic<T>, sample: T) {
        let b = self.boxed(topic.name(), sample);
        lock(&self.inbox)
            .entry((task, topic.name()))
            .or_default()
            .push_back(b);
    }

    /// The oldest sample the tasks published on `topic` and nobody took yet.
    pub fn take<T: Default + 'static>(&self, topic: Topic<T>) -> Option<T> {
        let mut boxed = lock(&self.outbox).get_mut(topic.name())?.pop_front()?;
        let sample = boxed.downcast_mut::<T>().map(std::mem::take);
        self.keep_spare(topic.name(), boxed);
        sample
    }

    /// `task` starts again as a new process would: what waited for it is gone, and its seqs
    /// count from the start.
    pub fn restarted(&self, task: &'static str) {
        lock(&self.inbox).retain(|(t, _), _| *t != task);
        lock(&self.seqs).retain(|(t, _), _| *t != task);
    }

    /// One step of `task` (`woken`: as if a sample of its trigger had come).
    pub fn step(&self, task: &mut dyn Task, woken: bool) -> Result<Next, TaskError> {
        let wiring = task.wiring();
        let ports = TaskPorts {
            driver: self,
            wiring,
        };
        task.step(&Context::new(&ports, self.clock), woken)
    }
}

/// One task's view of the driver.
struct TaskPorts<'a> {
    driver: &'a InProcess,
    wiring: Wiring,
}

impl Ports for TaskPorts<'_> {
    fn read(&self, topic: &'static str, read: &mut dyn FnMut(&dyn Any)) -> Result<bool, TaskError> {
        if !self.wiring.reads(topic) {
            return Err(self.wiring.refuse("reads", topic));
        }
        let next = lock(&self.driver.inbox)
            .get_mut(&(self.wiring.name, topic))
            .and_then(VecDeque::pop_front);
        let Some(sample) = next else {
            return Ok(false);
        };
        read(sample.as_ref());
        self.driver.keep_spare(topic, sample);
        Ok(true)
    }

    fn write(
        &self,
        topic: &'static str,
        erased: Erased,
        sent_at: Option<u64>,
        build: &mut dyn FnMut(&mut dyn Any) -> bool,
    ) -> Result<bool, TaskError> {
        if !self.wiring.publishes(topic) {
            return Err(self.wiring.refuse("publishes", topic));
        }
        let spare = lock(&self.driver.spare).get_mut(topic).and_then(Vec::pop);
        let mut sample = match spare {
            Some(mut b) => {
                (erased.reset)(b.as_mut());
                b
            }
            None => (erased.fresh)(),
        };
        if !build(sample.as_mut()) {
            self.driver.keep_spare(topic, sample);
            return Ok(false);
        }
        let mut seqs = lock(&self.driver.seqs);
        let seq = seqs.entry((self.wiring.name, topic)).or_default();
        *seq += 1;
        if let Some(stamp) = (erased.stamp)(sample.as_mut()) {
            stamp.seq = *seq;
            stamp.source = self.wiring.source as u32;
            stamp.t_pub_ns = sent_at.unwrap_or_else(|| self.driver.now_ns.load(Relaxed));
        }
        lock(&self.driver.outbox)
            .entry(topic)
            .or_default()
            .push_back(sample);
        Ok(true)
    }

    fn wait(&self, topic: &'static str, _timeout: Duration) -> Result<bool, TaskError> {
        if !self.wiring.waits_on(topic) {
            return Err(self.wiring.refuse("waits on", topic));
        }
        let waiting = lock(&self.driver.inbox)
            .get(&(self.wiring.name, topic))
            .is_some_and(|q| !q.is_empty());
        if waiting {
            Ok(true)
        } else {
            Err(Box::new(Starved {
                task: self.wiring.name,
                topic,
            }))
        }
    }

    fn now_ns(&self) -> u64 {
        self.driver.now_ns.load(Relaxed)
    }

    fn running(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Idle, Pace};
    use hexapod_ipc_types::{Key, Source, Status, topics};

    /// Answers each Key with a Status whose tick is the key's code.
    struct Echo;

    const READS: [topics::AnyTopic; 1] = [topics::KEY.erased()];
    const PUBLISHES: [topics::AnyTopic; 1] = [topics::STATUS.erased()];

    impl Task for Echo {
        fn wiring(&self) -> Wiring {
            Wiring {
                name: "echo",
                source: Source::Input,
                subscribes: &READS,
                triggered: true,
                idle: Idle::Clock,
                reads: &[],
                publishes: &PUBLISHES,
            }
        }

        fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
            while let Some(code) = ctx.recv_with(topics::KEY, |k: &Key| k.code)? {
                ctx.publish_with(topics::STATUS, |s| {
                    s.stamp.tick = u64::from(code);
                    Some(())
                })?;
            }
            Ok(Next::Wait)
        }
    }

    struct Stray;

    impl Task for Stray {
        fn wiring(&self) -> Wiring {
            Wiring {
                name: "stray",
                ..Echo.wiring()
            }
        }

        fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
            ctx.publish_with(topics::PLAN, |_| Some(()))?;
            ctx.wait_for(topics::KEY, Duration::from_secs(1))?;
            Ok(Next::Wait)
        }
    }

    #[test]
    fn a_task_reads_what_it_is_given_and_its_samples_are_stamped_in_order() {
        let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
        driver.set_now_ns(7);
        for code in [3, 5] {
            driver.deliver(
                "echo",
                topics::KEY,
                Key {
                    code,
                    ..Key::default()
                },
            );
        }
        assert_eq!(driver.step(&mut Echo, true).unwrap(), Next::Wait);
        let a = driver.take(topics::STATUS).unwrap();
        let b = driver.take(topics::STATUS).unwrap();
        assert_eq!((a.stamp.tick, a.stamp.seq, a.stamp.t_pub_ns), (3, 1, 7));
        assert_eq!((b.stamp.tick, b.stamp.seq), (5, 2));
        assert_eq!(b.stamp.source, Source::Input as u32);
        assert!(driver.take(topics::STATUS).is_none());
        // Restarted: its seqs count again from one.
        driver.restarted("echo");
        driver.deliver("echo", topics::KEY, Key::default());
        driver.step(&mut Echo, true).unwrap();
        assert_eq!(driver.take(topics::STATUS).unwrap().stamp.seq, 1);
    }

    #[test]
    fn a_reused_box_carries_nothing_of_its_last_sample_and_a_copy_between_steps_counts_on() {
        let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
        driver.deliver(
            "echo",
            topics::KEY,
            Key {
                code: 9,
                ..Key::default()
            },
        );
        driver.step(&mut Echo, true).unwrap();
        let first = driver.take(topics::STATUS).unwrap();
        assert_eq!(first.stamp.tick, 9);
        // The next Status is built in the first one's box: zero again but for what is set.
        driver.deliver("echo", topics::KEY, Key::default());
        driver.step(&mut Echo, true).unwrap();
        let second = driver.take(topics::STATUS).unwrap();
        assert_eq!((second.stamp.tick, second.stamp.seq), (0, 2));
        assert_eq!(
            second,
            Status {
                stamp: second.stamp,
                ..Status::default()
            }
        );
        let copy = driver.between_steps();
        copy.deliver("echo", topics::KEY, Key::default());
        copy.step(&mut Echo, true).unwrap();
        assert_eq!(copy.take(topics::STATUS).unwrap().stamp.seq, 3);
    }

    #[test]
    fn an_undeclared_topic_and_a_wait_nobody_answers_are_errors_that_name_them() {
        let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
        let e = driver.step(&mut Stray, true).unwrap_err().to_string();
        assert!(e.contains("stray publishes \"plan\""), "{e}");
        assert!(driver.take(topics::PLAN).is_none());
        struct Waits;
        impl Task for Waits {
            fn wiring(&self) -> Wiring {
                Echo.wiring()
            }
            fn step(&mut self, ctx: &Context<'_>, _: bool) -> Result<Next, TaskError> {
                ctx.wait_for(topics::KEY, Duration::from_secs(1))?;
                Ok(Next::Wait)
            }
        }
        let e = driver.step(&mut Waits, true).unwrap_err().to_string();
        assert_eq!(
            e,
            "echo waits for \"key\", which nothing in this process gives it"
        );
        // A topic it only reads wakes nobody: waiting on it is refused.
        struct WaitsOnARead;
        const STATUS: [topics::AnyTopic; 1] = [topics::STATUS.erased()];
        impl Task for WaitsOnARead {
            fn wiring(&self) -> Wiring {
                Wiring {
                    reads: &STATUS,
                    ..Echo.wiring()
                }
            }
            fn step(&mut self, ctx: &Context<'_>, _: bool) -> Result<Next, TaskError> {
                ctx.wait_for(topics::STATUS, Duration::from_secs(1))?;
                Ok(Next::Wait)
            }
        }
        let e = driver
            .step(&mut WaitsOnARead, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("echo waits on \"status\""), "{e}");
    }
}
