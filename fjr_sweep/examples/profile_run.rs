//! One sweep run of the 12 s paper scenario (config/paper.yaml), repeated N times, for a profiler:
//! `cargo build --release -p fjr_sweep --example profile_run`, then e.g.
//! `valgrind --tool=callgrind target/release/examples/profile_run 1` or
//! `perf record -g target/release/examples/profile_run 200`. Prints a checksum of the outcomes so
//! that nothing is optimised away.

use fjr_core::sim::Scenario;
use fjr_sweep::params::ParamInput;
use std::path::PathBuf;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let input = ParamInput::from_paths(&[root.join("config/paper.yaml")], vec![]).expect("params");
    let sc = Scenario::from_params(&input.resolve().expect("resolve"), 12.0).expect("scenario");
    let mut sum = 0.0;
    for _ in 0..n {
        let o = fjr_sweep::run::judge(std::hint::black_box(&sc), 0);
        sum += o.energy + o.metrics.final_error_norm;
    }
    println!("{n} runs, checksum {sum:.17e}");
}
