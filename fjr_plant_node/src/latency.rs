//! State-to-command latency, measured where it matters: in the plant, from publishing state k to
//! receiving the command that answers k (the command carries k's stamp), and the periods the
//! answer missed (not there when the next state went out, so the zero-order hold reused the old
//! command). Fixed-size, allocation-free: cheap enough to stay on in every clock mode.

/// Width of one fine histogram bucket \[ns\].
pub const BUCKET_NS: u64 = 1_000;
/// Fine buckets: 1 µs each, up to 10 ms.
pub const BUCKETS: usize = 10_000;
/// Width of one coarse bucket \[ns\]: 1 ms, from 10 ms up to 1 s.
pub const COARSE_BUCKET_NS: u64 = 1_000_000;
/// Coarse buckets; longer latencies go to one overflow count (their maximum is still exact).
pub const COARSE_BUCKETS: usize = 990;
const FINE_END_NS: u64 = BUCKET_NS * BUCKETS as u64;

/// A latency histogram with 1 µs buckets up to 10 ms, 1 ms buckets up to 1 s, an overflow count
/// and the exact maximum. Quantiles are exact to the bucket (the upper edge of the bucket holding
/// the quantile, capped by the maximum).
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u32; BUCKETS]>,
    coarse: Box<[u32; COARSE_BUCKETS]>,
    overflow: u64,
    n: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            counts: Box::new([0; BUCKETS]),
            coarse: Box::new([0; COARSE_BUCKETS]),
            overflow: 0,
            n: 0,
            max_ns: 0,
        }
    }
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram")
            .field("n", &self.n)
            .field("max_ns", &self.max_ns)
            .field("overflow", &self.overflow)
            .finish()
    }
}

impl Histogram {
    /// Records one latency \[ns\].
    pub fn record(&mut self, ns: u64) {
        let bump = |c: &mut u32| *c = c.saturating_add(1);
        if ns < FINE_END_NS {
            bump(&mut self.counts[(ns / BUCKET_NS) as usize]);
        } else {
            match usize::try_from((ns - FINE_END_NS) / COARSE_BUCKET_NS) {
                Ok(b) if b < COARSE_BUCKETS => bump(&mut self.coarse[b]),
                _ => self.overflow += 1,
            }
        }
        self.n += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// How many latencies were recorded.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The largest latency \[ns\] (0 when empty).
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The `q`-quantile (0 < q ≤ 1) \[ns\]: the upper edge of the bucket holding the ⌈q·n⌉-th
    /// smallest value, never more than the maximum; `None` when empty.
    pub fn quantile_ns(&self, q: f64) -> Option<u64> {
        if self.n == 0 {
            return None;
        }
        let rank = ((q * self.n as f64).ceil() as u64).clamp(1, self.n);
        let fine = self
            .counts
            .iter()
            .enumerate()
            .map(|(b, &c)| (c, (b as u64 + 1) * BUCKET_NS));
        let coarse = self
            .coarse
            .iter()
            .enumerate()
            .map(|(b, &c)| (c, FINE_END_NS + (b as u64 + 1) * COARSE_BUCKET_NS));
        let mut seen = 0u64;
        for (c, upper) in fine.chain(coarse) {
            seen += u64::from(c);
            if seen >= rank {
                return Some(upper.min(self.max_ns));
            }
        }
        Some(self.max_ns) // in the overflow
    }

    /// Empties the histogram (no allocation).
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.coarse.fill(0);
        self.overflow = 0;
        self.n = 0;
        self.max_ns = 0;
    }
}

/// Latency figures of a window or a run \[µs\], and the missed periods.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LatencySummary {
    /// Answers measured.
    pub answered: u64,
    /// States whose answer was not there when the next state went out.
    pub missed: u64,
    /// States published (each counted once, resends not).
    pub states: u64,
    /// Median \[µs\] (None without answers).
    pub median_us: Option<f64>,
    /// 99th percentile \[µs\].
    pub p99_us: Option<f64>,
    /// 99.9th percentile \[µs\].
    pub p999_us: Option<f64>,
    /// Maximum \[µs\].
    pub max_us: Option<f64>,
}

impl LatencySummary {
    /// States judged missed or not: all but the newest, which has not had its chance yet.
    pub fn judged(&self) -> u64 {
        self.states.saturating_sub(1)
    }

