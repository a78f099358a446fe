//! Round-trip statistics of the floor examples (`udp_floor`, `dds_floor`): nearest-rank
//! quantiles, as the plant's latency tracker reports them, a human line and a JSON object.
//! Paced at a control rate, the floors also count *missed* pings as the plant counts missed
//! periods: the answer was not back by the next deadline (or never came), so the loop's missed
//! periods can be set against theirs.

/// Statistics of round-trip times \[µs\] (NaN when there are none).
pub struct RoundTrips {
    pub count: usize,
    pub min: f64,
    pub median: f64,
    pub mean: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Pings answered after the next pacing deadline, or lost, per mille of all pings (None when
    /// not paced).
    pub missed: Option<f64>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

impl RoundTrips {
    /// From the measured times \[µs\], in any order, the pings that got no answer, and, when
    /// paced, the pings answered after the next deadline or not at all.
    pub fn of(mut rtts: Vec<f64>, lost: usize, missed: Option<usize>) -> Self {
        rtts.sort_by(f64::total_cmp);
        let nan = f64::NAN;
        let pings = rtts.len() + lost;
        let missed = missed
            .filter(|_| pings > 0)
            .map(|m| 1000.0 * m as f64 / pings as f64);
        RoundTrips {
            count: rtts.len(),
            min: rtts.first().copied().unwrap_or(nan),
            median: quantile(&rtts, 0.5),
            mean: rtts.iter().sum::<f64>() / rtts.len().max(1) as f64,
            p99: quantile(&rtts, 0.99),
            p999: quantile(&rtts, 0.999),
            max: rtts.last().copied().unwrap_or(nan),
            missed,
        }
    }

    /// `min … µs, median … µs, mean … µs, p99 … µs, p99.9 … µs, max … µs[, missed … ‰]`.
    pub fn line(&self) -> String {
        let missed = self
            .missed
            .map_or(String::new(), |m| format!(", missed {m:.2} ‰"));
        format!(
            "min {:.1} µs, median {:.1} µs, mean {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs{missed}",
            self.min, self.median, self.mean, self.p99, self.p999, self.max
        )
    }

    /// `"min_us": …, "median_us": …, …` (null for NaN), to close a JSON object.
    pub fn json_fields(&self) -> String {
        let num = |x: f64| {
            if x.is_finite() {
                format!("{x:.1}")
            } else {
                "null".into()
            }
        };
        format!(
            "\"min_us\": {}, \"median_us\": {}, \"mean_us\": {}, \"p99_us\": {}, \"p999_us\": {}, \"max_us\": {}, \
             \"missed_per_mille\": {}",
            num(self.min),
            num(self.median),
            num(self.mean),
            num(self.p99),
            num(self.p999),
            num(self.max),
            self.missed.map_or("null".into(), |m| format!("{m:.3}"))
        )
    }
}

/// CPU time \[s\] this process's threads have used so far (the first field of each
/// `/proc/self/task/*/schedstat`: nanoseconds on a CPU), or None where Linux does not say.
/// Threads that have already exited are not counted: call it while every thread of interest lives.
pub fn process_cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// `"cpu_s": …` over a window that started at `cpu0` \[s\] (null when unknown).
pub fn cpu_json(cpu0: Option<f64>) -> String {
    match (cpu0, process_cpu_seconds()) {
        (Some(a), Some(b)) => format!("\"cpu_s\": {:.4}", b - a),
        _ => "\"cpu_s\": null".into(),
    }
}
