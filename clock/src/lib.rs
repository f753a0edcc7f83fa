//! How a run's time passes: one value, [`Clock`], set once for the run by the launcher and
//! handed to every service, which asks it questions instead of branching on a flag.
//!
//! A run is paced one of two ways ([`Pace`]):
//! * **lockstep**: a tick happens when all its inputs are there, however long that takes.
//!   Nothing falls back on time, so the same inputs give the same bits (tests, gait-bench,
//!   replay, the golden recordings);
//! * **real time**: the vehicle's clock makes the ticks, every period; an input later than its
//!   allowance is done without (the planner's grace fallback), and a service that falls behind
//!   does only the newest ticks.
//!
//! The clock never reads the time: callers pass "now" in (CLOCK_MONOTONIC in the process shells,
//! the recording's stamps in replay), so the libraries stay deterministic.

use std::time::Duration;

/// How the ticks of a run are paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pace {
    /// A tick happens when its inputs are there: reproducible bit for bit.
    Lockstep,
    /// The vehicle's clock makes a tick every period; late inputs are done without.
    RealTime,
}

impl Pace {
    /// The name a recording's metadata and the profile use (`lockstep`, `real-time`).
    pub const fn name(self) -> &'static str {
        match self {
            Pace::Lockstep => "lockstep",
            Pace::RealTime => "real-time",
        }
    }
}

/// Whether to wait on for an input that has not come, or go on without it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputWait {
    /// Wait until it comes, however long (`None`), or this long at most.
    Until(Option<Duration>),
    /// Its allowance is over: go on without it.
    Over,
}

/// A run's time: its tick period and its pace. As configuration (`[clock]` of a service's
/// file) it is `period_s` and `pace`; a period that is not a positive number is refused.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "ClockFields")]
pub struct Clock {
    period_s: f64,
    pace: Pace,
}

/// A clock as its configuration reads, before its period is checked.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ClockFields {
    period_s: f64,
    pace: Pace,
}

/// A tick period that is not one.
#[derive(Debug, PartialEq)]
pub struct BadPeriod(pub f64);

impl std::fmt::Display for BadPeriod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "period_s = {} is not a tick period in seconds", self.0)
    }
}

impl std::error::Error for BadPeriod {}

impl TryFrom<ClockFields> for Clock {
    type Error = BadPeriod;
    fn try_from(c: ClockFields) -> Result<Clock, BadPeriod> {
        if c.period_s.is_finite() && c.period_s > 0.0 {
            Ok(Clock::new(c.period_s, c.pace))
        } else {
            Err(BadPeriod(c.period_s))
        }
    }
}

/// A tick in a configuration: a whole number, which TOML holds up to `i64::MAX`; a tick past
/// that (`u64::MAX`, "no end") is written as its digits (`#[serde(with = "tick_field")]`).
pub mod tick_field {
    use serde::{Deserialize, Deserializer, Serializer};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Tick {
        Number(u64),
        Digits(String),
    }

    /// Writes `tick` as a number, or as its digits past `i64::MAX`.
    pub fn serialize<S: Serializer>(tick: &Option<u64>, s: S) -> Result<S::Ok, S::Error> {
        match tick {
            Some(t) if i64::try_from(*t).is_ok() => s.serialize_some(t),
            Some(t) => s.serialize_some(&t.to_string()),
            None => s.serialize_none(),
        }
    }

    /// Reads a tick as a number or as its digits.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
        match Option::<Tick>::deserialize(d)? {
            Some(Tick::Number(n)) => Ok(Some(n)),
            Some(Tick::Digits(s)) => s.parse().map(Some).map_err(serde::de::Error::custom),
            None => Ok(None),
        }
    }
}

/// The tick period of a run that does not say one, s (100 Hz).
pub const DEFAULT_PERIOD_S: f64 = 0.01;

/// How long a service that waits on its inputs sleeps at most before it looks again whether it
/// is asked to stop, when the run's clock does not wake it every period.
pub const IDLE_WAKE: Duration = Duration::from_millis(200);

impl Clock {
    /// A clock of period `period_s` (s) and pace `pace`.
    pub const fn new(period_s: f64, pace: Pace) -> Clock {
        Clock { period_s, pace }
    }

    /// The tick period, s.
    pub const fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The tick period, ns.
    pub fn period_ns(&self) -> u64 {
        (self.period_s * 1e9).round() as u64
    }

