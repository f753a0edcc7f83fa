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
//! 3. The side-by-side of the wake-ups (`[ipc] wakeup`, `spin_us`): the floor and the recorded
//!    graph run again with each of the others, so each is compared with its own floor and all
//!    with iceoryx2's default (the socket).
//!
//! The floor runs where the control path runs: ping and pong on the control core of
//! `[scheduling] split`, so it is the very hop the control path makes three times (across two
//! cores a spinning listener would not be woken at all, and the floor would not be a hop).

use std::path::PathBuf;
use std::process::Command as Process;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use hexapod_ipc_types::{Key, Source, Stamp};
use hexapod_runtime::graph::{
    CPUS_ENV, Graph, PREFIX_ENV, SPIN_ENV, WAKEUP_ENV, Wakeup, pin_thread, remove_prefix_leftovers,
    set_spin_budget,
};
use hexapod_runtime::monotonic_ns;
use serde::Serialize;

use crate::graph_config::{Ipc, MAX_TICK_HZ, OnRecordError, Scheduling};
use crate::run::{RunOptions, run};
use hexapod_analysis::profile::{Percentiles, Profile};

/// The topics of the floor measurement.
use hexapod_ipc_types::topics::bench::{PING, PONG};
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
    /// The wake-up measured in full; the others are measured side by side.
    pub ipc: Ipc,
    /// Also measure real-time mode (SCHED_FIFO, memory locked) beside the normal one.
    pub realtime: bool,
    /// Also measure the recorded run with samples copied beside zero-copy.
    pub copy: bool,
}

/// Zero-copy beside copying, the recorded run with the measured wake-up, us.
#[derive(Clone, Debug, Serialize)]
pub struct CopyReport {
    /// Zero-copy (loaned samples built in place, read by reference): the control path's p50.
    pub zero_copy_p50_us: f64,
    /// Its p99.
    pub zero_copy_p99_us: f64,
    /// Copied (`send_copy`, copied out on receipt): p50.
    pub copy_p50_us: f64,
    /// Its p99.
    pub copy_p99_us: f64,
    /// Its deadline misses.
    pub copy_deadline_misses: usize,
    /// Zero-copy's p50 against copying's, as a fraction (negative: faster).
    pub change_p50: f64,
    /// The planner's step, zero-copy against copied, p50 us.
    pub planner_step_p50_us: [f64; 2],
}

/// The variants side by side: `first`, then futex without and with a spin of two periods (long
/// enough that the control path never sleeps) and with the idle poller, then iceoryx2's two,
/// each once.
pub fn side_by_side(first: Ipc, period_us: u64) -> Vec<Ipc> {
    let mut all = vec![first];
    let idle_polled = Ipc::plain(Wakeup::Futex)
        .idle_polled(true)
        .expect("no spin: the idle poller goes with it");
    for v in [
        Ipc::plain(Wakeup::Futex),
        Ipc::futex(2 * period_us),
        idle_polled,
        Ipc::plain(Wakeup::Semaphore),
        Ipc::plain(Wakeup::Socket),
    ] {
        if !all.contains(&v) {
            all.push(v);
        }
    }
    all
}

/// The wake-up real-time mode is measured with, beside normal mode: a spinning one's plain
/// variant (a spinning SCHED_FIFO service would starve the lower priorities on its CPU), a
/// sleeping one (idle-polled or not) as it is.
fn sleeping(v: Ipc) -> Ipc {
    if v.spin_us() > 0 {
        Ipc::plain(v.wakeup())
    } else {
        v
    }
}

