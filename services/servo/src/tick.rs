//! The servo's service tick: each Plan is served with exactly the Feedback it was made from.
//!
//! Two Feedback may arrive before a Plan (a vehicle catching up), so the last few are kept and
//! the Plan's `feedback_seq` picks one; a Plan whose Feedback is gone (older than the window, or
//! from before a restart) is skipped rather than served with the wrong joints. The process
//! (`hexapod-servo`) and `hexapod replay --check` both drive this struct.

use std::collections::VecDeque;

use hexapod_ipc_types as msg;
use hexapod_vehicle::Vehicle;

use crate::{ServoOutput, ServoParams, ipc, servo};

/// Feedback kept to match plans against.
pub const RECENT_FEEDBACK: usize = 16;

/// The Jacobian servo and its window of recent Feedback.
#[derive(Clone)]
pub struct ServoTick {
    vehicle: Vehicle,
    params: ServoParams,
    recent: VecDeque<msg::Feedback>,
    /// The last output made, as the servo made it (before it was written as Joints).
    made: Option<ServoOutput>,
}

/// Why a servo checkpoint could not be restored.
#[derive(Debug, thiserror::Error)]
pub enum ServoCheckpointError {
    /// It ends before its last Feedback.
    #[error("servo checkpoint truncated")]
    Truncated,
    /// It keeps more Feedback than the servo's window.
    #[error("servo checkpoint: {count} feedback kept, more than the window of {RECENT_FEEDBACK}")]
    TooMany {
        /// The Feedback it says it keeps.
        count: usize,
    },
    /// A kept Feedback does not decode.
    #[error("servo checkpoint: {0}")]
    Feedback(#[source] msg::cdr::CdrError),
}

impl ServoTick {
    /// A servo tick for `vehicle`.
    pub fn new(vehicle: Vehicle, params: ServoParams) -> ServoTick {
        ServoTick {
            vehicle,
            params,
            recent: VecDeque::with_capacity(RECENT_FEEDBACK),
            made: None,
        }
    }

    /// The window of Feedback, saved for a checkpoint: each as its CDR bytes, oldest first,
    /// behind their count (`u32`, little-endian) and each one's length.
    pub fn save(&self) -> Vec<u8> {
        use msg::RosMessage as _;
        let mut out = (self.recent.len() as u32).to_le_bytes().to_vec();
        for f in &self.recent {
            let b = f.to_cdr();
            out.extend((b.len() as u32).to_le_bytes());
            out.extend(b);
        }
        out
    }

    /// A servo tick resumed from [`ServoTick::save`]'s bytes.
    pub fn restore(
        vehicle: Vehicle,
        params: ServoParams,
        bytes: &[u8],
    ) -> Result<ServoTick, ServoCheckpointError> {
        use msg::RosMessage as _;
        let mut tick = ServoTick::new(vehicle, params);
        let mut rest = bytes;
        let mut take = |n: usize| -> Result<&[u8], ServoCheckpointError> {
            if rest.len() < n {
                return Err(ServoCheckpointError::Truncated);
            }
            let (a, b) = rest.split_at(n);
            rest = b;
            Ok(a)
        };
        let word = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        let count = word(take(4)?);
        if count > RECENT_FEEDBACK {
            return Err(ServoCheckpointError::TooMany { count });
        }
        for _ in 0..count {
            let len = word(take(4)?);
            let f = msg::Feedback::from_cdr(take(len)?).map_err(ServoCheckpointError::Feedback)?;
            tick.feedback(f);
        }
        Ok(tick)
    }

    /// The last output made, as the servo made it (the closed-loop harness judges it).
    pub fn last_output(&self) -> Option<ServoOutput> {
        self.made
    }

    /// A Feedback arrived.
    pub fn feedback(&mut self, feedback: msg::Feedback) {
        if self.recent.len() == RECENT_FEEDBACK {
            self.recent.pop_front();
        }
        self.recent.push_back(feedback);
    }

    /// The Joints of `plan` (stamped with the plan's tick; seq, source and send time are the
    /// publisher's), or `None` if its Feedback is not in the window.
    pub fn joints(&mut self, plan: &msg::Plan) -> Option<msg::Joints> {
        let mut j = msg::Joints::default();
        self.joints_into(plan, &mut j).then_some(j)
    }

    /// As [`ServoTick::joints`], written into `j` (the publisher's loaned sample); false, and
    /// `j` untouched, if the plan's Feedback is not in the window.
    pub fn joints_into(&mut self, plan: &msg::Plan, j: &mut msg::Joints) -> bool {
        let Some(fb) = self
            .recent
            .iter()
            .rev()
            .find(|f| f.stamp.seq == plan.feedback_seq)
        else {
            return false;
        };
        // A tipped vehicle's drives stop (zero drive; a servo bus holds where it is).
        let enabled = !msg::Warnings(plan.warnings).has(msg::Warnings::TIPPED);
        let out = servo(
            &self.vehicle,
            &self.params,
            &ipc::joint_positions(fb),
            &ipc::targets(plan),
            enabled,
        );
        let stamp = msg::Stamp {
            tick: plan.stamp.tick,
            ..msg::Stamp::default()
        };
        ipc::write_joints(j, &out, stamp, plan.stamp.seq, fb.stamp.seq, enabled);
        self.made = Some(out);
        true
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use hexapod_vehicle::bundled_vehicles_dir;

    fn servo_tick() -> ServoTick {
        let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
        ServoTick::new(v, ServoParams::default())
    }

    fn feedback(seq: u64) -> msg::Feedback {
        msg::Feedback {
            stamp: msg::Stamp {
                tick: seq,
                seq,
                ..msg::Stamp::default()
            },
            ..msg::Feedback::default()
        }
    }

    fn plan(tick: u64, seq: u64, feedback_seq: u64) -> msg::Plan {
        msg::Plan {
            stamp: msg::Stamp {
                tick,
                seq,
                ..msg::Stamp::default()
            },
            feedback_seq,
            ..msg::Plan::default()
        }
    }

    #[test]
    fn a_plan_is_served_with_the_feedback_it_was_made_from() {
        let mut s = servo_tick();
        s.feedback(feedback(3));
        s.feedback(feedback(4));
        let j = s.joints(&plan(3, 30, 3)).unwrap();
        assert_eq!((j.stamp.tick, j.plan_seq, j.feedback_seq), (3, 30, 3));
        assert_eq!(j.enabled, 1);
    }

    #[test]
    fn a_plan_whose_feedback_left_the_window_is_skipped() {
        let mut s = servo_tick();
        for k in 1..=(RECENT_FEEDBACK as u64 + 1) {
            s.feedback(feedback(k));
        }
        assert!(s.joints(&plan(1, 1, 1)).is_none());
        assert!(s.joints(&plan(2, 2, 2)).is_some());
        // A restarted link begins its seqs again: a plan of an unknown seq is not served.
        assert!(s.joints(&plan(9, 9, 999)).is_none());
    }
}
