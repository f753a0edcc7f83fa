//! A latency histogram of bounded size, whatever the run's length: log-linear buckets in
//! nanoseconds, exact below 2^[`SUB_BITS`] ns (2 us) and within 2^-[`SUB_BITS`] (0.05 %) of the
//! value above, so a percentile read from it is the value to that precision. The profile of a
//! run of any length fits in a few hundred kilobytes.

use std::collections::BTreeMap;

/// Bits of precision: values below 2^SUB_BITS ns are exact, larger ones are kept to this many
/// significant bits.
pub const SUB_BITS: u32 = 11;

/// Counts of latencies, ns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Histogram {
    /// Bucket index -> count.
    counts: BTreeMap<u32, u64>,
    count: u64,
    max_ns: u64,
}

/// The bucket of a value: how far it is shifted to keep SUB_BITS significant bits (0 in the
/// exact range), above those bits.
fn bucket(ns: u64) -> u32 {
    let bits = 64 - ns.leading_zeros();
    if bits <= SUB_BITS {
        ns as u32
    } else {
        let shift = bits - SUB_BITS;
        (shift << SUB_BITS) | (ns >> shift) as u32 & ((1 << SUB_BITS) - 1)
    }
}

/// The lowest value of a bucket and its width, ns.
fn range(b: u32) -> (u64, u64) {
    let shift = b >> SUB_BITS;
    let mantissa = u64::from(b & ((1 << SUB_BITS) - 1));
    (mantissa << shift, 1 << shift)
}

impl Histogram {
    /// Adds a value, ns.
    pub fn add(&mut self, ns: u64) {
        *self.counts.entry(bucket(ns)).or_default() += 1;
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Values added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest value added, ns (exact).
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The nearest-rank quantile `q` in [0, 1], ns: the middle of its bucket (exact below 2 us),
    /// never above the largest value; 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (&b, &n) in &self.counts {
            seen += n;
            if seen >= rank {
                let (lo, width) = range(b);
                let mid = lo as f64 + (width - 1) as f64 / 2.0;
                return mid.min(self.max_ns as f64);
            }
        }
        self.max_ns as f64
    }

    /// Each non-empty bucket: its middle value, ns, and its count (for plots).
    pub fn buckets(&self) -> impl Iterator<Item = (f64, u64)> + '_ {
        self.counts.iter().map(|(&b, &n)| {
            let (lo, width) = range(b);
            (lo as f64 + (width - 1) as f64 / 2.0, n)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_hold_their_values_within_the_precision() {
        for v in [
            0u64,
            1,
            2047,
            2048,
            2049,
            39_000,
            1_000_000,
            123_456_789,
            u64::MAX / 3,
        ] {
            let (lo, width) = range(bucket(v));
            assert!(lo <= v && v < lo + width, "{v}: [{lo}, {})", lo + width);
            assert!(
                width == 1 || (width as f64) / (v as f64) <= 1.0 / 1024.0,
                "{v}"
            );
        }
        // Buckets are ordered as their values.
        let mut last = 0;
        for v in (0..5_000_000u64).step_by(997) {
            let b = bucket(v);
            assert!(b >= last);
            last = b;
        }
    }

    #[test]
    fn quantiles_are_nearest_rank_to_the_precision() {
        let mut h = Histogram::default();
        for us in 1..=1000u64 {
            h.add(us * 1000);
        }
        for (q, want) in [(0.5, 500_000.0), (0.9, 900_000.0), (0.99, 990_000.0)] {
            let got = h.quantile_ns(q);
            assert!((got - want).abs() <= want / 2048.0, "q {q}: {got}");
        }
        assert_eq!(h.quantile_ns(1.0), 1_000_000.0);
        assert_eq!((h.count(), h.max_ns()), (1000, 1_000_000));
        assert_eq!(Histogram::default().quantile_ns(0.5), 0.0);
        let mut small = Histogram::default();
        [5u64, 1, 3].into_iter().for_each(|v| small.add(v));
        assert_eq!(small.quantile_ns(0.5), 3.0, "exact below 2 us");
    }
}
