//! `fjr replay BAG`: a recorded run through a node offline, compared with what the node did; the
//! CSV, plot and metrics of `fjr sim`. Exit codes: 0 reproduced (within `--tolerance`), 4
//! differs beyond it, 2 a bad argument or parameter, a bag that cannot be read or lacks the topics
//! the replay needs.

use super::BadConfig;
use crate::{ReplayArgs, ReplayNode};
use anyhow::{Context as _, Result};
use fjr::output::{self, replay as text};
use fjr::replay::answered::{answered_states, on_period_grid, stamp_secs};
use fjr::replay::compare::{compare, compare_modes};
use fjr::replay::{controller, plant, Recording, StateSource};
use fjr_controller_node::logic::ControllerLogic;
use fjr_core::config::{ControllerSettings, PlantSettings, ScenarioParams};
use fjr_core::controller::{Mode, Output};
use fjr_core::model::FjrState;
use fjr_core::sim::{Sample, Scenario};
use std::collections::HashMap;
use std::process::ExitCode;

/// Scenario time of each stamp, counted from `t0`: k·dt on a lockstep run's grid of stamps (the
/// very times `fjr sim` computes, so its CSV and a lockstep replay's are the same), else the stamp
/// difference in seconds.
fn clock(stamps: impl IntoIterator<Item = i64>, t0: i64, dt: f64) -> impl Fn(i64) -> f64 {
    let grid = on_period_grid(stamps, dt);
    move |s: i64| {
        let rel = (s - t0) as f64 * 1e-9;
        if grid {
            (rel / dt).round() * dt
        } else {
            rel
        }
    }
}

/// Checks the arguments, reads the bag, replays, prints and writes; the exit code.
pub fn run(args: &ReplayArgs) -> Result<ExitCode> {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Err(BadConfig::new(format!(
            "--tolerance {}: must be finite and >= 0",
            args.tolerance
        ))
        .into());
    }
    let p = args.params.resolve()?;
    let (plant_ov, ctrl_ov) = args.params.split_overrides()?;
    let rec = Recording::read(
        &args.bag,
        &args.namespace,
        args.node == ReplayNode::Controller,
    )
    .map_err(BadConfig::new)?;
    let states_from = match rec.source {
        StateSource::Dynamic => "states from",
        StateSource::Separate => "states matched by stamp from",
    };
    println!(
        "fjr replay: {} through the {} ({}; {states_from} {})",
        args.bag.display(),
        match args.node {
            ReplayNode::Controller => "controller",
            ReplayNode::Plant => "plant",
        },
        args.params.files_label(),
        rec.state_topics.join(" + ")
    );
    match args.node {
        ReplayNode::Controller => replay_controller(args, &p, &rec, !ctrl_ov.is_empty()),
        ReplayNode::Plant => replay_plant(args, &p, &rec, !plant_ov.is_empty()),
    }
}

fn what_if_line(node: &str) {
    if node == "controller" {
        println!(
            "  open-loop what-if: these controller parameters (-p) on the recorded states, not the \
             run they would have made (the recorded arm never felt these commands); restarts where \
             the recorded run's were"
        );
    } else {
        println!(
            "  open-loop what-if: this plant (-p) under the recorded torques and forces, not the run \
             it would have made (the controller never saw these states)"
        );
    }
}

