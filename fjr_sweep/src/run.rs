//! One run, judged: the closed loop of `fjr sim` (the same loop, `sim::run_delayed`), its metrics
//! accumulated as it goes, the motor energy, and the gain checker's verdict, Eqs.(46), (47), (57).

use crate::metrics::MetricsAcc;
use fjr_core::gains::{self, Condition};
use fjr_core::metrics::Metrics;
use fjr_core::sim::{self, Scenario};

/// The gain checker's conditions in the order `fjr_core::gains::check` returns them, as result
/// columns: Eq.(46), Eq.(47) at ω = 1 and ω = 0, Eq.(57) lines 1–3.
pub const CONDITION_COLUMNS: [&str; 6] = [
    "eq46",
    "eq47_omega1",
    "eq47_omega0",
    "eq57_line1",
    "eq57_line2",
    "eq57_line3",
];

/// What one run is judged by.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The metrics, as `fjr sim --metrics-json` writes them.
    pub metrics: Metrics,
    /// ∫ Σᵢ |τᵢ θ̇ᵢ| dt \[J\] (see [`MetricsAcc::energy`]).
    pub energy: f64,
    /// The gain checker's verdict, one flag per entry of [`CONDITION_COLUMNS`].
    pub conditions: [bool; 6],
    /// True when the run did not diverge and, for every joint with a step, settled into its 2 %
    /// band before the first force event and is inside that band at the end.
    pub settled: bool,
}

/// The gain checker's conditions for a scenario (as `fjr check-gains` evaluates them).
pub fn check_gains(sc: &Scenario) -> Vec<Condition> {
    gains::check(&sc.controller, &sc.plant.model, &sc.plant.initial.q)
}

/// Runs `sc` with commands acting `delay_periods` late (0: at once, as `fjr sim` by default).
pub fn judge(sc: &Scenario, delay_periods: usize) -> Outcome {
    let mut acc = MetricsAcc::new(sc);
    let div = sim::run_delayed(sc, delay_periods, |s| acc.push(s, sc.events.active(s.t)));
    let metrics = acc.finish(div.as_ref());
    let checks = check_gains(sc);
    let mut conditions = [false; 6];
    for (flag, c) in conditions.iter_mut().zip(&checks) {
        *flag = c.pass;
    }
    let step = sc.controller.q_d - sc.plant.initial.q;
    let settled = metrics.diverged.is_none()
        && (0..2).all(|i| {
            step[i].abs() <= 1e-12
                || (metrics.settling_time[i].is_some()
                    && metrics.final_error[i] <= 0.02 * step[i].abs())
        });
    Outcome {
        metrics,
        energy: acc.energy(),
        conditions,
        settled,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamInput;
    use std::path::PathBuf;

    fn paper(overrides: &[&str]) -> Scenario {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let input = ParamInput::from_paths(
            &[root.join("config/paper.yaml")],
            overrides.iter().map(|s| s.to_string()).collect(),
        )
        .unwrap();
        Scenario::from_params(&input.resolve().unwrap(), 12.0).unwrap()
    }

    #[test]
    fn the_condition_columns_follow_the_checkers_order() {
        let labels: Vec<String> = check_gains(&paper(&[]))
            .into_iter()
            .map(|c| c.label)
            .collect();
        assert_eq!(
            labels,
            [
                "Eq.(46)",
                "Eq.(47) at ω = 1",
                "Eq.(47) at ω = 0",
                "Eq.(57) line 1",
                "Eq.(57) line 2",
                "Eq.(57) line 3"
            ]
        );
    }

    #[test]
    fn the_papers_run_settles_with_one_condition_holding_and_the_literal_one_does_not() {
        let o = judge(&paper(&[]), 0);
        assert!(o.settled, "{:?}", o.metrics);
        assert_eq!(o.conditions, [false, false, false, false, true, false]);
        assert!(o.energy > 0.0);
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let input = ParamInput::from_paths(
            &[
                root.join("config/paper.yaml"),
                root.join("config/scenarios/paper_literal.yaml"),
            ],
            vec![],
        )
        .unwrap();
        let sc = Scenario::from_params(&input.resolve().unwrap(), 12.0).unwrap();
        let o = judge(&sc, 0);
        assert!(o.metrics.diverged.is_some() && !o.settled);
    }
}
