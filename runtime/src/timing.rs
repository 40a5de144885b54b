//! The run's timing, measured on the plant's side without allocating: the flight
//! software's response time per tick (from the Measurement's publish to the Command's
//! arrival) and, in realtime, how late the bench clock woke for each tick. Kept in
//! fixed log-linear histograms (under 1 % relative error), their quantiles in the summary.

use std::time::Duration;

use spacehil_mission::{Latencies, TimingSummary};

/// Sub-buckets per power of two: values are kept to 1/128 (0.8 %).
const SUB: usize = 128;
const SUB_BITS: u32 = 7;
/// Powers of two up to 2^40 ns (18 minutes).
const OCTAVES: usize = 41;

/// A histogram of durations [ns]; every bucket made once.
pub struct Histogram {
    counts: Box<[u64]>,
    n: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            counts: vec![0; OCTAVES * SUB].into_boxed_slice(),
            n: 0,
            max_ns: 0,
        }
    }
}

fn bucket(ns: u64) -> usize {
    if ns < SUB as u64 {
        return ns as usize;
    }
    let octave = 63 - ns.leading_zeros();
    let shift = octave - SUB_BITS;
    let sub = (ns >> shift) as usize - SUB;
    ((octave - SUB_BITS + 1) as usize * SUB + sub).min(OCTAVES * SUB - 1)
}

/// The middle of a bucket's span [ns].
fn value(b: usize) -> u64 {
    if b < SUB {
        return b as u64;
    }
    let shift = (b / SUB - 1) as u32;
    let lo = ((b % SUB + SUB) as u64) << shift;
    lo + ((1u64 << shift) >> 1)
}

impl Histogram {
    pub fn record(&mut self, d: Duration) {
        let ns = d.as_nanos().min(u64::MAX as u128) as u64;
        self.counts[bucket(ns)] += 1;
        self.n += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// The `q` quantile [ns] (0 without samples); `q = 1` is the exact maximum.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.n == 0 {
            return 0;
        }
        if q >= 1.0 {
            return self.max_ns;
        }
        let rank = ((q * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return value(b).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// p50, p99, p99.9 and the maximum [us], over `count` samples.
    pub fn latencies(&self) -> Latencies {
        let us = |q| self.quantile_ns(q) as f64 * 1e-3;
        Latencies {
            count: self.n,
            p50_us: us(0.5),
            p99_us: us(0.99),
            p999_us: us(0.999),
            max_us: us(1.0),
        }
    }
}

/// What the loop measures.
#[derive(Default)]
pub struct TimingStats {
    pub response: Histogram,
    /// Realtime only.
    pub wake: Option<Histogram>,
}

impl TimingStats {
    pub fn new(realtime: bool) -> Self {
        Self {
            response: Histogram::default(),
            wake: realtime.then(Histogram::default),
        }
    }

    pub fn summary(&self, deadline_misses: u64) -> TimingSummary {
        TimingSummary {
            response: self.response.latencies(),
            deadline_misses,
            wake_late: self.wake.as_ref().map(Histogram::latencies),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_keep_values_within_one_percent() {
        for ns in [0u64, 1, 127, 128, 129, 1000, 12_345, 9_876_543, 1 << 39] {
            let v = value(bucket(ns));
            assert!(
                (v as f64 - ns as f64).abs() <= ns as f64 / 128.0 + 0.5,
                "{ns} kept as {v}"
            );
        }
    }

    #[test]
    fn quantiles_of_a_known_spread() {
        let mut h = Histogram::default();
        for us in 1..=1000u64 {
            h.record(Duration::from_micros(us));
        }
        let l = h.latencies();
        assert_eq!(l.count, 1000);
        assert!((l.p50_us - 500.0).abs() < 5.0, "{l:?}");
        assert!((l.p99_us - 990.0).abs() < 9.0, "{l:?}");
        assert!((l.p999_us - 999.0).abs() < 9.0, "{l:?}");
        assert_eq!(l.max_us, 1000.0);
    }
}
