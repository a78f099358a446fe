//! One result row: the run's index, its axis values, its outcome, and its CSV text. The columns
//! are the same for the CLI's CSV and the Python module's table.

use crate::run::{Outcome, CONDITION_COLUMNS};
use crate::spec::Spec;
use std::fmt::Write as _;

/// The outcome columns after `run` and the axes, in order. The six condition columns are
/// [`CONDITION_COLUMNS`] (spelled there only, in the gain checker's order).
pub const OUTCOME_COLUMNS: &[&str] = &concat::<24>(&[
    &[
        "status",
        "error",
        "diverged_at",
        "settled",
        "overshoot_pct1",
        "overshoot_pct2",
        "settling_time1",
        "settling_time2",
        "final_error1",
        "final_error2",
        "final_error_norm",
        "max_abs_tau1",
        "max_abs_tau2",
        "max_excursion_during_events",
        "saturated_fraction",
        "energy",
    ],
    &CONDITION_COLUMNS,
    &["conditions_holding", "conditions_all"],
]);

/// The column lists `parts` one after the other (N: their total length, checked at compile time).
const fn concat<const N: usize>(parts: &[&[&'static str]]) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut k, mut p) = (0, 0);
    while p < parts.len() {
        let mut i = 0;
        while i < parts[p].len() {
            out[k] = parts[p][i];
            k += 1;
            i += 1;
        }
        p += 1;
    }
    assert!(k == N, "OUTCOME_COLUMNS: N is not the number of columns");
    out
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The run's index in the sweep.
    pub run: usize,
    /// The axes' values (for a `scale` axis, the factor).
    pub values: Vec<f64>,
    /// The outcome, or why the run's parameters were refused.
    pub outcome: Result<Outcome, String>,
}

/// The header of a sweep's result table.
pub fn header(spec: &Spec) -> Vec<String> {
    let mut h = vec!["run".to_string()];
    h.extend(spec.axes.iter().map(|a| a.key.clone()));
    h.extend(OUTCOME_COLUMNS.iter().map(|s| s.to_string()));
    h
}

/// A field quoted for CSV when it needs it (commas, quotes, line breaks).
pub fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The header line (no newline).
pub fn header_line(spec: &Spec) -> String {
    header(spec)
        .iter()
        .map(|h| quote(h))
        .collect::<Vec<_>>()
        .join(",")
}

impl Row {
    /// The row as one CSV line (no newline): numbers as the shortest text that reads back as the
    /// same f64 (as `fjr sim`'s CSV), an empty field for none, `true`/`false` for flags.
    pub fn csv_line(&self) -> String {
        let mut s = self.run.to_string();
        let num = |s: &mut String, x: f64| {
            let _ = write!(s, ",{x}");
        };
        let opt = |s: &mut String, x: Option<f64>| match x {
            Some(x) => num(s, x),
            None => s.push(','),
        };
        for &v in &self.values {
            num(&mut s, v);
        }
        match &self.outcome {
            Err(e) => {
                let _ = write!(s, ",invalid,{}", quote(e));
                // Every outcome column after status and error stays empty.
                for _ in 2..OUTCOME_COLUMNS.len() {
                    s.push(',');
                }
            }
            Ok(o) => {
                let m = &o.metrics;
                let status = if m.diverged.is_some() {
                    "diverged"
                } else {
                    "ok"
                };
                let _ = write!(
                    s,
                    ",{status},{}",
                    quote(m.diverged.as_deref().unwrap_or(""))
                );
                opt(&mut s, m.diverged_at);
                let _ = write!(s, ",{}", o.settled);
                for x in m.overshoot_pct {
                    num(&mut s, x);
                }
                for x in m.settling_time {
                    opt(&mut s, x);
                }
                for x in m.final_error {
                    num(&mut s, x);
                }
                num(&mut s, m.final_error_norm);
                for x in m.max_abs_tau {
                    num(&mut s, x);
                }
                opt(&mut s, m.max_excursion_during_events);
                num(&mut s, m.saturated_fraction);
                num(&mut s, o.energy);
                for c in o.conditions {
                    let _ = write!(s, ",{c}");
                }
                let holding = o.conditions.iter().filter(|&&c| c).count();
                let _ = write!(s, ",{holding},{}", holding == CONDITION_COLUMNS.len());
            }
        }
        s
    }
}

/// Runs run `i` of `spec` and judges it.
pub fn run(spec: &Spec, i: usize) -> Row {
    let values = spec.values(i);
    let outcome = spec
        .scenario(i)
        .map(|sc| crate::run::judge(&sc, spec.delay_periods))
        .map_err(|e| e.to_string());
    Row {
        run: i,
        values,
        outcome,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// The CSV line of a judged run has one field per header column, and the condition columns
    /// (named in `run::CONDITION_COLUMNS` only) hold the run's condition flags in that order.
    #[test]
    fn a_rows_fields_line_up_with_the_header() {
        let text = "base: {params_files: [config/paper.yaml]}\nduration: 0.2\ndesign: grid\nparameters:\n  controller:gains.lambda_theta: {range: [2.0, 40.0], steps: 2}\n";
        let spec =
            Spec::parse(text, &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")).unwrap();
        let header = header(&spec);
        assert_eq!(header.len(), 2 + OUTCOME_COLUMNS.len());
        for i in 0..spec.runs() {
            let r = run(&spec, i);
            let o = r.outcome.as_ref().unwrap();
            let line = r.csv_line();
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), header.len(), "{line}");
            let field = |name: &str| fields[header.iter().position(|h| h == name).unwrap()];
            for (name, flag) in CONDITION_COLUMNS.iter().zip(o.conditions) {
                assert_eq!(field(name), flag.to_string(), "{name} in {line}");
            }
            let holding = o.conditions.iter().filter(|&&c| c).count();
            assert_eq!(field("conditions_holding"), holding.to_string());
            assert_eq!(field("conditions_all"), (holding == 6).to_string());
            assert_eq!(field("status"), "ok");
        }
    }
}
