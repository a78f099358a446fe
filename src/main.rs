//! `fjr`: offline simulator, gain checker and parameter reference.

mod plot;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use fjr_core::config::ScenarioParams;
use fjr_core::params::ParamSources;
use fjr_core::sim::{self, Sample, Scenario};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fjr",
    version,
    about = "Flexible joint robot: unified vibration suppression and compliance control"
)]
struct Cli {
    /// Without a subcommand: `launch` with its defaults (the paper's scenario in real time).
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(clap::Args, Clone)]
struct ParamArgs {
    /// ROS 2 params file (repeatable; later files override earlier ones).
    #[arg(
        long = "params-file",
        value_name = "FILE",
        default_value = "config/paper.yaml"
    )]
    params_file: Vec<PathBuf>,
    /// Parameter override `NODE:NAME:=VALUE` (NODE = plant | controller | all); beats every file.
    #[arg(short = 'p', long = "param", value_name = "NODE:NAME:=VALUE")]
    param: Vec<String>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the closed loop offline (no DDS) and write a CSV, metrics and optionally a plot.
    Sim {
        #[command(flatten)]
        params: ParamArgs,
        /// Simulated duration [s].
        #[arg(long, default_value_t = 12.0)]
        duration: f64,
        /// CSV output, one row per control period.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// PNG plot of the run (link positions, ω, τ, observer error).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Metrics as JSON.
        #[arg(long = "metrics-json")]
        metrics_json: Option<PathBuf>,
    },
    /// Evaluate the paper's stability conditions Eqs.(46), (47), (57) for a configuration.
    CheckGains {
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Run both ROS 2 nodes in this process over DDS, with a live status line and a summary.
    Launch {
        #[command(flatten)]
        params: ParamArgs,
        /// Lockstep clock mode (deterministic, as fast as the round trip allows) instead of realtime.
        #[arg(long)]
        lockstep: bool,
        /// Scenario duration [s].
        #[arg(long, default_value_t = 12.0)]
        duration: f64,
        /// Namespace of both nodes.
        #[arg(long, default_value = "/")]
        namespace: String,
    },
    /// Print the parameter reference of both nodes as Markdown.
    Params,
    /// Record every fjr topic into a rosbag2 MCAP bag (Jazzy format), natively (no Python).
    Record {
        /// Bag folder to create (must not exist or be empty): DIR/DIR_0.mcap + DIR/metadata.yaml.
        #[arg(short = 'o', long)]
        output: PathBuf,
        /// Stop after this much wall time [s] (default: on Ctrl-C / SIGTERM only).
        #[arg(long)]
        duration: Option<f64>,
        /// Namespace of the fjr nodes (relative topic names resolve in it).
        #[arg(long, default_value = "/")]
        namespace: String,
        /// Topics to record (default: all fjr topics).
        #[arg(long, num_args = 1.., value_name = "TOPIC")]
        topics: Vec<String>,
    },
}

/// Exit codes: 0 success, 2 bad arguments or parameters, 3 the run diverged, 1 anything else.
const EXIT_BAD_CONFIG: u8 = 2;
const EXIT_DIVERGED: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// `(name, raw value)` overrides of one node.
type Overrides = Vec<(String, String)>;

/// Splits `-p NODE:NAME:=VALUE` overrides into (plant, controller) lists.
fn split_overrides(args: &ParamArgs) -> std::result::Result<(Overrides, Overrides), String> {
    let (mut plant, mut ctrl) = (Vec::new(), Vec::new());
    for p in &args.param {
        let (node, rest) = p
            .split_once(':')
            .ok_or_else(|| format!("-p {p}: expected NODE:NAME:=VALUE"))?;
        let (name, value) = rest
            .split_once(":=")
            .ok_or_else(|| format!("-p {p}: expected NODE:NAME:=VALUE"))?;
        let ov = (name.to_string(), value.to_string());
        match node {
            "plant" => plant.push(ov),
            "controller" => ctrl.push(ov),
            "all" => {
                plant.push(ov.clone());
                ctrl.push(ov);
            }
            other => {
                return Err(format!(
                    "-p {p}: unknown node '{other}' (plant, controller or all)"
                ))
            }
        }
    }
    Ok((plant, ctrl))
}

fn resolve(args: &ParamArgs) -> std::result::Result<ScenarioParams, String> {
    let src = ParamSources::from_files(&args.params_file).map_err(|e| e.to_string())?;
    let (plant, ctrl) = split_overrides(args)?;
    let mut plant_src = src.clone();
    let mut ctrl_src = src;
    plant_src.overrides = plant;
    ctrl_src.overrides = ctrl;
    ScenarioParams::resolve_each(&plant_src, &ctrl_src, "/").map_err(|e| e.to_string())
}

