//! The pure parts of a replay: which recorded states the controller answered ([`answered`]), and
//! how far the replayed values are from the recorded ones ([`compare`]: per joint max and RMS
//! difference, the first period beyond the tolerance; [`compare_modes`]: the mode transitions).

use super::Stamp;
use fjr_core::controller::Mode;
use fjr_core::nalgebra::Vector2;

/// The answered states as the recorded commands name them: every `fjr/torque_cmd` carries the
/// stamp of the state it answers. Sorted by stamp, each stamp once (a resent state is answered
/// again with the same command; the first is kept).
pub fn answered(commands: &[(Stamp, Vector2<f64>)]) -> Vec<(Stamp, Vector2<f64>)> {
    let mut v = commands.to_vec();
    // A stable sort keeps the first of equal stamps first.
    v.sort_by_key(|c| c.0);
    v.dedup_by_key(|c| c.0);
    v
}

/// The difference on one joint over all periods compared.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDiff {
    /// max |replayed − recorded| (∞ if a value is not finite).
    pub max_abs: f64,
    /// √(mean (replayed − recorded)²).
    pub rms: f64,
}

/// One period that differs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// Its index among the periods compared.
    pub index: usize,
    /// Its stamp.
    pub stamp: Stamp,
    /// The recorded value.
    pub recorded: Vector2<f64>,
    /// The replayed value.
    pub replayed: Vector2<f64>,
}

impl Difference {
    /// The larger of the two joints' |difference| (∞ if not finite).
    pub fn max_abs(&self) -> f64 {
        abs_diff(&self.replayed, &self.recorded).max()
    }
}

/// How far the replayed values are from the recorded ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Periods compared.
    pub periods: usize,
    /// Per joint.
    pub joints: [JointDiff; 2],
    /// Periods with any difference at all (not bit for bit).
    pub differing: usize,
    /// Periods with a difference beyond the tolerance.
    pub beyond: usize,
    /// The first of them.
    pub first_beyond: Option<Difference>,
    /// The tolerance \[the values' unit\].
    pub tolerance: f64,
}

impl Comparison {
    /// True when no period differs beyond the tolerance.
    pub fn within(&self) -> bool {
        self.beyond == 0
    }
}

/// |a − b| per joint, ∞ where it is not finite (NaN included).
fn abs_diff(a: &Vector2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    (a - b).map(|d| {
        if d.is_finite() {
            d.abs()
        } else {
            f64::INFINITY
        }
    })
}

/// Compares `(stamp, recorded, replayed)` period by period: beyond `tolerance` means
/// |replayed − recorded| > tolerance on either joint (a non-finite difference always is).
pub fn compare(
    periods: impl IntoIterator<Item = (Stamp, Vector2<f64>, Vector2<f64>)>,
    tolerance: f64,
) -> Comparison {
    let mut c = Comparison {
        periods: 0,
        joints: [JointDiff::default(); 2],
        differing: 0,
        beyond: 0,
        first_beyond: None,
        tolerance,
    };
    let mut sq = [0.0f64; 2];
    for (index, (stamp, recorded, replayed)) in periods.into_iter().enumerate() {
        c.periods += 1;
        let d = abs_diff(&replayed, &recorded);
        for j in 0..2 {
            c.joints[j].max_abs = c.joints[j].max_abs.max(d[j]);
            sq[j] += d[j] * d[j];
        }
        // Bit for bit: the same value (so also 0.0 against -0.0 is a difference of 0, as f64 says).
        if replayed != recorded {
            c.differing += 1;
        }
        if d.iter().any(|&x| x > tolerance) {
            c.beyond += 1;
            c.first_beyond.get_or_insert(Difference {
                index,
                stamp,
                recorded,
                replayed,
            });
        }
    }
    if c.periods > 0 {
        for (joint, sq) in c.joints.iter_mut().zip(sq) {
            joint.rms = (sq / c.periods as f64).sqrt();
        }
    }
    c
}

