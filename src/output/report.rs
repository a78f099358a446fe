//! The text the `fjr` commands print: run summaries with their mode transitions and metric tables,
//! the live status line of `fjr launch`, the lines of `fjr record`, the parameter reference.
//!
//! Every function returns the text (each line ending in `\n`, except the live lines, which start
//! with `\r` to overwrite the status line); the callers decide where it goes.

use crate::launch::LaunchResult;
use fjr_core::controller::Mode;
use fjr_core::metrics::Metrics;
use fjr_core::sim::{Divergence, Sample};
use std::fmt::Write as _;
use std::path::Path;

/// One line per mode transition: `  t =   7.0010 s  mode -> compliance`.
pub fn transitions(transitions: &[(f64, Mode)]) -> String {
    let mut s = String::new();
    for (t, mode) in transitions {
        let _ = writeln!(s, "  t = {t:8.4} s  mode -> {}", mode.as_str());
    }
    s
}

/// What `fjr sim` prints after a run: periods and law, the transitions, the metrics table.
pub fn sim_summary(
    periods: usize,
    dt: f64,
    law: &str,
    mode_transitions: &[(f64, Mode)],
    metrics: &Metrics,
) -> String {
    let mut s = format!("fjr sim: {periods} periods of {dt} s, law {law}\n");
    s.push_str(&transitions(mode_transitions));
    s.push_str(&metrics.table());
    s
}

/// The error line of a run that diverged (without the `\n`).
pub fn diverged(d: &Divergence) -> String {
    format!(
        "error: the run diverged at t = {:.4} s: {} (stopped)",
        d.t, d.reason
    )
}

/// The first line of `fjr launch`.
pub fn launch_header(law: &str, params_files: &str, clock_mode: &str, duration: f64) -> String {
    format!("fjr launch: {law} on {params_files}, {clock_mode} mode, {duration} s (Ctrl-C stops)\n")
}

/// The live status line of `fjr launch` (stderr, overwritten in place): the latest state.
pub fn live_status(s: &Sample) -> String {
    let e = s.out.terms.e_q;
    format!(
        "\r  t = {:8.3} s  mode {:<21} ω {:.3}  q ({:+.4}, {:+.4})  e_q ({:+.4}, {:+.4})",
        s.t,
        s.out.mode.as_str(),
        s.out.terms.omega,
        s.state.q.x,
        s.state.q.y,
        e.x,
        e.y
    )
}

/// The live line of a mode published on `fjr/controller/mode` at scenario time `t` (it blanks the
/// rest of the status line it overwrites).
pub fn live_mode(t: f64, mode: Mode) -> String {
    format!(
        "\r  t = {t:8.3} s  mode -> {}{}",
        mode.as_str(),
        " ".repeat(30)
    )
}

/// What `fjr launch` prints after the run, `wall` seconds after it started: what was observed,
/// the nodes' counters, DDS trouble if any, the transitions and the metrics table.
pub fn launch_summary(r: &LaunchResult, wall: f64) -> String {
    let t = r.samples.last().map_or(0.0, |s| s.t);
    let mut s = format!(
        "fjr launch: {} states observed over {t:.3} s of scenario time in {wall:.2} s wall ({:.1}x real time)\n",
        r.samples.len(),
        t / wall.max(1e-9)
    );
    let (p, c) = (&r.plant.counters, &r.controller.counters);
    let _ = writeln!(
        s,
        "  plant: {} steps, {} commands, {} rejected, {} watchdog trips; controller: {} states answered, {} rejected",
        p.steps, p.commands, p.rejected_commands, p.watchdog_trips, c.answered, c.rejected
    );
    let l = &r.plant.latency;
    let _ = writeln!(
        s,
        "  state -> command (plant, in the loop): {}; {} of {} periods missed their answer ({:.2} ‰)",
        l.quantiles(),
        l.missed,
        l.judged(),
        l.missed_per_mille()
    );
    let dds = r.plant.publishers + r.controller.publishers;
    if dds != Default::default() {
        let _ = writeln!(
            s,
            "  DDS: {} samples refused, {} stalled writers replaced (a subscriber stopped acknowledging)",
            dds.failed, dds.rebuilds
        );
    }
    s.push_str(&transitions(&r.transitions));
    s.push_str(&r.metrics.table());
    s
}

