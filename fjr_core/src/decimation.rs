//! A per-period stream at a lower rate ([`Decimation`]): the users' topics at `user_topics.rate`.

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
}