/// One wake-up's floor and recorded graph run, us.
#[derive(Clone, Debug, Serialize)]
pub struct WakeupReport {
    /// The wake-up and its spin, as text (`futex+spin 2000 us`).
    pub label: String,
    /// The wake-up.
    pub wakeup: &'static str,
    /// Its spin budget, us.
    pub spin_us: u64,
    /// Its raw hop: p50.
    pub raw_hop_p50_us: f64,
    /// p99.
    pub raw_hop_p99_us: f64,
    /// The control path with it, recorder on: p50.
    pub e2e_p50_us: f64,
    /// p99.
    pub e2e_p99_us: f64,
    /// `e2e_p50_us / raw_hop_p50_us` (its own floor).
    pub ratio_p50: f64,
    /// `e2e_p99_us / raw_hop_p99_us`.
    pub ratio_p99: f64,
    /// Deadline misses of its run.
    pub deadline_misses: usize,
    /// Stalls of the machine the probe saw during its run.
    pub machine_stalls: usize,
    /// Of its misses, those with no machine stall meanwhile: the stack was late.
    pub stack_misses: usize,
}

/// One stage of the control path in the recorded run, us.
#[derive(Clone, Debug, Serialize)]
pub struct StageBreakdown {
    /// Its name (`hexapod profile`'s).
    pub stage: &'static str,
    /// p50.
    pub p50_us: f64,
    /// p99.
    pub p99_us: f64,
}

/// The stages of the breakdown, in path order: the two hops with the steps they end in, each
/// step inside its process, and the last hop.
pub const BREAKDOWN: [&str; 5] = [
    "feedback_to_plan",
    "planner_step",
    "plan_to_joints",
    "servo_step",
    "joints_to_link",
];

/// The recorded run's planner and servo steps replayed in the bench's own process, one after
/// another with warm caches (what `cargo bench` measures, over the steps the run made), against
/// the same steps inside the graph, us.
#[derive(Clone, Debug, Serialize)]
pub struct StepsReplayed {
    /// Steps replayed.
    pub count: usize,
    /// The planner's step replayed: p50.
    pub planner_p50_us: f64,
    /// See `planner_p50_us`: p99.
    pub planner_p99_us: f64,
    /// The planner's step inside the graph over the replayed one, at p50.
    pub planner_graph_ratio_p50: f64,
    /// The servo's step replayed: p50.
    pub servo_p50_us: f64,
    /// See `servo_p50_us`: p99.
    pub servo_p99_us: f64,
    /// The servo's step inside the graph over the replayed one, at p50.
    pub servo_graph_ratio_p50: f64,
    /// The control path of a tick on the in-process driver (the planner's and the servo's
    /// tasks, one process, no wake-ups): p50.
    pub in_process_path_p50_us: f64,
    /// See `in_process_path_p50_us`: p99.
    pub in_process_path_p99_us: f64,
    /// The same ticks' control path through the processes of the graph (feedback to joints at
    /// the link): p50.
    pub graph_path_p50_us: f64,
    /// What the process boundary costs the path at p50: the graph's less the in-process one
    /// (wake-ups, shared memory, the link's serial hop).
    pub process_boundary_p50_us: f64,
}

impl StepsReplayed {
    /// The steps of the recording at `path`, against the `graph`'s profile of the same run.
    fn of(path: &std::path::Path, graph: &Profile) -> anyhow::Result<StepsReplayed> {
        let recording = crate::replay::Recording::load(path)?;
        let mut t = recording
            .step_times()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let us = |ns: &mut Vec<f64>| {
            ns.iter_mut().for_each(|v| *v /= 1e3);
            Percentiles::of(ns)
        };
        let (planner, servo) = (us(&mut t.planner_ns), us(&mut t.servo_ns));
        let path = us(&mut t.path_ns);
        let graph_path = graph.stages["feedback_to_joints"].p50;
        Ok(StepsReplayed {
            count: planner.count,
            planner_p50_us: planner.p50,
            planner_p99_us: planner.p99,
            planner_graph_ratio_p50: graph.stages["planner_step"].p50 / planner.p50,
            servo_p50_us: servo.p50,
            servo_p99_us: servo.p99,
            servo_graph_ratio_p50: graph.stages["servo_step"].p50 / servo.p50,
            in_process_path_p50_us: path.p50,
            in_process_path_p99_us: path.p99,
            graph_path_p50_us: graph_path,
            process_boundary_p50_us: graph_path - path.p50,
        })
    }
}

