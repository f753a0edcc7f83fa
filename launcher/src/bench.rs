//! `hexapod bench`: the graph's latency against the floor iceoryx2 sets, in one run on one
//! machine, so the ratio means something wherever it is run.
//!
//! 1. The floor: two processes ping-pong a small sample over the same kind of ports the graph
//!    uses (publish-subscribe plus an event per topic), paced at the graph's rate; every
//!    one-way hop (publish + notify -> the other process awake with the sample) is a sample.
//! 2. The graph at that rate in real time with the recorder on, once more with it off, and once
//!    with the recorder on but no CPU placement (the kernel's choice, for the side-by-side of
//!    `[scheduling] split`). The control path feedback -> planner -> servo -> link is three
//!    hops, so its latency is compared with three floors' worth.

use std::path::PathBuf;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use hexapod_ipc_types::graph::{Graph, PREFIX_ENV, remove_prefix_leftovers};
use hexapod_ipc_types::{Key, Source, Stamp, monotonic_ns};
use serde::Serialize;

use crate::graph_config::{Scheduling, Supervision};
use crate::profile::Percentiles;
use crate::run::{RunOptions, run};

/// The ping topic of the floor measurement.
const PING: &str = "bench-ping";
/// The pong topic.
const PONG: &str = "bench-pong";
/// Tells the pong process to exit.
const STOP_CODE: u32 = u32::MAX;
/// Round trips before measuring (page faults, first wake-ups).
const WARM_UP: u64 = 200;

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// The graph's tick rate, Hz.
    pub rate_hz: f64,
    /// Ticks (and round trips) per measurement.
    pub ticks: u64,
    /// The scenario the graph runs.
    pub scenario: PathBuf,
    /// Where the service binaries are (and `hexapod` itself, for the pong process).
    pub bin_dir: PathBuf,
    /// Where the recording of the recorded run goes.
    pub record: PathBuf,
}

/// The measurements, us.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Tick rate, Hz.
    pub rate_hz: f64,
    /// Ticks per graph run.
    pub ticks: u64,
    /// One raw iceoryx2 hop between two processes: p50.
    pub raw_hop_p50_us: f64,
    /// p99.
    pub raw_hop_p99_us: f64,
    /// The raw hop in full.
    pub raw_hop: Percentiles,
    /// The control path, Feedback published to Joints at the link, recorder on: p50.
    pub e2e_p50_us: f64,
    /// p99.
    pub e2e_p99_us: f64,
    /// `e2e_p50_us / raw_hop_p50_us`: at most 3.5 for three hops and less than half a hop of
    /// compute, serialization and recording.
    pub ratio_p50: f64,
    /// `e2e_p99_us / raw_hop_p99_us`.
    pub ratio_p99: f64,
    /// Deadline misses of the recorded run.
    pub deadline_misses: usize,
    /// The control path with the recorder off: p50.
    pub e2e_unrecorded_p50_us: f64,
    /// p99.
    pub e2e_unrecorded_p99_us: f64,
    /// Deadline misses of the unrecorded run.
    pub deadline_misses_unrecorded: usize,
    /// What recording costs at p50, as a fraction of the unrecorded p50.
    pub recorder_cost_p50: f64,
    /// The control path, recorder on, with the kernel placing every process (no
    /// `[scheduling]`): p50.
    pub e2e_unpinned_p50_us: f64,
    /// p99.
    pub e2e_unpinned_p99_us: f64,
    /// Deadline misses of the unpinned run.
    pub deadline_misses_unpinned: usize,
    /// Every stage of the recorded run.
    pub stages: std::collections::BTreeMap<&'static str, Percentiles>,
}

/// Runs the three measurements.
pub fn bench(opts: &BenchOptions) -> anyhow::Result<BenchReport> {
    if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0 && opts.rate_hz <= 10_000.0) {
        bail!("--rate must be in (0, 10000] Hz, not {}", opts.rate_hz);
    }
    if opts.ticks < 100 {
        bail!("--ticks must be at least 100, not {}", opts.ticks);
    }
    let raw = raw_hop(opts)?;
    let graph_run = |record: Option<PathBuf>, scheduling: Scheduling| {
        run(&RunOptions {
            scenario: opts.scenario.clone(),
            lockstep: false,
            record,
            ticks: Some(opts.ticks),
            dt_s: 1.0 / opts.rate_hz,
            bin_dir: opts.bin_dir.clone(),
            line_noise_every: None,
            device: None,
            baud: 1_000_000,
            supervision: Supervision::default(),
            prefix: None,
            scheduling,
            operator: None,
            gamepad: false,
            console: false,
        })
    };
    let recorded = graph_run(Some(opts.record.clone()), Scheduling::split())?;
    let unrecorded = graph_run(None, Scheduling::split())?;
    let unpinned = graph_run(Some(opts.record.clone()), Scheduling::default())?;
    for (name, s) in [
        ("recorded", &recorded),
        ("unrecorded", &unrecorded),
        ("unpinned", &unpinned),
    ] {
        if !s.faults.is_empty() {
            bail!("the {name} graph run had faults: {:?}", s.faults);
        }
    }
    let profile = |s: &crate::run::RunSummary| {
        s.profile
            .clone()
            .ok_or_else(|| anyhow::anyhow!("the graph run has no profile"))
    };
    let (p_on, p_off, p_free) = (
        profile(&recorded)?,
        profile(&unrecorded)?,
        profile(&unpinned)?,
    );
    let (on, off, free) = (
        &p_on.stages["feedback_to_joints"],
        &p_off.stages["feedback_to_joints"],
        &p_free.stages["feedback_to_joints"],
    );
    Ok(BenchReport {
        rate_hz: opts.rate_hz,
        ticks: opts.ticks,
        raw_hop_p50_us: raw.p50,
        raw_hop_p99_us: raw.p99,
        e2e_p50_us: on.p50,
        e2e_p99_us: on.p99,
        ratio_p50: on.p50 / raw.p50,
        ratio_p99: on.p99 / raw.p99,
        deadline_misses: p_on.deadline_misses,
        e2e_unrecorded_p50_us: off.p50,
        e2e_unrecorded_p99_us: off.p99,
        deadline_misses_unrecorded: p_off.deadline_misses,
        recorder_cost_p50: (on.p50 - off.p50) / off.p50,
        e2e_unpinned_p50_us: free.p50,
        e2e_unpinned_p99_us: free.p99,
        deadline_misses_unpinned: p_free.deadline_misses,
        stages: p_on.stages.clone(),
        raw_hop: raw,
    })
}