    /// The pace.
    pub const fn pace(&self) -> Pace {
        self.pace
    }

    /// Whether ticks are made by time (real time) rather than by the arrival of their inputs.
    pub const fn ticks_by_time(&self) -> bool {
        matches!(self.pace, Pace::RealTime)
    }

    /// An input of this tick has been waited for `waited_ns`; it is allowed `allowance_ns`
    /// after its tick's other inputs. Lockstep waits as long as it takes; real time waits out
    /// the allowance and then goes on without it.
    pub fn input_wait(&self, waited_ns: u64, allowance_ns: u64) -> InputWait {
        match self.pace {
            Pace::Lockstep => InputWait::Until(None),
            Pace::RealTime if waited_ns < allowance_ns => {
                InputWait::Until(Some(Duration::from_nanos(allowance_ns - waited_ns)))
            }
            Pace::RealTime => InputWait::Over,
        }
    }

    /// Of the ticks a service finds waiting, how many behind the newest are still done: all of
    /// them in lockstep (`None`), `realtime_backlog` in real time (the rest are history no
    /// vehicle waits for any more).
    pub const fn backlog(&self, realtime_backlog: u64) -> Option<u64> {
        match self.pace {
            Pace::Lockstep => None,
            Pace::RealTime => Some(realtime_backlog),
        }
    }

    /// How long a service waiting on its trigger sleeps before it looks around (a stop, a
    /// silent line): every period in real time, [`IDLE_WAKE`] in lockstep, where only inputs
    /// make ticks.
    pub fn wake_every(&self) -> Duration {
        match self.pace {
            Pace::Lockstep => IDLE_WAKE,
            Pace::RealTime => Duration::from_secs_f64(self.period_s),
        }
    }

    /// A deadline measured by the clock (`duration`), or by counting attempts in lockstep
    /// (`attempts`), which never reads the time: whether it has passed after `attempts_made`
    /// attempts taking `elapsed`.
    pub fn passed(
        &self,
        elapsed: Duration,
        duration: Duration,
        attempts_made: u64,
        attempts: u64,
    ) -> bool {
        attempts_made >= attempts || (self.ticks_by_time() && elapsed >= duration)
    }
}

/// The step schedule of a vehicle: in real time a step is due every period (and one that falls
/// far behind starts again from now); in lockstep the vehicle steps when it is driven, never by
/// the clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSchedule {
    clock: Clock,
    next_step_ns: u64,
}

/// How far behind its clock a real-time vehicle may fall and still catch up, s.
pub const CATCH_UP_S: f64 = 0.05;

impl StepSchedule {
    /// A schedule on `clock`, not started.
    pub const fn new(clock: Clock) -> StepSchedule {
        StepSchedule {
            clock,
            next_step_ns: 0,
        }
    }

    /// The clock.
    pub const fn clock(&self) -> &Clock {
        &self.clock
    }

    /// Starts at `now_ns`: the first step is due a period later.
    pub fn start(&mut self, now_ns: u64) {
        self.next_step_ns = now_ns + self.clock.period_ns();
    }

    /// How long a wait for input may last at `now_ns`, at most `longest`: until the next step
    /// when one is due by time, else `longest`.
    pub fn wait_at(&self, now_ns: u64, longest: Duration, stepping: bool) -> Duration {
        if self.clock.ticks_by_time() && stepping {
            Duration::from_nanos(self.next_step_ns.saturating_sub(now_ns)).min(longest)
        } else {
            longest
        }
    }

    /// Whether a step by time is due at `now_ns`; if so, the next one is scheduled.
    pub fn due(&mut self, now_ns: u64) -> bool {
        if !self.clock.ticks_by_time() || now_ns < self.next_step_ns {
            return false;
        }
        self.next_step_ns = next_step_ns(self.next_step_ns, now_ns, self.clock.period_ns());
        true
    }
}

