//! `hexapod replay FILE --check`: a recording is a test. The recorded Feedback and Command of
//! every tick (matched by the seqs each Plan recorded) go through today's planner and servo
//! libraries in one process; every field of every replayed Plan and Joints must equal the
//! recording, or the first divergence is named: tick, topic, field path, both values.

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Command, Feedback, Joints, Plan, RosMessage};

use hexapod_clock::{Clock, Pace};
use hexapod_ipc_types::StampFlags;
use hexapod_planner::Planner;
use hexapod_planner::task::{self as planner_task, PlannerTask};
use hexapod_planner::tick::{PlannerTick, TickConfig};
use hexapod_recording::recording::{Each, RecordedRun, RecordingError, RunHeader, Sample};
use hexapod_servo::task::{self as servo_task, ServoTask};
use hexapod_servo::{ServoParams, ServoTick};
use hexapod_task::InProcess;
use hexapod_vehicle::Vehicle;

use crate::checkpoint::Checkpoint;

/// The recorded messages a replay looks a plan's inputs and outputs up in. By (seq, tick): a
/// restarted service counts its seq from 1 again, so a seq alone is not one message; with the
/// tick it is.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    feedback: BTreeMap<(u64, u64), Feedback>,
    /// Every Command (a restarted input reuses seqs; the one at or just before a plan's tick is
    /// the one the plan used).
    command: BTreeMap<(u64, u64), Command>,
    /// By (plan seq, tick).
    joints: BTreeMap<(u64, u64), Joints>,
    /// The keys of each map in arrival order with their ticks, for a stream to forget the old.
    order: [VecDeque<(u64, (u64, u64))>; 3],
    /// Messages seen of plan, feedback, command, joints.
    seen: [u64; 4],
}

/// Which map of [`Inputs`].
#[derive(Clone, Copy)]
enum Kind {
    Feedback = 0,
    Command = 1,
    Joints = 2,
}

/// A streamed replay keeps this many ticks of messages behind the plan it replays (and waits as
/// long before it replays a plan, so its joints have arrived): the samples of one tick come
/// within it in any order. Commands are kept far longer: a real-time fallback plan uses the
/// last Command before an input's stall, which the graph allows to last a minute.
pub const WINDOW_TICKS: u64 = 4096;
/// See [`WINDOW_TICKS`].
pub const COMMAND_WINDOW_TICKS: u64 = 1 << 17;

impl Inputs {
    /// Takes a recorded message (plans are the caller's).
    fn add(&mut self, sample: &Sample) {
        match sample {
            Sample::Feedback(f) => {
                let key = (f.stamp.seq, f.stamp.tick);
                self.feedback.insert(key, *f);
                self.order[Kind::Feedback as usize].push_back((f.stamp.tick, key));
                self.seen[1] += 1;
            }
            Sample::Command(c) => {
                let key = (c.stamp.seq, c.stamp.tick);
                self.command.insert(key, *c);
                self.order[Kind::Command as usize].push_back((c.stamp.tick, key));
                self.seen[2] += 1;
            }
            Sample::Joints(j) => {
                let key = (j.plan_seq, j.stamp.tick);
                self.joints.insert(key, *j);
                self.order[Kind::Joints as usize].push_back((j.stamp.tick, key));
                self.seen[3] += 1;
            }
            Sample::Plan(_) => self.seen[0] += 1,
            _ => {}
        }
    }

    /// Forgets what arrived with a tick before `tick`, commands `command_extra_ticks` further
    /// back.
    fn forget_before(&mut self, tick: u64, command_extra_ticks: u64) {
        let command_tick = tick.saturating_sub(command_extra_ticks);
        for (kind, limit) in [
            (Kind::Feedback, tick),
            (Kind::Command, command_tick),
            (Kind::Joints, tick),
        ] {
            let order = &mut self.order[kind as usize];
            while let Some(&(t, key)) = order.front() {
                if t >= limit {
                    break;
                }
                order.pop_front();
                match kind {
                    Kind::Feedback => self.feedback.remove(&key).map(drop),
                    Kind::Command => self.command.remove(&key).map(drop),
                    Kind::Joints => self.joints.remove(&key).map(drop),
                };
            }
        }
    }