/// Real-time mode beside the normal one, us, both with the measured wake-up's sleeping variant
/// ([`sleeping`]).
#[derive(Clone, Debug, Serialize)]
pub struct RealtimeReport {
    /// The wake-up of both runs.
    pub wakeup: String,
    /// Normal mode: the control path's p50.
    pub normal_p50_us: f64,
    /// Its p99.
    pub normal_p99_us: f64,
    /// Its deadline misses.
    pub normal_deadline_misses: usize,
    /// Of those, the stack's (no machine stall meanwhile).
    pub normal_stack_misses: usize,
    /// Real-time mode: the control path's p50.
    pub e2e_p50_us: f64,
    /// Its p99.
    pub e2e_p99_us: f64,
    /// Deadline misses.
    pub deadline_misses: usize,
    /// Of those, the stack's.
    pub stack_misses: usize,
    /// p50 against the normal recorded run's, as a fraction (negative: faster).
    pub change_p50: f64,
    /// p99 likewise.
    pub change_p99: f64,
}

/// The measurements, us.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Tick rate, Hz.
    pub rate_hz: f64,
    /// Ticks per graph run.
    pub ticks: u64,
    /// The wake-up measured in full: its floor and its recorded run (`raw_hop_p50_us`,
    /// `e2e_p50_us`, `ratio_p50` ... at the top level of the JSON). `ratio_p50` is at most 3.5
    /// for three hops and less than half a hop of compute, serialization and recording.
    #[serde(flatten)]
    pub measured: WakeupReport,
    /// Its raw hop in full.
    pub raw_hop: Percentiles,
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
    /// The control path, recorded without the 3D view: p50.
    pub e2e_without_3d_p50_us: f64,
    /// p99.
    pub e2e_without_3d_p99_us: f64,
    /// The control path, recorded with the 3D view and the live Foxglove server on: p50.
    pub e2e_with_foxglove_p50_us: f64,
    /// p99.
    pub e2e_with_foxglove_p99_us: f64,
    /// Deadline misses of that run.
    pub deadline_misses_with_foxglove: usize,
    /// The control path, recorded, without the machine-stall probe: p50.
    pub e2e_unprobed_p50_us: f64,
    /// p99.
    pub e2e_unprobed_p99_us: f64,
    /// Deadline misses of that run (none can be told the machine's).
    pub deadline_misses_unprobed: usize,
    /// What the probe costs at p50, as a fraction of the p50 without it.
    pub stall_probe_cost_p50: f64,
    /// With `--copy`: zero-copy beside copying.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub copy: Option<CopyReport>,
    /// With `--rt`: the recorded run again in real-time mode (SCHED_FIFO, memory locked).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RealtimeReport>,
    /// What the recorder's 3D channels and the live server cost together at p50, as a
    /// fraction of the p50 recorded without them.
    pub view3d_and_foxglove_cost_p50: f64,
    /// The control path of the recorded run stage by stage ([`BREAKDOWN`]).
    pub breakdown: Vec<StageBreakdown>,
    /// The recorded run's steps replayed warm, against the graph's.
    pub steps_replayed: StepsReplayed,
    /// Every stage of the recorded run.
    pub stages: std::collections::BTreeMap<&'static str, Percentiles>,
    /// `e2e_p50_us` over the raw hop p50 of iceoryx2's default wake-up (the socket): how the
    /// graph compares with the floor iceoryx2 gives out of the box.
    pub ratio_p50_socket_floor: f64,
    /// Every wake-up side by side, this one first.
    pub wakeups: Vec<WakeupReport>,
}

