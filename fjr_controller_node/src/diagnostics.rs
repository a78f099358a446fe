//! The controller's `/diagnostics` status, built from plain values (no transport, no clock).

use crate::logic::Counters;
use fjr_core::config::CONTROLLER_NODE;
use fjr_core::controller::Mode;
use fjr_core::window::Windowed;
use fjr_msgs::{DiagnosticStatus, KeyValue};
use fjr_ros::port::other_type_note;
use fjr_ros::resilient::PublisherHealth;

/// How long answers took to publish: the mean over the run, the largest of the window.
pub type PublishTimes = Windowed;

/// Everything one controller status reports.
#[derive(Debug, Clone, Copy)]
pub struct ControllerReport<'a> {
    /// Control law (its parameter spelling).
    pub law: &'a str,
    /// Current mode (none before the first answer).
    pub mode: Option<Mode>,
    /// Current ω.
    pub omega: f64,
    /// States are stale: not commanding.
    pub stale: bool,
    /// Counters.
    pub counters: Counters,
    /// Refused samples and replaced writers.
    pub publishers: PublisherHealth,
    /// Publish times.
    pub publish_times: &'a PublishTimes,
    /// Publishers of another message type on the input topics (`fjr_ros::sentinel`).
    pub other_type_publishers: u64,
}

/// The controller's status: ERROR while states are stale, WARN before the first answer, after
/// rejected messages or while publishers of another type are on its inputs, OK otherwise.
pub fn status(r: &ControllerReport<'_>, hardware_id: String) -> DiagnosticStatus {
    let c = &r.counters;
    let level = if r.stale {
        DiagnosticStatus::ERROR
    } else if c.answered == 0 || c.rejected > 0 || r.other_type_publishers > 0 {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let mode = r.mode.map_or("-", |m| m.as_str());
    let mut message = if r.stale {
        "states stale: not commanding".to_string()
    } else if c.answered == 0 {
        "waiting for the first state".to_string()
    } else {
        format!("answering, mode {mode}")
    };
    message += &other_type_note(r.other_type_publishers, "input topics");
    DiagnosticStatus {
        level,
        name: format!("{CONTROLLER_NODE}: control loop"),
        message,
        hardware_id,
        values: [
            KeyValue::new("law", r.law),
            KeyValue::new("mode", mode),
            KeyValue::new("omega", format!("{:.6}", r.omega)),
            KeyValue::new("states_answered", c.answered),
            KeyValue::new("states_repeated", c.repeated),
            KeyValue::new("rejected_messages", c.rejected),
            KeyValue::new("out_of_order_states", c.out_of_order),
            KeyValue::new("saturated_periods", c.saturated),
            KeyValue::new("stale_events", c.stale_events),
            KeyValue::new("observer_restarts", c.observer_restarts),
            KeyValue::new("skipped_states", c.skipped_states),
            KeyValue::new("other_type_publishers", r.other_type_publishers),
            KeyValue::new(
                "mean_publish_time_us",
                format!("{:.1}", r.publish_times.mean() * 1e6),
            ),
            KeyValue::new(
                "max_publish_time_us",
                format!("{:.1}", r.publish_times.window_max() * 1e6),
            ),
        ]
        .into_iter()
        .chain(r.publishers.key_values())
        .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(stale: bool, answered: u64, rejected: u64, t: &PublishTimes) -> ControllerReport<'_> {
        ControllerReport {
            law: "unified",
            mode: (answered > 0).then_some(Mode::Compliance),
            omega: 0.05,
            stale,
            counters: Counters {
                answered,
                rejected,
                ..Default::default()
            },
            publishers: PublisherHealth::default(),
            publish_times: t,
            other_type_publishers: 0,
        }
    }

    #[test]
    fn level_and_message_follow_the_stream() {
        let t = PublishTimes::default();
        let s = status(&report(false, 0, 0, &t), String::new());
        assert_eq!(
            (s.level, s.message.as_str()),
            (DiagnosticStatus::WARN, "waiting for the first state")
        );
        let s = status(&report(false, 10, 0, &t), String::new());
        assert_eq!(
            (s.level, s.message.as_str()),
            (DiagnosticStatus::OK, "answering, mode compliance")
        );
        let s = status(&report(false, 10, 1, &t), String::new());
        assert_eq!(s.level, DiagnosticStatus::WARN);
        let s = status(&report(true, 10, 0, &t), String::new());
        assert_eq!(
            (s.level, s.message.as_str()),
            (DiagnosticStatus::ERROR, "states stale: not commanding")
        );
        let mut r = report(false, 10, 0, &t);
        r.other_type_publishers = 2;
        let s = status(&r, String::new());
        assert_eq!(
            (s.level, s.message.as_str()),
            (
                DiagnosticStatus::WARN,
                "answering, mode compliance; 2 publishers of another type on the input topics"
            )
        );
        let n = s.values.iter().find(|kv| kv.key == "other_type_publishers");
        assert_eq!(n.map(|kv| kv.value.as_str()), Some("2"));
    }

    #[test]
    fn publish_times_keep_the_mean_and_a_windowed_max() {
        let mut t = PublishTimes::default();
        for x in [1e-5, 3e-5] {
            t.add(x);
        }
        let s = status(&report(false, 2, 0, &t), "/c".into());
        let v = |k: &str| {
            s.values
                .iter()
                .find(|kv| kv.key == k)
                .unwrap()
                .value
                .clone()
        };
        assert_eq!(
            (v("mean_publish_time_us"), v("max_publish_time_us")),
            ("20.0".into(), "30.0".into())
        );
        assert_eq!(
            (v("mode"), v("omega"), v("writer_rebuilds")),
            ("compliance".into(), "0.050000".into(), "0".into())
        );
        t.new_window();
        t.add(1e-5);
        assert_eq!((t.window_max(), t.mean()), (1e-5, 5e-5 / 3.0));
    }
}