    /// Missed periods per thousand states judged.
    pub fn missed_per_mille(&self) -> f64 {
        match self.judged() {
            0 => 0.0,
            judged => 1000.0 * self.missed as f64 / judged as f64,
        }
    }

    /// `median 339 µs, p99 1537 µs, p99.9 5575 µs, max 28693 µs` in whole µs, `-` for a figure
    /// without answers: the text of the run summaries.
    pub fn quantiles(&self) -> String {
        let us = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.0}"));
        format!(
            "median {} µs, p99 {} µs, p99.9 {} µs, max {} µs",
            us(self.median_us),
            us(self.p99_us),
            us(self.p999_us),
            us(self.max_us)
        )
    }
}

/// How many published states are remembered for late answers.
const RING: usize = 32;

#[derive(Debug, Clone, Copy, Default)]
struct Sent {
    valid: bool,
    counted: bool,
    stamp: i64,
    at_ns: u64,
    answered: bool,
}

/// Per state: when it went out and whether it was answered; histograms of one diagnostics window
/// and of the whole run. Times are nanoseconds on one monotonic clock.
///
/// States are counted, and judged missed or not, from the first answer on: before it the plant
/// is braked, waiting for a controller, and there is no command to hold.
#[derive(Debug, Clone, Default)]
pub struct AnswerTracker {
    started: bool,
    ring: [Sent; RING],
    next: usize,
    last: Option<usize>,
    window: Histogram,
    run: Histogram,
    window_counts: Counts,
    run_counts: Counts,
}

#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    states: u64,
    missed: u64,
}

impl AnswerTracker {
    /// State `stamp` is being published at `now_ns`. The previous state, if still unanswered,
    /// missed its period. Publishing the same state again (a lockstep resend) changes nothing.
    pub fn publishing(&mut self, stamp: i64, now_ns: u64) {
        if let Some(i) = self.last {
            let prev = &self.ring[i];
            if prev.stamp == stamp {
                return;
            }
            if prev.counted && !prev.answered {
                self.window_counts.missed += 1;
                self.run_counts.missed += 1;
            }
        }
        self.ring[self.next] = Sent {
            valid: true,
            counted: self.started,
            stamp,
            at_ns: now_ns,
            answered: false,
        };
        self.last = Some(self.next);
        self.next = (self.next + 1) % RING;
        if self.started {
            self.window_counts.states += 1;
            self.run_counts.states += 1;
        }
    }

    /// A valid command stamped `stamp` arrived at `now_ns`: the first answer to a counted state
    /// is measured; repeats and answers to unknown states are not. The first command of all (the
    /// brake release) starts the counting, with the state it answers.
    pub fn answered(&mut self, stamp: i64, now_ns: u64) {
        let first = !self.started;
        if first {
            self.started = true;
            self.window_counts.states += 1;
            self.run_counts.states += 1;
        }
        let Some(s) = self
            .ring
            .iter_mut()
            .find(|s| s.valid && s.stamp == stamp && !s.answered)
        else {
            return;
        };
        s.answered = true;
        if !(first || s.counted) {
            return; // a late answer to a state from before the first answer
        }
        let l = now_ns.saturating_sub(s.at_ns);
        self.window.record(l);
        self.run.record(l);
    }

    /// The current window's figures; then a new window starts.
    pub fn take_window(&mut self) -> LatencySummary {
        let s = summary(&self.window, self.window_counts);
        self.window.clear();
        self.window_counts = Counts {
            // the newest state is judged in the next window
            states: u64::from(self.last.is_some() && self.started),
            missed: 0,
        };
        s
    }

    /// The whole run's figures.
    pub fn run(&self) -> LatencySummary {
        summary(&self.run, self.run_counts)
    }
}