/// Runs the three measurements.
pub fn bench(opts: &BenchOptions) -> anyhow::Result<BenchReport> {
    if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0 && opts.rate_hz <= MAX_TICK_HZ) {
        bail!(
            "--rate must be in (0, {MAX_TICK_HZ}] Hz, not {}",
            opts.rate_hz
        );
    }
    if opts.ticks < 100 {
        bail!("--ticks must be at least 100, not {}", opts.ticks);
    }
    // The idle poller keeps the control path's CPU awake; a machine of one CPU has none apart.
    let placed = !Scheduling::split().control_cpus.is_empty();
    let first = if placed {
        opts.ipc
    } else {
        opts.ipc.not_idle_polling()
    };
    let raw = raw_hop(opts, first)?;
    let runs = Runs::measure(opts, first)?;
    let measured = wakeup_report(first, &raw, &runs.on);
    let period_us = (1e6 / opts.rate_hz).round() as u64;
    let mut wakeups = vec![measured.clone()];
    for other in side_by_side(first, period_us)
        .into_iter()
        .skip(1)
        .filter(|v| placed || !v.idle_poll())
    {
        let other_raw = raw_hop(opts, other)?;
        let p = graph_profile(opts, &other.label(), Variant::recorded(opts, other))?;
        wakeups.push(wakeup_report(other, &other_raw, &p));
    }
    Ok(runs.report(opts, first, raw, measured, wakeups))
}

/// One graph run of the bench: what differs from the measured one.
struct Variant {
    record: Option<PathBuf>,
    scheduling: Scheduling,
    ipc: Ipc,
    view3d: bool,
    foxglove: Option<String>,
}

impl Variant {
    /// Recorded, placed, with the 3D view: the measured graph, woken by `ipc`.
    fn recorded(opts: &BenchOptions, ipc: Ipc) -> Variant {
        Variant {
            record: Some(opts.record.clone()),
            scheduling: Scheduling::split(),
            ipc,
            view3d: true,
            foxglove: None,
        }
    }

    /// The run's options.
    fn options(self, opts: &BenchOptions) -> RunOptions {
        let Variant {
            record,
            scheduling,
            ipc,
            view3d,
            foxglove,
        } = self;
        let graph = crate::graph_config::GraphConfig {
            scenario: Some(opts.scenario.clone()),
            lockstep: Some(false),
            tick_hz: Some(opts.rate_hz),
            recording: crate::graph_config::RecordConfig {
                on_error: OnRecordError::Stop,
                ..Default::default()
            },
            scheduling,
            foxglove: foxglove.map(|bind| crate::graph_config::FoxgloveConfig {
                bind,
                network_teleop: false,
            }),
            ..Default::default()
        };
        RunOptions {
            graph,
            services: crate::graph_spec::GraphSpec::built_in(),
            record,
            // The bench's own recording: each bench replaces the last.
            overwrite: true,
            config: None,
            ticks: Some(opts.ticks),
            bin_dir: opts.bin_dir.clone(),
            line_noise_every: None,
            missing_servos: Vec::new(),
            prefix: None,
            ipc,
            console: false,
            open_end: false,
            log_level: "warn".to_owned(),
            view3d,
        }
    }
}

/// One graph run in real time: its profile, or an error if it had faults.
fn graph_profile(opts: &BenchOptions, name: &str, variant: Variant) -> anyhow::Result<Profile> {
    let summary = run(&variant.options(opts))?;
    if !summary.faults.is_empty() {
        bail!("the {name} graph run had faults: {:?}", summary.faults);
    }
    summary
        .profile
        .ok_or_else(|| anyhow::anyhow!("the {name} graph run has no profile"))
}

/// The graph runs of a bench, each changing one thing against the measured one.
struct Runs {
    /// The measured graph: recorded, placed, with the 3D view.
    on: Profile,
    steps_replayed: StepsReplayed,
    /// Recorded without the 3D channels.
    plain: Profile,
    /// With the live Foxglove view serving on a free port of this machine.
    fox: Profile,
    /// Unrecorded.
    off: Profile,
    /// Without the stall probe.
    unprobed: Profile,
    /// Real-time mode against the normal one, both with the wake-up's sleeping variant.
    realtime: Option<(Profile, Profile)>,
    /// Copied samples.
    copy: Option<Profile>,
    /// Unplaced.
    free: Profile,
}

