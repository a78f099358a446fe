//! `fjr`: offline simulator, gain checker and parameter reference.
//!
//! This file is the command line itself (the clap definitions) and the dispatch to one module per
//! subcommand in [`cmd`]. Exit codes: 0 success, 2 bad arguments or parameters, 3 the run
//! diverged, 4 a replay differs from its recording, 1 anything else.

mod cmd;

use clap::{Parser, Subcommand};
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

#[derive(Subcommand)]
enum Cmd {
    /// Run the closed loop offline (no DDS) and write a CSV, metrics and optionally a plot.
    Sim(SimArgs),
    /// Evaluate the paper's stability conditions Eqs.(46), (47), (57) for a configuration.
    CheckGains(CheckGainsArgs),
    /// Run both ROS 2 nodes in this process over DDS (or Zenoh: RMW_IMPLEMENTATION=rmw_zenoh_cpp), with a live status line and a summary.
    Launch(LaunchArgs),
    /// Print the parameter reference of both nodes as Markdown.
    Params,
    /// Record every fjr topic into a rosbag2 MCAP bag (Jazzy format), natively (no Python).
    Record(RecordArgs),
    /// Feed a recorded rosbag2 (MCAP) bag through a node offline and compare with what it did.
    Replay(ReplayArgs),
    /// Run a grid or Monte Carlo sweep of the offline loop (a robustness map): one CSV row per run.
    Sweep(SweepArgs),
}

/// The configuration options of `sim`, `check-gains` and `launch`.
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

#[derive(clap::Args)]
struct SimArgs {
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
    /// Every command acts this many control periods after the state it answers: 0 at once (as in
    /// lockstep), 1 a realtime loop answering within its period, ⌈L/dt⌉ for a latency L. Shows
    /// the delay a gain set tolerates (docs/RELIABILITY.md, "Delay and loss").
    #[arg(long = "delay-periods", default_value_t = 0)]
    delay_periods: usize,
}

#[derive(clap::Args)]
struct CheckGainsArgs {
    #[command(flatten)]
    params: ParamArgs,
}

#[derive(clap::Args)]
struct LaunchArgs {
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
    /// Keep the control stream between the two nodes on the middleware only. By default the
    /// states and commands also go straight from node to node in this process (as rclcpp's
    /// use_intra_process_comms), still published on DDS (or Zenoh) for everyone else.
    #[arg(long)]
    no_intra_process: bool,
}

impl Default for LaunchArgs {
    /// `fjr` without a subcommand: the defaults of `fjr launch`.
    fn default() -> Self {
        Self {
            params: ParamArgs {
                params_file: vec![PathBuf::from("config/paper.yaml")],
                param: Vec::new(),
            },
            lockstep: false,
            duration: 12.0,
            namespace: "/".into(),
            no_intra_process: false,
        }
    }
}

#[derive(clap::Args)]
struct RecordArgs {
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
}

/// The node `fjr replay` feeds the bag through.
#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq, Debug)]
enum ReplayNode {
    /// The recorded states the controller answered, through the controller: its commands and mode
    /// transitions against the recorded ones.
    Controller,
    /// The recorded applied torques and tip forces through the plant: its states against the
    /// recorded ones.
    Plant,
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// The bag: a rosbag2 folder (metadata.yaml and .mcap files) or one .mcap file.
    bag: PathBuf,
    /// The node to replay.
    #[arg(long, value_enum, default_value_t = ReplayNode::Controller)]
    node: ReplayNode,
    #[command(flatten)]
    params: ParamArgs,
    /// Namespace of the recorded nodes (relative topic names resolve in it).
    #[arg(long, default_value = "/")]
    namespace: String,
    /// Largest difference that still counts as reproduced (N·m for commands, rad for positions);
    /// 0: bit for bit. Beyond it: exit code 4.
    #[arg(long, default_value_t = 0.0)]
    tolerance: f64,
    /// CSV output, one row per replayed period (the columns of `fjr sim`).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// PNG plot of the replayed run.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Metrics of the replayed run as JSON.
    #[arg(long = "metrics-json")]
    metrics_json: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// The sweep spec (YAML; its params_files are relative to its folder). See README, "fjr sweep".
    spec: PathBuf,
    /// Result CSV (default: the spec's name with .csv, in the current folder). Written as
    /// OUT.partial while running; an interrupted sweep resumes from it.
    #[arg(short = 'o', long)]
    out: Option<PathBuf>,
    /// Worker threads (0: one per CPU).
    #[arg(short = 'j', long, default_value_t = 0)]
    jobs: usize,
    /// Discard an earlier partial or finished result and start over.
    #[arg(long)]
    fresh: bool,
    /// Stop once this many runs are done in this call (run again to resume).
    #[arg(long = "stop-after", value_name = "N")]
    stop_after: Option<usize>,
    /// Rows written to the partial file per write.
    #[arg(long, default_value_t = 32)]
    batch: usize,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        None => cmd::launch::run(&LaunchArgs::default()),
        Some(Cmd::Launch(args)) => cmd::launch::run(&args),
        Some(Cmd::Sim(args)) => cmd::sim::run(&args),
        Some(Cmd::CheckGains(args)) => cmd::check_gains::run(&args),
        Some(Cmd::Params) => cmd::params::run(),
        Some(Cmd::Record(args)) => cmd::record::run(args),
        Some(Cmd::Replay(args)) => cmd::replay::run(&args),
        Some(Cmd::Sweep(args)) => cmd::sweep::run(&args),
    };
    cmd::exit(result)
}
