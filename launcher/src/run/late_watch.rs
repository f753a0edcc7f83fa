//! A control path that falls behind the vehicle: seen, named, and recorded once per episode.

use hexapod_ipc_types::{Event, EventKind, Source};

use crate::supervisor::event;

/// How far, s, the vehicle may run ahead of the last Joints before the control path is late.
const LATE_S: f64 = 0.2;

/// Real time: the control path is late when the vehicle is more than a limit of ticks ahead of
/// the last Joints (0.2 s, and at least a few ticks); it has recovered when it is within two.
/// Each change is one Event.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LateWatch {
    late_ticks: u64,
    /// The worst lag of the present late episode.
    late: Option<u64>,
}

impl LateWatch {
    pub(crate) fn new(dt_s: f64) -> LateWatch {
        LateWatch {
            late_ticks: ((LATE_S / dt_s).ceil() as u64).max(5),
            late: None,
        }
    }

    /// The Event the latest ticks call for, if any. `vehicle_tick` is the newest the vehicle
    /// is known to be at (its truth, when simulated; else its feedback).
    pub(crate) fn update(
        &mut self,
        tick_now: u64,
        vehicle_tick: u64,
        feedback_tick: u64,
        plan_tick: u64,
        joints_tick: u64,
    ) -> Option<Event> {
        let vehicle_tick = vehicle_tick.max(feedback_tick);
        let behind = vehicle_tick.saturating_sub(joints_tick);
        match self.late {
            None if behind > self.late_ticks => {
                // Which service stopped answering: no feedback, no plans, or only no joints
                // (each judged against the vehicle's tick, as the lateness itself is).
                let (service, name) =
                    if vehicle_tick.saturating_sub(feedback_tick) > self.late_ticks {
                        (Source::Link, "link")
                    } else if vehicle_tick.saturating_sub(plan_tick) > self.late_ticks {
                        (Source::Planner, "planner")
                    } else {
                        (Source::Servo, "servo")
                    };
                self.late = Some(behind);
                Some(event(
                    tick_now,
                    EventKind::ServiceLate,
                    service,
                    behind as i64,
                    &format!("{name} late: no joints for {behind} ticks"),
                ))
            }
            Some(worst) if behind <= 2 => {
                self.late = None;
                Some(event(
                    tick_now,
                    EventKind::ServiceRecovered,
                    Source::Launcher,
                    worst as i64,
                    "control path caught up",
                ))
            }
            Some(worst) => {
                self.late = Some(worst.max(behind));
                None
            }
            None => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_late_watch_raises_one_event_per_episode_and_names_the_stalled_service() {
        // 100 Hz: late past 20 ticks behind.
        let mut w = LateWatch::new(0.01);
        assert!(w.update(10, 10, 10, 10, 10).is_none());
        assert!(
            w.update(30, 30, 30, 30, 10).is_none(),
            "20 behind is not late yet"
        );
        // Plans keep coming, joints do not: the servo.
        let e = w.update(31, 31, 31, 31, 10).unwrap();
        assert_eq!(e.kind, EventKind::ServiceLate as u32);
        assert_eq!(e.service, Source::Servo as u32);
        assert_eq!(e.value, 21);
        // Still late, and worse: no second event.
        assert!(w.update(40, 40, 40, 40, 10).is_none());
        // Caught up: recovered, with the worst lag.
        let e = w.update(41, 41, 41, 41, 39).unwrap();
        assert_eq!(e.kind, EventKind::ServiceRecovered as u32);
        assert_eq!(e.value, 30);
        // No plans either: the planner.
        let e = w.update(80, 80, 80, 50, 50).unwrap();
        assert_eq!(e.service, Source::Planner as u32);
        // The vehicle's truth a few ticks ahead of its feedback while the planner stalls: still
        // the planner (each lag is judged against the same tick).
        let mut w = LateWatch::new(0.01);
        let e = w.update(31, 31, 28, 10, 10).unwrap();
        assert_eq!(e.service, Source::Planner as u32);
        // The vehicle goes on but no feedback comes: the link.
        let mut w = LateWatch::new(0.01);
        let e = w.update(90, 120, 90, 90, 90).unwrap();
        assert_eq!(e.service, Source::Link as u32);
    }
}