impl Runs {
    fn measure(opts: &BenchOptions, first: Ipc) -> anyhow::Result<Runs> {
        let recorded = || Variant::recorded(opts, first);
        let on = graph_profile(opts, "recorded", recorded())?;
        // Before the next run replaces the recording.
        let steps_replayed = StepsReplayed::of(&opts.record, &on)?;
        let plain = graph_profile(
            opts,
            "recorded without 3D",
            Variant {
                view3d: false,
                ..recorded()
            },
        )?;
        let port = std::net::TcpListener::bind("127.0.0.1:0")?
            .local_addr()?
            .port();
        let fox = graph_profile(
            opts,
            "recorded with the Foxglove view",
            Variant {
                foxglove: Some(format!("127.0.0.1:{port}")),
                ..recorded()
            },
        )?;
        let off = graph_profile(
            opts,
            "unrecorded",
            Variant {
                record: None,
                ..recorded()
            },
        )?;
        let unprobed = graph_profile(
            opts,
            "recorded without the stall probe",
            Variant {
                scheduling: Scheduling {
                    stall_probe: false,
                    ..Scheduling::split()
                },
                ..recorded()
            },
        )?;
        let realtime = opts
            .realtime
            .then(|| {
                let plain = Variant::recorded(opts, sleeping(first));
                let normal = graph_profile(opts, "recorded, normal (for real-time)", plain)?;
                let rt = Variant {
                    scheduling: Scheduling {
                        realtime: true,
                        ..Scheduling::split()
                    },
                    ..Variant::recorded(opts, sleeping(first))
                };
                let realtime = graph_profile(opts, "recorded, real-time", rt)?;
                anyhow::Ok((normal, realtime))
            })
            .transpose()?;
        let copy = opts
            .copy
            .then(|| {
                graph_profile(
                    opts,
                    "recorded, copied",
                    Variant::recorded(opts, first.copying()),
                )
            })
            .transpose()?;
        // Unplaced, there is no control CPU to keep awake.
        let free = graph_profile(
            opts,
            "unpinned",
            Variant {
                scheduling: Scheduling::default(),
                ..Variant::recorded(opts, first.not_idle_polling())
            },
        )?;
        Ok(Runs {
            on,
            steps_replayed,
            plain,
            fox,
            off,
            unprobed,
            realtime,
            copy,
            free,
        })
    }