/// The transitions of a sequence of modes: each value where it differs from the one before.
pub fn transitions<T: Copy>(seq: impl IntoIterator<Item = (T, Mode)>) -> Vec<(T, Mode)> {
    let mut out: Vec<(T, Mode)> = Vec::new();
    for (t, m) in seq {
        if out.last().map(|l| l.1) != Some(m) {
            out.push((t, m));
        }
    }
    out
}

/// The recorded mode transitions against the replayed ones.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeComparison {
    /// Recorded: (stamp \[s\] if known, mode). The times come from `fjr/controller/state` (each
    /// answer's stamp and mode); from `fjr/controller/mode` alone (no stamp) they are unknown.
    pub recorded: Vec<(Option<f64>, Mode)>,
    /// Replayed: (stamp \[s\], mode), over the time the recording covers.
    pub replayed: Vec<(f64, Mode)>,
    /// Nothing recorded to compare with.
    pub unrecorded: bool,
}

impl ModeComparison {
    /// Timed: the same modes in the same order at the same stamps. Untimed: the recorded sequence
    /// is the replayed one, or its end (a latched mode topic recorded from a later value on).
    pub fn same(&self) -> bool {
        if self.unrecorded {
            return true;
        }
        let timed = self.recorded.first().is_some_and(|r| r.0.is_some());
        let n = self.recorded.len();
        if timed {
            n == self.replayed.len()
                && self
                    .recorded
                    .iter()
                    .zip(&self.replayed)
                    .all(|((tr, mr), (tp, mp))| mr == mp && *tr == Some(*tp))
        } else {
            n <= self.replayed.len()
                && self
                    .recorded
                    .iter()
                    .zip(&self.replayed[self.replayed.len() - n..])
                    .all(|((_, mr), (_, mp))| mr == mp)
        }
    }
}

