//! The remote operator: a station on another computer, whose input arrives through the robot's
//! bridge as [`Remote`] samples at a steady rate. The safe stop is the robot's, not the
//! bridge's: when the newest sample is older than its deadline the input halts the vehicle
//! (Halt, the stick centred, `LINK LOST`), whatever the network or either bridge does, and the
//! vehicle does not move again until the operator re-arms it on purpose once the samples come
//! again: a mode key, or the deadman released and pressed again. A zenoh session reconnects by
//! itself when a link comes back; a robot that resumed walking then, on its own, would be
//! dangerous.
//!
//! Ages are counted in ticks from the sample's stamp (the newest Feedback tick the bridge had
//! seen when it passed the sample on), like a Teleop Twist's hold, so a recording replays the
//! same decisions. Before the first sample the station has not armed the vehicle either: a
//! robot that listens for a station holds Halt until one arms it.

use hexapod_ipc_types::{EventKind, Remote};

use crate::keyboard::{KeyAction, action};

/// Where the link to the remote operator is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// No sample yet: the vehicle holds Halt until the station arms it.
    Awaiting,
    /// The samples come and the operator has armed the vehicle: the remote input drives.
    Armed,
    /// The newest sample is older than the deadline: Halt.
    Lost {
        /// The tick the loss was declared.
        since_tick: u64,
    },
    /// Samples come again after a loss (or for the first time): Halt until re-armed.
    Returned {
        /// Whether a sample with the deadman released has come since (a press after it
        /// re-arms).
        released_since: bool,
    },
}

/// What the remote operator gives one tick's command.
#[derive(Clone, Debug, PartialEq)]
pub struct RemoteTick {
    /// The keys that arrived since the last tick, in order (each acted on once).
    pub keys: Vec<char>,
    /// The remote stick and deadman (`None`: no fresh sample, or none yet).
    pub stick: Option<([f64; 3], bool)>,
    /// Whether the command must be Halt with the stick centred (lost, or not re-armed).
    pub halted: bool,
    /// Events for the recording and the console: each kind and value.
    pub events: Vec<(EventKind, i64)>,
}

/// The remote operator's state across ticks.
#[derive(Clone, Debug)]
pub struct RemoteOperator {
    deadline_ticks: u64,
    dt_s: f64,
    state: LinkState,
    /// The newest sample passed on (by the station's counter).
    newest: Option<Remote>,
    /// The number of the newest key acted on.
    keys_done: u64,
    /// The deadman as last seen, for a press (released, then held) to re-arm.
    deadman_before: bool,
    /// Samples that came since the last tick.
    arrived: bool,
}

impl RemoteOperator {
    /// A remote operator whose samples may be at most `deadline_s` old, on a `dt_s` tick.
    pub fn new(deadline_s: f64, dt_s: f64) -> RemoteOperator {
        RemoteOperator {
            deadline_ticks: (deadline_s / dt_s).round().max(1.0) as u64,
            dt_s,
            state: LinkState::Awaiting,
            newest: None,
            keys_done: 0,
            deadman_before: false,
            arrived: false,
        }
    }

    /// The link's state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// A sample arrived. One older than the newest (by the station's counter, within the same
    /// station run) is ignored; a station that restarted counts from 1 again and is taken.
    pub fn arrive(&mut self, r: &Remote) {
        let newer = self
            .newest
            .is_none_or(|n| r.station_seq > n.station_seq || r.station_sent_ns > n.station_sent_ns);
        if newer {
            if self
                .newest
                .is_some_and(|n| r.newest_key < n.newest_key && r.station_seq < n.station_seq)
            {
                self.keys_done = 0; // a new station run: its keys count from 1 again
            }
            self.newest = Some(*r);
            self.arrived = true;
        }
    }