    /// The bench's report from its runs, the raw hop and the wake-ups side by side.
    fn report(
        self,
        opts: &BenchOptions,
        first: Ipc,
        raw: Percentiles,
        measured: WakeupReport,
        wakeups: Vec<WakeupReport>,
    ) -> BenchReport {
        let socket_floor_p50 = wakeups
            .iter()
            .find(|w| w.wakeup == Wakeup::Socket.name() && w.spin_us == 0)
            .map_or(raw.p50, |w| w.raw_hop_p50_us);
        let unprobed = &self.unprobed.stages["feedback_to_joints"];
        let (off, free, plain, fox) = (
            &self.off.stages["feedback_to_joints"],
            &self.free.stages["feedback_to_joints"],
            &self.plain.stages["feedback_to_joints"],
            &self.fox.stages["feedback_to_joints"],
        );
        BenchReport {
            rate_hz: opts.rate_hz,
            ticks: opts.ticks,
            ratio_p50_socket_floor: measured.e2e_p50_us / socket_floor_p50,
            recorder_cost_p50: (measured.e2e_p50_us - off.p50) / off.p50,
            stall_probe_cost_p50: (measured.e2e_p50_us - unprobed.p50) / unprobed.p50,
            measured,
            wakeups,
            e2e_unrecorded_p50_us: off.p50,
            e2e_unrecorded_p99_us: off.p99,
            deadline_misses_unrecorded: self.off.deadline_misses,
            e2e_unprobed_p50_us: unprobed.p50,
            e2e_unprobed_p99_us: unprobed.p99,
            deadline_misses_unprobed: self.unprobed.deadline_misses,
            e2e_unpinned_p50_us: free.p50,
            e2e_unpinned_p99_us: free.p99,
            deadline_misses_unpinned: self.free.deadline_misses,
            e2e_without_3d_p50_us: plain.p50,
            e2e_without_3d_p99_us: plain.p99,
            e2e_with_foxglove_p50_us: fox.p50,
            e2e_with_foxglove_p99_us: fox.p99,
            deadline_misses_with_foxglove: self.fox.deadline_misses,
            realtime: self.realtime.map(|(n, p)| {
                let (rt, normal) = (
                    &p.stages["feedback_to_joints"],
                    &n.stages["feedback_to_joints"],
                );
                RealtimeReport {
                    wakeup: sleeping(first).label(),
                    normal_p50_us: normal.p50,
                    normal_p99_us: normal.p99,
                    normal_deadline_misses: n.deadline_misses,
                    normal_stack_misses: n.attribution.stack_misses,
                    e2e_p50_us: rt.p50,
                    e2e_p99_us: rt.p99,
                    deadline_misses: p.deadline_misses,
                    stack_misses: p.attribution.stack_misses,
                    change_p50: (rt.p50 - normal.p50) / normal.p50,
                    change_p99: (rt.p99 - normal.p99) / normal.p99,
                }
            }),
            copy: self.copy.map(|c| {
                let (zero, copied) = (
                    &self.on.stages["feedback_to_joints"],
                    &c.stages["feedback_to_joints"],
                );
                CopyReport {
                    zero_copy_p50_us: zero.p50,
                    zero_copy_p99_us: zero.p99,
                    copy_p50_us: copied.p50,
                    copy_p99_us: copied.p99,
                    copy_deadline_misses: c.deadline_misses,
                    change_p50: (zero.p50 - copied.p50) / copied.p50,
                    planner_step_p50_us: [
                        self.on.stages["planner_step"].p50,
                        c.stages["planner_step"].p50,
                    ],
                }
            }),
            view3d_and_foxglove_cost_p50: (fox.p50 - plain.p50) / plain.p50,
            breakdown: BREAKDOWN
                .iter()
                .map(|&stage| StageBreakdown {
                    stage,
                    p50_us: self.on.stages[stage].p50,
                    p99_us: self.on.stages[stage].p99,
                })
                .collect(),
            steps_replayed: self.steps_replayed,
            stages: self.on.stages,
            raw_hop: raw,
        }
    }
}

/// A wake-up's line: its raw hop beside the graph's control path.
fn wakeup_report(v: Ipc, raw: &Percentiles, p: &Profile) -> WakeupReport {
    let e2e = &p.stages["feedback_to_joints"];
    WakeupReport {
        label: v.label(),
        wakeup: v.wakeup().name(),
        spin_us: v.spin_us(),
        raw_hop_p50_us: raw.p50,
        raw_hop_p99_us: raw.p99,
        e2e_p50_us: e2e.p50,
        e2e_p99_us: e2e.p99,
        ratio_p50: e2e.p50 / raw.p50,
        ratio_p99: e2e.p99 / raw.p99,
        deadline_misses: p.deadline_misses,
        machine_stalls: p.attribution.machine_stalls,
        stack_misses: p.attribution.stack_misses,
    }
}

