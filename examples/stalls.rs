//! The machine's own floor for a 1 kHz loop: how often, and for how long, a CPU is taken away from
//! a thread that never blocks. One thread per CPU, pinned, reads the monotonic clock in a loop; a
//! gap between two readings is time that thread did not run — an interrupt, a kernel thread, a
//! process of higher priority, or (on a virtual machine) the host not running the vCPU at all.
//! A gap on every CPU at once is the whole machine stopping. A loop that must answer within 1 ms
//! misses a period for about every gap of a millisecond or more that lands on its round trip or
//! on its wake-up, whatever its own code does: `scripts/bench` sets the loop's missed periods
//! against this (BENCHMARKS.md, "What limits each number").
//!
//! ```sh
//! cargo build --release --example stalls
//! target/release/examples/stalls --seconds 60
//! ```
//!
//! Prints, per CPU, the gaps of at least 0.1, 0.5, 1, 5, 20 and 100 ms per second, the longest gap
//! and the time lost, and the whole-machine pauses (a gap on every CPU at once, ≥ 1 ms); then a
//! `json: {...}` line. It keeps every CPU busy for its whole run: run it alone.

use fjr_ros::realtime::Realtime;
use std::process::ExitCode;
use std::time::{Duration, Instant};

const USAGE: &str = "usage: stalls [--seconds S]";

/// The gap thresholds of the histogram \[ms\].
const BINS_MS: [f64; 6] = [0.1, 0.5, 1.0, 5.0, 20.0, 100.0];

/// A gap: start and end, in seconds since the common start.
type Gap = (f64, f64);

/// Spins on CPU `cpu` until `end`, returning the gaps of at least 0.1 ms.
fn spin(cpu: usize, start: Instant, end: Instant) -> std::io::Result<Vec<Gap>> {
    Realtime {
        priority: 0,
        cpu: Some(cpu),
    }
    .enter_loop()?;
    let min = Duration::from_micros(100);
    let mut gaps = Vec::with_capacity(1 << 16);
    let mut last = Instant::now();
    while last < end {
        let now = Instant::now();
        if now - last >= min {
            let at = |t: Instant| (t - start).as_secs_f64();
            gaps.push((at(last), at(now)));
        }
        last = now;
    }
    Ok(gaps)
}

/// Intervals during which every CPU was in a gap of its own (the whole machine stopped).
fn all_stopped(per_cpu: &[Vec<Gap>]) -> Vec<Gap> {
    let mut common: Vec<Gap> = per_cpu.first().cloned().unwrap_or_default();
    for other in &per_cpu[1..] {
        let mut next = Vec::new();
        for &(a, b) in &common {
            for &(c, d) in other {
                let (s, e) = (a.max(c), b.min(d));
                if e > s {
                    next.push((s, e));
                }
            }
        }
        common = next;
    }
    common
}

fn parse() -> Result<f64, String> {
    let mut seconds: f64 = 60.0;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => {
                let v = it.next().ok_or("--seconds needs a value")?;
                seconds = v.parse().map_err(|e| format!("--seconds {v}: {e}"))?;
            }
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    if !(seconds > 0.0 && seconds.is_finite()) {
        return Err("--seconds must be > 0".into());
    }
    Ok(seconds)
}

fn main() -> ExitCode {
    let seconds = match parse() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("stalls: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(seconds);
    let threads: Vec<_> = (0..cpus)
        .map(|cpu| std::thread::spawn(move || spin(cpu, start, end)))
        .collect();
    let mut per_cpu = Vec::new();
    for (cpu, t) in threads.into_iter().enumerate() {
        match t.join() {
            Ok(Ok(g)) => per_cpu.push(g),
            Ok(Err(e)) => {
                eprintln!("stalls: cannot pin a thread to CPU {cpu}: {e}");
                return ExitCode::FAILURE;
            }
            Err(_) => {
                eprintln!("stalls: the thread of CPU {cpu} panicked");
                return ExitCode::FAILURE;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let ms = |g: &Gap| (g.1 - g.0) * 1e3;
    let mut json = Vec::new();
    for (cpu, gaps) in per_cpu.iter().enumerate() {
        let rates: Vec<f64> = BINS_MS
            .iter()
            .map(|&b| gaps.iter().filter(|g| ms(g) >= b).count() as f64 / wall)
            .collect();
        let longest = gaps.iter().map(ms).fold(0.0, f64::max);
        let lost = gaps.iter().map(ms).sum::<f64>() / wall;
        // The rate of each bin, written by `f(threshold, rate)`, comma-separated.
        let per_bin = |f: &dyn Fn(f64, f64) -> String| {
            let items: Vec<String> = BINS_MS.iter().zip(&rates).map(|(&b, &r)| f(b, r)).collect();
            items.join(", ")
        };
        println!(
            "stalls: CPU {cpu}: gaps per second ≥ {}; longest {longest:.1} ms; {lost:.2} ms lost per second",
            per_bin(&|b, r| format!("{b} ms: {r:.2}"))
        );
        json.push(format!(
            "{{\"cpu\": {cpu}, \"per_s\": {{{}}}, \"longest_ms\": {longest:.3}, \"lost_ms_per_s\": {lost:.3}}}",
            per_bin(&|b, r| format!("\"{b}\": {r:.3}"))
        ));
    }
    let pauses: Vec<f64> = all_stopped(&per_cpu)
        .iter()
        .map(ms)
        .filter(|&m| m >= 1.0)
        .collect();
    let longest_pause = pauses.iter().copied().fold(0.0, f64::max);
    println!(
        "stalls: every CPU stopped at once (≥ 1 ms): {} times in {wall:.1} s, longest {longest_pause:.1} ms",
        pauses.len()
    );
    println!(
        "json: {{\"seconds\": {wall:.3}, \"cpus\": [{}], \"pauses\": {}, \"longest_pause_ms\": {longest_pause:.3}}}",
        json.join(", "),
        pauses.len()
    );
    ExitCode::SUCCESS
}
