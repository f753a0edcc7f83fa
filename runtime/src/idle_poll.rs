//! The idle poller (`[ipc] idle_poll`): one thread per control CPU that polls at `SCHED_IDLE`,
//! so the CPU never halts while the control services sleep on their futexes.
//!
//! Why: in a virtual machine an idle CPU halts, and waking it again is a VM exit and a host
//! reschedule; meanwhile the host may run another guest's work on the core and take its caches.
//! A service that yield-spins instead (`[ipc] spin_us`) keeps the CPU awake, but it is an
//! ordinary task: three of them on the control CPU take their fair share of it, and a task
//! there that needs more than that share (the simulated vehicle's physics, a quarter of a 1 kHz
//! tick) is held back for milliseconds, and its ticks arrive in bursts the planner must skip.
//! `SCHED_IDLE` runs only when no other task of the CPU wants it, and a waking task of any other
//! policy takes the CPU from it at once, so it costs the graph nothing but the CPU's idle time
//! (the user-space form of the kernel's `idle=poll`, for the control CPUs only). Lowering one's
//! own policy needs no permission, and under real-time mode the SCHED_FIFO services preempt it
//! alike.
//!
//! The poll touches one cache line (the stop flag) and makes no system call, so it leaves the
//! control path's caches as they were.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use thread_priority::ThreadPriority;
use thread_priority::unix::{
    NormalThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy,
    thread_native_id,
};

/// Why the poller could not start.
#[derive(Debug, thiserror::Error)]
#[error("idle poller on CPU {cpu}: {reason}")]
pub struct IdlePollError {
    /// The CPU.
    pub cpu: usize,
    /// What failed.
    pub reason: String,
}

/// The running pollers; dropping it stops and joins them.
pub struct IdlePoller {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl IdlePoller {
    /// Starts a poller on each of `cpus`, each pinned there at `SCHED_IDLE`; returns once all
    /// poll (or the first error, with the started ones stopped again).
    pub fn start(cpus: &[usize]) -> Result<IdlePoller, IdlePollError> {
        let mut poller = IdlePoller {
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::with_capacity(cpus.len()),
        };
        for &cpu in cpus {
            let (ready_tx, ready_rx) = std::sync::mpsc::channel();
            let stop = poller.stop.clone();
            let thread = std::thread::Builder::new()
                .name(format!("idle-poll-{cpu}"))
                .spawn(move || {
                    let entered = enter(cpu);
                    let polling = entered.is_ok();
                    let _ = ready_tx.send(entered);
                    if polling {
                        while !stop.load(Ordering::Relaxed) {
                            core::hint::spin_loop();
                        }
                    }
                })
                .map_err(|e| IdlePollError {
                    cpu,
                    reason: format!("thread: {e}"),
                })?;
            poller.threads.push(thread);
            let entered = ready_rx.recv().unwrap_or_else(|_| {
                Err(IdlePollError {
                    cpu,
                    reason: "the thread ended before it polled".to_owned(),
                })
            });
            entered?; // a failed start drops `poller`: the others stop
        }
        Ok(poller)
    }

    /// CPUs polled.
    pub fn cpus(&self) -> usize {
        self.threads.len()
    }
}

/// Pins the calling thread to `cpu` and lowers it to `SCHED_IDLE`.
fn enter(cpu: usize) -> Result<(), IdlePollError> {
    let failed = |reason: String| IdlePollError { cpu, reason };
    crate::graph::pin_thread(&cpu.to_string())
        .map_err(|e| failed(e.to_string()))?
        .keep();
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Min,
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle),
    )
    .map_err(|e| failed(format!("SCHED_IDLE: {e:?}")))
}

impl Drop for IdlePoller {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The poller runs at SCHED_IDLE where it was put, and stops when dropped.
    #[test]
    fn polls_at_idle_policy_on_its_cpu_and_stops() {
        let poller = IdlePoller::start(&[0]).expect("SCHED_IDLE needs no permission");
        assert_eq!(poller.cpus(), 1);
        let me = std::process::id();
        let policies: Vec<(String, String)> = std::fs::read_dir(format!("/proc/{me}/task"))
            .expect("own tasks")
            .filter_map(|t| {
                let dir = t.ok()?.path();
                let comm = std::fs::read_to_string(dir.join("comm")).ok()?;
                let sched = std::fs::read_to_string(dir.join("sched")).ok()?;
                let policy = sched
                    .lines()
                    .find(|l| l.starts_with("policy"))?
                    .split(':')
                    .nth(1)?
                    .trim()
                    .to_owned();
                Some((comm.trim().to_owned(), policy))
            })
            .collect();
        // SCHED_IDLE is policy 5 (sched(7)).
        assert!(
            policies.contains(&("idle-poll-0".to_owned(), "5".to_owned())),
            "{policies:?}"
        );
        drop(poller);
        // Joined, the thread is gone; the kernel may take a moment to drop its task entry.
        let left = || {
            std::fs::read_dir(format!("/proc/{me}/task"))
                .expect("own tasks")
                .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
                .any(|c| c.trim() == "idle-poll-0")
        };
        let until = std::time::Instant::now() + std::time::Duration::from_secs(2);
        while left() && std::time::Instant::now() < until {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(!left(), "the poller stopped and was joined");
    }

    /// A CPU that does not exist is refused, naming it.
    #[test]
    fn a_cpu_that_does_not_exist_is_named() {
        let e = IdlePoller::start(&[4096]).err().expect("no CPU 4096");
        assert_eq!(e.cpu, 4096);
        assert!(e.to_string().contains("CPU 4096"), "{e}");
    }
}