/// The floor: one-way hops of a paced ping-pong with a child process, woken by `v`, both on the
/// control core.
fn raw_hop(opts: &BenchOptions, v: Ipc) -> anyhow::Result<Percentiles> {
    let control_cpus = Scheduling::split().control_cpus;
    let control = Scheduling::env(&control_cpus);
    let _pinned = control.as_deref().map(pin_thread).transpose()?;
    // This process's listeners spin as the graph's would, for this measurement only.
    struct SpinReset;
    impl Drop for SpinReset {
        fn drop(&mut self) {
            set_spin_budget(Duration::ZERO);
        }
    }
    set_spin_budget(Duration::from_micros(v.spin_us()));
    let _reset = SpinReset;
    // The control core kept awake as the graph's would be.
    let _idle_poll = v
        .idle_poll()
        .then(|| hexapod_runtime::idle_poll::IdlePoller::start(&control_cpus))
        .transpose()?;
    let wakeup = v.wakeup();
    let prefix = format!(
        "hexapod_bench_{}_{}_",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    );
    let graph = Graph::join_with("bench-ping", Some(&prefix), wakeup)?;
    let ping = graph.publisher(PING)?;
    let pong = graph.subscriber(PONG)?;
    let exe = opts.bin_dir.join("hexapod");
    let mut child = Process::new(&exe);
    child
        .arg("bench-pong")
        .env(PREFIX_ENV, &prefix)
        .env(WAKEUP_ENV, wakeup.name())
        .env(SPIN_ENV, v.spin_us().to_string());
    match &control {
        Some(cpus) => child.env(CPUS_ENV, cpus),
        None => child.env_remove(CPUS_ENV),
    };
    let mut child = child
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let result = (|| -> anyhow::Result<Percentiles> {
        let until = Instant::now() + Duration::from_secs(10);
        while graph.subscriber_count(PING)? < 1 {
            if Instant::now() > until {
                bail!("the pong process did not subscribe within 10 s");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
        let mut next = Instant::now();
        let mut hops = Vec::with_capacity(2 * opts.ticks as usize);
        for i in 0..WARM_UP + opts.ticks {
            // Ctrl-C is a termination request of the node (caught from the moment it joined).
            if graph.wait(Duration::ZERO).is_err() {
                bail!("stopped by a termination request (Ctrl-C or SIGTERM)");
            }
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
    let pong = graph.publisher(PONG)?;
    let ping = graph.subscriber(PING)?;
    while graph.wait(Duration::ZERO).is_ok() {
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
    /// The stage-by-stage line, the steps replayed in one process, and the copied and
    /// real-time comparisons when they were measured.
    fn push_stages_and_variants(&self, text: &mut String) {
        text.push_str("  stage by stage (recorder on):");
        for b in &self.breakdown {
            text.push_str(&format!(
                " {} p50 {:.1} / p99 {:.1} us;",
                b.stage, b.p50_us, b.p99_us
            ));
        }
        text.push('\n');
        let r = &self.steps_replayed;
        text.push_str(&format!(
            "  in-process driver (the same tasks, one process, no wake-ups, warm): planner p50 {:.1} / p99 {:.1} us (the graph's {:.2} x), servo p50 {:.1} / p99 {:.1} us (the graph's {:.2} x); the path p50 {:.1} / p99 {:.1} us against the graph's {:.1}: the process boundary costs {:.1} us\n",
            r.planner_p50_us,
            r.planner_p99_us,
            r.planner_graph_ratio_p50,
            r.servo_p50_us,
            r.servo_p99_us,
            r.servo_graph_ratio_p50,
            r.in_process_path_p50_us,
            r.in_process_path_p99_us,
            r.graph_path_p50_us,
            r.process_boundary_p50_us
        ));
        if let Some(c) = &self.copy {
            text.push_str(&format!(
                "  zero-copy against copied samples: p50 {:.1} us against {:.1} ({:+.1} %), p99 {:.1} us against {:.1}; planner step p50 {:.1} us against {:.1}\n",
                c.zero_copy_p50_us,
                c.copy_p50_us,
                c.change_p50 * 100.0,
                c.zero_copy_p99_us,
                c.copy_p99_us,
                c.planner_step_p50_us[0],
                c.planner_step_p50_us[1]
            ));
        }
        if let Some(rt) = &self.realtime {
            text.push_str(&format!(
                "  real-time mode against normal ({}): p50 {:.1} us against {:.1} ({:+.1} %), p99 {:.1} us against {:.1} ({:+.1} %), deadline misses {} against {}\n",
                rt.wakeup,
                rt.e2e_p50_us,
                rt.normal_p50_us,
                rt.change_p50 * 100.0,
                rt.e2e_p99_us,
                rt.normal_p99_us,
                rt.change_p99 * 100.0,
                rt.deadline_misses,
                rt.normal_deadline_misses
            ));
        }
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut text = format!(
            "hexapod bench: {ticks} ticks at {rate:.0} Hz, woken by {wakeup}\n\
             \x20 raw iceoryx2 hop (two processes): p50 {rp50:.1} us, p99 {rp99:.1} us\n\
             \x20 control path (3 hops), recorder on: p50 {ep50:.1} us ({r50:.2} x raw p50), p99 {ep99:.1} us ({r99:.2} x raw p99), deadline misses {dm} ({sm} the stack's; {ms} machine stalls)\n\
             \x20 control path, recorder off: p50 {up50:.1} us, p99 {up99:.1} us, deadline misses {udm}\n\
             \x20 recording costs {cost:+.1} % at p50\n\
             \x20 without CPU placement (recorder on): p50 {fp50:.1} us, p99 {fp99:.1} us, deadline misses {fdm}\n",
            ticks = self.ticks,
            rate = self.rate_hz,
            wakeup = self.measured.label,
            rp50 = self.measured.raw_hop_p50_us,
            rp99 = self.measured.raw_hop_p99_us,
            ep50 = self.measured.e2e_p50_us,
            r50 = self.measured.ratio_p50,
            ep99 = self.measured.e2e_p99_us,
            r99 = self.measured.ratio_p99,
            dm = self.measured.deadline_misses,
            sm = self.measured.stack_misses,
            ms = self.measured.machine_stalls,
            up50 = self.e2e_unrecorded_p50_us,
            up99 = self.e2e_unrecorded_p99_us,
            udm = self.deadline_misses_unrecorded,
            cost = self.recorder_cost_p50 * 100.0,
            fp50 = self.e2e_unpinned_p50_us,
            fp99 = self.e2e_unpinned_p99_us,
            fdm = self.deadline_misses_unpinned,
        );
        text.push_str(&format!(
            "  recorded without the 3D view: p50 {:.1} us, p99 {:.1} us; with it and the Foxglove server: p50 {:.1} us, p99 {:.1} us, deadline misses {} ({:+.1} % at p50)\n",
            self.e2e_without_3d_p50_us,
            self.e2e_without_3d_p99_us,
            self.e2e_with_foxglove_p50_us,
            self.e2e_with_foxglove_p99_us,
            self.deadline_misses_with_foxglove,
            self.view3d_and_foxglove_cost_p50 * 100.0
        ));
        text.push_str(&format!(
            "  without the stall probe (recorder on): p50 {:.1} us, p99 {:.1} us, deadline misses {} (the probe costs {:+.1} % at p50)\n",
            self.e2e_unprobed_p50_us,
            self.e2e_unprobed_p99_us,
            self.deadline_misses_unprobed,
            self.stall_probe_cost_p50 * 100.0
        ));
        self.push_stages_and_variants(&mut text);
        text.push_str(&format!(
            "  the same over iceoryx2's default floor (socket): {:.2} x raw p50\n\
             \x20 wake-ups side by side (recorder on, each against its own floor):\n",
            self.ratio_p50_socket_floor
        ));
        for w in &self.wakeups {
            text.push_str(&format!(
                "    {:<21} raw hop p50 {:5.1} us, p99 {:6.1} us | control path p50 {:6.1} us ({:.2} x), p99 {:6.1} us ({:.2} x), deadline misses {} ({} the stack's, {} stalls)\n",
                w.label,
                w.raw_hop_p50_us,
                w.raw_hop_p99_us,
                w.e2e_p50_us,
                w.ratio_p50,
                w.e2e_p99_us,
                w.ratio_p99,
                w.deadline_misses,
                w.stack_misses,
                w.machine_stalls
            ));
        }
        f.write_str(&text)
    }
}