fn replay_controller(
    args: &ReplayArgs,
    p: &ScenarioParams,
    rec: &Recording,
    what_if: bool,
) -> Result<ExitCode> {
    let settings = ControllerSettings::from_params(&p.controller).map_err(BadConfig::new)?;
    let law = settings.controller.law.as_str();
    let mut logic = ControllerLogic::from_settings(settings);
    let dt = logic.settings().controller.dt;
    let answered = answered_states(rec, dt);
    // A what-if follows the recorded run's stale streams: where a replay with the recording's
    // parameters (the files, without -p) restarted the controller.
    let baseline = if what_if {
        let recorded = crate::ParamArgs {
            params_file: args.params.params_file.clone(),
            param: Vec::new(),
        }
        .resolve()?;
        let s = ControllerSettings::from_params(&recorded.controller).map_err(BadConfig::new)?;
        let opts = controller::Options {
            infer_restarts: true,
            restarts: None,
        };
        Some(
            controller::replay(&mut ControllerLogic::from_settings(s), &answered, opts)
                .restarted_at(),
        )
    } else {
        None
    };
    let r = controller::replay(
        &mut logic,
        &answered,
        controller::Options {
            infer_restarts: !what_if,
            restarts: baseline.as_ref(),
        },
    );
    if what_if {
        what_if_line("controller");
    }
    let uncompared = r.answers.iter().filter(|a| a.recorded.is_none()).count();
    println!(
        "  law {law}: {} answered states replayed ({} recorded commands, {} controller states)",
        r.answers.len(),
        rec.commands.len(),
        rec.controller_states.len(),
    );
    if uncompared > 0 {
        println!(
            "  {uncompared} of them answered by the recorded run (the lockstep plant went on) \
             with neither command nor controller state in the bag: fed, not compared"
        );
    }
    if let Some(first) = r.missing_states.first() {
        println!(
            "  {} answered states are not in the bag (first stamped {first} ns): the next answer \
             after each integrates over more periods than the node did",
            r.missing_states.len()
        );
    }
    if r.restarts + r.inferred_restarts + r.not_restarted > 0 {
        println!(
            "  controller restarts after a stale state stream: {} at silences in the stamps, {} \
             found from the commands; {} silences the node did not count (held off the CPU itself)",
            r.restarts, r.inferred_restarts, r.not_restarted
        );
    }
    let Some(t0) = r.answers.first().map(|a| a.stamp) else {
        return Err(BadConfig::new(format!(
            "bag {}: none of the {} recorded commands answers a state in the bag \
             ({} answered stamps, none with its state recorded)",
            args.bag.display(),
            rec.commands.len(),
            answered.len()
        ))
        .into());
    };
    let c = compare(
        r.answers
            .iter()
            .filter_map(|a| a.recorded.map(|rec| (a.stamp, rec, a.replayed.tau))),
        args.tolerance,
    );
    print!("{}", text::comparison(&c, "τ", "N·m", t0));
    if r.terms_compared > 0 {
        println!(
            "  the controller's published terms (fjr/controller/state: ω, e_o, θ̂_d, estimates, \
             unsaturated τ): {} of {} answers identical",
            r.terms_compared - r.terms_differ,
            r.terms_compared
        );
    }
    let timed: Vec<(f64, Mode)> = rec
        .controller_states
        .iter()
        .map(|(t, _, o)| (*t, o.mode))
        .collect();
    let replayed: Vec<(f64, Mode)> = r
        .answers
        .iter()
        .map(|a| (stamp_secs(a.stamp), a.replayed.mode))
        .collect();
    let modes = compare_modes(&timed, &rec.modes, &replayed);
    print!("{}", text::modes(&modes, stamp_secs(t0)));
    if !what_if && c.first_beyond.is_some_and(|d| d.index == 0) {
        println!(
            "  the very first answer differs: are these the recording's parameters \
             (--params-file, -p), and does the bag start before the controller's first answer?"
        );
    }
    let t = clock(
        r.answers.iter().map(|a| a.stamp),
        t0,
        logic.settings().controller.dt,
    );
    let samples: Vec<Sample> = r
        .answers
        .iter()
        .map(|a| Sample {
            t: t(a.stamp),
            state: FjrState {
                q: a.m.q,
                dq: a.m.dq,
                theta: a.m.theta,
                dtheta: a.m.dtheta,
            },
            f_e: a.m.f_e,
            out: a.replayed,
        })
        .collect();
    write_outputs(args, p, &samples, "controller")?;
    // Bit for bit means the terms too (a saturated τ can hide a difference in them).
    let same = c.within() && modes.same() && (args.tolerance > 0.0 || r.terms_differ == 0);
    print!("{}", text::verdict(same, args.tolerance));
    Ok(exit(same))
}

