//! Gaps in a recording: every publisher numbers its samples (`Stamp::seq`, from 1, one stream
//! per topic and source), so a recorder that finds a number skipped knows samples were lost
//! on the way to it (its subscriber's buffer overflowed while it was starved), how many, and
//! between which ticks. A number that does not grow is a restarted publisher: a new stream,
//! not a gap. Seq 0 is a sample with no numbering (the launcher's own events).

use std::collections::BTreeMap;

/// Samples lost from one topic between two that were received.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Gap {
    /// The topic.
    pub topic: String,
    /// The publisher's source code (`Stamp::source`).
    pub source: u32,
    /// Samples lost.
    pub lost: u64,
    /// The tick of the last sample before the gap (none: lost from the stream's start).
    pub after_tick: Option<u64>,
    /// The tick of the first sample after it.
    pub before_tick: u64,
}

impl Gap {
    /// The ticks the lost samples were of (inclusive), as far as their neighbours tell.
    pub fn ticks(&self) -> (u64, u64) {
        let first = self
            .after_tick
            .map_or(0, |t| t.saturating_add(1))
            .min(self.before_tick);
        let last = self.before_tick.saturating_sub(1).max(first);
        (first, last)
    }
}

impl std::fmt::Display for Gap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (a, b) = self.ticks();
        write!(
            f,
            "recording gap on {} at ticks {a}-{b} ({} samples lost)",
            self.topic, self.lost
        )
    }
}

/// Watches the sequence numbers of every stream (topic, source) a recorder receives.
#[derive(Clone, Debug, Default)]
pub struct SeqWatch {
    /// Per stream: the last seq and tick received.
    last: BTreeMap<(&'static str, u32), (u64, u64)>,
    /// Samples lost in all.
    lost: u64,
    /// The samples begin mid-run (a series whose first parts were rotated away): each
    /// stream's first number is where it begins, not a loss since the start.
    mid_run: bool,
}

impl SeqWatch {
    /// A sample of `topic` from `source` with `seq` at `tick`: the gap before it, if any.
    pub fn see(&mut self, topic: &'static str, source: u32, seq: u64, tick: u64) -> Option<Gap> {
        if seq == 0 {
            return None;
        }
        let before = self.last.insert((topic, source), (seq, tick));
        let (last_seq, last_tick) = match before {
            Some(b) if seq > b.0 => b,
            // A new stream: the first sample of a publisher, or a restarted one (its numbers
            // begin again). A recorder subscribed before any publisher sees seq 1 first.
            Some(_) => return None,
            None if seq > 1 && !self.mid_run => (0, tick),
            None => return None,
        };
        let lost = seq - last_seq - 1;
        if lost == 0 {
            return None;
        }
        self.lost += lost;
        Some(Gap {
            topic: topic.to_owned(),
            source,
            lost,
            after_tick: (last_seq > 0).then_some(last_tick),
            before_tick: tick,
        })
    }

    /// Samples lost in all so far.
    pub fn lost(&self) -> u64 {
        self.lost
    }
}

/// The gaps of a recording (or of its series of parts), found by the sequence numbers of what
/// it holds, up to any damage (the error says where reading stopped).
pub fn of_recording(path: &std::path::Path) -> (Vec<Gap>, Option<crate::RecordingError>) {
    let mut watch = SeqWatch::default();
    let mut gaps = Vec::new();
    let read = crate::recording::stream(path, |header, _, sample| {
        // A series kept from a later part (the first rotated away), or a flight recorder's
        // snapshot, begins mid-run.
        watch.mid_run = header.run.get("part").is_some_and(|p| p != "0")
            || header.run.contains_key("first_tick");
        let (topic, stamp) = sample.topic_and_stamp();
        gaps.extend(watch.see(topic, stamp.source, stamp.seq, stamp.tick));
        Ok(())
    });
    (gaps, read.err())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_skipped_number_is_a_gap_with_its_ticks_and_a_restart_is_not() {
        let mut w = SeqWatch::default();
        assert_eq!(w.see("plan", 3, 1, 0), None);
        assert_eq!(w.see("plan", 3, 2, 1), None);
        // Samples 3..=9 (ticks 2..=8) lost.
        let g = w.see("plan", 3, 10, 9).expect("a gap");
        assert_eq!(g.lost, 7);
        assert_eq!(g.ticks(), (2, 8));
        assert_eq!(
            g.to_string(),
            "recording gap on plan at ticks 2-8 (7 samples lost)"
        );
        // Another source on the same topic is its own stream.
        assert_eq!(w.see("plan", 4, 1, 9), None);
        // A restarted publisher counts from 1 again: no gap.
        assert_eq!(w.see("plan", 3, 1, 12), None);
        assert_eq!(w.see("plan", 3, 2, 13), None);
        // Unnumbered samples are never gaps.
        assert_eq!(w.see("event", 1, 0, 5), None);
        assert_eq!(w.see("event", 1, 0, 5), None);
        assert_eq!(w.lost(), 7);
    }

    #[test]
    fn a_recording_that_begins_mid_run_loses_nothing_before_it() {
        let mut w = SeqWatch {
            mid_run: true,
            ..SeqWatch::default()
        };
        assert_eq!(w.see("feedback", 2, 500, 499), None);
        assert!(
            w.see("feedback", 2, 502, 501).is_some(),
            "a gap after it is one"
        );
    }

    #[test]
    fn samples_lost_before_the_first_received_are_a_gap_from_the_start() {
        let mut w = SeqWatch::default();
        let g = w.see("feedback", 2, 5, 4).expect("4 lost");
        assert_eq!(g.lost, 4);
        assert_eq!(g.ticks(), (0, 3));
    }
}