    /// The remote operator's part in the command of `tick`.
    pub fn tick(&mut self, tick: u64) -> RemoteTick {
        let fresh = self
            .newest
            .filter(|n| tick <= n.stamp.tick.saturating_add(self.deadline_ticks));
        let keys: Vec<char> = match (&fresh, self.arrived) {
            (Some(r), true) => self.new_keys(r),
            _ => Vec::new(),
        };
        self.arrived = false;
        let deadman = fresh.is_some_and(|r| r.deadman == 1);
        let mut events = Vec::new();
        self.state = match (self.state, &fresh) {
            (LinkState::Armed, None) => {
                let age = self.newest.map_or(0, |n| tick.saturating_sub(n.stamp.tick));
                events.push((EventKind::LinkLost, self.ms(age)));
                LinkState::Lost { since_tick: tick }
            }
            (LinkState::Lost { since_tick }, Some(_)) => {
                events.push((
                    EventKind::LinkReturned,
                    self.ms(tick.saturating_sub(since_tick)),
                ));
                LinkState::Returned {
                    released_since: !deadman,
                }
            }
            (LinkState::Awaiting, Some(_)) => LinkState::Returned {
                released_since: !deadman,
            },
            (LinkState::Returned { .. }, None) => LinkState::Lost { since_tick: tick },
            (LinkState::Returned { released_since }, Some(_)) => {
                let pressed = released_since && deadman && !self.deadman_before;
                if pressed {
                    events.push((EventKind::LinkRearmed, 0));
                    LinkState::Armed
                } else {
                    LinkState::Returned {
                        released_since: released_since || !deadman,
                    }
                }
            }
            (s, _) => s,
        };
        // A mode key arms at once, in the very sample that brings the link back too.
        let mode_key = keys
            .iter()
            .any(|&k| matches!(action(k), Some(KeyAction::Mode(_))));
        if fresh.is_some() && mode_key && matches!(self.state, LinkState::Returned { .. }) {
            events.push((EventKind::LinkRearmed, 0));
            self.state = LinkState::Armed;
        }
        self.deadman_before = deadman;
        RemoteTick {
            halted: self.state != LinkState::Armed,
            stick: fresh.map(|r| (r.stick, r.deadman == 1)),
            keys,
            events,
        }
    }

    /// The keys of `r` not yet acted on (a key older than the window of 8 is lost, as a key
    /// typed while the link is down is).
    fn new_keys(&mut self, r: &Remote) -> Vec<char> {
        let n = usize::from(r.key_count.min(8));
        let first = r.newest_key.saturating_sub(n as u64) + 1; // the number of keys[0]
        let keys = r.keys[..n]
            .iter()
            .enumerate()
            .filter(|(i, _)| first + *i as u64 > self.keys_done)
            .filter_map(|(_, &code)| char::from_u32(code))
            .collect();
        self.keys_done = self.keys_done.max(r.newest_key);
        keys
    }

