//! The launcher's children: each service a separate process in the run's iceoryx2 prefix (and
//! on its CPUs), reaped and restarted by the supervision policy, stopped in reverse start order.
//! Every exit and restart is an Event sample, so it is in the recording.

use crate::events::Events;
use crate::fault::Fault;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use std::os::unix::process::CommandExt as _;

use hexapod_ipc_types::topics::AnyTopic;
use hexapod_ipc_types::{Event, EventKind, Source};
use hexapod_runtime::graph::{
    CPUS_ENV, Graph, PARENT_ENV, PREFIX_ENV, SPIN_ENV, WAKEUP_ENV, remove_dead_nodes,
};
use hexapod_runtime::monotonic_ns;

use crate::graph_config::{Ipc, Policy, Scheduling, Supervision};
use crate::graph_spec::{self, CpuClass, ServiceSpec, TaskKind};
use hexapod_runtime::realtime::RT_PRIORITY_ENV;

/// One running service of the graph.
pub(crate) struct Service {
    pub(crate) spec: ServiceSpec,
    pub(crate) args: Vec<String>,
    /// Its CPU list ([`CPUS_ENV`]), if pinned.
    pub(crate) cpus: Option<String>,
    pub(crate) child: Child,
    pub(crate) restarts: u32,
    /// It exited and is to be started again at this time (the restart backoff, waited out
    /// without blocking the recorder).
    pub(crate) restart_at: Option<Instant>,
    /// A service the run does not need exited, was reported, and is left out from then on.
    pub(crate) ended: bool,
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
    /// The services' logs (their stderr), collected; `None` leaves their stderr as it is.
    pub(crate) logs: Option<crate::service_log::Collector>,
    /// The level filter handed to the services (`--log-level`).
    pub(crate) log_level: String,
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
            logs: None,
            log_level: "info".to_owned(),
        }
    }

    fn start(
        &self,
        spec: &ServiceSpec,
        args: &[String],
        cpus: Option<&str>,
    ) -> anyhow::Result<Child> {
        let exe = self.bin_dir.join(spec.binary());
        let mut process = Process::new(&exe);
        process
            .args(args)
            .env(PREFIX_ENV, &self.prefix)
            .env(WAKEUP_ENV, self.ipc.wakeup().name())
            .env(SPIN_ENV, self.ipc.spin_us().to_string())
            .env(
                hexapod_runtime::graph::transfer::COPY_ENV,
                if self.ipc.copy() { "1" } else { "0" },
            )
            .env(PARENT_ENV, std::process::id().to_string());
        match cpus {
            Some(c) => process.env(CPUS_ENV, c),
            None => process.env_remove(CPUS_ENV),
        };
        match spec.rt_priority.filter(|_| self.scheduling.realtime) {
            Some(p) => process.env(RT_PRIORITY_ENV, p.to_string()),
            None => process.env_remove(RT_PRIORITY_ENV),
        };
        if self.logs.is_some() {
            process
                .env(hexapod_runtime::log::LOG_FORMAT_ENV, "json")
                .env(hexapod_runtime::log::LOG_LEVEL_ENV, &self.log_level)
                .stderr(std::process::Stdio::piped());
        }
        if spec.task == TaskKind::Display {
            // The console stays in the terminal's foreground process group: only that group may
            // read the terminal and set it to raw mode. Ctrl-C is a key there, and closes it.
        } else {
            // Their own process group: a terminal's Ctrl-C reaches the launcher, which stops
            // them in order and finishes the recording.
            process.process_group(0);
            if let Some(log) = &self.log {
                process
                    .stdin(std::process::Stdio::null())
                    .stdout(log.try_clone()?);
                if self.logs.is_none() {
                    process.stderr(log.try_clone()?);
                }
            }
        }
        let mut child = process.spawn().with_context(|| {
            format!(
                "cannot start {} (build the workspace binaries: cargo build --workspace --bins)",
                exe.display()
            )
        })?;
        if let (Some(logs), Some(stderr)) = (&self.logs, child.stderr.take()) {
            logs.attach(spec.binary(), stderr);
        }
        Ok(child)
    }

    /// Starts `spec`'s process on its service file for the run `launch`, written into the run's
    /// work folder `work` (the launcher's own: a restart reads the same file).
    pub(crate) fn spawn_configured(
        &mut self,
        spec: &ServiceSpec,
        launch: &graph_spec::Launch<'_>,
        work: &Path,
    ) -> anyhow::Result<()> {
        let file = work.join(format!("{}.toml", spec.task.name()));
        let text = spec
            .file_text(launch)
            .with_context(|| format!("the configuration of {}", spec.binary()))?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        self.spawn(spec, vec![file.display().to_string()])
    }

    /// Starts a service of the graph spec with its command line, on the CPUs of its class.
    pub(crate) fn spawn(&mut self, spec: &ServiceSpec, args: Vec<String>) -> anyhow::Result<()> {
        let cpus = Scheduling::env(match spec.cpu {
            CpuClass::Control => &self.scheduling.control_cpus,
            CpuClass::Other => &self.scheduling.other_cpus,
        });
        let child = self.start(spec, &args, cpus.as_deref())?;
        self.list.push(Service {
            spec: spec.clone(),
            args,
            cpus,
            child,
            restarts: 0,
            restart_at: None,
            ended: false,
        });
        Ok(())
    }

    /// Waits until every topic has the subscribers the barrier asks for (every service
    /// listening), or fails with the service that exited meanwhile, or after `timeout`.
    pub(crate) fn wait_at_barrier(
        &mut self,
        graph: &Graph,
        barrier: &[(AnyTopic, usize)],
        timeout: Duration,
    ) -> anyhow::Result<()> {
        let wait_until = Instant::now() + timeout;
        loop {
            let mut ready = true;
            for &(topic, n) in barrier {
                ready &= graph_spec::subscriber_count(graph, topic)? >= n;
            }
            if ready {
                return Ok(());
            }
            if let Some(f) = self.exited() {
                bail!("{f} while the graph was starting");
            }
            if Instant::now() > wait_until {
                bail!(
                    "the services did not all subscribe within {} s",
                    timeout.as_secs()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Whether a service is waiting out its restart backoff.
    pub(crate) fn restarting(&self) -> bool {
        self.list.iter().any(|s| s.restart_at.is_some())
    }

    /// Reaps exited services: restarts them as the policy says (with an Event for the exit and
    /// for the restart), or returns the fault that stops the graph.
    pub(crate) fn supervise(
        &mut self,
        policy: &Supervision,
        events: &Events,
        tick: u64,
    ) -> Result<(), Fault> {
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
        events: &Events,
        tick: u64,
    ) -> Result<(), Fault> {
        let name = svc.spec.binary();
        if svc.ended {
            return Ok(());
        }
        if let Some(at) = svc.restart_at {
            if Instant::now() < at {
                return Ok(());
            }
            svc.restart_at = None;
            return match self.start(&svc.spec, &svc.args, svc.cpus.as_deref()) {
                Ok(child) => {
                    svc.child = child;
                    svc.restarts += 1;
                    tracing::warn!(service = name, restarts = svc.restarts, "restarted");
                    events.send(event(
                        tick,
                        EventKind::ServiceRestarted,
                        svc.spec.source(),
                        i64::from(svc.restarts),
                        &format!("{name} restarted"),
                    ));
                    Ok(())
                }
                Err(source) => Err(Fault::Restart {
                    service: name,
                    source,
                }),
            };
        }
        let Ok(Some(status)) = svc.child.try_wait() else {
            return Ok(());
        };
        let code = status.code().map_or_else(
            || -i64::from(std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0)),
            i64::from,
        );
        tracing::warn!(service = name, %status, tick, "exited");
        events.send(event(
            tick,
            EventKind::ServiceExited,
            svc.spec.source(),
            code,
            &format!("{name} exited ({status})"),
        ));
        if !svc.spec.essential {
            // The run goes on without it (a Foxglove view whose port was taken).
            svc.ended = true;
            return Ok(());
        }
        // A fatal fault (a servo missing, a silent bus with its drives off) would only come
        // back: never restarted.
        let fatal = status.code() == Some(i32::from(hexapod_runtime::FATAL_EXIT));
        let can = svc.spec.restart
            && !fatal
            && policy.policy == Policy::Restart
            && svc.restarts < policy.max_restarts;
        if !can {
            // The fault names its cause: the error the service ended with, once.
            let why = self
                .logs
                .as_ref()
                .and_then(|l| l.last_error(name, Duration::from_millis(300)))
                .map(|w| {
                    w.strip_prefix(&format!("{name}: "))
                        .unwrap_or(&w)
                        .to_owned()
                });
            return Err(Fault::Exited {
                service: name,
                status: status.to_string(),
                restarts: (svc.restarts > 0 && !fatal).then_some(svc.restarts),
                why,
            });
        }
        // Its dead node's ports go before the new one joins (docs/architecture.md,
        // supervision); the cleanup counts toward the backoff, which the recorder's loop waits
        // out while it goes on recording.
        svc.restart_at =
            Some(Instant::now() + Duration::from_millis(policy.backoff_ms << svc.restarts.min(10)));
        let _ = remove_dead_nodes(&self.prefix, self.ipc.wakeup());
        Ok(())
    }

    /// The services restarted during the run, and how often.
    pub(crate) fn restarted(&self) -> Vec<(String, u32)> {
        self.list
            .iter()
            .filter(|v| v.restarts > 0)
            .map(|v| (v.spec.binary().to_owned(), v.restarts))
            .collect()
    }

    /// Whether the operator closed the console (it exited cleanly): the run ends.
    pub(crate) fn console_closed(&mut self) -> bool {
        self.list.iter_mut().any(|svc| {
            svc.spec.task == TaskKind::Display
                && svc
                    .child
                    .try_wait()
                    .ok()
                    .flatten()
                    .is_some_and(|status| status.success())
        })
    }

    pub(crate) fn exited(&mut self) -> Option<String> {
        for svc in self.list.iter_mut().filter(|s| s.spec.essential) {
            if let Ok(Some(status)) = svc.child.try_wait() {
                return Some(format!("{} exited ({status})", svc.spec.binary()));
            }
        }
        None
    }

    /// Stops `binary` (SIGTERM, then SIGKILL after 2 s) and starts it again with its command
    /// line: `hexapod replay --graph` remaking a restart the recording has.
    pub(crate) fn restart(&mut self, binary: &str) -> anyhow::Result<()> {
        let Some(i) = self.list.iter().position(|s| s.spec.binary() == binary) else {
            anyhow::bail!("{binary} is not a service of this graph");
        };
        stop_child(&mut self.list[i].child);
        let (spec, args, cpus) = {
            let s = &self.list[i];
            (s.spec.clone(), s.args.clone(), s.cpus.clone())
        };
        self.list[i].child = self.start(&spec, &args, cpus.as_deref())?;
        self.list[i].restarts += 1;
        Ok(())
    }

    /// Stops the services in reverse start order, each before the next: the link is gone
    /// before the simulator closes the far end of its line.
    pub(crate) fn stop(&mut self) {
        for svc in self.list.iter_mut().rev() {
            stop_child(&mut svc.child);
        }
    }
}

/// Stops one child: SIGTERM (it leaves the graph in order), SIGKILL after 2 s.
fn stop_child(c: &mut Child) {
    if c.try_wait().ok().flatten().is_some() {
        return;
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

/// An Event sample from the launcher.
pub(crate) fn event(tick: u64, kind: EventKind, service: Source, value: i64, text: &str) -> Event {
    let mut e = Event::new(tick, kind, service, value, text);
    e.stamp.t_pub_ns = monotonic_ns();
    e.stamp.source = Source::Launcher as u32;
    e
}

impl Drop for Services {
    fn drop(&mut self) {
        self.stop();
    }
}
