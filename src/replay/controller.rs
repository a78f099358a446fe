//! Controller replay: the recorded states the controller answered, fed to the controller node's
//! own logic ([`ControllerLogic`]) in stamp order, so lost periods (gaps in the stamps, integrated
//! over by `update_after`), stale streams and their restarts replay as the node did them.
//!
//! **Time.** The logic's `now` (its stale-state clock) is the state's stamp relative to the first
//! answered one: in lockstep the stamps are simulated time k·dt, in realtime wall-clock ROS time
//! taken by the plant as it published, which is when the controller received the state up to the
//! transport delay. A silence in the stamps longer than `state_timeout` makes the replayed
//! controller stale and restarts it at the next state, as the node did. What the bag cannot show: a
//! controller that went stale on its own clock while the stamps run on (states held up on the way
//! for `state_timeout`, the next one answered a few periods later in the stamps; a stream that goes
//! on with the very next period continues without a restart, in the node as here). Such a
//! restart is found from the commands instead ([`Options::infer_restarts`]): where the replayed
//! command differs from the recorded one, the period is replayed once more as the first after a
//! stale stream, and taken if that reproduces the recorded command bit for bit. The other way
//! round too: a silence in the stamps that the node did not count (it was held off the CPU itself,
//! `ControllerLogic::held_off`, as when a whole loaded machine stalls) is replayed without the
//! restart where that reproduces the command.
//!
//! **What cannot be replayed:** a state the controller received but did not answer leaves no
//! command in the bag: an older stamp than the last answered (out of order, ignored), or a resend
//! while stale. Neither changes the controller's state, but both reset its stale clock, which the
//! stamps of the answered states do not show. A recorded command whose state is not in the bag
//! (the recorder lost it) cannot be fed: it is counted, and the next state integrates over one more
//! period than the node did, so that answer differs.

use super::answered::{same_terms, AnsweredState};
use super::Stamp;
use fjr_controller_node::logic::ControllerLogic;
use fjr_core::controller::{Measurement, Mode, Output};
use fjr_core::nalgebra::Vector2;
use std::collections::BTreeSet;

/// One answered state as replayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayedAnswer {
    /// The stamp of the state (and of both commands).
    pub stamp: Stamp,
    /// The state fed.
    pub m: Measurement,
    /// The recorded answer's τ (None: an answer implied by a lockstep plant's advance, not
    /// compared).
    pub recorded: Option<Vector2<f64>>,
    /// The replayed controller's output.
    pub replayed: Output,
    /// The replayed mode when it changed with this answer.
    pub mode_changed: Option<Mode>,
    /// The replayed controller restarted with this answer (after a stale stream).
    pub restarted: bool,
}

/// How to replay.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options<'a> {
    /// Look for restarts the stamps do not show (see the module); only meaningful when the
    /// controller's parameters are the recording's.
    pub infer_restarts: bool,
    /// Restart exactly at these stamps and nowhere else (the restarts a replay with the recording's
    /// parameters found, [`ControllerReplay::restarted_at`]): a what-if with other gains follows
    /// the recorded run's stale streams, which its commands cannot show.
    pub restarts: Option<&'a BTreeSet<Stamp>>,
}

/// The result of a controller replay.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ControllerReplay {
    /// Every answered state fed, in stamp order.
    pub answers: Vec<ReplayedAnswer>,
    /// Stamps of recorded commands whose state the bag does not hold.
    pub missing_states: Vec<Stamp>,
    /// Stale streams seen in the stamps (the controller restarted at the next state).
    pub restarts: usize,
    /// Restarts found from the commands (see [`Options::infer_restarts`]).
    pub inferred_restarts: usize,
    /// Answers whose published terms (`fjr/controller/state`) the bag holds, and how many of them
    /// the replay does not reproduce bit for bit.
    pub terms_compared: usize,
    /// See [`ControllerReplay::terms_compared`].
    pub terms_differ: usize,
    /// Silences in the stamps after which the commands show the node did not restart (it was held
    /// off the CPU itself and did not count that time, `ControllerLogic::held_off`).
    pub not_restarted: usize,
}