/// When a real-time vehicle that stepped at `now_ns`, due at `due_ns`, steps next. A vehicle a
/// little behind (a busy core) catches up a period at a time. One paused for longer than
/// [`CATCH_UP_S`] (a stopped process, a paused machine) does not race through the time it
/// missed, a burst of hundreds of ticks no control path could follow: its world was paused with
/// it, and its clock starts again from now.
pub fn next_step_ns(due_ns: u64, now_ns: u64, period_ns: u64) -> u64 {
    let next = due_ns + period_ns;
    if now_ns.saturating_sub(next) as f64 > CATCH_UP_S * 1e9 {
        now_ns + period_ns
    } else {
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Section {
        clock: Clock,
        #[serde(default, with = "tick_field", skip_serializing_if = "Option::is_none")]
        end_tick: Option<u64>,
    }

    #[test]
    fn a_clock_and_a_tick_past_i64_go_through_a_configuration_file_unchanged() {
        for (clock, end_tick) in [
            (Clock::new(0.001, Pace::Lockstep), Some(u64::MAX)),
            (Clock::new(0.01, Pace::RealTime), Some(42)),
            (Clock::new(0.01, Pace::RealTime), None),
        ] {
            let s = Section { clock, end_tick };
            let text = toml::to_string(&s).unwrap();
            assert_eq!(toml::from_str::<Section>(&text).unwrap(), s, "{text}");
        }
        let text = toml::to_string(&Section {
            clock: Clock::new(0.01, Pace::RealTime),
            end_tick: None,
        })
        .unwrap();
        assert!(text.contains("pace = \"real-time\""), "{text}");
        for bad in ["0.0", "-1.0", "nan", "inf"] {
            let e = toml::from_str::<Section>(&format!(
                "[clock]\nperiod_s = {bad}\npace = \"lockstep\"\n"
            ))
            .unwrap_err();
            assert!(e.to_string().contains("not a tick period"), "{e}");
        }
        assert!(toml::from_str::<Section>("[clock]\nperiod_s = 0.01\npace = \"fast\"\n").is_err());
    }

    #[test]
    fn lockstep_waits_for_every_input_and_real_time_only_for_its_allowance() {
        let lockstep = Clock::new(0.01, Pace::Lockstep);
        let real_time = Clock::new(0.01, Pace::RealTime);
        assert_eq!(
            lockstep.input_wait(10_000 * MS, 5 * MS),
            InputWait::Until(None)
        );
        assert_eq!(
            real_time.input_wait(2 * MS, 5 * MS),
            InputWait::Until(Some(Duration::from_millis(3)))
        );
        assert_eq!(real_time.input_wait(5 * MS, 5 * MS), InputWait::Over);
        assert_eq!(lockstep.backlog(2), None);
        assert_eq!(real_time.backlog(2), Some(2));
        assert_eq!(lockstep.wake_every(), IDLE_WAKE);
        assert_eq!(real_time.wake_every(), Duration::from_millis(10));
    }

    #[test]
    fn a_deadline_counts_attempts_in_lockstep_and_time_in_real_time() {
        let lockstep = Clock::new(0.01, Pace::Lockstep);
        let real_time = Clock::new(0.01, Pace::RealTime);
        let long = Duration::from_secs(60);
        let short = Duration::from_millis(1);
        assert!(
            !lockstep.passed(long, short, 3, 10),
            "lockstep never reads the time"
        );
        assert!(lockstep.passed(Duration::ZERO, short, 10, 10));
        assert!(real_time.passed(long, short, 3, 10));
    }

    #[test]
    fn a_vehicle_steps_by_time_only_in_real_time_and_never_races_after_a_pause() {
        let mut lockstep = StepSchedule::new(Clock::new(0.01, Pace::Lockstep));
        lockstep.start(0);
        assert!(!lockstep.due(1_000 * MS), "lockstep steps when driven");
        assert_eq!(
            lockstep.wait_at(0, Duration::from_millis(10), true),
            Duration::from_millis(10)
        );
        let mut rt = StepSchedule::new(Clock::new(0.01, Pace::RealTime));
        rt.start(100 * MS);
        assert_eq!(
            rt.wait_at(104 * MS, Duration::from_millis(10), true),
            Duration::from_millis(6)
        );
        assert!(!rt.due(109 * MS));
        assert!(rt.due(110 * MS));
        // Paused 30 s: the next step is a period after now, not 3000 missed ones.
        assert!(rt.due(30_110 * MS));
        assert!(!rt.due(30_115 * MS));
        assert!(rt.due(30_120 * MS));
        assert_eq!(next_step_ns(100 * MS, 100 * MS, 10 * MS), 110 * MS);
        assert_eq!(next_step_ns(100 * MS, 140 * MS, 10 * MS), 110 * MS);
        assert_eq!(next_step_ns(100 * MS, 30_100 * MS, 10 * MS), 30_110 * MS);
    }
}
