//! `hexapod station`: the operator's side on another computer. It runs the bridge (the
//! station's side: what the robot sends into a graph of its own, the operator's input out) and
//! the console on it, in their own iceoryx2 prefix, and nothing of the control path: the
//! robot's graph walks on its own computer, and halts by itself when the station goes.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use hexapod_bridge::task::STATION_WIRING;
use hexapod_bridge::{BridgeConfig, Side};
use hexapod_runtime::monotonic_ns;
use hexapod_task::Declared;

use crate::graph_config::{Ipc, Scheduling};
use crate::graph_spec::{CpuClass, ServiceSpec, TaskKind, When};
use crate::supervisor::Services;
use crate::work_dir::WorkDir;

/// What a station runs with.
#[derive(Clone, Debug)]
pub struct StationOptions {
    /// The bridge's configuration (the station's side).
    pub bridge: BridgeConfig,
    /// Open the console (else the bridge alone, as with a scripted operator).
    pub console: bool,
    /// The vehicle file the console draws (the robot's).
    pub vehicle: PathBuf,
    /// Where the service binaries are.
    pub bin_dir: PathBuf,
    /// The station's iceoryx2 prefix (default: unique).
    pub prefix: Option<String>,
    /// The services' log filter.
    pub log_level: String,
}

fn spec(task: TaskKind, when: When, declared: Declared) -> ServiceSpec {
    ServiceSpec {
        task,
        when,
        cpu: CpuClass::Other,
        rt_priority: None,
        restart: false,
        essential: true,
        publishes: declared.publishes,
        listens: declared.listens,
    }
}

/// Runs a station until its console closes (or, without one, until its scripted operator is
/// done); fails with the reason its bridge ended otherwise.
pub fn run(opts: &StationOptions) -> anyhow::Result<()> {
    anyhow::ensure!(
        opts.bridge.side == Side::Station,
        "a station's bridge is the station's side"
    );
    opts.bridge.check()?;
    let prefix = opts.prefix.clone().unwrap_or_else(|| {
        format!(
            "hexapod_station_{}_{}_",
            std::process::id(),
            monotonic_ns() % 1_000_000_000
        )
    });
    let work = WorkDir::create(&prefix)?;
    let clock = hexapod_clock::Clock::new(
        hexapod_bridge::task::STEP.as_secs_f64(),
        hexapod_clock::Pace::RealTime,
    );
    let mut services = Services::new(
        &opts.bin_dir,
        &prefix,
        &Scheduling::default(),
        Ipc::default(),
    );
    services.log_level.clone_from(&opts.log_level);
    let bridge = spec(TaskKind::Bridge, When::Bridge, STATION_WIRING.declared());
    let file = work.path().join("bridge.toml");
    let text = hexapod_runtime::service_file::write_text(
        &clock,
        &bridge.declared(),
        "bridge",
        &toml::Value::try_from(&opts.bridge)?,
    )?;
    std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    services.spawn(&bridge, vec![file.display().to_string()])?;
    if opts.console {
        let display = spec(
            TaskKind::Display,
            When::Console,
            hexapod_display::task::WIRING.declared(),
        );
        let file = work.path().join("display.toml");
        let config = hexapod_display::task::DisplayConfig::new(opts.vehicle.clone(), None);
        let text = hexapod_runtime::service_file::write_text(
            &hexapod_clock::Clock::new(
                hexapod_clock::DEFAULT_PERIOD_S,
                hexapod_clock::Pace::RealTime,
            ),
            &display.declared(),
            "display",
            &toml::Value::try_from(&config)?,
        )?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
        services.spawn(&display, vec![file.display().to_string()])?;
    }
    let started = Instant::now();
    let result = loop {
        if opts.console && services.console_closed() {
            break Ok(());
        }
        if let Some(exited) = services.exited() {
            let bridge_ok = services.list.first_mut().is_some_and(|s| {
                s.child
                    .try_wait()
                    .ok()
                    .flatten()
                    .is_some_and(|st| st.success())
            });
            break if bridge_ok && !opts.console {
                Ok(())
            } else {
                Err(anyhow::anyhow!("{exited}"))
            };
        }
        std::thread::sleep(Duration::from_millis(20));
        let _ = started;
    };
    services.stop();
    drop(work);
    result
}

/// Lists the robots that answer at `endpoints` (their liveliness tokens), within `timeout`.
pub fn list(bridge: &BridgeConfig, timeout: Duration) -> anyhow::Result<Vec<String>> {
    let session = hexapod_bridge::session::open(bridge)?;
    // The session connects in the background: wait for the robot's side to be there.
    let until = Instant::now() + timeout;
    let mut names = Vec::new();
    while Instant::now() < until && names.is_empty() {
        names = hexapod_bridge::session::list_robots(&session, Duration::from_millis(300))?;
    }
    Ok(names)
}
