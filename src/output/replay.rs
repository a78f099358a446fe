//! What `fjr replay` prints: the comparison table (per joint max and RMS difference), the first
//! period beyond the tolerance, the mode transitions recorded and replayed, the verdict.

use crate::replay::compare::{Comparison, ModeComparison};
use fjr_core::controller::Mode;
use std::fmt::Write as _;

/// The per-joint table of a comparison of `what` (e.g. `τ`) in `unit`, and the lines about the
/// first period beyond the tolerance. `t0` is the stamp \[ns\] times are counted from.
pub fn comparison(c: &Comparison, what: &str, unit: &str, t0: i64) -> String {
    let mut s = format!(
        "  joint  {:<16}  RMS Δ{what} [{unit}]\n",
        format!("max |Δ{what}| [{unit}]")
    );
    for (j, d) in c.joints.iter().enumerate() {
        let _ = writeln!(s, "  {:<5}  {:<16e}  {:e}", j + 1, d.max_abs, d.rms);
    }
    if c.differing == 0 {
        let _ = writeln!(
            s,
            "  identical: {} of {} periods equal bit for bit",
            c.periods, c.periods
        );
    } else {
        let _ = writeln!(
            s,
            "  {} of {} periods differ, {} beyond the tolerance {:e} {unit}",
            c.differing, c.periods, c.beyond, c.tolerance
        );
    }
    if let Some(d) = &c.first_beyond {
        let _ = writeln!(
            s,
            "  first period beyond the tolerance: #{} at t = {:.4} s (stamp {} ns): recorded {what} ({:e}, {:e}), replayed ({:e}, {:e}), |Δ{what}| = {:e} {unit}",
            d.index,
            (d.stamp - t0) as f64 * 1e-9,
            d.stamp,
            d.recorded.x,
            d.recorded.y,
            d.replayed.x,
            d.replayed.y,
            d.max_abs()
        );
    }
    s
}

fn sequence(items: impl Iterator<Item = (Option<f64>, Mode)>) -> String {
    let v: Vec<String> = items
        .map(|(t, m)| match t {
            Some(t) => format!("{} ({t:.4} s)", m.as_str()),
            None => m.as_str().to_string(),
        })
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(" -> ")
    }
}

/// The recorded and replayed mode transitions, times counted from `t0` \[s\].
pub fn modes(m: &ModeComparison, t0: f64) -> String {
    let mut s = String::new();
    let source = match m.recorded.first() {
        Some((Some(_), _)) => " (fjr/controller/state)",
        Some((None, _)) => " (fjr/controller/mode)",
        None => "",
    };
    let _ = writeln!(
        s,
        "  modes recorded{source}: {}",
        sequence(m.recorded.iter().map(|(t, md)| (t.map(|t| t - t0), *md)))
    );
    let verdict = if m.unrecorded {
        "nothing recorded to compare"
    } else if m.same() {
        "the same"
    } else {
        "DIFFERENT"
    };
    let _ = writeln!(
        s,
        "  modes replayed: {} — {verdict}",
        sequence(m.replayed.iter().map(|(t, md)| (Some(t - t0), *md)))
    );
    s
}

/// The verdict line.
pub fn verdict(same: bool, tolerance: f64) -> String {
    if same && tolerance == 0.0 {
        "fjr replay: reproduced bit for bit\n".into()
    } else if same {
        format!("fjr replay: reproduced within {tolerance:e}\n")
    } else {
        format!("fjr replay: DIFFERS beyond the tolerance {tolerance:e} (exit code 4)\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::compare::{compare, compare_modes};
    use fjr_core::nalgebra::Vector2;

    #[test]
    fn the_table_names_the_first_difference() {
        let c = compare(
            [
                (1_000_000, Vector2::new(1.0, 2.0), Vector2::new(1.0, 2.0)),
                (2_000_000, Vector2::new(1.0, 2.0), Vector2::new(1.0, 2.5)),
            ],
            0.0,
        );
        let s = comparison(&c, "τ", "N·m", 1_000_000);
        assert!(
            s.contains("1 of 2 periods differ, 1 beyond the tolerance 0e0 N·m"),
            "{s}"
        );
        assert!(s.contains("#1 at t = 0.0010 s (stamp 2000000 ns)"), "{s}");
        assert!(s.contains("|Δτ| = 5e-1 N·m"), "{s}");
        let same = compare([(0, Vector2::new(1.0, 2.0), Vector2::new(1.0, 2.0))], 0.0);
        assert!(comparison(&same, "q", "rad", 0).contains("identical: 1 of 1 periods"));
    }

    #[test]
    fn modes_and_verdicts() {
        use Mode::*;
        let m = compare_modes(
            &[(10.0, VibrationSuppression), (17.0, Compliance)],
            &[],
            &[(10.0, VibrationSuppression), (17.0, Compliance)],
        );
        let s = modes(&m, 10.0);
        assert!(s.contains("recorded (fjr/controller/state): vibration_suppression (0.0000 s) -> compliance (7.0000 s)"), "{s}");
        assert!(s.contains("— the same"), "{s}");
        assert!(verdict(true, 0.0).contains("bit for bit"));
        assert!(verdict(false, 1e-9).contains("exit code 4"));
    }
}
