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
//! The replay starts from the first recorded state (a lockstep bag starts with the configured initial
//! state: its plant resends state 0 until the controller answers; a realtime recorder misses the
//! states it took to discover the plant) at its scenario time: in lockstep its stamp, in realtime
//! the offset at which the scheduled events give the recorded forces ([`first_period`]).
//!
//! Limits: the bag must not miss a state (in lockstep a gap in the k·dt stamps stops the replay
//! there; in realtime a lost state cannot be told from a late period, and the comparison shows it);
//! a realtime bag that starts before the release and has an injected wrench during the first event
//! gets no offset. `use_sim_time` runs (several steps per `/clock` jump) are not replayed.

use super::answered::{on_period_grid, stamp_secs};
use super::recorded::RecordedState;
use super::Stamp;
use fjr_core::config::PlantSettings;
use fjr_core::force::ForceSchedule;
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
    /// How far the first recorded state is from the configured initial state (max over q, q̇, θ,
    /// θ̇): 0 for a bag that starts with the plant's first state.
    pub initial_offset: f64,
    /// The scenario time of the first recorded state, in periods ([`first_period`]).
    pub first_period: u64,
    /// States missing from the bag (each gap ends a piece of the replay).
    pub gaps: u64,
    /// The stamps at which the replay started again from a recorded state after a gap.
    pub restarts: Vec<Stamp>,
}

fn state_of(s: &RecordedState) -> FjrState {
    FjrState {
        q: s.m.q,
        dq: s.m.dq,
        theta: s.m.theta,
        dtheta: s.m.dtheta,
    }
}

/// How far from the recorded q one step after a realtime stamp gap may land and still count as
/// a late tick rather than lost states \[rad\] (a late tick replays to the last bit).
pub const RESYNC_BEYOND: f64 = 1e-9;

/// The plant braked the step from `prev` to `next`: θ held exactly, θ̇ = 0 exactly.
fn braked(prev: &RecordedState, next: &RecordedState) -> bool {
    next.m.dtheta == Vector2::zeros() && next.m.theta == prev.m.theta
}

/// The scenario time, in periods, of the first of `states`: in lockstep (stamps k·dt, counted
/// from the release) its stamp; otherwise the offset at which the scheduled events reproduce the
/// most recorded tip forces exactly (among `candidates`), `default` when no recorded force tells
/// (none during an event: then the offset does not matter within these states).
pub fn first_period(
    states: &[(Stamp, RecordedState)],
    events: &ForceSchedule,
    dt: f64,
    candidates: std::ops::RangeInclusive<u64>,
    default: u64,
) -> u64 {
    let Some(&(s0, _)) = states.first() else {
        return default;
    };
    if on_period_grid(states.iter().map(|s| s.0), dt) {
        return (s0 as f64 * 1e-9 / dt).round() as u64;
    }
    // Each state's periods since the bag's first released step (scenario time stands still while
    // the plant waits for its first command), for the states with a force on them (scheduled, or
    // injected: those match no offset).
    let mut forced: Vec<(u64, Vector2<f64>)> = Vec::new();
    let mut k: Option<u64> = None;
    for w in states.windows(2) {
        let (prev, next) = (&w[0].1, &w[1].1);
        if k.is_some() || !braked(prev, next) {
            k = Some(k.map_or(1, |k| k + 1));
        }
        if let Some(k) = k.filter(|_| next.m.f_e != Vector2::zeros()) {
            forced.push((k, next.m.f_e));
            if forced.len() == 50 {
                break;
            }
        }
    }
    if forced.is_empty() {
        return default;
    }
    // The offset that reproduces the most of them exactly (at least three: an injection during
    // an event matches no offset), the earliest of equals.
    let matches = |k0: u64| {
        forced
            .iter()
            .filter(|(i, f)| events.force_at((k0 + i) as f64 * dt) == *f)
            .count()
    };
    let (best, n) = candidates.fold((default, 0), |(b, n), k0| {
        let m = matches(k0);
        if m > n {
            (k0, m)
        } else {
            (b, n)
        }
    });
    if n >= forced.len().min(3) {
        best
    } else {
        default
    }
}

