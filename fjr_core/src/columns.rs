//! The offline simulator's columns: one entry of [`COLUMNS`] per column of `fjr sim`'s CSV, its
//! header name next to the function that gives its value, so a column cannot get out of step with
//! its header. The CSV writer (`fjr::output::csv`) and the Python module (`fjr.simulate`, whose
//! arrays are these columns) both read this one table, so they give the same numbers.

use crate::sim::{Sample, Scenario};
use std::fmt;

/// The value of one cell: a number (written with `{}`, the shortest text that reads back as the
/// same `f64`) or a word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// A number.
    Num(f64),
    /// A word, e.g. the controller mode.
    Text(&'static str),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<&'static str> for Cell {
    fn from(s: &'static str) -> Self {
        Cell::Text(s)
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cell::Num(v) => fmt::Display::fmt(v, f),
            Cell::Text(s) => f.write_str(s),
        }
    }
}

/// One CSV column: its header and its value for a sample of a scenario.
#[derive(Clone, Copy)]
pub struct Column {
    /// Header name.
    pub name: &'static str,
    /// The value in the row of a sample.
    pub value: fn(&Sample, &Scenario) -> Cell,
}

/// The columns, in file order.
#[rustfmt::skip]
pub const COLUMNS: &[Column] = &[
    Column { name: "t", value: |s, _| s.t.into() },
    Column { name: "q1", value: |s, _| s.state.q.x.into() },
    Column { name: "q2", value: |s, _| s.state.q.y.into() },
    Column { name: "dq1", value: |s, _| s.state.dq.x.into() },
    Column { name: "dq2", value: |s, _| s.state.dq.y.into() },
    Column { name: "theta1", value: |s, _| s.state.theta.x.into() },
    Column { name: "theta2", value: |s, _| s.state.theta.y.into() },
    Column { name: "dtheta1", value: |s, _| s.state.dtheta.x.into() },
    Column { name: "dtheta2", value: |s, _| s.state.dtheta.y.into() },
    Column { name: "tau1", value: |s, _| s.out.tau.x.into() },
    Column { name: "tau2", value: |s, _| s.out.tau.y.into() },
    Column { name: "fx", value: |s, _| s.f_e.x.into() },
    Column { name: "fy", value: |s, _| s.f_e.y.into() },
    Column { name: "omega", value: |s, _| s.out.terms.omega.into() },
    Column { name: "e_o1", value: |s, _| s.out.terms.e_o.x.into() },
    Column { name: "e_o2", value: |s, _| s.out.terms.e_o.y.into() },
    Column { name: "qd1", value: |_, sc| sc.controller.q_d.x.into() },
    Column { name: "qd2", value: |_, sc| sc.controller.q_d.y.into() },
    Column { name: "beta", value: |s, _| s.out.terms.beta.into() },
    Column { name: "omega_raw", value: |s, _| s.out.terms.omega_raw.into() },
    Column { name: "theta_d1", value: |s, _| s.out.terms.theta_d.x.into() },
    Column { name: "theta_d2", value: |s, _| s.out.terms.theta_d.y.into() },
    Column { name: "theta_hat_d1", value: |s, _| s.out.terms.theta_hat_d.x.into() },
    Column { name: "theta_hat_d2", value: |s, _| s.out.terms.theta_hat_d.y.into() },
    Column { name: "s1", value: |s, _| s.out.terms.s.x.into() },
    Column { name: "s2", value: |s, _| s.out.terms.s.y.into() },
    Column { name: "mode", value: |s, _| s.out.mode.as_str().into() },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_are_unique_and_mode_is_last() {
        let mut names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
        assert_eq!(names.last(), Some(&"mode"));
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), COLUMNS.len());
    }

    #[test]
    fn cells_print_like_plain_display() {
        for v in [0.1 + 0.2, -1.0e-300, 12.0, f64::NAN, 1.0 / 3.0] {
            assert_eq!(Cell::from(v).to_string(), format!("{v}"));
        }
        assert_eq!(Cell::from("compliance").to_string(), "compliance");
    }
}
