//! The control path over the run's time, beside the machine's stalls: what `hexapod profile`
//! draws under its histograms, and how each deadline miss is told to be the machine's or the
//! stack's.
//!
//! Memory stays bounded whatever the run's length: the path is kept as the largest value per
//! bucket of ticks, and when the buckets reach [`POINTS`] each pair is merged into one of twice
//! the length. Stalls and misses are rare events, kept up to [`EVENTS`] each (and counted past
//! that).

use serde::Serialize;

/// Buckets of the path kept at most.
pub const POINTS: usize = 2048;

/// Stalls (and misses) kept at most, each (160 kB each at most). A miss past the cap cannot be
/// checked against the stalls and counts as the stack's; a run with that many is the stack's
/// problem anyway (a lockstep run, which has no deadlines, has a miss per tick and no probe).
pub const EVENTS: usize = 10_000;

/// The control path's largest value per bucket of ticks: (time of the bucket's first Feedback,
/// ns; the largest path, ns).
#[derive(Clone, Debug, Default)]
pub struct LatencyTimeline {
    ticks_per_point: u64,
    filled: u64,
    points: Vec<(u64, u64)>,
    /// The machine's stalls: (from, to), CLOCK_MONOTONIC ns, in time order.
    stalls: Vec<(u64, u64)>,
    stalls_seen: usize,
    /// The deadline misses: (from, to) of the tick's path, ns.
    misses: Vec<(u64, u64)>,
}

/// How the deadline misses divide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Attribution {
    /// Whether stalls were probed in the run (without a probe every miss is the stack's).
    pub probed: bool,
    /// Stalls the probe saw.
    pub machine_stalls: usize,
    /// Misses during which the machine stalled.
    pub stalled_misses: usize,
    /// Misses with no stall: the stack was late.
    pub stack_misses: usize,
}

impl LatencyTimeline {
    /// The path of a tick whose first Feedback was published at `at_ns` (none: it never
    /// reached the link).
    pub fn path(&mut self, at_ns: u64, path_ns: Option<u64>) {
        let v = path_ns.unwrap_or(0);
        if self.ticks_per_point == 0 {
            self.ticks_per_point = 1;
        }
        match self.points.last_mut() {
            Some(last) if self.filled < self.ticks_per_point => last.1 = last.1.max(v),
            _ => {
                if self.points.len() == POINTS {
                    self.halve();
                    return self.path(at_ns, path_ns);
                }
                self.points.push((at_ns, v));
                self.filled = 0;
            }
        }
        self.filled += 1;
    }

    fn halve(&mut self) {
        self.points = self
            .points
            .chunks(2)
            .map(|pair| (pair[0].0, pair.iter().map(|p| p.1).max().unwrap_or(0)))
            .collect();
        self.ticks_per_point *= 2;
        // The last merged bucket is full only if both halves were.
        self.filled = self.ticks_per_point;
    }

    /// A missed deadline: the tick's path ran from `from_ns` to `to_ns`.
    pub fn miss(&mut self, from_ns: u64, to_ns: u64) {
        if self.misses.len() < EVENTS {
            self.misses.push((from_ns, to_ns));
        }
    }

    /// The machine was away from `from_ns` to `to_ns`.
    pub fn stall(&mut self, from_ns: u64, to_ns: u64) {
        self.stalls_seen += 1;
        if self.stalls.len() < EVENTS {
            self.stalls.push((from_ns, to_ns));
        }
    }

    /// The buckets: (time, ns; largest path, ns).
    pub fn points(&self) -> &[(u64, u64)] {
        &self.points
    }

    /// The stalls: (from, to), ns.
    pub fn stalls(&self) -> &[(u64, u64)] {
        &self.stalls
    }

    /// Divides the misses: one during which (or while its path ran) the machine stalled is the
    /// machine's; the rest are the stack's. `probed`: whether a probe ran at all.
    pub fn attribute(&self, misses: usize, probed: bool) -> Attribution {
        let mut stalls = self.stalls.clone();
        stalls.sort_unstable();
        let stalled = self
            .misses
            .iter()
            .filter(|&&(from, to)| {
                // The first stall ending at or after the path began, if it began before the
                // path ended.
                let i = stalls.partition_point(|s| s.1 < from);
                stalls.get(i).is_some_and(|s| s.0 <= to)
            })
            .count();
        // Misses past the cap were not kept: the stack's.
        let stalled = if probed { stalled.min(misses) } else { 0 };
        Attribution {
            probed,
            machine_stalls: self.stalls_seen,
            stalled_misses: stalled,
            stack_misses: misses - stalled,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_miss_inside_a_stall_is_the_machines_and_one_beside_it_the_stacks() {
        let mut t = LatencyTimeline::default();
        t.stall(10_000, 12_000);
        t.stall(50_000, 51_000);
        // From 11 000 to 13 000: the first stall was still on.
        t.miss(11_000, 13_000);
        // From 20 000 to 22 000: no stall.
        t.miss(20_000, 22_000);
        // A stall that began while the path ran.
        t.miss(49_000, 50_500);
        let a = t.attribute(3, true);
        assert_eq!(
            a,
            Attribution {
                probed: true,
                machine_stalls: 2,
                stalled_misses: 2,
                stack_misses: 1,
            }
        );
        // Without a probe every miss is the stack's.
        assert_eq!(t.attribute(3, false).stack_misses, 3);
    }

    #[test]
    fn the_path_keeps_each_buckets_largest_value_in_bounded_memory() {
        let mut t = LatencyTimeline::default();
        for i in 0..(3 * POINTS as u64) {
            // One spike at tick 5000.
            let v = if i == 5000 { 9_000_000 } else { 20_000 + i % 7 };
            t.path(i * 1_000_000, Some(v));
        }
        assert!(t.points().len() <= POINTS);
        assert!(t.points().len() > POINTS / 2);
        assert_eq!(t.points()[0].0, 0);
        assert!(
            t.points().iter().any(|p| p.1 == 9_000_000),
            "the spike survives the merging"
        );
        assert!(t.points().windows(2).all(|w| w[0].0 < w[1].0));
    }
}
