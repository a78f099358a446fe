//! Runs per second of a sweep of the 12 s paper scenario on 1 and on every worker thread:
//! `cargo run --release -p fjr_sweep --example throughput -- [RUNS]`. Prints a table with the
//! machine and the date (tests/bench/sweep_bench.py runs it next to the Python and Dask figures).

use fjr_sweep::engine;
use fjr_sweep::spec::Spec;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = format!(
        "base: {{params_files: [config/paper.yaml]}}\ndesign: monte_carlo\nsamples: {runs}\nseed: 1\nparameters:\n  all:model.stiffness: {{scale: [0.5, 1.5]}}\n  controller:gains.k_p: {{scale: [0.5, 1.5]}}\n"
    );
    let spec = Spec::parse(&text, &root).expect("spec");
    let idx: Vec<usize> = (0..runs).collect();
    let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Resolving the parameters of a run alone (no simulation), for the breakdown.
    let t = Instant::now();
    for &i in &idx {
        std::hint::black_box(spec.scenario(i).unwrap());
    }
    let resolve = t.elapsed().as_secs_f64() / runs as f64;
    println!("threads  runs  seconds  runs/s  runs/s/thread  CPU ms/run");
    let mut one = 0.0;
    for threads in [1, ncpu] {
        let pool = engine::pool(threads).unwrap();
        let cpu0 = cpu_seconds();
        let t = Instant::now();
        let rows = engine::run_rows(&spec, &idx, &pool);
        let s = t.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu0;
        assert_eq!(rows.len(), runs);
        let rate = runs as f64 / s;
        if threads == 1 {
            one = rate;
        }
        println!(
            "{threads:>7}  {runs:>4}  {s:>7.2}  {rate:>6.1}  {:>13.1}  {:>10.2}   (× {:.2} of 1 thread)",
            rate / threads as f64,
            cpu * 1e3 / runs as f64,
            rate / one
        );
    }
    println!(
        "parameters of one run resolved from the files: {:.0} µs",
        resolve * 1e6
    );
}

/// CPU time this process has used \[s\] (user + system, from /proc/self/stat; 0 elsewhere): the
/// cost of a run on a machine shared with other work, next to the wall-clock rate.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which is in parentheses): utime and stime are 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    // Linux reports them in clock ticks of 1/100 s (USER_HZ).
    f.iter().sum::<f64>() / 100.0
}
