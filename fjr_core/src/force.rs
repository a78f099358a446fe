//! Scheduled external force events at the tip, Eq.(63).

use nalgebra::Vector2;

/// One trapezoidal force event, Eq.(63): zero before `start`, a linear ramp of length `ramp` up to
/// `force`, held, and a linear ramp back to zero ending at `end`.
///
/// Eq.(63) as printed jumps at t₂ − δt (its fourth line reads aᵢ − aᵢ(t₂ − t)/δt, which is 0 at
/// t₂ − δt); we implement the evident intent, the symmetric ramp down aᵢ(t₂ − t)/δt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceEvent {
    /// t₁ \[s\].
    pub start: f64,
    /// t₂ \[s\].
    pub end: f64,
    /// δt \[s\], ≥ 0, at most half the event length.
    pub ramp: f64,
    /// a = (a₁, a₂) \[N\], in the base frame.
    pub force: Vector2<f64>,
}

impl ForceEvent {
    /// The paper's compliance event: t₁ = 7 s, t₂ = 8.5 s, δt = 0.04 s, a = (1.5, −2) N.
    pub fn paper() -> Self {
        Self {
            start: 7.0,
            end: 8.5,
            ramp: 0.04,
            force: Vector2::new(1.5, -2.0),
        }
    }

    /// Scalar envelope in \[0, 1\] at time `t`.
    pub fn envelope(&self, t: f64) -> f64 {
        if t <= self.start || t >= self.end {
            0.0
        } else if self.ramp > 0.0 && t < self.start + self.ramp {
            (t - self.start) / self.ramp
        } else if self.ramp > 0.0 && t > self.end - self.ramp {
            (self.end - t) / self.ramp
        } else {
            1.0
        }
    }

    /// f_e(t) of this event.
    pub fn force_at(&self, t: f64) -> Vector2<f64> {
        self.force * self.envelope(t)
    }
}

/// A set of scheduled events; overlapping events add.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ForceSchedule {
    /// The events.
    pub events: Vec<ForceEvent>,
}

impl ForceSchedule {
    /// Sum of every event's force at time `t`.
    pub fn force_at(&self, t: f64) -> Vector2<f64> {
        self.events.iter().map(|e| e.force_at(t)).sum()
    }

    /// True when some event is active (non-zero envelope window) at `t`.
    pub fn active(&self, t: f64) -> bool {
        self.events.iter().any(|e| t > e.start && t < e.end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_event_follows_eq63() {
        let e = ForceEvent::paper();
        assert_eq!(e.force_at(7.0), Vector2::zeros());
        assert!((e.force_at(7.02) - Vector2::new(0.75, -1.0)).norm() < 1e-12);
        assert_eq!(e.force_at(8.0), Vector2::new(1.5, -2.0));
        assert!((e.force_at(8.48) - Vector2::new(0.75, -1.0)).norm() < 1e-9);
        assert_eq!(e.force_at(8.5), Vector2::zeros());
        assert_eq!(e.force_at(9.0), Vector2::zeros());
    }

    #[test]
    fn envelope_is_continuous() {
        let e = ForceEvent::paper();
        let mut t = 6.9;
        let mut prev = e.envelope(t);
        while t < 8.6 {
            t += 1e-4;
            let v = e.envelope(t);
            assert!((v - prev).abs() <= 1e-4 / e.ramp + 1e-9, "jump at t = {t}");
            prev = v;
        }
    }
}
