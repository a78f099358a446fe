//! Plant replay: the recorded applied torques (`motor_states` effort) and tip forces through the
//! plant node's own logic ([`PlantLogic`]), period by period from its initial state, compared with
//! the recorded states.
//!
//! Each recorded state is one plant step after the one before (the plant publishes once per step in
//! every loop; a lockstep resend repeats a stamp and is read once). State k+1 carries the torque
//! applied over \[tₖ, tₖ₊₁\] and the tip force at tₖ₊₁: scheduled events (Eq.(63), from the plant's
//! parameters, on scenario time) plus any injected wrench, which is recovered as the recorded force
//! minus the scheduled one and held over the step, as the node holds it. A step the plant braked (θ
//! held exactly, θ̇ = 0 exactly: before the first command, or the watchdog's brake) is replayed as a
//! braked step of the logic: before release by giving it no command, after release by letting its
//! watchdog trip.
//!
//! Limits: the bag must start with the plant's first state (a lockstep bag does, its plant resends
//! state 0 until the controller answers; a realtime recorder misses the first states it takes to
//! discover the plant), and must not miss one (in lockstep a gap in the k·dt stamps stops the replay
//! there; in realtime a lost state cannot be told from a late period, and the comparison shows it).
//! `use_sim_time` runs (several steps per `/clock` jump) are not replayed.

use super::answered::on_period_grid;
use super::recorded::RecordedState;
use super::Stamp;
use fjr_core::config::PlantSettings;
use fjr_core::model::FjrState;
use fjr_core::nalgebra::Vector2;
use fjr_plant_node::logic::{Phase, PlantLogic};

/// One recorded state against the replayed one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantPeriod {
    /// The recorded state's stamp.
    pub stamp: Stamp,
    /// The recorded state.
    pub recorded: FjrState,
    /// The replayed state.
    pub replayed: FjrState,
    /// The torque applied over the period before it (recorded) \[N·m\].
    pub tau: Vector2<f64>,
    /// The tip force at it (recorded) \[N\].
    pub f_e: Vector2<f64>,
}

/// The result of a plant replay.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantReplay {
    /// Every recorded state compared (the first against the initial state).
    pub periods: Vec<PlantPeriod>,
    /// Braked steps (before release and by the watchdog).
    pub braked: usize,
    /// Why the replay stopped before the bag's last state, if it did.
    pub stopped: Option<String>,
}

fn state_of(s: &RecordedState) -> FjrState {
    FjrState {
        q: s.m.q,
        dq: s.m.dq,
        theta: s.m.theta,
        dtheta: s.m.dtheta,
    }
}

