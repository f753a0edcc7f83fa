//! `hexapod bench`: the graph's latency against the raw iceoryx2 hop.

use std::path::PathBuf;

use clap::Args;
use hexapod_launcher::bench::{BenchOptions, bench};
use hexapod_launcher::graph_config::Ipc;
use hexapod_runtime::graph::Wakeup;

use super::{Format, bin_dir, emit};

#[derive(Args)]
pub struct BenchArgs {
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Ticks per measurement.
    #[arg(long, default_value_t = 10_000)]
    ticks: u64,
    /// The scenario the graph runs.
    #[arg(long, default_value = "configs/scenarios/demo.toml")]
    scenario: PathBuf,
    /// The recording of the recorded run.
    #[arg(long, default_value = "recordings/runs/bench.mcap")]
    record: PathBuf,
    /// The wake-up measured in full (the others are measured side by side). Default: the
    /// futex, with the idle poller keeping the control core awake (as fast as a spin at 1 kHz
    /// here, without a spin's starving of the rest of the core).
    #[arg(long, default_value_t = Wakeup::Futex)]
    wakeup: Wakeup,
    /// A spin budget instead of the idle poller, us (futex only; e.g. two tick periods).
    #[arg(long)]
    spin_us: Option<u64>,
    /// Measure the wake-up in full without the idle poller.
    #[arg(long)]
    no_idle_poll: bool,
    /// Also measure real-time mode (SCHED_FIFO, memory locked) beside the normal one.
    #[arg(long)]
    rt: bool,
    /// Also measure the recorded run with every sample copied (the old way: built on the
    /// stack and copied in, copied out before it is read) beside zero-copy.
    #[arg(long)]
    copy: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn execute(a: BenchArgs) -> anyhow::Result<()> {
    let spin_us = hexapod_launcher::graph_config::bounds::check(
        "--spin-us",
        a.spin_us.unwrap_or(0),
        hexapod_launcher::graph_config::bounds::SPIN_US,
    )
    .map_err(anyhow::Error::msg)?;
    let ipc = Ipc::new(a.wakeup, spin_us)
        .and_then(|ipc| ipc.idle_polled(!a.no_idle_poll && spin_us == 0))
        .map_err(anyhow::Error::msg)?;
    let r = bench(&BenchOptions {
        rate_hz: a.rate,
        ticks: a.ticks,
        scenario: a.scenario,
        bin_dir: bin_dir()?,
        record: a.record,
        ipc,
        realtime: a.rt,
        copy: a.copy,
    })?;
    emit(&r, Format::json(a.json, true))
}
