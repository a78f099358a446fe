//! What both nodes measure per `/diagnostics` window: a statistic with the window's mean and
//! maximum and the mean over the whole run ([`Windowed`]), and a peer's silence counted over the
//! node's own running time ([`held_off`]).

use crate::metrics::Mean;

/// A statistic over windows of values: the current window's count, mean and maximum, and the
/// mean over every value since the start.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Windowed {
    all: Mean,
    window: Mean,
    window_max: f64,
}

impl Windowed {
    /// Adds one value.
    pub fn add(&mut self, x: f64) {
        self.all.add(x);
        self.window.add(x);
        self.window_max = self.window_max.max(x);
    }

    /// Starts a new window (the run's mean goes on).
    pub fn new_window(&mut self) {
        self.window = Mean::default();
        self.window_max = 0.0;
    }

    /// Values in the current window.
    pub fn window_count(&self) -> u64 {
        self.window.count()
    }

    /// Mean of the current window (0 when empty).
    pub fn window_mean(&self) -> f64 {
        self.window.mean()
    }

    /// Largest value of the current window (0 when empty).
    pub fn window_max(&self) -> f64 {
        self.window_max
    }

    /// Mean over every value since the start (0 before the first).
    pub fn mean(&self) -> f64 {
        self.all.mean()
    }
}

/// The start of a peer's silence `since` \[s\], after the node itself was held off the CPU for
/// `held` s (it woke that much later than its period allows, and nothing from the peer was
/// waiting) until `now`: moved forward by that time, never past `now`. A watchdog counting from
/// it counts the peer's silence only over time the node was running: when the whole machine stops
/// (a virtual machine paused by its host, measured every ~120 s for 5–125 ms here,
/// docs/RELIABILITY.md), the peer stood still too and owes nothing for that time. A peer that is
/// really gone is still detected, one timeout of the node's running time after its last message.
pub fn held_off(since: f64, held: f64, now: f64) -> f64 {
    (since + held.max(0.0)).min(now)
}

/// Which samples of a per-period stream go out at a lower rate (`user_topics.rate`): the first
/// sample of each interval 1/rate of the stamps (stamps in ns, intervals counted from 0). On
/// lockstep stamps k·dt at a rate that divides the control rate, that is every n-th period,
/// k = 0, n, 2n, …; both nodes pick the same stamps. A rate of 0, or at least the control rate,
/// takes every sample (a late period's stamp may share an interval of one period with the next).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimation {
    /// The interval \[ns\], 0 for every sample.
    interval: i64,
    /// The interval of the last sample taken.
    last: Option<i64>,
}

impl Decimation {
    /// At most `rate` Hz of a stream at `control_rate` Hz (0: every sample).
    pub fn new(rate: f64, control_rate: f64) -> Self {
        let interval = if rate > 0.0 && rate < control_rate {
            (1e9 / rate).round() as i64
        } else {
            0
        };
        Self {
            interval,
            last: None,
        }
    }

    /// True for every sample.
    pub fn every(&self) -> bool {
        self.interval == 0
    }

    /// Whether the sample stamped `stamp_ns` goes out (the first of its interval; a stamp that
    /// goes back, as a restarted stream's, starts over).
    pub fn take(&mut self, stamp_ns: i64) -> bool {
        if self.interval == 0 {
            return true;
        }
        let i = stamp_ns.div_euclid(self.interval);
        if self.last == Some(i) {
            return false;
        }
        self.last = Some(i);
        true
    }

    /// The same rule at another rate, keeping the last interval when it is unchanged.
    pub fn retuned(self, rate: f64, control_rate: f64) -> Self {
        let new = Self::new(rate, control_rate);
        if new.interval == self.interval {
            self
        } else {
            new
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_takes_the_first_sample_of_each_interval() {
        let ms = 1_000_000;
        // 250 Hz of a 1 kHz lockstep stream: k = 0, 4, 8, …
        let mut d = Decimation::new(250.0, 1000.0);
        let taken: Vec<i64> = (0..20).filter(|k| d.take(k * ms)).collect();
        assert_eq!(taken, [0, 4, 8, 12, 16]);
        // Wall-clock stamps with jitter: one per interval, whichever comes first in it.
        let mut d = Decimation::new(250.0, 1000.0);
        let stamps = [
            1_000_300_000,
            1_001_200_000,
            1_003_990_000,
            1_004_000_100,
            1_007_100_000,
        ];
        let taken: Vec<bool> = stamps.iter().map(|&s| d.take(s)).collect();
        assert_eq!(taken, [true, false, false, true, false]);
        // A stream that starts over is taken from its start again.
        assert!(d.take(0) && !d.take(ms) && d.take(4 * ms));
        // 0, or the control rate and above: every sample, even two in one period.
        for rate in [0.0, 1000.0, 2000.0] {
            let mut d = Decimation::new(rate, 1000.0);
            assert!(d.every() && d.take(5) && d.take(5) && d.take(6));
        }
        // A rate that does not divide the control rate: 300 Hz of 1 kHz takes 300 of 1000.
        let mut d = Decimation::new(300.0, 1000.0);
        assert_eq!((0..1000).filter(|k| d.take(k * ms)).count(), 300);
    }

    #[test]
    fn a_retuned_decimation_keeps_its_interval_when_the_rate_is_the_same() {
        let ms = 1_000_000;
        let mut d = Decimation::new(250.0, 1000.0);
        assert!(d.take(0));
        let mut same = d.retuned(250.0, 1000.0);
        assert!(!same.take(ms), "still in the interval of stamp 0");
        let mut faster = d.retuned(500.0, 1000.0);
        assert!(faster.take(ms) && !faster.take(ms + 1) && faster.take(2 * ms));
    }

    #[test]
    fn a_window_restarts_its_mean_and_maximum_but_not_the_runs_mean() {
        let mut w = Windowed::default();
        w.add(1.0);
        w.add(3.0);
        assert_eq!(
            (w.window_count(), w.window_mean(), w.window_max()),
            (2, 2.0, 3.0)
        );
        w.new_window();
        w.add(5.0);
        assert_eq!(
            (w.window_count(), w.window_mean(), w.window_max()),
            (1, 5.0, 5.0)
        );
        assert_eq!(w.mean(), 3.0);
    }

    #[test]
    fn held_off_moves_the_silence_forward_but_never_past_now() {
        assert_eq!(held_off(1.0, 0.25, 2.0), 1.25);
        assert_eq!(held_off(1.0, -0.5, 2.0), 1.0);
        assert_eq!(held_off(1.0, 5.0, 2.0), 2.0);
    }
}