fn replay_plant(
    args: &ReplayArgs,
    p: &ScenarioParams,
    rec: &Recording,
    what_if: bool,
) -> Result<ExitCode> {
    let settings = PlantSettings::from_params(&p.plant).map_err(BadConfig::new)?;
    let dt = settings.shared.dt();
    let states: Vec<_> = rec.states.iter().map(|(s, st)| (*s, *st)).collect();
    // Evidence of every state the plant published: the controller's answers and every stamp on
    // any state topic.
    let mut published: Vec<f64> = rec.controller_states.iter().map(|c| c.0).collect();
    published.extend(rec.seen_stamps.iter().map(|s| stamp_secs(*s)));
    published.sort_by(f64::total_cmp);
    let r = plant::replay(settings, &states, &published, !what_if);
    if what_if {
        what_if_line("plant");
    }
    println!(
        "  {} recorded states replayed from the first, {} of them braked steps",
        r.periods.len(),
        r.braked
    );
    if r.initial_offset == 0.0 {
        println!("  the bag starts at the configured initial state");
    } else {
        println!(
            "  the bag starts {:e} away from the configured initial state (max over q, q̇, θ, θ̇), \
             {:.4} s of scenario time after the release: replayed from there",
            r.initial_offset,
            r.first_period as f64 * dt
        );
    }
    if r.gaps > 0 {
        println!(
            "  the bag misses {} plant state(s) (a lockstep gap, or stamps on other topics): \
             replayed in {} pieces, each from its first recorded state",
            r.gaps,
            r.restarts.len() + 1
        );
    }
    let Some(t0) = r.periods.first().map(|p| p.stamp) else {
        return Err(BadConfig::new(format!(
            "bag {}: no plant states to replay",
            args.bag.display()
        ))
        .into());
    };
    let c = compare(
        r.periods
            .iter()
            .map(|p| (p.stamp, p.recorded.q, p.replayed.q)),
        args.tolerance,
    );
    print!("{}", text::comparison(&c, "q", "rad", t0));
    let worst = |f: fn(&FjrState) -> fjr_core::nalgebra::Vector2<f64>| {
        r.periods
            .iter()
            .map(|p| (f(&p.replayed) - f(&p.recorded)).amax())
            .fold(
                0.0,
                |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) },
            )
    };
    println!(
        "  max |Δq̇| {:e} rad/s, max |Δθ| {:e} rad, max |Δθ̇| {:e} rad/s",
        worst(|x| x.dq),
        worst(|x| x.theta),
        worst(|x| x.dtheta)
    );
    // The controller's output for the CSV and plot, where the bag has it (else the applied τ).
    let outputs: HashMap<u64, Output> = rec
        .controller_states
        .iter()
        .map(|(t, _, o)| (t.to_bits(), *o))
        .collect();
    let t = clock(r.periods.iter().map(|p| p.stamp), t0, dt);
    let samples: Vec<Sample> = r
        .periods
        .iter()
        .map(|p| Sample {
            t: t(p.stamp),
            state: p.replayed,
            f_e: p.f_e,
            out: outputs
                .get(&stamp_secs(p.stamp).to_bits())
                .copied()
                .unwrap_or(Output {
                    tau: p.tau,
                    mode: Mode::VibrationSuppression,
                    terms: Default::default(),
                }),
        })
        .collect();
    write_outputs(args, p, &samples, "plant")?;
    if let Some(why) = &r.stopped {
        return Err(BadConfig::new(format!(
            "bag {}: the plant replay stopped early: {why}",
            args.bag.display()
        ))
        .into());
    }
    print!("{}", text::verdict(c.within(), args.tolerance));
    Ok(exit(c.within()))
}

fn exit(same: bool) -> ExitCode {
    if same {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(super::EXIT_DIFFERS)
    }
}

/// `--csv`, `--metrics-json`, `--plot`, as `fjr sim` writes them.
fn write_outputs(
    args: &ReplayArgs,
    p: &ScenarioParams,
    samples: &[Sample],
    node: &str,
) -> Result<()> {
    if args.csv.is_none() && args.plot.is_none() && args.metrics_json.is_none() {
        return Ok(());
    }
    let duration = samples.last().map_or(0.0, |s| s.t);
    let sc = Scenario::from_params(p, duration.max(1e-9)).map_err(BadConfig::new)?;
    if let Some(path) = &args.csv {
        output::csv::write(path, samples, &sc)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.metrics_json {
        output::write_json(path, &sc.metrics(samples, None))?;
    }
    if let Some(path) = &args.plot {
        let title = format!(
            "fjr replay {} through the {node} ({})",
            args.bag.display(),
            args.params.files_label()
        );
        output::plot::plot_run(
            path,
            &title,
            samples,
            [sc.controller.q_d.x, sc.controller.q_d.y],
            sc.controller.radius,
        )?;
    }
    Ok(())
}
