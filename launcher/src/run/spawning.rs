//! Starting the graph's services and waiting for the vehicle's line.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};

use hexapod_runtime::graph::Graph;

use super::*;
use crate::graph_spec::{self, Launch, TaskKind};
use crate::supervisor::Services;

/// Starts the services of the graph spec in order and waits at the start barrier: every sample
/// of a lockstep run is published once, so the vehicle's first feedback waits until every
/// service is subscribed (the recorder included).
pub(crate) fn spawn(
    opts: &RunOptions,
    setup: &Setup,
    graph: &Graph,
    service_log: &Path,
) -> anyhow::Result<Services> {
    let mut services = Services::new(
        &opts.bin_dir,
        &setup.prefix,
        &opts.graph.scheduling,
        opts.ipc,
    );
    // The console owns the terminal: what the other services print waits in a file, and is
    // shown once the console has closed.
    if opts.console {
        services.log = Some(
            std::fs::File::create(service_log)
                .with_context(|| format!("creating {}", service_log.display()))?,
        );
    }
    // Their logs, collected for the screen (that file while the console is open) and the
    // recording.
    let echo: Box<dyn std::io::Write + Send> = match &services.log {
        Some(f) => Box::new(f.try_clone()?),
        None => Box::new(std::io::stderr()),
    };
    services.logs = Some(crate::service_log::Collector::new(echo));
    services.log_level.clone_from(&opts.log_level);
    let bridge = opts.graph.bridge_config()?;
    let pty_file = setup.pty_file();
    let start_file = setup.start_file();
    let mut launch = Launch {
        scenario: opts.scenario(),
        vehicle: &setup.vehicle_path,
        end_tick: if opts.open_end {
            u64::MAX
        } else {
            setup.timeline.end_tick
        },
        script_end_tick: opts.open_end.then_some(setup.timeline.end_tick),
        clock: opts.clock(),
        pty_file: &pty_file,
        start_file: &start_file,
        device: opts.graph.device().unwrap_or_default(),
        baud: opts.graph.link.baud,
        operator: opts.graph.operator.as_deref(),
        gamepad: opts.graph.gamepad.unwrap_or(false),
        line_noise_every: opts.line_noise_every,
        foxglove: opts.graph.foxglove_bind(),
        foxglove_network_teleop: opts.graph.foxglove_network_teleop(),
        simulated: opts.graph.device().is_none(),
        bus: opts.graph.bus(),
        missing_servos: &opts.missing_servos,
        stale: opts.graph.link.stale(),
        bridge: bridge.as_ref(),
    };
    let specs = opts.services.running(
        opts.graph.device().is_none(),
        opts.console,
        opts.graph.foxglove.is_some(),
        bridge.is_some(),
    );
    // The simulator first: the link needs the pseudo-terminal it opens.
    let sim = specs.iter().find(|s| s.task == TaskKind::Sim);
    let pty = match sim {
        Some(spec) => {
            services.spawn_configured(spec, &launch, &setup.work)?;
            Some(wait_for_pty(&pty_file, &mut services)?)
        }
        None => None,
    };
    if let Some(p) = &pty {
        launch.device = p;
    }
    for spec in specs.iter().filter(|s| s.task != TaskKind::Sim) {
        services.spawn_configured(spec, &launch, &setup.work)?;
    }
    let barrier = graph_spec::barrier(&specs, graph_spec::launcher_reads(opts.record.is_some()));
    services.wait_at_barrier(graph, &barrier, Duration::from_secs(20))?;
    std::fs::write(&start_file, "")?;
    Ok(services)
}

/// The simulator's pseudo-terminal, once it has opened it.
fn wait_for_pty(pty_file: &Path, services: &mut Services) -> anyhow::Result<String> {
    let wait_until = Instant::now() + Duration::from_secs(10);
    loop {
        if let Ok(p) = std::fs::read_to_string(pty_file) {
            return Ok(p);
        }
        if let Some(f) = services.exited() {
            bail!("{f} before opening its pseudo-terminal");
        }
        if Instant::now() > wait_until {
            bail!("the simulator did not open its pseudo-terminal within 10 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
