//! The launcher's children: each service a separate process in the run's iceoryx2 prefix (and
//! on its CPUs), reaped and restarted by the supervision policy, stopped in reverse start order.
//! Every exit and restart is an Event sample, so it is in the recording.

use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use std::os::unix::process::CommandExt as _;

use hexapod_ipc_types::{Event, EventKind, Source};
use hexapod_runtime::graph::{
    CPUS_ENV, PARENT_ENV, PREFIX_ENV, Pub, SPIN_ENV, WAKEUP_ENV, remove_dead_nodes,
};
use hexapod_runtime::monotonic_ns;

use crate::graph_config::{Ipc, Policy, Scheduling, Supervision};

/// The console's binary: the one service that keeps the terminal.
pub(crate) const CONSOLE: &str = "hexapod-display";

pub(crate) struct Service {
    pub(crate) name: &'static str,
    pub(crate) source: Source,
    pub(crate) args: Vec<String>,
    /// Its CPU list ([`CPUS_ENV`]), if pinned.
    pub(crate) cpus: Option<String>,
    pub(crate) child: Child,
    pub(crate) restarts: u32,
    /// Control services are restarted by the policy; the vehicle (simulator) is not.
    pub(crate) restartable: bool,
}

pub(crate) struct Services {
    pub(crate) list: Vec<Service>,
    pub(crate) bin_dir: PathBuf,
    pub(crate) prefix: String,
    pub(crate) scheduling: Scheduling,
    /// The run's wake-up and spin budget, handed to every service ([`WAKEUP_ENV`],
    /// [`SPIN_ENV`]).
    pub(crate) ipc: Ipc,
    /// Where the services' output goes while the console owns the terminal (`None`: the
    /// launcher's own stdout and stderr).
    pub(crate) log: Option<std::fs::File>,
}

impl Services {
    /// No services yet; they will run from `bin_dir` in `prefix` woken by `ipc`, placed by
    /// `scheduling`.
    pub(crate) fn new(bin_dir: &Path, prefix: &str, scheduling: &Scheduling, ipc: Ipc) -> Services {
        Services {
            list: Vec::new(),
            bin_dir: bin_dir.to_path_buf(),
            prefix: prefix.to_owned(),
            scheduling: scheduling.clone(),
            ipc,
            log: None,
        }
    }

    pub(crate) fn start(
        &self,
        name: &str,
        args: &[String],
        cpus: Option<&str>,
    ) -> anyhow::Result<Child> {
        let exe = self.bin_dir.join(name);
        let mut process = Process::new(&exe);
        process
            .args(args)
            .env(PREFIX_ENV, &self.prefix)
            .env(WAKEUP_ENV, self.ipc.wakeup().name())
            .env(SPIN_ENV, self.ipc.spin_us().to_string())
            .env(PARENT_ENV, std::process::id().to_string());
        match cpus {
            Some(c) => process.env(CPUS_ENV, c),
            None => process.env_remove(CPUS_ENV),
        };
        if name == CONSOLE {
            // The console stays in the terminal's foreground process group: only that group may
            // read the terminal and set it to raw mode. Ctrl-C is a key there, and closes it.
        } else {
            // Their own process group: a terminal's Ctrl-C reaches the launcher, which stops
            // them in order and finishes the recording.
            process.process_group(0);
            if let Some(log) = &self.log {
                process
                    .stdin(std::process::Stdio::null())
                    .stdout(log.try_clone()?)
                    .stderr(log.try_clone()?);
            }
        }
        process.spawn().with_context(|| {
            format!(
                "cannot start {} (build the workspace binaries: cargo build --workspace --bins)",
                exe.display()
            )
        })
    }

    pub(crate) fn spawn(
        &mut self,
        name: &'static str,
        source: Source,
        args: Vec<String>,
        restartable: bool,
    ) -> anyhow::Result<()> {
        // The simulated vehicle shares the control path's CPU: its clock must not wait for the
        // recorder's compression (a real vehicle has its own computer).
        let control = matches!(
            source,
            Source::Sim | Source::Link | Source::Planner | Source::Servo
        );
        let cpus = Scheduling::env(if control {
            &self.scheduling.control_cpus
        } else {
            &self.scheduling.other_cpus
        });
        let child = self.start(name, &args, cpus.as_deref())?;
        self.list.push(Service {
            name,
            source,
            args,
            cpus,
            child,
            restarts: 0,
            restartable,
        });
        Ok(())
    }