    fn ms(&self, ticks: u64) -> i64 {
        (ticks as f64 * self.dt_s * 1000.0).round() as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    fn sample(seq: u64, tick: u64, deadman: bool, keys: &[char], newest_key: u64) -> Remote {
        let mut r = Remote {
            station_seq: seq,
            station_sent_ns: seq * 20_000_000,
            deadman: u8::from(deadman),
            stick: [0.0, 0.5, 0.0],
            pad_connected: 1,
            newest_key,
            key_count: keys.len() as u8,
            ..Remote::default()
        };
        r.stamp.tick = tick;
        for (k, c) in r.keys.iter_mut().zip(keys) {
            *k = u32::from(*c);
        }
        r
    }

    #[test]
    fn a_robot_that_listens_holds_halt_until_the_station_arms_it() {
        let mut o = RemoteOperator::new(0.2, DT);
        assert!(o.tick(0).halted, "no station yet");
        o.arrive(&sample(1, 1, true, &[], 0));
        let t = o.tick(2);
        assert!(t.halted, "a deadman already held at contact does not arm");
        o.arrive(&sample(2, 3, false, &[], 0));
        assert!(o.tick(4).halted);
        o.arrive(&sample(3, 5, true, &[], 0));
        let t = o.tick(6);
        assert!(!t.halted, "released, then pressed: armed");
        assert_eq!(t.events, vec![(EventKind::LinkRearmed, 0)]);
        assert_eq!(t.stick, Some(([0.0, 0.5, 0.0], true)));
    }

    #[test]
    fn a_mode_key_arms_and_each_key_is_acted_on_once() {
        let mut o = RemoteOperator::new(0.2, DT);
        o.arrive(&sample(1, 1, false, &['d'], 1));
        let t = o.tick(2);
        assert_eq!(t.keys, vec!['d']);
        assert!(!t.halted, "D re-arms");
        // The same window again, and a newer key: only the new one.
        o.arrive(&sample(2, 3, false, &['d', 'h'], 2));
        assert_eq!(o.tick(4).keys, vec!['h']);
        o.arrive(&sample(3, 5, false, &['d', 'h'], 2));
        assert!(o.tick(6).keys.is_empty());
        // A key in a lost sample still arrives in the next.
        o.arrive(&sample(5, 7, false, &['d', 'h', 'i', 'n'], 4));
        assert_eq!(o.tick(8).keys, vec!['i', 'n']);
    }

    #[test]
    fn past_the_deadline_it_halts_and_stays_halted_after_the_link_returns() {
        let mut o = RemoteOperator::new(0.2, DT);
        o.arrive(&sample(1, 1, false, &['d'], 1));
        assert!(!o.tick(2).halted);
        // Fresh through tick 21 (20 ticks of deadline), lost at 22.
        for tick in 3..=21 {
            assert!(!o.tick(tick).halted, "tick {tick}");
        }
        let t = o.tick(22);
        assert!(t.halted);
        assert_eq!(t.events, vec![(EventKind::LinkLost, 210)]);
        assert_eq!(o.state(), LinkState::Lost { since_tick: 22 });
        // It comes back with the deadman held: still halted, and its stick is not used.
        o.arrive(&sample(2, 100, true, &['d'], 1));
        let t = o.tick(101);
        assert!(t.halted);
        assert_eq!(t.events, vec![(EventKind::LinkReturned, 790)]);
        o.arrive(&sample(3, 102, true, &['d'], 1));
        assert!(o.tick(103).halted, "held all along is not a press");
        o.arrive(&sample(4, 104, false, &['d'], 1));
        assert!(o.tick(105).halted);
        o.arrive(&sample(5, 106, true, &['d'], 1));
        assert!(!o.tick(107).halted, "released and pressed again");
    }

    #[test]
    fn a_mode_key_in_the_sample_that_brings_the_link_back_arms_and_says_both() {
        let mut o = RemoteOperator::new(0.2, DT);
        o.arrive(&sample(1, 1, false, &['d'], 1));
        assert!(!o.tick(2).halted);
        assert!(o.tick(40).halted, "lost");
        o.arrive(&sample(2, 50, false, &['d', 'i'], 2));
        let t = o.tick(51);
        assert!(!t.halted, "I re-arms");
        assert_eq!(t.keys, vec!['i']);
        assert_eq!(
            t.events.iter().map(|e| e.0).collect::<Vec<_>>(),
            vec![EventKind::LinkReturned, EventKind::LinkRearmed]
        );
    }

    #[test]
    fn an_older_sample_is_ignored_and_a_restarted_station_is_taken() {
        let mut o = RemoteOperator::new(0.2, DT);
        o.arrive(&sample(5, 10, false, &['d'], 3));
        assert_eq!(o.tick(11).keys, vec!['d']);
        let mut old = sample(4, 11, true, &['x'], 2);
        old.station_sent_ns = 0;
        o.arrive(&old);
        assert_eq!(o.tick(12).stick, Some(([0.0, 0.5, 0.0], false)));
        // The station restarted: its counters begin again.
        let mut again = sample(1, 13, false, &['i'], 1);
        again.station_sent_ns = u64::MAX / 2;
        o.arrive(&again);
        assert_eq!(o.tick(14).keys, vec!['i']);
    }
}
