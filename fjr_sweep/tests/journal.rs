//! A sweep written as it goes: stopped (by the stop hook) or killed in the middle of a line, it
//! resumes where it stopped and ends with the same file as a sweep run in one go; a partial
//! result never has the final name.

use fjr_sweep::engine::{self, Ended};
use fjr_sweep::journal::{partial_path, Journal, JournalError};
use fjr_sweep::row;
use fjr_sweep::spec::Spec;
use std::io::Write;
use std::path::PathBuf;

fn spec() -> Spec {
    let text = "base: {params_files: [config/paper.yaml]}\nduration: 0.3\ndesign: grid\nparameters:\n  all:model.stiffness: {scale: [0.5, 1.5], steps: 5}\n  controller:gains.k_p: {range: [5, 15], steps: 4}\n";
    Spec::parse(text, &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")).unwrap()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fjr-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn open(s: &Spec, out: &std::path::Path, fresh: bool) -> Result<Journal, JournalError> {
    Journal::open(out, &s.fingerprint(), &row::header_line(s), s.runs(), fresh)
}

#[test]
fn a_stopped_sweep_resumes_and_ends_as_one_run_in_one_go() {
    let s = spec();
    let d = dir("resume");
    let pool = engine::pool(2).unwrap();

    let whole = d.join("whole.csv");
    let mut j = open(&s, &whole, false).unwrap();
    let ended = engine::run_journal(&s, &mut j, &pool, 3, None, |_, _| {}).unwrap();
    assert_eq!(ended, Ended::Complete);
    j.finish().unwrap();
    assert!(!partial_path(&whole).exists());

    let out = d.join("out.csv");
    let mut j = open(&s, &out, false).unwrap();
    let ended = engine::run_journal(&s, &mut j, &pool, 3, Some(7), |_, _| {}).unwrap();
    assert_eq!(ended, Ended::Stopped);
    let first = j.done().len();
    assert_eq!(first, 7, "at most 7 runs start in the stopped call");
    drop(j);
    assert!(!out.exists(), "a stopped sweep must not look complete");
    // A kill in the middle of a write: a line without its newline at the end.
    std::fs::OpenOptions::new()
        .append(true)
        .open(partial_path(&out))
        .unwrap()
        .write_all(b"19,1.5,15,ok,,")
        .unwrap();

    let mut j = open(&s, &out, false).unwrap();
    assert_eq!(j.done().len(), first, "the cut line is dropped");
    let mut calls = Vec::new();
    let ended = engine::run_journal(&s, &mut j, &pool, 3, None, |done, total| {
        calls.push((done, total))
    })
    .unwrap();
    assert_eq!(ended, Ended::Complete);
    assert_eq!(calls.last(), Some(&(20, 20)));
    assert!(calls.first().unwrap().0 > first);
    j.finish().unwrap();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(&whole).unwrap()
    );

    // The finished file is not overwritten by accident; a partial of another spec is refused.
    assert!(matches!(
        open(&s, &out, false),
        Err(JournalError::Exists(_))
    ));
    let other = Spec::parse(
        "base: {params_files: [config/paper.yaml]}\nduration: 0.2\ndesign: grid\nparameters:\n  all:model.stiffness: {scale: [0.5, 1.5], steps: 5}\n  controller:gains.k_p: {range: [5, 15], steps: 4}\n",
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".."),
    )
    .unwrap();
    let o = d.join("other.csv");
    drop(open(&s, &o, false).unwrap());
    assert!(matches!(
        open(&other, &o, false),
        Err(JournalError::OtherSpec(_))
    ));
    assert!(open(&other, &o, true).is_ok());
}

#[test]
fn rows_do_not_depend_on_the_pool_or_the_order_of_runs() {
    let s = spec();
    let runs: Vec<usize> = (0..s.runs()).collect();
    let a = engine::run_rows(&s, &runs, &engine::pool(1).unwrap());
    let rev: Vec<usize> = runs.iter().rev().copied().collect();
    let mut b = engine::run_rows(&s, &rev, &engine::pool(2).unwrap());
    b.reverse();
    assert_eq!(a, b);
    let line = a[0].csv_line();
    assert_eq!(line.split(',').count(), row::header(&s).len(), "{line}");
}