/// Replays `states` (by stamp, each with its applied τ) through a plant built from `settings`.
/// The stamps of a lockstep run ([`on_period_grid`]) are checked for gaps.
pub fn replay(settings: PlantSettings, states: &[(Stamp, RecordedState)]) -> PlantReplay {
    let dt = settings.shared.dt();
    let lockstep = on_period_grid(states.iter().map(|s| s.0), dt);
    let events = settings.events.clone();
    // Past this silence the watchdog trips: where the recorded plant braked after release.
    let trip = 2.0 * settings.runtime.watchdog_timeout;
    let mut logic = PlantLogic::from_settings(settings);
    let mut r = PlantReplay::default();
    let Some((s0, first)) = states.first() else {
        return r;
    };
    r.periods.push(PlantPeriod {
        stamp: *s0,
        recorded: state_of(first),
        replayed: *logic.plant().state(),
        tau: first.tau.unwrap_or_default(),
        f_e: first.m.f_e,
    });
    let (mut now, mut last_command) = (0.0, 0.0);
    for w in states.windows(2) {
        let ((s_prev, prev), (stamp, next)) = (w[0], w[1]);
        if lockstep {
            let periods = ((stamp - s_prev) as f64 * 1e-9 / dt).round();
            if periods != 1.0 {
                r.stopped = Some(format!(
                    "{} state(s) missing from the bag after t = {:.4} s (stamps {} ns and {} ns)",
                    periods - 1.0,
                    s_prev as f64 * 1e-9,
                    s_prev,
                    stamp
                ));
                break;
            }
        }
        let Some(tau) = next.tau else {
            r.stopped = Some(format!(
                "the state stamped {stamp} ns has no applied torque (motor effort)"
            ));
            break;
        };
        now += dt;
        let braked = next.m.dtheta == Vector2::zeros() && next.m.theta == prev.m.theta;
        if !braked {
            logic.command(tau, now);
            last_command = now;
        } else {
            r.braked += 1;
            if logic.phase() == Phase::Running {
                // The recorded plant's watchdog tripped: let the replayed one trip here too.
                now = now.max(last_command + trip);
            }
        }
        // The scheduled force runs on scenario time once released; the rest was injected.
        let released = logic.phase() != Phase::WaitingForController;
        let injected = if released {
            let scheduled = events.force_at((logic.k() + 1) as f64 * dt);
            next.m.f_e - scheduled
        } else {
            next.m.f_e
        };
        logic.inject_wrench(injected, now);
        logic.step(now);
        r.periods.push(PlantPeriod {
            stamp,
            recorded: state_of(&next),
            replayed: *logic.plant().state(),
            tau,
            f_e: next.m.f_e,
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use fjr_core::config::PLANT_PARAMS;
    use fjr_core::controller::Measurement;
    use fjr_core::params::{ParamSet, ParamValue};

    fn settings(lockstep: bool) -> PlantSettings {
        let mut p = ParamSet::defaults(PLANT_PARAMS);
        for (n, v) in [
            ("force_events.start", 0.02),
            ("force_events.end", 0.05),
            ("force_events.ramp", 0.01),
            ("force_events.fx", 3.0),
            ("force_events.fy", -1.0),
        ] {
            p.set(n, &ParamValue::DoubleArray(vec![v])).unwrap();
        }
        if lockstep {
            p.set("clock_mode", &ParamValue::String("lockstep".into()))
                .unwrap();
        }
        PlantSettings::from_params(&p).unwrap()
    }

    /// A plant node's run as a bag records it: `brake_for` periods braked before the first
    /// command, then torques, an injected wrench over periods 30..40, and a watchdog brake over
    /// 60..70; every published state with its applied τ.
    fn recorded_run(lockstep: bool, brake_for: usize) -> Vec<(Stamp, RecordedState)> {
        let mut node = PlantLogic::from_settings(settings(lockstep));
        let publish = |l: &PlantLogic, tau: Vector2<f64>, now: f64| {
            let x = *l.plant().state();
            RecordedState {
                m: Measurement {
                    q: x.q,
                    dq: x.dq,
                    theta: x.theta,
                    dtheta: x.dtheta,
                    f_e: l.measured_force(now),
                },
                tau: Some(tau),
            }
        };
        let mut out = vec![(0, publish(&node, Vector2::zeros(), 0.0))];
        for i in 1..100usize {
            let now = i as f64 * 1e-3;
            if (30..40).contains(&i) {
                node.inject_wrench(Vector2::new(0.0, -0.5), now);
            }
            if i > brake_for && !(60..70).contains(&i) {
                node.command(Vector2::new((i as f64 * 0.1).sin(), 0.5), now);
            }
            let now = if (60..70).contains(&i) {
                now + 0.2
            } else {
                now
            };
            let tau = node.step(now).tau;
            out.push((i as Stamp * 1_000_000, publish(&node, tau, now)));
        }
        out
    }

    fn max_q_diff(r: &PlantReplay) -> f64 {
        r.periods
            .iter()
            .map(|p| (p.replayed.q - p.recorded.q).amax())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_lockstep_run_replays_exactly_with_events_injections_and_the_watchdog() {
        let rec = recorded_run(true, 0);
        let r = replay(settings(true), &rec);
        assert_eq!(r.stopped, None);
        assert_eq!(r.periods.len(), 100);
        assert_eq!(r.braked, 10, "the watchdog's brake");
        // Bit for bit where no wrench was injected during an event; the injection recovered as
        // (scheduled + injected) − scheduled may differ from the injected one in its last bit.
        for p in &r.periods[..30] {
            assert_eq!(p.replayed, p.recorded, "stamp {}", p.stamp);
        }
        assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
    }

    #[test]
    fn braked_periods_before_the_first_command_replay_as_braked() {
        let rec = recorded_run(false, 12);
        let r = replay(settings(false), &rec);
        assert_eq!(r.braked, 12 + 10);
        for p in &r.periods[..30] {
            assert_eq!(p.replayed, p.recorded, "stamp {}", p.stamp);
        }
        assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
    }

    #[test]
    fn a_gap_in_lockstep_stamps_stops_the_replay_there() {
        let mut rec = recorded_run(true, 0);
        rec.remove(50);
        let r = replay(settings(true), &rec);
        assert_eq!(r.periods.len(), 50);
        assert!(r.stopped.unwrap().contains("1 state(s) missing"));
    }

    #[test]
    fn other_torques_move_the_arm_elsewhere() {
        let mut rec = recorded_run(true, 0);
        for (_, s) in rec.iter_mut().skip(10) {
            s.tau = s.tau.map(|t| t * 1.5);
        }
        let r = replay(settings(true), &rec);
        assert!(max_q_diff(&r) > 1e-9);
    }
}
