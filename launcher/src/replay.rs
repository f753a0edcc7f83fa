//! `hexapod replay FILE --check`: a recording is a test. The recorded Feedback and Command of
//! every tick (matched by the seqs each Plan recorded) go through today's planner and servo
//! libraries in one process; every field of every replayed Plan and Joints must equal the
//! recording, or the first divergence is named: tick, topic, field path, both values.

use std::collections::BTreeMap;
use std::path::Path;

use hexapod_ipc_types::{Command, Feedback, Joints, Plan, RosMessage};
use hexapod_planner::Planner;
use hexapod_servo::{ServoParams, servo};
use hexapod_vehicle::Vehicle;

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Unreadable, truncated or corrupt.
    #[error("recording {path}: {detail}")]
    Read {
        /// The file.
        path: String,
        /// What went wrong.
        detail: String,
    },
    /// Readable, but not a replayable run.
    #[error("recording {path}: {detail}")]
    Content {
        /// The file.
        path: String,
        /// What is missing or unsupported.
        detail: String,
    },
}

/// A recording's inputs and outputs.
pub struct Recording {
    vehicle: Vehicle,
    dt_s: f64,
    feedback: BTreeMap<u64, Feedback>,
    command: BTreeMap<u64, Command>,
    plans: Vec<Plan>,
    joints: BTreeMap<u64, Joints>,
}

/// The first difference found.
#[derive(Clone, Debug, PartialEq)]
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

impl Recording {
    /// Reads a recording of `hexapod run`.
    pub fn load(path: &Path) -> Result<Recording, ReplayError> {
        let shown = path.display().to_string();
        let read = |detail: String| ReplayError::Read {
            path: shown.clone(),
            detail,
        };
        let content = |detail: String| ReplayError::Content {
            path: shown.clone(),
            detail,
        };
        let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
        let summary = mcap::Summary::read(&bytes).map_err(|e| read(e.to_string()))?;
        let summary =
            summary.ok_or_else(|| read("no summary (truncated? try `hexapod recover`)".into()))?;
        let vehicle_toml = mcap::read::attachment(
            &bytes,
            summary
                .attachment_indexes
                .iter()
                .find(|a| a.name == "vehicle.toml")
                .ok_or_else(|| content("no vehicle.toml attachment".into()))?,
        )
        .map_err(|e| read(e.to_string()))?;
        let vehicle = Vehicle::from_toml_str(
            &String::from_utf8_lossy(&vehicle_toml.data),
            "recorded vehicle.toml",
        )
        .map_err(|e| content(e.to_string()))?;
        let dt_s = summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "run")
            .and_then(|m| mcap::read::metadata(&bytes, m).ok())
            .and_then(|m| m.metadata.get("dt_s").and_then(|v| v.parse().ok()))
            .ok_or_else(|| content("no run metadata with dt_s".into()))?;
        let mut rec = Recording {
            vehicle,
            dt_s,
            feedback: BTreeMap::new(),
            command: BTreeMap::new(),
            plans: Vec::new(),
            joints: BTreeMap::new(),
        };
        for m in mcap::MessageStream::new(&bytes).map_err(|e| read(e.to_string()))? {
            let m = m.map_err(|e| read(e.to_string()))?;
            let bad = |e: hexapod_ipc_types::cdr::CdrError| {
                read(format!("{} message: {e}", m.channel.topic))
            };
            match m.channel.topic.as_str() {
                "feedback" => {
                    let f = Feedback::from_cdr(&m.data).map_err(bad)?;
                    rec.feedback.insert(f.stamp.seq, f);
                }
                "command" => {
                    let c = Command::from_cdr(&m.data).map_err(bad)?;
                    rec.command.insert(c.stamp.seq, c);
                }
                "plan" => rec.plans.push(Plan::from_cdr(&m.data).map_err(bad)?),
                "joints" => {
                    let j = Joints::from_cdr(&m.data).map_err(bad)?;
                    rec.joints.insert(j.plan_seq, j);
                }
                _ => {}
            }
        }
        if rec.plans.is_empty() {
            return Err(content("no plans to replay".into()));
        }
        Ok(rec)
    }

    /// Replays every plan and joints through today's libraries and compares.
    pub fn check(&self) -> Result<CheckReport, String> {
        let mut planner = Planner::new(self.vehicle.clone());
        let params = ServoParams::default();
        let mut report = CheckReport {
            ticks: 0,
            joints: 0,
            divergence: None,
        };
        for recorded in &self.plans {
            let tick = recorded.stamp.tick;
            if recorded.stamp.flags != 0 {
                return Err(format!(
                    "the plan of tick {tick} was made without a fresh command (a real-time fallback); it cannot be replayed"
                ));
            }
            let fb = self.feedback.get(&recorded.feedback_seq).ok_or(format!(
                "tick {tick}: its feedback (seq {}) is not in the recording",
                recorded.feedback_seq
            ))?;
            let cmd = self.command.get(&recorded.command_seq).ok_or(format!(
                "tick {tick}: its command (seq {}) is not in the recording",
                recorded.command_seq
            ))?;
            let plan = planner.step(
                &hexapod_planner::ipc::measured(fb),
                &hexapod_planner::ipc::command(cmd),
                self.dt_s,
            );
            let replayed = hexapod_planner::ipc::plan(
                &plan,
                recorded.stamp,
                recorded.command_seq,
                recorded.feedback_seq,
            );
            report.ticks += 1;
            if let Some(d) = first_difference(tick, "plan", recorded, &replayed) {
                report.divergence = Some(d);
                return Ok(report);
            }
            if let Some(j) = self.joints.get(&recorded.stamp.seq) {
                let jfb = self.feedback.get(&j.feedback_seq).unwrap_or(fb);
                let out = servo(
                    &self.vehicle,
                    &params,
                    &hexapod_servo::ipc::joint_positions(jfb),
                    &hexapod_servo::ipc::targets(&replayed),
                    j.enabled != 0,
                );
                let again = hexapod_servo::ipc::joints(
                    &out,
                    j.stamp,
                    j.plan_seq,
                    j.feedback_seq,
                    j.enabled != 0,
                );
                report.joints += 1;
                if let Some(d) = first_difference(tick, "joints", j, &again) {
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
fn first_difference<M: RosMessage>(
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