    /// Every topic a replay compares or feeds must be there: a recording without its joints
    /// would otherwise "replay identically" with nothing compared.
    fn complete(&self) -> Result<(), ReplayError> {
        let names = [
            topics::PLAN.name(),
            topics::FEEDBACK.name(),
            topics::COMMAND.name(),
            topics::JOINTS.name(),
        ];
        match names.iter().zip(self.seen).find(|(_, n)| *n == 0) {
            Some((topic, _)) => Err(ReplayError::MissingTopic(topic)),
            None => Ok(()),
        }
    }

    /// The recorded Feedback a plan of `tick` named by `seq`.
    pub fn feedback(&self, seq: u64, tick: u64) -> Option<&Feedback> {
        self.feedback.get(&(seq, tick))
    }

    /// The recorded Command a plan of `tick` named by `seq`: of the Commands with that seq
    /// (one per run of the input), the latest at or before the tick.
    pub fn command(&self, seq: u64, tick: u64) -> Option<&Command> {
        self.command
            .range((seq, 0)..=(seq, tick))
            .next_back()
            .map(|(_, c)| c)
    }

    /// The recorded Joints made from the plan of `plan_seq` of `tick`.
    pub fn joints_of_plan(&self, plan_seq: u64, tick: u64) -> Option<&Joints> {
        self.joints.get(&(plan_seq, tick))
    }

    /// The Feedback the servo of `j` used: its seq at its tick, else the nearest before.
    fn feedback_of_joints(&self, j: &Joints) -> Option<&Feedback> {
        self.feedback
            .range((j.feedback_seq, 0)..=(j.feedback_seq, j.stamp.tick))
            .next_back()
            .map(|(_, f)| f)
    }
}

/// A recording's inputs and outputs, in memory (for the graph replay; `--check` streams).
pub struct Recording {
    vehicle: Vehicle,
    dt_s: f64,
    inputs: Inputs,
    plans: Vec<Plan>,
}

/// The first difference found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// The tick.
    pub tick: u64,
    /// `plan` or `joints`.
    pub topic: &'static str,
    /// Field path, e.g. `feet[2].desired_pos_body_m.x`.
    pub field: String,
    /// The recorded value.
    pub recorded: String,
    /// Today's value.
    pub replayed: String,
}

/// The outcome of a check.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// Ticks replayed (plans compared).
    pub ticks: u64,
    /// Joints compared.
    pub joints: u64,
    /// The first divergence, if any.
    pub divergence: Option<Divergence>,
    /// Where the recording has a gap (plans lost on the way to the recorder): the ticks of the
    /// plans missing. The check stops there, since what follows depends on them.
    pub gap: Option<(u64, u64)>,
    /// The recording begins mid-run: the replay resumed from its checkpoint after this tick,
    /// and the first tick it replayed is the next.
    pub resumed_after: Option<u64>,
}

/// How a recording was replayed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum How {
    /// In this process, through the planner's and servo's tick structs.
    Check,
    /// Through the real planner and servo processes.
    Graph,
}

/// What `hexapod replay` reports: identical or the first divergence.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// The recording.
    #[serde(skip)]
    pub file: String,
    /// Every plan and joints field was the same.
    pub identical: bool,
    /// How.
    pub how: How,
    /// Ticks replayed (plans compared).
    pub ticks: u64,
    /// Joints compared.
    pub joints: u64,
    /// Wall time of the replay, s.
    pub wall_s: f64,
    /// The first divergence, if any.
    pub divergence: Option<Divergence>,
    /// A gap in the recording that stopped the check: the ticks missing.
    pub gap: Option<(u64, u64)>,
    /// The first tick replayed, when the recording begins mid-run (resumed from its
    /// checkpoint); none: from the run's start.
    pub from_tick: Option<u64>,
}