fn summary(h: &Histogram, c: Counts) -> LatencySummary {
    let us = |ns: u64| ns as f64 * 1e-3;
    LatencySummary {
        answered: h.count(),
        missed: c.missed,
        states: c.states,
        median_us: h.quantile_ns(0.5).map(us),
        p99_us: h.quantile_ns(0.99).map(us),
        p999_us: h.quantile_ns(0.999).map(us),
        max_us: (h.count() > 0).then(|| us(h.max_ns())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_exact_to_the_bucket() {
        let mut h = Histogram::default();
        assert_eq!(h.quantile_ns(0.5), None);
        for us in 1..=1000u64 {
            h.record(us * 1000 - 500); // 0.5 µs below each integer µs
        }
        assert_eq!(h.count(), 1000);
        assert_eq!(h.quantile_ns(0.5), Some(500_000));
        assert_eq!(h.quantile_ns(0.99), Some(990_000));
        assert_eq!(h.quantile_ns(0.999), Some(999_000));
        assert_eq!(
            h.quantile_ns(1.0),
            Some(999_500),
            "capped at the exact maximum"
        );
        assert_eq!(h.max_ns(), 999_500);
    }

    #[test]
    fn long_latencies_have_millisecond_buckets_then_overflow() {
        let mut h = Histogram::default();
        h.record(100_000);
        for _ in 0..8 {
            h.record(50_400_000); // 50.4 ms: the coarse bucket [50, 51) ms
        }
        h.record(5_000_000_000); // 5 s, beyond the buckets
        assert_eq!(h.quantile_ns(0.1), Some(101_000));
        assert_eq!(h.quantile_ns(0.5), Some(51_000_000));
        assert_eq!(h.quantile_ns(0.9), Some(51_000_000));
        assert_eq!(
            h.quantile_ns(1.0),
            Some(5_000_000_000),
            "the overflow: the exact maximum"
        );
        h.clear();
        assert_eq!((h.count(), h.max_ns(), h.quantile_ns(0.5)), (0, 0, None));
        h.record(10_000_000); // exactly 10 ms: the first coarse bucket
        assert_eq!(h.quantile_ns(0.5), Some(10_000_000));
    }

    #[test]
    fn an_answer_before_the_next_state_is_measured_and_not_missed() {
        let mut t = AnswerTracker::default();
        for k in 1..=100i64 {
            let at = k as u64 * 1_000_000;
            t.publishing(k, at);
            t.answered(k, at + 150_000); // 150 µs later
        }
        t.publishing(101, 101_000_000);
        let w = t.take_window();
        assert_eq!((w.answered, w.missed, w.states), (100, 0, 101));
        // 150 µs lies in the bucket [150, 151) µs; its upper edge is capped by the exact maximum
        assert_eq!(w.median_us, Some(150.0));
        assert_eq!(w.missed_per_mille(), 0.0);
    }

    #[test]
    fn states_before_the_first_answer_are_neither_counted_nor_missed() {
        let mut t = AnswerTracker::default();
        for k in 1..=5 {
            t.publishing(k, k as u64 * 1_000_000); // no controller yet
        }
        t.answered(4, 5_200_000); // the first answer, to state 4 (5 was never answered)
        t.answered(3, 5_300_000); // a late answer to an uncounted state: not measured
        t.answered(5, 5_400_000); // nor this one
        t.publishing(6, 6_000_000);
        t.publishing(7, 7_000_000); // 6 unanswered: missed
        let r = t.run();
        assert_eq!((r.states, r.answered, r.missed), (3, 1, 1), "{r:?}");
        assert_eq!(r.max_us, Some(1200.0));
    }

    #[test]
    fn a_late_or_missing_answer_counts_as_missed_and_late_ones_still_measure() {
        let mut t = AnswerTracker::default();
        t.publishing(0, 500_000);
        t.answered(0, 600_000); // the controller is there
        t.publishing(1, 1_000_000);
        t.publishing(2, 2_000_000); // 1 unanswered when 2 goes out: missed
        t.answered(1, 2_300_000); // late answer to 1: 1.3 ms, measured
        t.answered(2, 2_400_000); // 2 answered in time
        t.answered(2, 2_500_000); // a repeat: not measured again
        t.answered(99, 2_600_000); // unknown state: ignored
        t.publishing(3, 3_000_000);
        t.publishing(3, 3_020_000); // a resend of 3: not a new state
        t.publishing(4, 4_000_000); // 3 unanswered: missed
        let w = t.take_window();
        assert_eq!((w.answered, w.missed, w.states), (3, 2, 5));
        assert_eq!(w.max_us, Some(1300.0));
        assert_eq!(w.median_us, Some(401.0), "the upper edge of [400, 401) µs");
        assert!((w.missed_per_mille() - 500.0).abs() < 1e-9);
        // the run keeps everything; the new window starts with state 4 pending
        t.answered(4, 4_100_000);
        t.publishing(5, 5_000_000);
        let w = t.take_window();
        assert_eq!((w.answered, w.missed, w.states), (1, 0, 2));
        let r = t.run();
        assert_eq!((r.answered, r.missed, r.states), (4, 2, 6));
    }
}
