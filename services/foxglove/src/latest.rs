//! The newest tick the 3D view can draw: the newest plan, with the feedback it was planned
//! from (by seq) and the simulator's truth of the same tick. The three arrive on their own
//! topics in any order; a short history of each is kept until the plan's partners are in.

use std::collections::VecDeque;

use hexapod_ipc_types::{Feedback, Plan, Truth};

/// Samples kept per topic while waiting for a plan's partners.
const HISTORY: usize = 64;

/// The newest plan and its partners.
#[derive(Debug, Default)]
pub struct Latest {
    plan: Option<Plan>,
    feedback: VecDeque<Feedback>,
    truth: VecDeque<Truth>,
    drawn_tick: Option<u64>,
}

fn keep<T>(q: &mut VecDeque<T>, x: T) {
    if q.len() == HISTORY {
        q.pop_front();
    }
    q.push_back(x);
}

impl Latest {
    /// A plan came.
    pub fn plan(&mut self, p: Plan) {
        self.plan = Some(p);
    }

    /// A feedback came.
    pub fn feedback(&mut self, f: Feedback) {
        keep(&mut self.feedback, f);
    }

    /// A truth came.
    pub fn truth(&mut self, t: Truth) {
        keep(&mut self.truth, t);
    }

    /// The newest plan not drawn yet, with its feedback and (if the simulator runs, `with_truth`)
    /// its truth; none while a partner is missing.
    pub fn take(&mut self, with_truth: bool) -> Option<(Plan, Feedback, Option<Truth>)> {
        let p = self.plan?;
        if self.drawn_tick == Some(p.stamp.tick) {
            return None;
        }
        let f = *self
            .feedback
            .iter()
            .rev()
            .find(|f| f.stamp.seq == p.feedback_seq)?;
        let t = self
            .truth
            .iter()
            .rev()
            .find(|t| t.stamp.tick == p.stamp.tick)
            .copied();
        if with_truth && t.is_none() {
            return None;
        }
        self.drawn_tick = Some(p.stamp.tick);
        Some((p, f, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_ipc_types::Stamp;

    fn stamp(tick: u64, seq: u64) -> Stamp {
        Stamp {
            tick,
            seq,
            ..Stamp::default()
        }
    }

    #[test]
    fn a_plan_is_drawn_once_its_feedback_and_truth_are_in() {
        let mut l = Latest::default();
        l.plan(Plan {
            stamp: stamp(7, 7),
            feedback_seq: 3,
            ..Plan::default()
        });
        assert!(l.take(true).is_none(), "nothing yet");
        l.feedback(Feedback {
            stamp: stamp(7, 3),
            ..Feedback::default()
        });
        assert!(l.take(true).is_none(), "no truth yet");
        assert!(
            l.take(false).is_some(),
            "without a simulator the feedback is enough"
        );
        l.plan(Plan {
            stamp: stamp(8, 8),
            feedback_seq: 3,
            ..Plan::default()
        });
        l.truth(Truth {
            stamp: stamp(8, 1),
            ..Truth::default()
        });
        let (p, f, t) = l.take(true).unwrap();
        assert_eq!(
            (p.stamp.tick, f.stamp.seq, t.map(|t| t.stamp.tick)),
            (8, 3, Some(8))
        );
        assert!(l.take(true).is_none(), "drawn once");
    }
}