impl ReplayReport {
    /// The report of a check of `file` that took `wall_s`.
    pub fn new(file: &Path, how: How, check: CheckReport, wall_s: f64) -> ReplayReport {
        ReplayReport {
            file: file.display().to_string(),
            identical: check.divergence.is_none() && check.gap.is_none(),
            how,
            ticks: check.ticks,
            joints: check.joints,
            wall_s,
            divergence: check.divergence,
            gap: check.gap,
            from_tick: check.resumed_after.map(|t| t + 1),
        }
    }
}

impl std::fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some((a, b)) = self.gap {
            return writeln!(
                f,
                "{}: recording gap at ticks {a}-{b} (lost on the way to the recorder): {} plans and {} joints before it replayed identical; what follows depends on the ticks lost and is not checked",
                self.file, self.ticks, self.joints
            );
        }
        match &self.divergence {
            Some(d) => writeln!(
                f,
                "{}: diverged at tick {}, topic {}, field {}: recorded {}, replayed {}",
                self.file, d.tick, d.topic, d.field, d.recorded, d.replayed
            ),
            None => writeln!(
                f,
                "{}: {} plans and {} joints replayed ({}){}, identical ({:.0} ticks/s)",
                self.file,
                self.ticks,
                self.joints,
                match self.how {
                    How::Check => "check",
                    How::Graph => "graph",
                },
                self.from_tick.map_or_else(String::new, |t| format!(
                    " from tick {t}, its first replayable (the recording begins mid-run; resumed from its checkpoint)"
                )),
                self.ticks as f64 / self.wall_s
            ),
        }
    }
}

impl Recording {
    /// Reads a recording of `hexapod run`.
    pub fn load(path: &Path) -> Result<Recording, RecordingError> {
        Recording::from_run(&RecordedRun::load(path)?)
    }

    /// The replayable part of a decoded recording.
    pub fn from_run(run: &RecordedRun) -> Result<Recording, RecordingError> {
        let mut inputs = Inputs::default();
        let mut plans = Vec::new();
        for (_, s) in &run.samples {
            inputs.add(s);
            if let Sample::Plan(p) = s {
                plans.push(*p);
            }
        }
        inputs.complete().map_err(|e| run.content(e.to_string()))?;
        Ok(Recording {
            vehicle: recorded_vehicle(&run.header)?,
            dt_s: run.dt_s()?,
            inputs,
            plans,
        })
    }

    /// The recorded vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The recorded tick period, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The recorded plans, in order.
    pub fn plans(&self) -> &[Plan] {
        &self.plans
    }

    /// The recorded messages the plans name.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// Replays every plan and joints through today's libraries and compares (see [`Checker`]).
    pub fn check(&self) -> Result<CheckReport, ReplayError> {
        let mut checker = Checker::new(self.vehicle.clone(), self.dt_s);
        for recorded in &self.plans {
            if !checker.plan(recorded, &self.inputs)? {
                break;
            }
        }
        Ok(checker.report)
    }

    /// Replays every plan as [`Recording::check`] does, timing each step (a divergence is an
    /// error: the times would not be of the recorded steps).
    pub fn step_times(&self) -> Result<StepTimes, ReplayError> {
        let mut checker = Checker::new(self.vehicle.clone(), self.dt_s);
        checker.timing = Some(StepTimes::default());
        for recorded in &self.plans {
            if !checker.plan(recorded, &self.inputs)? {
                return Err(ReplayError::Diverged(format!(
                    "{:?}",
                    checker.report.divergence
                )));
            }
        }
        Ok(checker.timing.unwrap_or_default())
    }
}