/// The floor: one-way hops of a paced ping-pong with a child process.
fn raw_hop(opts: &BenchOptions) -> anyhow::Result<Percentiles> {
    let prefix = format!(
        "hexapod_bench_{}_{}_",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    );
    let graph = Graph::join_with_prefix("bench-ping", Some(&prefix))?;
    let ping = graph.publisher::<Key>(PING)?;
    let pong = graph.subscriber::<Key>(PONG)?;
    let exe = opts.bin_dir.join("hexapod");
    let mut child = Process::new(&exe)
        .arg("bench-pong")
        .env(PREFIX_ENV, &prefix)
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let result = (|| -> anyhow::Result<Percentiles> {
        let until = Instant::now() + Duration::from_secs(10);
        while graph.subscriber_count::<Key>(PING)? < 1 {
            if Instant::now() > until {
                bail!("the pong process did not subscribe within 10 s");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
        let mut next = Instant::now();
        let mut hops = Vec::with_capacity(2 * opts.ticks as usize);
        for i in 0..WARM_UP + opts.ticks {
            next += period;
            if let Some(d) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            let t0 = monotonic_ns();
            ping.send(key(i, 0, t0))?;
            let back = loop {
                if let Some(k) = pong.try_recv()? {
                    break k;
                }
                if !pong.wait(Duration::from_secs(1))? && child.try_wait()?.is_some() {
                    bail!("the pong process exited");
                }
            };
            let t2 = monotonic_ns();
            if i >= WARM_UP {
                hops.push(back.stamp.t_pub_ns.saturating_sub(t0) as f64 / 1e3);
                hops.push(t2.saturating_sub(back.stamp.t_pub_ns) as f64 / 1e3);
            }
        }
        Ok(Percentiles::of(&mut hops))
    })();
    let _ = ping.send(key(0, STOP_CODE, monotonic_ns()));
    let deadline = Instant::now() + Duration::from_secs(2);
    while child.try_wait()?.is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    if child.try_wait()?.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    drop((ping, pong, graph));
    let _ = remove_prefix_leftovers(&prefix);
    result
}

fn key(tick: u64, code: u32, t_pub_ns: u64) -> Key {
    Key {
        stamp: Stamp {
            tick,
            seq: tick,
            t_pub_ns,
            source: Source::Launcher as u32,
            flags: 0,
        },
        code,
    }
}

/// The pong process (`hexapod bench-pong`): answers every ping at once.
pub fn pong() -> anyhow::Result<()> {
    let graph = Graph::join("bench-pong")?;
    let pong = graph.publisher::<Key>(PONG)?;
    let ping = graph.subscriber::<Key>(PING)?;
    while graph.node().wait(Duration::ZERO).is_ok() {
        ping.wait(Duration::from_secs(1))?;
        while let Some(k) = ping.try_recv()? {
            if k.code == STOP_CODE {
                return Ok(());
            }
            pong.send(key(k.stamp.tick, 0, monotonic_ns()))?;
        }
    }
    Ok(())
}

impl BenchReport {
    /// The report as text.
    pub fn text(&self) -> String {
        format!(
            "hexapod bench: {ticks} ticks at {rate:.0} Hz\n\
             \x20 raw iceoryx2 hop (two processes): p50 {rp50:.1} us, p99 {rp99:.1} us\n\
             \x20 control path (3 hops), recorder on: p50 {ep50:.1} us ({r50:.2} x raw p50), p99 {ep99:.1} us ({r99:.2} x raw p99), deadline misses {dm}\n\
             \x20 control path, recorder off: p50 {up50:.1} us, p99 {up99:.1} us, deadline misses {udm}\n\
             \x20 recording costs {cost:+.1} % at p50\n\
             \x20 without CPU placement (recorder on): p50 {fp50:.1} us, p99 {fp99:.1} us, deadline misses {fdm}\n",
            ticks = self.ticks,
            rate = self.rate_hz,
            rp50 = self.raw_hop_p50_us,
            rp99 = self.raw_hop_p99_us,
            ep50 = self.e2e_p50_us,
            r50 = self.ratio_p50,
            ep99 = self.e2e_p99_us,
            r99 = self.ratio_p99,
            dm = self.deadline_misses,
            up50 = self.e2e_unrecorded_p50_us,
            up99 = self.e2e_unrecorded_p99_us,
            udm = self.deadline_misses_unrecorded,
            cost = self.recorder_cost_p50 * 100.0,
            fp50 = self.e2e_unpinned_p50_us,
            fp99 = self.e2e_unpinned_p99_us,
            fdm = self.deadline_misses_unpinned,
        )
    }
}