/// The line `fjr record` prints once it is subscribed.
pub fn record_started(topics: usize, mcap: &Path, duration: Option<f64>) -> String {
    format!(
        "fjr record: recording {topics} topics into {} ({}; Ctrl-C stops)\n",
        mcap.display(),
        duration.map_or("no time limit".to_string(), |d| format!("{d} s"))
    )
}

/// One recorded topic in the summary of `fjr record`.
#[derive(Debug, Clone)]
pub struct RecordedTopic<'a> {
    /// Absolute topic name.
    pub topic: &'a str,
    /// Messages written.
    pub count: u64,
    /// ROS 2 type name.
    pub type_name: String,
}

/// What `fjr record` prints after closing the bag: totals, one line per topic, the losses.
pub fn record_summary(
    messages: u64,
    seconds: f64,
    bag: &Path,
    topics: &[RecordedTopic<'_>],
    dropped: u64,
) -> String {
    let mut s = format!(
        "fjr record: {messages} messages in {seconds:.3} s -> {}\n",
        bag.display()
    );
    let width = topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
    for t in topics {
        let _ = writeln!(s, "  {:<width$}  {:>8}  {}", t.topic, t.count, t.type_name);
    }
    if dropped > 0 {
        let _ = writeln!(
            s,
            "  ({dropped} messages could not be read and are not in the bag)"
        );
    }
    s
}

/// The parameter reference of both nodes as Markdown tables (`fjr params`; also in the README).
pub fn param_reference() -> String {
    use fjr_core::config::{CONTROLLER_NODE, CONTROLLER_PARAMS, PLANT_NODE, PLANT_PARAMS};
    let mut s = String::new();
    for (node, specs) in [
        (PLANT_NODE, PLANT_PARAMS),
        (CONTROLLER_NODE, CONTROLLER_PARAMS),
    ] {
        s.push_str(&format!("#### `{node}`\n\n| name | type | default | rule | unit | runtime | description |\n|---|---|---|---|---|---|---|\n"));
        let defaults = fjr_core::params::ParamSet::defaults(specs);
        for sp in specs {
            s.push_str(&format!(
                "| `{}` | {} | `{}` | {} | {} | {} | {} |\n",
                sp.name,
                sp.ty.name(),
                defaults.get(sp.name),
                sp.rule.describe(),
                sp.unit,
                if sp.runtime { "yes" } else { "no" },
                sp.doc.replace('|', "\\|")
            ));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transition_lines() {
        assert_eq!(
            transitions(&[(0.0, Mode::VibrationSuppression), (7.001, Mode::Compliance)]),
            "  t =   0.0000 s  mode -> vibration_suppression\n  t =   7.0010 s  mode -> compliance\n"
        );
    }

    #[test]
    fn record_lines() {
        assert_eq!(
            record_started(9, Path::new("b/b_0.mcap"), None),
            "fjr record: recording 9 topics into b/b_0.mcap (no time limit; Ctrl-C stops)\n"
        );
        assert_eq!(
            record_started(2, Path::new("b/b_0.mcap"), Some(1.5)),
            "fjr record: recording 2 topics into b/b_0.mcap (1.5 s; Ctrl-C stops)\n"
        );
        let topics = [
            RecordedTopic {
                topic: "/clock",
                count: 12,
                type_name: "rosgraph_msgs/msg/Clock".into(),
            },
            RecordedTopic {
                topic: "/joint_states",
                count: 3,
                type_name: "sensor_msgs/msg/JointState".into(),
            },
        ];
        assert_eq!(
            record_summary(15, 0.25, Path::new("b"), &topics, 1),
            "fjr record: 15 messages in 0.250 s -> b\n\
             \x20 /clock               12  rosgraph_msgs/msg/Clock\n\
             \x20 /joint_states         3  sensor_msgs/msg/JointState\n\
             \x20 (1 messages could not be read and are not in the bag)\n"
        );
    }
}
