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

#[cfg(test)]
mod tests {
    use super::*;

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