/// Prints a configuration error and gives the bad-config exit code.
fn bad_config(e: impl std::fmt::Display) -> Result<ExitCode> {
    eprintln!("error: {e}");
    Ok(ExitCode::from(EXIT_BAD_CONFIG))
}

fn check_duration(duration: f64) -> std::result::Result<(), String> {
    if duration.is_finite() && duration > 0.0 {
        Ok(())
    } else {
        Err(format!("--duration {duration}: must be finite and > 0"))
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    let cmd = cli.cmd.unwrap_or(Cmd::Launch {
        params: ParamArgs {
            params_file: vec![PathBuf::from("config/paper.yaml")],
            param: Vec::new(),
        },
        lockstep: false,
        duration: 12.0,
        namespace: "/".into(),
    });
    match cmd {
        Cmd::Launch {
            params,
            lockstep,
            duration,
            namespace,
        } => launch(params, lockstep, duration, namespace),
        Cmd::Sim {
            params,
            duration,
            csv,
            plot,
            metrics_json,
        } => {
            let p = match resolve(&params).and_then(|p| check_duration(duration).map(|_| p)) {
                Ok(p) => p,
                Err(e) => return bad_config(e),
            };
            let sc = Scenario::from_params(&p, duration).map_err(|e| anyhow::anyhow!("{e}"))?;
            let (samples, div) = sim::run_collect(&sc);
            let m = sc.metrics(&samples, div.as_ref());
            if let Some(path) = &csv {
                write_csv(path, &samples, &sc)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            if let Some(path) = &metrics_json {
                std::fs::write(path, serde_json::to_string_pretty(&m)?)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            if let Some(path) = &plot {
                let files: Vec<String> = params
                    .params_file
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect();
                let title = format!(
                    "fjr sim {} ({}, {} s)",
                    files.join(" + "),
                    sc.controller.law.as_str(),
                    duration
                );
                plot::plot_run(
                    path,
                    &title,
                    &samples,
                    [sc.controller.q_d.x, sc.controller.q_d.y],
                    sc.controller.radius,
                )?;
            }
            println!(
                "fjr sim: {} periods of {} s, law {}",
                samples.len(),
                sc.controller.dt,
                sc.controller.law.as_str()
            );
            for (t, mode) in sim::transitions(&samples) {
                println!("  t = {t:8.4} s  mode -> {}", mode.as_str());
            }
            print!("{}", m.table());
            if let Some(d) = div {
                eprintln!(
                    "error: the run diverged at t = {:.4} s: {} (stopped)",
                    d.t, d.reason
                );
                return Ok(ExitCode::from(EXIT_DIVERGED));
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::CheckGains { params } => {
            let p = match resolve(&params) {
                Ok(p) => p,
                Err(e) => return bad_config(e),
            };
            let sc = Scenario::from_params(&p, 1.0).map_err(|e| anyhow::anyhow!("{e}"))?;
            let conds =
                fjr_core::gains::check(&sc.controller, &sc.plant.model, &sc.plant.initial.q);
            print!("{}", fjr_core::gains::report(&conds));
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Params => {
            print!("{}", param_reference());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Record {
            output,
            duration,
            namespace,
            topics,
        } => record(fjr::record::RecordOptions {
            output,
            duration,
            namespace,
            topics,
            domain: None,
        }),
    }
}

fn record(opts: fjr::record::RecordOptions) -> Result<ExitCode> {
    if let Err(e) = fjr::record::validate(&opts) {
        return bad_config(e);
    }
    if let Err(e) = fjr_ros::context::domain_id_from_env() {
        return bad_config(e);
    }
    fjr_ros::logging::init(&["warn".to_string()]);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let summary = rt.block_on(async {
        let (tx, rx) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            fjr_ros::cli::wait_for_shutdown_signal().await;
            let _ = tx.send(true);
        });
        fjr::record::record(&opts, rx, |s| {
            println!(
                "fjr record: recording {} topics into {} ({}; Ctrl-C stops)",
                s.topics.len(),
                s.mcap.display(),
                opts.duration
                    .map_or("no time limit".to_string(), |d| format!("{d} s"))
            );
            let _ = std::io::stdout().flush();
        })
        .await
    })?;
    let width = summary
        .topics
        .iter()
        .map(|t| t.topic.len())
        .max()
        .unwrap_or(0);
    println!(
        "fjr record: {} messages in {:.3} s -> {}",
        summary.message_count(),
        summary.duration_ns() as f64 * 1e-9,
        summary.bag.display()
    );
    for t in &summary.topics {
        println!(
            "  {:<width$}  {:>8}  {}",
            t.topic,
            t.count,
            t.spec.kind.type_name()
        );
    }
    if summary.dropped > 0 {
        println!(
            "  ({} messages could not be read and are not in the bag)",
            summary.dropped
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn launch(params: ParamArgs, lockstep: bool, duration: f64, namespace: String) -> Result<ExitCode> {
    use fjr::launch::{self, LaunchOptions};
    let (plant_overrides, controller_overrides) =
        match split_overrides(&params).and_then(|o| check_duration(duration).map(|_| o)) {
            Ok(o) => o,
            Err(e) => return bad_config(e),
        };
    let opts = LaunchOptions {
        params_files: params.params_file.clone(),
        plant_overrides,
        controller_overrides,
        lockstep,
        duration,
        namespace,
        domain: None,
        verbose: true,
    };
    let p = match launch::resolve(&opts) {
        Ok(p) => p,
        Err(e) => return bad_config(e),
    };
    // The status line reports modes; the nodes' own info lines would repeat them.
    fjr_ros::logging::init(&["warn".to_string()]);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let files: Vec<String> = params
        .params_file
        .iter()
        .map(|f| f.display().to_string())
        .collect();
    println!(
        "fjr launch: {} on {}, {} mode, {duration} s (Ctrl-C stops)",
        p.controller.str("law"),
        files.join(" + "),
        if lockstep {
            "lockstep"
        } else {
            p.plant.str("clock_mode")
        }
    );
    let started = std::time::Instant::now();
    let result = rt.block_on(async {
        let (tx, rx) = tokio::sync::watch::channel(false);
        tokio::spawn(async move {
            fjr_ros::cli::wait_for_shutdown_signal().await;
            let _ = tx.send(true);
        });
        launch::launch(&opts, p, rx).await
    })?;
    let wall = started.elapsed().as_secs_f64();
    let t = result.samples.last().map_or(0.0, |s| s.t);
    println!(
        "fjr launch: {} states observed over {t:.3} s of scenario time in {wall:.2} s wall ({:.1}x real time)",
        result.samples.len(),
        t / wall.max(1e-9)
    );
    println!(
        "  plant: {} steps, {} commands, {} rejected, {} watchdog trips; controller: {} states answered, {} rejected",
        result.plant.counters.steps,
        result.plant.counters.commands,
        result.plant.counters.rejected_commands,
        result.plant.counters.watchdog_trips,
        result.controller.counters.answered,
        result.controller.counters.rejected
    );
    let dds = result.plant.publishers + result.controller.publishers;
    if dds != Default::default() {
        println!(
            "  DDS: {} samples refused, {} stalled writers replaced (a subscriber stopped acknowledging)",
            dds.failed, dds.rebuilds
        );
    }
    for (t, mode) in &result.transitions {
        println!("  t = {t:8.4} s  mode -> {}", mode.as_str());
    }
    print!("{}", result.metrics.table());
    Ok(ExitCode::SUCCESS)
}

fn write_csv(path: &PathBuf, samples: &[Sample], sc: &Scenario) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        w,
        "t,q1,q2,dq1,dq2,theta1,theta2,dtheta1,dtheta2,tau1,tau2,fx,fy,omega,e_o1,e_o2,\
         qd1,qd2,beta,omega_raw,theta_d1,theta_d2,theta_hat_d1,theta_hat_d2,s1,s2,mode"
    )?;
    let qd = sc.controller.q_d;
    for s in samples {
        let (x, o, tr) = (&s.state, &s.out, &s.out.terms);
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.t,
            x.q.x,
            x.q.y,
            x.dq.x,
            x.dq.y,
            x.theta.x,
            x.theta.y,
            x.dtheta.x,
            x.dtheta.y,
            o.tau.x,
            o.tau.y,
            s.f_e.x,
            s.f_e.y,
            tr.omega,
            tr.e_o.x,
            tr.e_o.y,
            qd.x,
            qd.y,
            tr.beta,
            tr.omega_raw,
            tr.theta_d.x,
            tr.theta_d.y,
            tr.theta_hat_d.x,
            tr.theta_hat_d.y,
            tr.s.x,
            tr.s.y,
            o.mode.as_str()
        )?;
    }
    w.flush()
}

fn param_reference() -> String {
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