    /// Reaps exited services: restarts them as the policy says (with an Event for the exit and
    /// for the restart), or returns the fault that stops the graph.
    pub(crate) fn supervise(
        &mut self,
        policy: &Supervision,
        events: &Pub<Event>,
        tick: u64,
    ) -> Result<(), String> {
        // The list is set aside while each service is looked at, so a restart can use the rest.
        let mut list = std::mem::take(&mut self.list);
        let result = list
            .iter_mut()
            .try_for_each(|svc| self.supervise_one(svc, policy, events, tick));
        self.list = list;
        result
    }

    fn supervise_one(
        &self,
        svc: &mut Service,
        policy: &Supervision,
        events: &Pub<Event>,
        tick: u64,
    ) -> Result<(), String> {
        let Ok(Some(status)) = svc.child.try_wait() else {
            return Ok(());
        };
        let code = status.code().map_or_else(
            || -i64::from(std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0)),
            i64::from,
        );
        let _ = events.send(event(
            tick,
            EventKind::ServiceExited,
            svc.source,
            code,
            &format!("{} exited ({status})", svc.name),
        ));
        let can = svc.restartable
            && policy.policy == Policy::Restart
            && svc.restarts < policy.max_restarts;
        if !can {
            return Err(format!("{} exited ({status})", svc.name));
        }
        // Its dead node's ports go before the new one joins (design.md section 6); the
        // cleanup counts toward the backoff.
        let backoff =
            Instant::now() + Duration::from_millis(policy.backoff_ms << svc.restarts.min(10));
        let _ = remove_dead_nodes(&self.prefix, self.ipc.wakeup());
        if let Some(rest) = backoff.checked_duration_since(Instant::now()) {
            std::thread::sleep(rest);
        }
        match self.start(svc.name, &svc.args, svc.cpus.as_deref()) {
            Ok(child) => {
                svc.child = child;
                svc.restarts += 1;
                let _ = events.send(event(
                    tick,
                    EventKind::ServiceRestarted,
                    svc.source,
                    i64::from(svc.restarts),
                    &format!("{} restarted", svc.name),
                ));
            }
            Err(e) => return Err(format!("{} could not be restarted: {e}", svc.name)),
        }
        Ok(())
    }

    /// Whether the operator closed the console (it exited cleanly): the run ends.
    pub(crate) fn console_closed(&mut self) -> bool {
        self.list.iter_mut().any(|svc| {
            svc.name == CONSOLE
                && svc
                    .child
                    .try_wait()
                    .ok()
                    .flatten()
                    .is_some_and(|status| status.success())
        })
    }

    pub(crate) fn exited(&mut self) -> Option<String> {
        for svc in &mut self.list {
            if let Ok(Some(status)) = svc.child.try_wait() {
                return Some(format!("{} exited ({status})", svc.name));
            }
        }
        None
    }

    /// Stops the services in reverse start order, each before the next: the link is gone
    /// before the simulator closes the far end of its line.
    pub(crate) fn stop(&mut self) {
        for svc in self.list.iter_mut().rev() {
            let c = &mut svc.child;
            if c.try_wait().ok().flatten().is_some() {
                continue;
            }
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(c.id() as i32),
                nix::sys::signal::Signal::SIGTERM,
            );
            let deadline = Instant::now() + Duration::from_secs(2);
            while c.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(2));
            }
            if c.try_wait().ok().flatten().is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

/// An Event sample from the launcher.
pub(crate) fn event(tick: u64, kind: EventKind, service: Source, value: i64, text: &str) -> Event {
    let mut t = [0u8; 64];
    let n = text.len().min(64);
    t[..n].copy_from_slice(&text.as_bytes()[..n]);
    Event {
        stamp: hexapod_ipc_types::Stamp {
            tick,
            seq: 0,
            t_pub_ns: monotonic_ns(),
            source: Source::Launcher as u32,
            flags: 0,
        },
        kind: kind as u32,
        service: service as u32,
        value,
        text: t,
    }
}

impl Drop for Services {
    fn drop(&mut self) {
        self.stop();
    }
}