impl ControllerReplay {
    /// The stamps of the answers the controller restarted with.
    pub fn restarted_at(&self) -> BTreeSet<Stamp> {
        self.answers
            .iter()
            .filter(|a| a.restarted)
            .map(|a| a.stamp)
            .collect()
    }
}

/// Replays the `answered` states ([`super::answered::answered_states`]) through `logic`.
pub fn replay(
    logic: &mut ControllerLogic,
    answered: &[AnsweredState],
    opts: Options,
) -> ControllerReplay {
    let mut r = ControllerReplay::default();
    let Some(t0) = answered.first().map(|a| a.stamp) else {
        return r;
    };
    for &AnsweredState {
        stamp,
        recorded,
        state,
        output,
    } in answered
    {
        let Some(m) = state else {
            r.missing_states.push(stamp);
            continue;
        };
        let now = (stamp - t0) as f64 * 1e-9;
        let before = opts.infer_restarts.then(|| logic.clone());
        let stale = match opts.restarts {
            // As given: nothing else makes it stale.
            Some(at) => {
                at.contains(&stamp) && (logic.is_stale() || logic.check_stale(f64::INFINITY))
            }
            None => logic.check_stale(now),
        };
        if stale {
            r.restarts += 1;
        }
        let restarts = logic.counters().observer_restarts;
        let Some(mut a) = logic.measurement(stamp, m, now) else {
            // Not answered although the node answered it: only an older stamp (or a resend while
            // stale) is refused, and `answered` holds each stamp once, in order.
            continue;
        };
        // The answer as recorded: its τ, and its published terms where the bag has them (a
        // saturated τ hides an observer that restarted, or did not).
        let matches = |out: &Output| {
            recorded.map_or(true, |tau| out.tau == tau)
                && output.map_or(true, |rec| same_terms(&rec, out))
        };
        let mut restarted = logic.counters().observer_restarts > restarts;
        let differs = !matches(&a.output);
        if let Some(mut alt) = before.filter(|_| differs) {
            // The node's stale clock may have disagreed with the stamps: replay this state the
            // other way (as the first after a silence, any time past the timeout will do; or, where
            // the stamps say stale, as the node held off the CPU that did not count the silence).
            let other_way = stale || (!alt.is_stale() && alt.check_stale(f64::INFINITY));
            if let Some(b) = alt.measurement(stamp, m, now).filter(|_| other_way) {
                if matches(&b.output) {
                    restarted = alt.counters().observer_restarts > restarts;
                    *logic = alt;
                    a = b;
                    if stale {
                        r.restarts -= 1;
                        r.not_restarted += 1;
                    } else {
                        r.inferred_restarts += 1;
                    }
                }
            }
        }
        r.terms_compared += usize::from(output.is_some());
        r.terms_differ += usize::from(output.is_some_and(|rec| !same_terms(&rec, &a.output)));
        r.answers.push(ReplayedAnswer {
            stamp,
            m,
            recorded,
            replayed: a.output,
            mode_changed: a.mode_changed,
            restarted,
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::compare::{answered, compare};
    use crate::replay::recorded::RecordedState;
    use fjr_core::config::CONTROLLER_PARAMS;
    use fjr_core::controller::Controller;
    use fjr_core::params::ParamSet;
    use std::collections::BTreeMap;

    const MS: Stamp = 1_000_000;

    fn logic() -> ControllerLogic {
        ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap()
    }

    fn state(k: Stamp) -> RecordedState {
        let x = k as f64 * 1e-4;
        RecordedState {
            m: Measurement {
                q: Vector2::new(0.1 + x, -x),
                dq: Vector2::new(0.2, x),
                theta: Vector2::new(0.25 + x, 0.03),
                dtheta: Vector2::new(x, 0.0),
                f_e: Vector2::new(if (40..60).contains(&k) { 3.0 } else { 0.0 }, 0.0),
            },
            tau: None,
        }
    }

    type Run = (BTreeMap<Stamp, RecordedState>, Vec<(Stamp, Vector2<f64>)>);

    /// The answered states of a run: its commands' stamps with their states.
    fn of(
        states: &BTreeMap<Stamp, RecordedState>,
        cmds: &[(Stamp, Vector2<f64>)],
    ) -> Vec<AnsweredState> {
        answered(cmds)
            .into_iter()
            .map(|(stamp, tau)| AnsweredState {
                stamp,
                recorded: Some(tau),
                state: states.get(&stamp).map(|s| s.m),
                output: None,
            })
            .collect()
    }

    /// A node run: the logic answering `stamps` (in ms) as a node would, with `stale_before`
    /// periods at which it went stale on its own clock; returns the states and the commands.
    fn recorded_run(stamps: &[Stamp], stale_before: &[Stamp]) -> Run {
        let mut node = logic();
        let (mut states, mut cmds) = (BTreeMap::new(), Vec::new());
        for &k in stamps {
            let now = k as f64 * 1e-3;
            if stale_before.contains(&k) {
                assert!(node.check_stale(now + 1.0));
            } else {
                node.check_stale(now);
            }
            let s = state(k);
            let a = node.measurement(k * MS, s.m, now).unwrap();
            states.insert(k * MS, s);
            cmds.push((k * MS, a.output.tau));
            if k % 7 == 0 {
                // A resend of the same state: the same command again.
                let again = node.measurement(k * MS, s.m, now).unwrap();
                assert!(again.repeated);
                cmds.push((k * MS, again.output.tau));
            }
        }
        (states, cmds)
    }

    #[test]
    fn a_complete_run_replays_bit_for_bit_with_gaps_and_stale_streams() {
        // Lost states (gaps of 2 and 4 periods) and a 0.3 s silence (stale, then a restart).
        let mut stamps: Vec<Stamp> = (0..100).filter(|k| ![10, 20, 21, 22].contains(k)).collect();
        stamps.extend(400..450);
        let (states, cmds) = recorded_run(&stamps, &[]);
        let r = replay(
            &mut logic(),
            &of(&states, &cmds),
            Options {
                infer_restarts: false,
                restarts: None,
            },
        );
        assert_eq!(r.answers.len(), stamps.len());
        assert_eq!((r.restarts, r.inferred_restarts), (1, 0));
        assert!(r.missing_states.is_empty());
        let c = compare(
            r.answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!((c.differing, c.beyond), (0, 0), "{c:?}");
        let modes: Vec<Mode> = r.answers.iter().filter_map(|a| a.mode_changed).collect();
        assert_eq!(modes.first(), Some(&Mode::VibrationSuppression));
        assert!(modes.contains(&Mode::Compliance));
    }

    #[test]
    fn a_restart_the_stamps_do_not_show_is_inferred_from_the_commands() {
        // States held up on the way: the node went stale before stamp 35, five periods after 30.
        let stamps: Vec<Stamp> = (0..31).chain(35..80).collect();
        let (states, cmds) = recorded_run(&stamps, &[35]);
        let a = of(&states, &cmds);
        let plain = replay(
            &mut logic(),
            &a,
            Options {
                infer_restarts: false,
                restarts: None,
            },
        );
        let c = compare(
            plain
                .answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!(
            c.first_beyond.unwrap().stamp,
            35 * MS,
            "differs from the restart on"
        );
        let inferred = replay(
            &mut logic(),
            &a,
            Options {
                infer_restarts: true,
                restarts: None,
            },
        );
        assert_eq!((inferred.restarts, inferred.inferred_restarts), (0, 1));
        let c = compare(
            inferred
                .answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!(c.differing, 0);
    }

    #[test]
    fn a_silence_the_node_did_not_count_is_replayed_without_the_restart() {
        // 0.3 s between stamps 49 and 350, but the node was held off the CPU meanwhile: no restart.
        let mut node = logic();
        let (mut states, mut cmds) = (BTreeMap::new(), Vec::new());
        for k in (0..50).chain(350..400) {
            let now = k as f64 * 1e-3;
            if k == 350 {
                node.held_off(0.3, now);
            }
            assert!(!node.check_stale(now));
            let s = state(k);
            cmds.push((
                k * MS,
                node.measurement(k * MS, s.m, now).unwrap().output.tau,
            ));
            states.insert(k * MS, s);
        }
        let r = replay(
            &mut logic(),
            &of(&states, &cmds),
            Options {
                infer_restarts: true,
                restarts: None,
            },
        );
        assert_eq!((r.restarts, r.not_restarted), (0, 1));
        let c = compare(
            r.answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!(c.differing, 0);
    }

    #[test]
    fn a_state_missing_from_the_bag_is_counted_and_shifts_the_next_answer() {
        let stamps: Vec<Stamp> = (0..20).collect();
        let (mut states, cmds) = recorded_run(&stamps, &[]);
        states.remove(&(5 * MS));
        let r = replay(
            &mut logic(),
            &of(&states, &cmds),
            Options {
                infer_restarts: true,
                restarts: None,
            },
        );
        assert_eq!(r.missing_states, [5 * MS]);
        assert_eq!(r.answers.len(), 19);
        let c = compare(
            r.answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!(c.first_beyond.unwrap().stamp, 6 * MS);
        // What the replay did at stamp 6 is the node's answer after a gap of 2 periods.
        let mut twin = Controller::new(logic().settings().controller.clone());
        for k in 0..5 {
            twin.update(&state(k).m);
        }
        let six = r.answers.iter().find(|a| a.stamp == 6 * MS).unwrap();
        assert_eq!(six.replayed, twin.update_after(&state(6).m, 2));
    }

    #[test]
    fn a_what_if_restarts_where_the_recorded_run_did() {
        let stamps: Vec<Stamp> = (0..31).chain(35..80).collect();
        let (states, cmds) = recorded_run(&stamps, &[35]);
        let a = of(&states, &cmds);
        let base = replay(
            &mut logic(),
            &a,
            Options {
                infer_restarts: true,
                restarts: None,
            },
        );
        let at = base.restarted_at();
        assert_eq!(at, BTreeSet::from([35 * MS]));
        // The recorded gains, forced to those restarts: the recorded run again.
        let forced = replay(
            &mut logic(),
            &a,
            Options {
                infer_restarts: false,
                restarts: Some(&at),
            },
        );
        assert_eq!(forced.restarted_at(), at);
        for (f, b) in forced.answers.iter().zip(&base.answers) {
            assert_eq!(f.replayed, b.replayed);
        }
    }

    #[test]
    fn other_gains_change_the_commands() {
        let stamps: Vec<Stamp> = (0..50).collect();
        let (states, cmds) = recorded_run(&stamps, &[]);
        let mut p = ParamSet::defaults(CONTROLLER_PARAMS);
        p.set(
            "gains.k_p",
            &fjr_core::params::ParamValue::DoubleArray(vec![12.0, 12.0]),
        )
        .unwrap();
        let mut what_if = ControllerLogic::new(&p).unwrap();
        let r = replay(
            &mut what_if,
            &of(&states, &cmds),
            Options {
                infer_restarts: false,
                restarts: None,
            },
        );
        let c = compare(
            r.answers
                .iter()
                .map(|a| (a.stamp, a.recorded.unwrap(), a.replayed.tau)),
            0.0,
        );
        assert_eq!(c.periods, 50);
        assert!(c.differing > 0 && c.first_beyond.unwrap().index == 0);
    }
}
