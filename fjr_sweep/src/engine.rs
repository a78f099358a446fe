//! The runs of a sweep on a rayon pool: [`run_rows`] for a list of runs (what one Dask task or one
//! Python chunk computes), [`run_journal`] for a whole sweep written as it goes (the CLI).

use crate::journal::Journal;
use crate::row::{self, Row};
use crate::spec::Spec;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

/// A pool of `threads` workers (0: one per CPU).
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))
}

/// Runs `runs` of `spec` on `pool`, rows in the order of `runs`.
pub fn run_rows(spec: &Spec, runs: &[usize], pool: &rayon::ThreadPool) -> Vec<Row> {
    pool.install(|| runs.par_iter().map(|&i| row::run(spec, i)).collect())
}

/// How a journal's sweep ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// Every run is in the journal.
    Complete,
    /// Stopped after `stop_after` runs (more may have finished); the journal resumes it.
    Stopped,
}

/// Runs every run of `spec` not yet in `journal` on `pool`, appending rows in batches of `batch`
/// as they finish, calling `progress(done, total)` after each batch. With `stop_after = Some(n)`,
/// at most n runs start in this call (a hook for tests and for sweeps in slices): the workers
/// count what they start, so the limit holds however fast the runs are.
pub fn run_journal(
    spec: &Spec,
    journal: &mut Journal,
    pool: &rayon::ThreadPool,
    batch: usize,
    stop_after: Option<usize>,
    mut progress: impl FnMut(usize, usize),
) -> std::io::Result<Ended> {
    let todo: Vec<usize> = (0..spec.runs())
        .filter(|i| !journal.done().contains(i))
        .collect();
    let total = spec.runs();
    // Set on a write error: nothing more is needed.
    let stop = AtomicBool::new(false);
    let started = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Row>();
    let mut result = Ok(());
    std::thread::scope(|s| {
        let stop = &stop;
        let started = &started;
        let todo = &todo;
        s.spawn(move || {
            pool.install(|| {
                todo.par_iter().for_each_with(tx, |tx, &i| {
                    let admitted =
                        stop_after.map_or(true, |n| started.fetch_add(1, Ordering::Relaxed) < n);
                    if admitted && !stop.load(Ordering::Relaxed) {
                        // The receiver only goes away on a write error; then nothing is needed.
                        let _ = tx.send(row::run(spec, i));
                    }
                })
            })
        });
        let mut buf: Vec<(usize, String)> = Vec::with_capacity(batch);
        let mut flush = |buf: &mut Vec<(usize, String)>, journal: &mut Journal| {
            let r = journal.append(buf);
            buf.clear();
            progress(journal.done().len(), total);
            r
        };
        for r in rx {
            if result.is_err() {
                continue;
            }
            buf.push((r.run, r.csv_line()));
            if buf.len() >= batch.max(1) {
                result = flush(&mut buf, journal);
                if result.is_err() {
                    stop.store(true, Ordering::Relaxed);
                }
            }
        }
        if result.is_ok() && !buf.is_empty() {
            result = flush(&mut buf, journal);
        }
    });
    result?;
    Ok(if journal.complete() {
        Ended::Complete
    } else {
        Ended::Stopped
    })
}
