//! Which recorded states the controller answered, with what, and the state it answered: the
//! evidence a bag holds, put together (pure; [`answered_states`]).
//!
//! - A recorded `fjr/torque_cmd` names the state it answers by its stamp: the strongest evidence,
//!   and its τ is what the replay is compared with.
//! - A recorded `fjr/controller/state` is published with every (new) answer: its stamp (seconds,
//!   f64, as the controller wrote `stamp.as_secs_f64()`) names the state, its τ and measurement are
//!   the answer's. It stands in where a recorder lost the command, or the plant's state (a
//!   recorder that subscribed to the controller's topics before the plant's, as
//!   `examples/record_bag.py` does when the controller starts first).
//! - In lockstep (every stamp on the grid k·dt) the plant publishes state k+1 only after it has
//!   applied the answer to state k, so every state followed by a later one was answered, even when
//!   the recorder missed the command (the first answer of a run, before it matched the controller).
//!   (A `use_sim_time` run on a clock of whole periods looks the same and is taken for lockstep.)

use super::compare::answered;
use super::recorded::Recording;
use super::Stamp;
use fjr_core::controller::{Measurement, Output};
use fjr_core::nalgebra::Vector2;
use fjr_msgs::Time;
use std::collections::{BTreeMap, HashMap};

/// One state the controller answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnsweredState {
    /// Its stamp.
    pub stamp: Stamp,
    /// The recorded answer's τ (command, else the controller's state), None if neither is in the
    /// bag (an answer implied by a lockstep plant's advance): fed, not compared.
    pub recorded: Option<Vector2<f64>>,
    /// The state answered (the plant's, else the controller's state's measurement), None if the bag
    /// holds neither: it cannot be fed.
    pub state: Option<Measurement>,
    /// The answer's output as `fjr/controller/state` recorded it (its terms: ω, e_o, θ̂_d, the
    /// unsaturated τ, …), if the bag has it.
    pub output: Option<Output>,
}

/// The recorded answer's published terms equal the replayed ones (bit for bit): what a saturated
/// τ hides (an observer restarted, or not) shows here.
pub fn same_terms(recorded: &Output, replayed: &Output) -> bool {
    let (a, b) = (&recorded.terms, &replayed.terms);
    recorded.tau == replayed.tau
        && recorded.mode == replayed.mode
        && a.omega == b.omega
        && a.omega_raw == b.omega_raw
        && a.beta == b.beta
        && a.e_q == b.e_q
        && a.s == b.s
        && a.theta_d == b.theta_d
        && a.theta_hat_d == b.theta_hat_d
        && a.e_o == b.e_o
        && a.e_s == b.e_s
        && a.p_q == b.p_q
        && a.p_theta == b.p_theta
        && a.p_theta_o == b.p_theta_o
        && a.tau_unsaturated == b.tau_unsaturated
}

/// A stamp as the controller writes it into `fjr/controller/state`.
pub fn stamp_secs(stamp: Stamp) -> f64 {
    Time::from_nanos_i64(stamp).as_secs_f64()
}

/// True when every stamp is a whole number of periods `dt`, rounded to ns as the plant stamps in
/// lockstep (k·dt·1e9 rounded). Realtime stamps (wall-clock ns) are not.
pub fn on_period_grid(stamps: impl IntoIterator<Item = Stamp>, dt: f64) -> bool {
    stamps.into_iter().all(|s| {
        let k = (s as f64 * 1e-9 / dt).round();
        (k * dt * 1e9).round() as Stamp == s
    })
}