/// Replays `states` (by stamp, each with its applied τ) through a plant built from `settings`,
/// started from the first recorded state at its scenario time ([`first_period`]: the scheduled
/// events are moved that much earlier). Where the bag misses states (a gap in the k·dt stamps of a
/// lockstep run; in realtime, a stamp of `published`, sorted seconds, between two recorded states:
/// a `fjr/controller/state` answering it, or a topic that holds part of it), the replay starts
/// again from the next recorded state, the periods lost counted into its scenario time. With
/// `resync` also where, after a realtime stamp gap of two periods or more, one step does not give
/// the recorded q within [`RESYNC_BEYOND`]: states no topic kept (a recorder that stalled); off for
/// a what-if, whose differences are the point.
pub fn replay(
    settings: PlantSettings,
    states: &[(Stamp, RecordedState)],
    published: &[f64],
    resync: bool,
) -> PlantReplay {
    let dt = settings.shared.dt();
    let mut r = PlantReplay::default();
    let Some((_, first)) = states.first() else {
        return r;
    };
    let x0 = state_of(first);
    let configured = settings.plant.initial;
    r.initial_offset = [
        (x0.q - configured.q).amax(),
        (x0.dq - configured.dq).amax(),
        (x0.theta - configured.theta).amax(),
        (x0.dtheta - configured.dtheta).amax(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    r.first_period = first_period(states, &settings.events, dt, 0..=100_000, 0);
    let mut from = 0;
    let mut k0 = r.first_period;
    loop {
        let seg = segment(
            settings.clone(),
            &states[from..],
            published,
            resync,
            k0,
            &mut r,
        );
        let Some((at, k_end, lost)) = seg else {
            break;
        };
        from += at;
        // The next piece starts `lost + 1` periods after the last replayed state, give or take
        // what the recorded forces say.
        let guess = k_end + lost + 1;
        k0 = first_period(
            &states[from..],
            &settings.events,
            dt,
            guess.saturating_sub(50)..=guess + 50,
            guess,
        );
        r.restarts.push(states[from].0);
    }
    r
}

/// Replays `states` from the first at scenario period `k0` into `r`; where states are missing
/// before state `at`, returns (`at`, the scenario period of the state before, the periods lost).
fn segment(
    mut settings: PlantSettings,
    states: &[(Stamp, RecordedState)],
    published: &[f64],
    resync: bool,
    k0: u64,
    r: &mut PlantReplay,
) -> Option<(usize, u64, u64)> {
    let dt = settings.shared.dt();
    let lockstep = on_period_grid(states.iter().map(|s| s.0), dt);
    let (s0, first) = states.first()?;
    if k0 > 0 {
        let shift = k0 as f64 * dt;
        for e in &mut settings.events.events {
            e.start -= shift;
            e.end -= shift;
        }
    }
    settings.plant.initial = state_of(first);
    let events = settings.events.clone();
    // Past this silence the watchdog trips: where the recorded plant braked after release.
    let trip = 2.0 * settings.runtime.watchdog_timeout;
    let mut logic = PlantLogic::from_settings(settings);
    r.periods.push(PlantPeriod {
        stamp: *s0,
        recorded: state_of(first),
        replayed: *logic.plant().state(),
        tau: first.tau.unwrap_or_default(),
        f_e: first.m.f_e,
    });
    let (mut now, mut last_command) = (0.0, 0.0);
    for (i, w) in states.windows(2).enumerate() {
        let ((s_prev, prev), (stamp, next)) = (w[0], w[1]);
        let lost = if lockstep {
            ((stamp - s_prev) as f64 * 1e-9 / dt).round() as u64 - 1
        } else {
            let (a, b) = (stamp_secs(s_prev), stamp_secs(stamp));
            let lo = published.partition_point(|t| *t <= a);
            let hi = published.partition_point(|t| *t < b);
            hi.saturating_sub(lo) as u64
        };
        if lost > 0 {
            r.gaps += lost;
            return Some((i + 1, k0 + logic.k(), lost));
        }
        let Some(tau) = next.tau else {
            r.stopped = Some(format!(
                "the state stamped {stamp} ns has no applied torque (motor effort)"
            ));
            return None;
        };
        now += dt;
        let braked = braked(&prev, &next);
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
        let k_before = logic.k();
        logic.step(now);
        // A realtime stamp gap is a late tick (one step) or states no topic kept (several): where
        // one step does not give the recorded state, they were lost.
        let gap = ((stamp - s_prev) as f64 * 1e-9 / dt).round() as u64;
        let off = (logic.plant().state().q - next.m.q).amax();
        if resync && !lockstep && gap >= 2 && (off.is_nan() || off > RESYNC_BEYOND) {
            r.gaps += gap - 1;
            return Some((i + 1, k0 + k_before, gap - 1));
        }
        r.periods.push(PlantPeriod {
            stamp,
            recorded: state_of(&next),
            replayed: *logic.plant().state(),
            tau,
            f_e: next.m.f_e,
        });
    }
    None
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
        let r = replay(settings(true), &rec, &[], true);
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
        let r = replay(settings(false), &rec, &[], true);
        assert_eq!(r.braked, 12 + 10);
        for p in &r.periods[..30] {
            assert_eq!(p.replayed, p.recorded, "stamp {}", p.stamp);
        }
        assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
    }

    #[test]
    fn a_bag_that_starts_after_the_release_finds_its_scenario_time_from_the_forces() {
        let rec = recorded_run(false, 0);
        // Wall-clock-like stamps, off the period grid; the recorder missed the first 10 states.
        let late: Vec<(Stamp, RecordedState)> = rec[10..]
            .iter()
            .map(|(s, st)| (1_700_000_000_000_000_123 + s, *st))
            .collect();
        let r = replay(settings(false), &late, &[], true);
        assert_eq!(r.first_period, 10);
        assert!(r.initial_offset > 0.0);
        assert_eq!(r.stopped, None);
        assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
        // With the events at the wrong time the arm goes elsewhere.
        let mut wrong = settings(false);
        wrong.events.events[0].start += 0.003;
        assert!(max_q_diff(&replay(wrong, &late, &[], true)) > 1e-9);
    }

    #[test]
    fn a_gap_starts_the_replay_again_from_the_next_recorded_state() {
        // Lockstep: the gap is in the k·dt stamps.
        let mut rec = recorded_run(true, 0);
        rec.remove(50);
        let r = replay(settings(true), &rec, &[], true);
        assert_eq!((r.gaps, r.restarts.clone()), (1, vec![51_000_000]));
        assert_eq!(r.periods.len(), 99);
        assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
        // Realtime: the controller answered the state the bag misses.
        let mut rec: Vec<(Stamp, RecordedState)> = recorded_run(false, 0)
            .into_iter()
            .map(|(s, st)| (1_700_000_000_000_000_123 + s, st))
            .collect();
        let lost = rec.remove(45).0;
        let blind = replay(settings(false), &rec, &[], false);
        assert!(max_q_diff(&blind) > 1e-9, "a lost step, replayed as one");
        // Evidence (a controller state stamped in the gap), or one step missing the recorded state.
        for (published, resync) in [(vec![stamp_secs(lost)], false), (vec![], true)] {
            let r = replay(settings(false), &rec, &published, resync);
            assert_eq!((r.gaps, r.restarts.len()), (1, 1));
            assert!(max_q_diff(&r) <= 1e-12, "{}", max_q_diff(&r));
        }
    }

    #[test]
    fn other_torques_move_the_arm_elsewhere() {
        let mut rec = recorded_run(true, 0);
        for (_, s) in rec.iter_mut().skip(10) {
            s.tau = s.tau.map(|t| t * 1.5);
        }
        let r = replay(settings(true), &rec, &[], true);
        assert!(max_q_diff(&r) > 1e-9);
    }
}
