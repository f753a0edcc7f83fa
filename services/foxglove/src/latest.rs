//! The ticks the 3D view can draw: each plan with the feedback it was planned from (by seq) and
//! the simulator's truth of the same tick. The three arrive on their own topics in any order; a
//! short history of each is kept until a plan's partners are in (a plan whose partners never
//! come is dropped when the history is full).

use std::collections::VecDeque;

use hexapod_ipc_types::{Feedback, Plan, Truth};

/// Samples kept per topic while waiting for a plan's partners.
const HISTORY: usize = 64;

/// The newest plan and its partners.
#[derive(Debug, Default)]
pub struct Latest {
    plans: VecDeque<Plan>,
    feedback: VecDeque<Feedback>,
    truth: VecDeque<Truth>,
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
        keep(&mut self.plans, p);
    }

    /// A feedback came.
    pub fn feedback(&mut self, f: Feedback) {
        keep(&mut self.feedback, f);
    }

    /// A truth came.
    pub fn truth(&mut self, t: Truth) {
        keep(&mut self.truth, t);
    }

    /// The plans whose partners are in, oldest first, each with its feedback and (if the
    /// simulator runs, `with_truth`) its truth; a plan waits while a partner is missing.
    pub fn ready(&mut self, with_truth: bool) -> Vec<(Plan, Feedback, Option<Truth>)> {
        let mut out = Vec::new();
        while let Some(p) = self.plans.front().copied() {
            let f = self
                .feedback
                .iter()
                .rev()
                .find(|f| f.stamp.seq == p.feedback_seq);
            let t = self
                .truth
                .iter()
                .rev()
                .find(|t| t.stamp.tick == p.stamp.tick);
            match (f, t) {
                (Some(f), t) if t.is_some() || !with_truth => out.push((p, *f, t.copied())),
                _ => break,
            }
            self.plans.pop_front();
        }
        out
    }

    /// The newest plan whose partners are in (the older ones ready are passed over).
    pub fn take(&mut self, with_truth: bool) -> Option<(Plan, Feedback, Option<Truth>)> {
        self.ready(with_truth).pop()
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
        // In order, each once its partners are in.
        for tick in 10..13 {
            l.plan(Plan {
                stamp: stamp(tick, tick),
                feedback_seq: tick,
                ..Plan::default()
            });
            l.feedback(Feedback {
                stamp: stamp(tick, tick),
                ..Feedback::default()
            });
        }
        assert!(l.ready(true).is_empty());
        for tick in 10..12 {
            l.truth(Truth {
                stamp: stamp(tick, tick),
                ..Truth::default()
            });
        }
        let ready: Vec<u64> = l.ready(true).iter().map(|(p, _, _)| p.stamp.tick).collect();
        assert_eq!(ready, [10, 11], "12 waits for its truth");
    }
}
