//! `hexapod replay FILE --check`: a recording is a test. The recorded Feedback and Command of
//! every tick (matched by the seqs each Plan recorded) go through today's planner and servo
//! libraries in one process; every field of every replayed Plan and Joints must equal the
//! recording, or the first divergence is named: tick, topic, field path, both values.

use std::collections::BTreeMap;
use std::path::Path;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::{Command, Feedback, Joints, Plan, RosMessage};

use hexapod_ipc_types::StampFlags;
use hexapod_planner::Planner;
use hexapod_planner::tick::{Decision, PlannerTick, TickConfig};
use hexapod_recording::recording::{RecordedRun, RecordingError};
use hexapod_servo::{ServoParams, ServoTick};
use hexapod_vehicle::Vehicle;

/// A recording's inputs and outputs.
pub struct Recording {
    vehicle: Vehicle,
    dt_s: f64,
    /// By (seq, tick): a restarted link counts its seq from 1 again, so a seq alone is not
    /// one message; with the tick it is.
    feedback: BTreeMap<(u64, u64), Feedback>,
    /// By seq, every Command of it (a restarted input reuses seqs; the one at or just before
    /// a plan's tick is the one the plan used).
    command: BTreeMap<u64, Vec<Command>>,
    plans: Vec<Plan>,
    /// By (plan seq, tick), as the feedback.
    joints: BTreeMap<(u64, u64), Joints>,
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
}

impl ReplayReport {
    /// The report of a check of `file` that took `wall_s`.
    pub fn new(file: &Path, how: How, check: CheckReport, wall_s: f64) -> ReplayReport {
        ReplayReport {
            file: file.display().to_string(),
            identical: check.divergence.is_none(),
            how,
            ticks: check.ticks,
            joints: check.joints,
            wall_s,
            divergence: check.divergence,
        }
    }
}

impl std::fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.divergence {
            Some(d) => writeln!(
                f,
                "{}: diverged at tick {}, topic {}, field {}: recorded {}, replayed {}",
                self.file, d.tick, d.topic, d.field, d.recorded, d.replayed
            ),
            None => writeln!(
                f,
                "{}: {} plans and {} joints replayed ({}), identical ({:.0} ticks/s)",
                self.file,
                self.ticks,
                self.joints,
                match self.how {
                    How::Check => "check",
                    How::Graph => "graph",
                },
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
        let vehicle = Vehicle::from_toml_str(
            &run.attachment_text("vehicle.toml")?,
            "recorded vehicle.toml",
        )
        .map_err(|e| run.content(e.to_string()))?;
        let rec = Recording {
            vehicle,
            dt_s: run.dt_s()?,
            feedback: run
                .feedback()
                .map(|f| ((f.stamp.seq, f.stamp.tick), f))
                .collect(),
            command: run.commands().fold(BTreeMap::new(), |mut m, c| {
                m.entry(c.stamp.seq).or_insert_with(Vec::new).push(c);
                m
            }),
            plans: run.plans().collect(),
            joints: run
                .joints()
                .map(|j| ((j.plan_seq, j.stamp.tick), j))
                .collect(),
        };
        // Every topic a replay compares or feeds must be there: a recording without its
        // joints would otherwise "replay identically" with nothing compared.
        for (topic, missing) in [
            (topics::PLAN.name(), rec.plans.is_empty()),
            (topics::FEEDBACK.name(), rec.feedback.is_empty()),
            (topics::COMMAND.name(), rec.command.is_empty()),
            (topics::JOINTS.name(), rec.joints.is_empty()),
        ] {
            if missing {
                return Err(run.content(format!(
                    "no {topic} messages: a replay needs the plan, feedback, command and joints topics"
                )));
            }
        }
        Ok(rec)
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

    /// The recorded Feedback a plan of `tick` named by `seq`.
    pub fn feedback(&self, seq: u64, tick: u64) -> Option<&Feedback> {
        self.feedback.get(&(seq, tick))
    }

    /// The recorded Command a plan of `tick` named by `seq`: of the Commands with that seq
    /// (one per run of the input), the latest at or before the tick.
    pub fn command(&self, seq: u64, tick: u64) -> Option<&Command> {
        self.command
            .get(&seq)?
            .iter()
            .filter(|c| c.stamp.tick <= tick)
            .max_by_key(|c| c.stamp.tick)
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

    /// Replays every plan and joints through today's libraries and compares: the recorded
    /// Command and Feedback of each plan go through the planner's and the servo's service ticks
    /// (the structs the processes run), in lockstep.
    pub fn check(&self) -> Result<CheckReport, String> {
        let config = TickConfig {
            dt_s: self.dt_s,
            lockstep: true,
            grace_s: 0.0,
        };
        let fresh_planner = || PlannerTick::new(Planner::new(self.vehicle.clone()), config);
        let fresh_servo = || ServoTick::new(self.vehicle.clone(), ServoParams::default());
        let (mut planner, mut servo) = (fresh_planner(), fresh_servo());
        let (mut last_plan_seq, mut last_joints_seq) = (0u64, 0u64);
        let mut report = CheckReport {
            ticks: 0,
            joints: 0,
            divergence: None,
        };
        for recorded in &self.plans {
            let tick = recorded.stamp.tick;
            // A seq that does not grow is a restarted planner: so is the replay's.
            if recorded.stamp.seq <= last_plan_seq {
                planner = fresh_planner();
            }
            last_plan_seq = recorded.stamp.seq;
            let fb = self.feedback(recorded.feedback_seq, tick).ok_or(format!(
                "tick {tick}: its feedback (seq {}) is not in the recording",
                recorded.feedback_seq
            ))?;
            let cmd = self.command(recorded.command_seq, tick);
            let flags = StampFlags(recorded.stamp.flags);
            let mut replayed = if flags.contains(StampFlags::NO_FRESH_COMMAND) {
                // The real-time fallback: the kept Command, or Halt, as the flags say.
                if let Some(c) = cmd {
                    planner.command(*c, 0);
                }
                planner.replay_fallback(fb, cmd, recorded.command_seq, flags)
            } else {
                let cmd = cmd.ok_or(format!(
                    "tick {tick}: its command (seq {}) is not in the recording",
                    recorded.command_seq
                ))?;
                planner.command(*cmd, 0);
                match planner.step(fb, 0, 0) {
                    Decision::Plan(p) => *p,
                    Decision::WaitForCommand(_) => {
                        return Err(format!(
                            "tick {tick}: its command (seq {}) is for tick {}",
                            recorded.command_seq, cmd.stamp.tick
                        ));
                    }
                }
            };
            // Seq, source and send time are the publisher's.
            replayed.stamp = recorded.stamp;
            report.ticks += 1;
            if let Some(d) = first_difference(tick, topics::PLAN.name(), recorded, &replayed) {
                report.divergence = Some(d);
                return Ok(report);
            }
            if let Some(j) = self.joints_of_plan(recorded.stamp.seq, tick) {
                if j.stamp.seq <= last_joints_seq {
                    servo = fresh_servo();
                }
                last_joints_seq = j.stamp.seq;
                servo.feedback(*self.feedback_of_joints(j).unwrap_or(fb));
                let Some(mut again) = servo.joints(&replayed) else {
                    return Err(format!(
                        "tick {tick}: the servo found no feedback for its plan"
                    ));
                };
                again.stamp = j.stamp;
                report.joints += 1;
                if let Some(d) = first_difference(tick, topics::JOINTS.name(), j, &again) {
                    report.divergence = Some(d);
                    return Ok(report);
                }
            }
        }
        Ok(report)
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
