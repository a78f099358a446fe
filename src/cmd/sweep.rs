//! `fjr sweep SPEC.yaml`: a robustness map — a grid or seeded Monte Carlo sweep of the offline
//! closed loop over plant and controller parameters, one CSV row per run (its parameters, its
//! metrics, the gain checker's verdict), on every core, resumable. The engine is `fjr_sweep`
//! (the Python module `fjr.sweep` runs the same).

use super::{BadConfig, EXIT_FAILURE};
use crate::SweepArgs;
use anyhow::{Context as _, Result};
use fjr_sweep::engine::{self, Ended};
use fjr_sweep::journal::{Journal, JournalError};
use fjr_sweep::row;
use fjr_sweep::spec::Spec;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Runs the sweep; exit 2 for a bad spec or result file, before anything runs.
pub fn run(args: &SweepArgs) -> Result<ExitCode> {
    let spec = Spec::from_file(&args.spec)
        .map_err(|e| BadConfig::new(format!("sweep spec {}: {e}", args.spec.display())))?;
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = args.spec.file_stem().unwrap_or_default();
        PathBuf::from(stem).with_extension("csv")
    });
    let mut journal = Journal::open(
        &out,
        &spec.fingerprint(),
        &row::header_line(&spec),
        spec.runs(),
        args.fresh,
    )
    .map_err(|e| match e {
        JournalError::Io(..) => anyhow::Error::new(e),
        _ => BadConfig::new(e).into(),
    })?;
    let pool = engine::pool(args.jobs).map_err(BadConfig::new)?;
    let resumed = journal.done().len();
    if resumed > 0 {
        eprintln!(
            "resuming {}: {resumed} of {} runs done",
            journal.partial_path().display(),
            spec.runs()
        );
    }
    let bar = ProgressBar::with_draw_target(Some(spec.runs() as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs  {per_sec}  elapsed {elapsed}  ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(resumed as u64);
    bar.reset_eta();
    let t0 = Instant::now();
    let ended = engine::run_journal(
        &spec,
        &mut journal,
        &pool,
        args.batch,
        args.stop_after,
        |done, _| bar.set_position(done as u64),
    )
    .with_context(|| format!("writing {}", journal.partial_path().display()))?;
    bar.finish_and_clear();
    let ran = journal.done().len() - resumed;
    let secs = t0.elapsed().as_secs_f64();
    let rate = format!(
        "{ran} runs in {secs:.1} s ({:.1} runs/s)",
        ran as f64 / secs.max(1e-9)
    );
    if ended == Ended::Stopped {
        eprintln!(
            "stopped after {rate}: {} of {} runs done; run the same command again to resume ({})",
            journal.done().len(),
            spec.runs(),
            journal.partial_path().display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let path = journal
        .finish()
        .with_context(|| format!("writing {}", out.display()))?;
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let col = |name: &str| row::header(&spec).iter().position(|h| h == name);
    let (status, settled_col, all_col) = (col("status"), col("settled"), col("conditions_all"));
    let (mut ok, mut diverged, mut invalid, mut settled, mut covered) = (0, 0, 0, 0, 0);
    for line in text.lines().skip(1) {
        let f = split_csv(line);
        let at = |c: Option<usize>| c.and_then(|c| f.get(c)).map(String::as_str);
        match at(status) {
            Some("ok") => ok += 1,
            Some("diverged") => diverged += 1,
            _ => invalid += 1,
        }
        settled += usize::from(at(settled_col) == Some("true"));
        covered += usize::from(at(all_col) == Some("true"));
    }
    println!(
        "{} runs → {}: {ok} ok, {diverged} diverged, {invalid} refused; {settled} settled; all 6 \
         sufficient conditions hold in {covered}; {rate}",
        spec.runs(),
        path.display()
    );
    if invalid > 0 {
        eprintln!("some runs' parameters were refused: see their `error` column");
        return Ok(ExitCode::from(EXIT_FAILURE));
    }
    Ok(ExitCode::SUCCESS)
}

/// The fields of one CSV line (quoted fields as `fjr_sweep::row::quote` writes them).
fn split_csv(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                if let Some(f) = out.last_mut() {
                    f.push('"')
                }
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(String::new()),
            (c, _) => {
                if let Some(f) = out.last_mut() {
                    f.push(c)
                }
            }
        }
    }
    out
}