/// The answered states of `rec`, by stamp (see the module for the evidence); `dt` is the control
/// period.
pub fn answered_states(rec: &Recording, dt: f64) -> Vec<AnsweredState> {
    let commands: BTreeMap<Stamp, Vector2<f64>> = answered(&rec.commands).into_iter().collect();
    // The controller's states by the bits of their stamp (first of each).
    let mut terms: HashMap<u64, (Measurement, Output)> = HashMap::new();
    for (t, m, out) in &rec.controller_states {
        terms.entry(t.to_bits()).or_insert((*m, *out));
    }
    let mut stamps: Vec<Stamp> = commands.keys().copied().collect();
    stamps.extend(
        rec.states
            .keys()
            .filter(|s| terms.contains_key(&stamp_secs(**s).to_bits())),
    );
    let lockstep = !rec.states.is_empty()
        && on_period_grid(rec.states.keys().chain(commands.keys()).copied(), dt);
    if lockstep {
        // Every state but the last was answered; the controller's states name theirs in seconds.
        stamps.extend(rec.states.keys().rev().skip(1));
        stamps.extend(rec.controller_states.iter().filter_map(|(t, _, _)| {
            let ns = (t * 1e9).round() as Stamp;
            (stamp_secs(ns) == *t && on_period_grid([ns], dt)).then_some(ns)
        }));
    }
    stamps.sort_unstable();
    stamps.dedup();
    stamps
        .into_iter()
        .map(|stamp| {
            let t = terms.get(&stamp_secs(stamp).to_bits());
            AnsweredState {
                stamp,
                recorded: commands.get(&stamp).copied().or(t.map(|t| t.1.tau)),
                state: rec.states.get(&stamp).map(|s| s.m).or(t.map(|t| t.0)),
                output: t.map(|t| t.1),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::recorded::{RecordedState, StateSource};
    use fjr_core::controller::Mode;

    fn m(x: f64) -> Measurement {
        Measurement {
            q: Vector2::new(x, 0.0),
            dq: Vector2::zeros(),
            theta: Vector2::zeros(),
            dtheta: Vector2::zeros(),
            f_e: Vector2::zeros(),
        }
    }

    fn out(x: f64) -> Output {
        Output {
            tau: Vector2::new(x, 0.0),
            mode: Mode::VibrationSuppression,
            terms: Default::default(),
        }
    }

    fn recording(states: &[Stamp], commands: &[Stamp], controller_states: &[Stamp]) -> Recording {
        Recording {
            states: states
                .iter()
                .map(|&s| {
                    (
                        s,
                        RecordedState {
                            m: m(s as f64),
                            tau: None,
                        },
                    )
                })
                .collect(),
            source: StateSource::Dynamic,
            state_topics: vec![],
            seen_stamps: vec![],
            commands: commands
                .iter()
                .map(|&s| (s, Vector2::new(s as f64, 1.0)))
                .collect(),
            modes: vec![],
            controller_states: controller_states
                .iter()
                .map(|&s| (stamp_secs(s), m(-(s as f64)), out(-(s as f64))))
                .collect(),
        }
    }

    const MS: Stamp = 1_000_000;

    #[test]
    fn lockstep_stamps_are_on_the_period_grid() {
        assert!(on_period_grid([0, MS, 7 * MS, 12_345 * MS], 1e-3));
        assert!(!on_period_grid([1_700_000_000_123_456_789], 1e-3));
        assert!(on_period_grid([0, 3_333_333, 6_666_667], 1.0 / 300.0));
    }

    #[test]
    fn in_lockstep_every_state_before_the_last_was_answered() {
        // The recorder missed the first command (it matched the controller late) and the last
        // state is unanswered; state 3's controller state stands in for its lost command.
        let r = recording(&[0, MS, 2 * MS, 3 * MS, 4 * MS], &[MS, 2 * MS], &[3 * MS]);
        let a = answered_states(&r, 1e-3);
        let stamps: Vec<Stamp> = a.iter().map(|a| a.stamp).collect();
        assert_eq!(stamps, [0, MS, 2 * MS, 3 * MS]);
        assert_eq!(a[0].recorded, None, "implied: fed, not compared");
        assert_eq!(a[1].recorded, Some(Vector2::new(MS as f64, 1.0)));
        assert_eq!(
            a[3].recorded,
            Some(Vector2::new(-3e6, 0.0)),
            "from the controller's state"
        );
        assert!(a.iter().all(|a| a.state.is_some()));
        assert_eq!(a[3].state, Some(m(3e6)), "the plant's state first");
    }

    #[test]
    fn terms_compare_what_a_saturated_torque_hides() {
        let a = out(30.0);
        let mut b = a;
        assert!(same_terms(&a, &b));
        b.terms.e_o.x = 1e-300;
        assert!(!same_terms(&a, &b), "the same τ, another observer error");
        let mut c = a;
        c.tau.y = 1.0;
        assert!(!same_terms(&a, &c));
    }

    #[test]
    fn in_realtime_only_commands_and_controller_states_count() {
        let t0 = 1_700_000_000_000_123_457;
        let s = |k: Stamp| t0 + k * 1_000_123;
        // The plant's first states reached the recorder after the controller's answers to them.
        let r = recording(
            &[s(2), s(3), s(4), s(5)],
            &[s(0), s(1), s(2), s(4)],
            &[s(0), s(1), s(3)],
        );
        let a = answered_states(&r, 1e-3);
        let stamps: Vec<Stamp> = a.iter().map(|a| a.stamp).collect();
        assert_eq!(
            stamps,
            [s(0), s(1), s(2), s(3), s(4)],
            "s(5) was never answered"
        );
        assert_eq!(
            a[0].state,
            Some(m(-(s(0) as f64))),
            "measured as the controller states it"
        );
        assert_eq!(a[2].state, Some(m(s(2) as f64)));
        assert_eq!(a[3].recorded, Some(Vector2::new(-(s(3) as f64), 0.0)));
        // A command whose state nobody recorded cannot be fed.
        let r = recording(&[s(1)], &[s(0), s(1)], &[]);
        assert_eq!(answered_states(&r, 1e-3)[0].state, None);
    }
}