/// Why a recording cannot be replayed (a divergence is not an error: it is the check's
/// answer, in its report).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A topic the replay compares or feeds has no message.
    #[error("no {0} messages: a replay needs the plan, feedback, command and joints topics")]
    MissingTopic(&'static str),
    /// A plan names a Feedback the recording does not hold.
    #[error("tick {tick}: its feedback (seq {seq}) is not in the recording")]
    NoFeedback {
        /// The plan's tick.
        tick: u64,
        /// The Feedback's seq.
        seq: u64,
    },
    /// A plan names a Command the recording does not hold.
    #[error("tick {tick}: its command (seq {seq}) is not in the recording")]
    NoCommand {
        /// The plan's tick.
        tick: u64,
        /// The Command's seq.
        seq: u64,
    },
    /// A plan names a Command of another tick.
    #[error("tick {tick}: its command (seq {seq}) is for tick {of}")]
    CommandOfTick {
        /// The plan's tick.
        tick: u64,
        /// The Command's seq.
        seq: u64,
        /// The Command's own tick.
        of: u64,
    },
    /// The replayed planner planned nothing for a recorded plan's Feedback (its tick is not
    /// after the last it planned).
    #[error("tick {tick}: the replayed planner does not plan it (it planned a later tick)")]
    NotPlanned {
        /// The plan's tick.
        tick: u64,
    },
    /// The servo's window holds no Feedback for a recorded plan.
    #[error("tick {tick}: the servo found no feedback for its plan")]
    ServoWithoutFeedback {
        /// The plan's tick.
        tick: u64,
    },
    /// Timing asked of a replay that diverged (the times would not be of the recorded steps).
    #[error("the replay diverged: {0}")]
    Diverged(String),
    /// A recording that begins mid-run (why, in the field) without a checkpoint.
    #[error(
        "{0}, and carries no checkpoint: the state its first plans grew from is not in it, so no tick of it replays (replay --check needs the run's start, or a flight recorder's snapshot)"
    )]
    NoCheckpoint(String),
    /// The recording's checkpoint does not decode.
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
    /// Its planner's part does not restore.
    #[error(transparent)]
    Planner(#[from] hexapod_planner::checkpoint::CheckpointError),
    /// A task's step failed.
    #[error("replayed step: {0}")]
    Step(#[source] hexapod_task::TaskError),
    /// Its servo's part does not restore.
    #[error(transparent)]
    Servo(#[from] hexapod_servo::ServoCheckpointError),
}

/// The vehicle a recording was made with.
fn recorded_vehicle(header: &RunHeader) -> Result<Vehicle, RecordingError> {
    Vehicle::from_toml_str(
        &header.attachment_text("vehicle.toml")?,
        "recorded vehicle.toml",
    )
    .map_err(|e| header.content(e.to_string()))
}

/// `replay --check` of a file, streamed: each plan is replayed once the stream is
/// [`WINDOW_TICKS`] past its tick, and older messages are forgotten, so memory is bounded by the
/// window whatever the file's size.
/// A recording split into parts is checked as one.
pub fn check_file(path: &Path) -> Result<CheckReport, RecordingError> {
    check_with(|each| hexapod_recording::recording::stream(path, each))
}

/// [`check_file`] of any source; `shown` names it.
pub fn check_stream(
    source: impl std::io::Read,
    shown: &str,
) -> Result<CheckReport, RecordingError> {
    check_with(|each| hexapod_recording::recording::stream_from(source, shown, each))
}

/// A replay fed a recording's samples as they come, in any order within a window of ticks:
/// each plan is replayed once the stream is the window past its tick, and older messages are
/// forgotten, so memory is bounded by the window. `replay --check` streams a file through one
/// (window [`WINDOW_TICKS`]); the flight recorder streams the run it records, to take
/// [`Checkpoint`]s.
pub struct StreamedCheck {
    checker: Checker,
    inputs: Inputs,
    pending: VecDeque<Plan>,
    newest_tick: u64,
    window_ticks: u64,
    /// Inputs are kept this many ticks behind the plan replayed, and Commands this many more.
    keep_ticks: (u64, u64),
    /// Plans of ticks up to this one are not replayed (a resumed replay's checkpoint).
    resumed_after: Option<u64>,
    done: bool,
}

impl StreamedCheck {
    /// A replay from the run's start, for `vehicle` at `dt_s`.
    pub fn new(vehicle: Vehicle, dt_s: f64, window_ticks: u64) -> StreamedCheck {
        StreamedCheck::with(Checker::new(vehicle, dt_s), window_ticks, None)
    }

    /// A replay resumed from `checkpoint`.
    pub fn resumed(
        vehicle: Vehicle,
        dt_s: f64,
        window_ticks: u64,
        checkpoint: &Checkpoint,
    ) -> Result<StreamedCheck, ReplayError> {
        let checker = Checker::resume(vehicle, dt_s, checkpoint)?;
        Ok(StreamedCheck::with(
            checker,
            window_ticks,
            Some(checkpoint.tick),
        ))
    }

    fn with(checker: Checker, window_ticks: u64, resumed_after: Option<u64>) -> StreamedCheck {
        StreamedCheck {
            checker,
            inputs: Inputs::default(),
            pending: VecDeque::new(),
            newest_tick: 0,
            window_ticks,
            keep_ticks: (WINDOW_TICKS, COMMAND_WINDOW_TICKS - WINDOW_TICKS),
            resumed_after,
            done: false,
        }
    }

    /// Keeps inputs `inputs_ticks` behind the plan replayed and Commands `command_ticks`
    /// more (the defaults: [`WINDOW_TICKS`], [`COMMAND_WINDOW_TICKS`]): a replay that runs
    /// beside a recorder keeps what its window needs, not what a whole file could.
    pub fn keeping(mut self, inputs_ticks: u64, command_ticks: u64) -> StreamedCheck {
        self.keep_ticks = (inputs_ticks.max(self.window_ticks), command_ticks);
        self
    }

    /// Takes a recorded sample; replays what the window has passed, calling `replayed` with
    /// the replay after each plan it replayed identically.
    pub fn take(
        &mut self,
        sample: &Sample,
        replayed: impl FnMut(&Checker),
    ) -> Result<(), ReplayError> {
        if self.done {
            return Ok(());
        }
        self.inputs.add(sample);
        let tick = match sample {
            Sample::Plan(p) => {
                if self.resumed_after.is_none_or(|c| p.stamp.tick > c) {
                    self.pending.push_back(*p);
                }
                p.stamp.tick
            }
            Sample::Feedback(f) => f.stamp.tick,
            Sample::Command(c) => c.stamp.tick,
            Sample::Joints(j) => j.stamp.tick,
            _ => return Ok(()),
        };
        self.newest_tick = self.newest_tick.max(tick);
        self.replay_before(self.newest_tick.saturating_sub(self.window_ticks), replayed)
    }

    /// Replays the pending plans before `tick`.
    fn replay_before(
        &mut self,
        tick: u64,
        mut replayed: impl FnMut(&Checker),
    ) -> Result<(), ReplayError> {
        while !self.done
            && let Some(p) = self.pending.front()
            && p.stamp.tick < tick
        {
            let p = self.pending.pop_front().unwrap_or_default();
            self.done = !self.checker.plan(&p, &self.inputs)?;
            if !self.done {
                replayed(&self.checker);
            }
            self.inputs.forget_before(
                p.stamp.tick.saturating_sub(self.keep_ticks.0),
                self.keep_ticks.1,
            );
        }
        Ok(())
    }

    /// The replay has diverged (or met a gap): it replays no more.
    pub fn stopped(&self) -> Option<&CheckReport> {
        self.done.then_some(&self.checker.report)
    }

    /// Replays what is left, and reports.
    pub fn finish(mut self) -> Result<CheckReport, ReplayError> {
        self.inputs.complete()?;
        self.replay_before(u64::MAX, |_| {})?;
        Ok(self.checker.report)
    }
}

/// Why a recording begins mid-run, if it does: a later part of a series read on its own (or
/// kept after its first parts were rotated away), or a snapshot.
fn begins_mid_run(header: &RunHeader) -> Option<String> {
    if let Some(part) = header.run.get("part").filter(|p| *p != "0") {
        return Some(format!(
            "it begins at part {part} of its series (the parts before it are not here: given on its own, or rotated away under max_total_mb)"
        ));
    }
    header
        .run
        .get("first_tick")
        .map(|t| format!("it begins mid-run, at tick {t}"))
}

/// The check of what `read` streams: from the run's start, or from the recording's
/// checkpoint when it begins mid-run.
fn check_with(
    read: impl FnOnce(&mut Each<'_>) -> Result<RunHeader, RecordingError>,
) -> Result<CheckReport, RecordingError> {
    let mut stream: Option<StreamedCheck> = None;
    let header = read(&mut |header, _, sample| {
        let s = match &mut stream {
            Some(s) => s,
            None => {
                let vehicle = recorded_vehicle(header).map_err(|e| e.to_string())?;
                let dt_s = header.dt_s().map_err(|e| e.to_string())?;
                stream.insert(
                    match header.attachments.get(crate::checkpoint::ATTACHMENT) {
                        Some(bytes) => StreamedCheck::resumed(
                            vehicle,
                            dt_s,
                            WINDOW_TICKS,
                            &Checkpoint::decode(bytes)?,
                        )?,
                        None => {
                            if let Some(why) = begins_mid_run(header) {
                                return Err(ReplayError::NoCheckpoint(why).into());
                            }
                            StreamedCheck::new(vehicle, dt_s, WINDOW_TICKS)
                        }
                    },
                )
            }
        };
        Ok(s.take(&sample, |_| {})?)
    })?;
    let Some(s) = stream else {
        let none = Inputs::default().complete().err();
        return Err(header.content(none.map_or_else(|| "no messages".into(), |e| e.to_string())));
    };
    s.finish().map_err(|e| header.content(e.to_string()))
}

/// Replays plans one by one through today's libraries and compares: the recorded Command and
/// Feedback of each plan go to the planner's and the servo's tasks (the code their processes
/// run), stepped by the in-process driver ([`hexapod_task::InProcess`]) on a lockstep clock: a
/// recorded real-time fallback comes as a Command of its tick with the fallback's flags, which
/// the planner's task makes as its process did.
pub struct Checker {
    vehicle: Vehicle,
    config: TickConfig,
    /// The planner's and the servo's tasks, the code their processes run, stepped by the
    /// in-process driver with the recorded inputs.
    planner: PlannerTask,
    servo: ServoTask,
    driver: InProcess,
    last_plan_seq: u64,
    last_plan_tick: u64,
    last_joints_seq: u64,
    report: CheckReport,
    /// Each step's time, when asked for ([`Recording::step_times`]).
    timing: Option<StepTimes>,
}

/// How long each replayed step took, ns: the planner's (its Command taken, then the step into
/// a Plan) and the servo's (its Feedback taken, then the Joints), one after another in one
/// process, caches warm: what `cargo bench` measures, over the steps a run really made.
#[derive(Clone, Debug, Default)]
pub struct StepTimes {
    /// The planner's steps.
    pub planner_ns: Vec<f64>,
    /// The servo's steps.
    pub servo_ns: Vec<f64>,
    /// Each tick's control path on the in-process driver: its Feedback and Command handed to
    /// the planner's task, its Plan to the servo's, the Joints taken.
    pub path_ns: Vec<f64>,
}

impl Checker {
    /// The tick of the plan it replayed last.
    pub fn last_tick(&self) -> u64 {
        self.last_plan_tick
    }

    /// The replay's state after the plan it replayed last.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            tick: self.last_plan_tick,
            last_plan_seq: self.last_plan_seq,
            last_joints_seq: self.last_joints_seq,
            planner: self.planner.tick().save(),
            servo: self.servo.tick().save(),
        }
    }

    /// A replay resumed from `checkpoint`: it goes on with the plan after its tick.
    pub fn resume(
        vehicle: Vehicle,
        dt_s: f64,
        checkpoint: &Checkpoint,
    ) -> Result<Checker, ReplayError> {
        let mut c = Checker::new(vehicle.clone(), dt_s);
        c.planner = PlannerTask::new(hexapod_planner::checkpoint::restore(
            vehicle.clone(),
            c.config,
            &checkpoint.planner,
        )?);
        c.servo = ServoTask::new(ServoTick::restore(
            vehicle,
            ServoParams::default(),
            &checkpoint.servo,
        )?);
        c.last_plan_seq = checkpoint.last_plan_seq;
        c.last_plan_tick = checkpoint.tick;
        c.last_joints_seq = checkpoint.last_joints_seq;
        c.report.resumed_after = Some(checkpoint.tick);
        Ok(c)
    }

    fn new(vehicle: Vehicle, dt_s: f64) -> Checker {
        // Replay waits for every recorded Command: recorded fallbacks come with their flags.
        let config = TickConfig {
            clock: Clock::new(dt_s, Pace::Lockstep),
            grace_s: 0.0,
        };
        Checker {
            planner: PlannerTask::new(PlannerTick::new(Planner::new(vehicle.clone()), config)),
            servo: ServoTask::new(ServoTick::new(vehicle.clone(), ServoParams::default())),
            driver: InProcess::new(config.clock),
            vehicle,
            config,
            last_plan_seq: 0,
            last_plan_tick: 0,
            last_joints_seq: 0,
            timing: None,
            report: CheckReport {
                ticks: 0,
                joints: 0,
                divergence: None,
                gap: None,
                resumed_after: None,
            },
        }
    }

    /// Replays one recorded plan (and the joints made from it); false once they diverged.
    fn plan(&mut self, recorded: &Plan, inputs: &Inputs) -> Result<bool, ReplayError> {
        let tick = recorded.stamp.tick;
        // A seq that skips is a gap in the recording: the plans between are lost, and every
        // later plan depends on them.
        if self.last_plan_seq > 0 && recorded.stamp.seq > self.last_plan_seq + 1 {
            self.report.gap = Some((self.last_plan_tick + 1, tick.saturating_sub(1)));
            return Ok(false);
        }
        self.last_plan_tick = tick;
        // A seq that does not grow is a restarted planner: so is the replay's.
        if recorded.stamp.seq <= self.last_plan_seq {
            self.planner = PlannerTask::new(PlannerTick::new(
                Planner::new(self.vehicle.clone()),
                self.config,
            ));
            self.driver.restarted(planner_task::WIRING.name);
        }
        self.last_plan_seq = recorded.stamp.seq;
        let (fb, command) = inputs_of(recorded, inputs)?;
        let planner = planner_task::WIRING.name;
        self.driver.deliver(planner, topics::COMMAND, command);
        self.driver.deliver(planner, topics::FEEDBACK, fb);
        let planner_ns = step_timed(&self.driver, &mut self.planner, self.timing.is_some())?;
        let Some(mut replayed) = self.driver.take(topics::PLAN) else {
            return Err(ReplayError::NotPlanned { tick });
        };
        // Seq, source and send time are the publisher's.
        replayed.stamp = recorded.stamp;
        // When the planner took its Feedback is timing, as the stamp's send time.
        replayed.t_in_ns = recorded.t_in_ns;
        self.report.ticks += 1;
        if let Some(d) = first_difference(tick, topics::PLAN.name(), recorded, &replayed) {
            self.report.divergence = Some(d);
            return Ok(false);
        }
        if let Some(j) = inputs.joints_of_plan(recorded.stamp.seq, tick) {
            if j.stamp.seq <= self.last_joints_seq {
                self.servo =
                    ServoTask::new(ServoTick::new(self.vehicle.clone(), ServoParams::default()));
                self.driver.restarted(servo_task::WIRING.name);
            }
            self.last_joints_seq = j.stamp.seq;
            let servo = servo_task::WIRING.name;
            let fb_of_joints = inputs.feedback_of_joints(j).copied().unwrap_or(fb);
            self.driver.deliver(servo, topics::FEEDBACK, fb_of_joints);
            self.driver.deliver(servo, topics::PLAN, replayed);
            let servo_ns = step_timed(&self.driver, &mut self.servo, self.timing.is_some())?;
            let Some(mut again) = self.driver.take(topics::JOINTS) else {
                return Err(ReplayError::ServoWithoutFeedback { tick });
            };
            if let (Some(t), Some(p), Some(s)) = (&mut self.timing, planner_ns, servo_ns) {
                t.planner_ns.push(p as f64);
                t.servo_ns.push(s as f64);
                t.path_ns.push((p + s) as f64);
            }
            again.stamp = j.stamp;
            again.t_in_ns = j.t_in_ns;
            keep_absent_fields(j, &mut again);
            self.report.joints += 1;
            if let Some(d) = first_difference(tick, topics::JOINTS.name(), j, &again) {
                self.report.divergence = Some(d);
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// The Feedback and Command a recorded plan was made from, as its planner is given them (by
/// `replay --check` and `replay --graph` alike): the recorded Command, or for a real-time
/// fallback a Command of its tick that carries the fallback's flags (the kept Command's, or
/// none: Halt), which the planner makes as it did.
pub fn inputs_of(recorded: &Plan, inputs: &Inputs) -> Result<(Feedback, Command), ReplayError> {
    let tick = recorded.stamp.tick;
    let fb = *inputs
        .feedback(recorded.feedback_seq, tick)
        .ok_or(ReplayError::NoFeedback {
            tick,
            seq: recorded.feedback_seq,
        })?;
    let kept = inputs.command(recorded.command_seq, tick);
    let flags = StampFlags(recorded.stamp.flags);
    if flags.contains(StampFlags::NO_FRESH_COMMAND) {
        let mut order = kept.copied().unwrap_or_default();
        order.stamp.tick = tick;
        order.stamp.seq = recorded.command_seq;
        order.stamp.flags = flags.0;
        return Ok((fb, order));
    }
    let cmd = kept.ok_or(ReplayError::NoCommand {
        tick,
        seq: recorded.command_seq,
    })?;
    if cmd.stamp.tick != tick {
        return Err(ReplayError::CommandOfTick {
            tick,
            seq: recorded.command_seq,
            of: cmd.stamp.tick,
        });
    }
    Ok((fb, *cmd))
}

/// Steps one of the replayed tasks; how long it took, ns, when `timed`.
fn step_timed(
    driver: &InProcess,
    task: &mut dyn hexapod_task::Task,
    timed: bool,
) -> Result<Option<u64>, ReplayError> {
    let started = timed.then(hexapod_runtime::monotonic_ns);
    driver.step(task, true).map_err(ReplayError::Step)?;
    Ok(started.map(|s| hexapod_runtime::monotonic_ns() - s))
}

/// A recording made before Joints had position goals reads them as zero; they are not
/// compared there. (A goal rate is a vehicle's rate limit, never zero where the field exists;
/// a stopped servo's zero goals replay as zero anyway.)
pub fn keep_absent_fields(
    recorded: &hexapod_ipc_types::Joints,
    replayed: &mut hexapod_ipc_types::Joints,
) {
    let zero = hexapod_ipc_types::Joint3::default();
    if recorded.goal_rate.iter().all(|r| *r == zero) {
        replayed.goal_position = recorded.goal_position;
        replayed.goal_rate = recorded.goal_rate;
    }
}

/// The first field where two messages differ, with its path: bytes are compared first (cheap);
/// only a mismatch is walked field by field through the JSON renderings.
pub fn first_difference<M: RosMessage>(
    tick: u64,
    topic: &'static str,
    recorded: &M,
    replayed: &M,
) -> Option<Divergence> {
    let (a, b) = (recorded.to_cdr(), replayed.to_cdr());
    if a == b {
        return None;
    }
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&recorded.to_json()).ok()?,
        serde_json::from_str(&replayed.to_json()).ok()?,
    );
    fn walk(
        path: String,
        a: &serde_json::Value,
        b: &serde_json::Value,
    ) -> Option<(String, String, String)> {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                x.iter().find_map(|(k, v)| {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(p, v, y.get(k).unwrap_or(&serde_json::Value::Null))
                })
            }
            (serde_json::Value::Array(x), serde_json::Value::Array(y)) => x
                .iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (v, w))| walk(format!("{path}[{i}]"), v, w)),
            _ if a != b => Some((path, a.to_string(), b.to_string())),
            _ => None,
        }
    }
    let (field, recorded, replayed) = walk(String::new(), &a, &b)?;
    Some(Divergence {
        tick,
        topic,
        field,
        recorded,
        replayed,
    })
}