/// Compares the replayed modes (`replayed`: (stamp \[s\], mode) of every replayed answer) with
/// the recorded ones: timed, from the per-answer modes of `fjr/controller/state` (`timed`), over
/// the stamps it covers, when the bag has them; else untimed from `fjr/controller/mode`
/// (`published`, one message per change).
pub fn compare_modes(
    timed: &[(f64, Mode)],
    published: &[Mode],
    replayed: &[(f64, Mode)],
) -> ModeComparison {
    let mut sorted = timed.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (recorded, from): (Vec<(Option<f64>, Mode)>, f64) = match sorted.first() {
        Some(first) => (
            transitions(sorted.iter().map(|&(t, m)| (Some(t), m))),
            first.0,
        ),
        None => (
            transitions(published.iter().map(|&m| (None, m))),
            f64::NEG_INFINITY,
        ),
    };
    ModeComparison {
        unrecorded: recorded.is_empty(),
        recorded,
        replayed: transitions(replayed.iter().copied().filter(|(t, _)| *t >= from)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Mode::{Compliance as C, Transition as T, VibrationSuppression as V};

    fn v(a: f64, b: f64) -> Vector2<f64> {
        Vector2::new(a, b)
    }

    #[test]
    fn answered_states_are_the_command_stamps_once_each_in_order() {
        let cmds = [
            (2, v(2.0, 0.0)),
            (1, v(1.0, 0.0)),
            (2, v(9.0, 9.0)), // a resend's answer: the first is kept
            (3, v(3.0, 0.0)),
        ];
        assert_eq!(
            answered(&cmds),
            [(1, v(1.0, 0.0)), (2, v(2.0, 0.0)), (3, v(3.0, 0.0))]
        );
        assert!(answered(&[]).is_empty());
    }

    #[test]
    fn statistics_by_hand() {
        let periods = [
            (10, v(1.0, 2.0), v(1.0, 2.0)),
            (20, v(1.0, 2.0), v(1.5, 2.0)),
            (30, v(0.0, 0.0), v(0.0, -2.0)),
            (40, v(3.0, 3.0), v(3.0, 3.0)),
        ];
        let c = compare(periods, 0.0);
        assert_eq!((c.periods, c.differing, c.beyond), (4, 2, 2));
        assert_eq!(c.joints[0].max_abs, 0.5);
        assert_eq!(c.joints[1].max_abs, 2.0);
        assert_eq!(c.joints[0].rms, (0.25f64 / 4.0).sqrt());
        assert_eq!(c.joints[1].rms, (4.0f64 / 4.0).sqrt());
        let first = c.first_beyond.unwrap();
        assert_eq!((first.index, first.stamp, first.max_abs()), (1, 20, 0.5));
        assert!(!c.within());
        // A tolerance between the two differences lets the smaller one through.
        let c = compare(periods, 1.0);
        assert_eq!((c.differing, c.beyond), (2, 1));
        assert_eq!(c.first_beyond.unwrap().stamp, 30);
        assert!(compare(periods, 2.0).within(), "at the tolerance is within");
    }

    #[test]
    fn identical_is_zero_everywhere_and_nothing_is_within() {
        let same = [
            (1, v(0.1, -0.2), v(0.1, -0.2)),
            (2, v(0.0, 0.0), v(-0.0, 0.0)),
        ];
        let c = compare(same, 0.0);
        assert_eq!((c.differing, c.beyond, c.first_beyond), (0, 0, None));
        assert_eq!(c.joints, [JointDiff::default(); 2]);
        let empty = compare(std::iter::empty(), 0.0);
        assert_eq!((empty.periods, empty.joints[0].rms), (0, 0.0));
    }

    #[test]
    fn a_non_finite_value_is_beyond_any_tolerance() {
        let c = compare([(1, v(1.0, 1.0), v(f64::NAN, 1.0))], 1e9);
        assert_eq!(c.beyond, 1);
        assert_eq!(c.joints[0].max_abs, f64::INFINITY);
        assert_eq!(c.first_beyond.unwrap().max_abs(), f64::INFINITY);
    }

    #[test]
    fn transitions_drop_repeats() {
        let seq = [(0, V), (1, V), (2, T), (3, C), (4, C), (5, T), (6, V)];
        assert_eq!(transitions(seq), [(0, V), (2, T), (3, C), (5, T), (6, V)]);
    }

    #[test]
    fn modes_compare_by_sequence_and_by_stamp_when_recorded() {
        let replayed = [(0.0, V), (0.001, V), (7.0, C), (8.5, T), (8.6, V)];
        // Timed, from the controller's state topic (out of order in the bag is fine).
        let timed = [(0.0, V), (7.0, C), (0.001, V), (8.5, T), (8.6, V)];
        let m = compare_modes(&timed, &[], &replayed);
        assert!(m.same(), "{m:?}");
        assert_eq!(m.recorded.len(), 4);
        // Recorded from a later answer on: compared from there.
        let m = compare_modes(&[(7.0, C), (0.001, V), (8.5, T), (8.6, V)], &[], &replayed);
        assert_eq!(m.replayed.first(), Some(&(0.001, V)));
        assert!(m.same(), "{m:?}");
        let late = [(0.0, V), (7.001, C), (8.5, T), (8.6, V)];
        assert!(!compare_modes(&late, &[], &replayed).same());
        // Untimed, from the mode topic: the sequence only.
        assert!(compare_modes(&[], &[V, C, T, V], &replayed).same());
        assert!(!compare_modes(&[], &[V, C, V], &replayed).same());
        // A latched topic recorded late starts with the mode in force then.
        assert!(compare_modes(&[], &[T, V], &replayed).same());
        assert!(!compare_modes(&[], &[C, V], &replayed).same());
        let none = compare_modes(&[], &[], &replayed);
        assert!(none.unrecorded && none.same());
    }
}
