//! The result file of a sweep, written as the runs finish and resumed after an interruption.
//!
//! Rows go to `OUT.partial` (a first line naming the spec's fingerprint and the number of runs,
//! then the header, then one line per finished run, in the order they finished, each batch in
//! one write). Killing the sweep at any moment leaves at worst a last line without its newline,
//! which the next start drops. Only when every run is in does [`Journal::finish`] write `OUT`
//! (rows sorted by run, through `OUT.tmp` and a rename) and remove the partial file: a file named
//! `OUT` is always complete, and a partial one is never named like one.

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Why a journal cannot be opened.
#[derive(Debug)]
pub enum JournalError {
    /// `OUT` exists already (a finished sweep): refused unless `fresh`.
    Exists(PathBuf),
    /// `OUT.partial` was written for another spec.
    OtherSpec(PathBuf),
    /// A file error.
    Io(PathBuf, io::Error),
}

impl std::fmt::Display for JournalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JournalError::Exists(p) => write!(
                f,
                "{} exists (a finished sweep): remove it, or pass --fresh (fresh=True) to run again",
                p.display()
            ),
            JournalError::OtherSpec(p) => write!(
                f,
                "{} holds runs of a different spec (fingerprint, runs or columns differ): remove it, \
                 or pass --fresh (fresh=True) to start over",
                p.display()
            ),
            JournalError::Io(p, e) => write!(f, "{}: {e}", p.display()),
        }
    }
}

impl std::error::Error for JournalError {}

/// An open result file.
#[derive(Debug)]
pub struct Journal {
    out: PathBuf,
    partial: PathBuf,
    file: File,
    header: String,
    done: BTreeSet<usize>,
    runs: usize,
}

/// `OUT.partial`.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

fn first_line(fingerprint: &str, runs: usize) -> String {
    format!("# fjr sweep partial results: fingerprint={fingerprint} runs={runs}")
}

impl Journal {
    /// Opens (or resumes) the result file `out` of a spec with this fingerprint, header line and
    /// number of runs. `fresh` discards an earlier partial file and a finished `out`.
    pub fn open(
        out: &Path,
        fingerprint: &str,
        header: &str,
        runs: usize,
        fresh: bool,
    ) -> Result<Self, JournalError> {
        let partial = partial_path(out);
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |e| JournalError::Io(p, e)
        };
        if fresh {
            for p in [out, partial.as_path()] {
                match fs::remove_file(p) {
                    Err(e) if e.kind() != io::ErrorKind::NotFound => {
                        return Err(JournalError::Io(p.to_path_buf(), e))
                    }
                    _ => {}
                }
            }
        } else if out.exists() {
            return Err(JournalError::Exists(out.to_path_buf()));
        }
        let first = first_line(fingerprint, runs);
        let mut done = BTreeSet::new();
        let file = if partial.exists() {
            let mut f = OpenOptions::new()
                .read(true)
                .write(true)
                .open(&partial)
                .map_err(io_err(&partial))?;
            let mut text = String::new();
            f.read_to_string(&mut text).map_err(io_err(&partial))?;
            let mut lines = text.split_inclusive('\n');
            let ok = lines.next() == Some(&format!("{first}\n"))
                && lines.next() == Some(&format!("{header}\n"));
            if !ok {
                return Err(JournalError::OtherSpec(partial));
            }
            let mut keep = first.len() + header.len() + 2;
            for l in lines {
                // A line without its newline was cut by the interruption: dropped.
                let Some(body) = l.strip_suffix('\n') else {
                    break;
                };
                let run = body
                    .split(',')
                    .next()
                    .and_then(|r| r.parse::<usize>().ok())
                    .filter(|&r| r < runs);
                match run {
                    Some(r) => done.insert(r),
                    None => return Err(JournalError::OtherSpec(partial)),
                };
                keep += l.len();
            }
            f.set_len(keep as u64).map_err(io_err(&partial))?;
            f.seek(SeekFrom::End(0)).map_err(io_err(&partial))?;
            f
        } else {
            let mut f = File::create(&partial).map_err(io_err(&partial))?;
            f.write_all(format!("{first}\n{header}\n").as_bytes())
                .map_err(io_err(&partial))?;
            f
        };
        Ok(Self {
            out: out.to_path_buf(),
            partial,
            file,
            header: header.to_string(),
            done,
            runs,
        })
    }

    /// The runs already in the file.
    pub fn done(&self) -> &BTreeSet<usize> {
        &self.done
    }

    /// True when every run is in.
    pub fn complete(&self) -> bool {
        self.done.len() == self.runs
    }

    /// The partial file's path.
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Appends finished runs (run index, CSV line without newline) in one write. A run already in
    /// the file is skipped.
    pub fn append(&mut self, rows: &[(usize, String)]) -> io::Result<()> {
        let mut buf = String::new();
        for (run, line) in rows {
            if *run < self.runs && self.done.insert(*run) {
                buf.push_str(line);
                buf.push('\n');
            }
        }
        if buf.is_empty() {
            return Ok(());
        }
        self.file.write_all(buf.as_bytes())?;
        self.file.flush()
    }

    /// The finished table: header and rows sorted by run (with newlines).
    pub fn sorted_text(&self) -> io::Result<String> {
        let text = fs::read_to_string(&self.partial)?;
        let mut rows: Vec<(usize, &str)> = text
            .split_inclusive('\n')
            .skip(2)
            .filter_map(|l| {
                let run = l.split(',').next()?.parse().ok()?;
                Some((run, l))
            })
            .collect();
        rows.sort_by_key(|r| r.0);
        let mut out = String::with_capacity(text.len());
        out.push_str(&self.header);
        out.push('\n');
        for (_, l) in rows {
            out.push_str(l);
        }
        Ok(out)
    }

    /// Writes `OUT` (sorted; through `OUT.tmp` and a rename) and removes the partial file. Only
    /// when [`Journal::complete`]: an incomplete journal is an error.
    pub fn finish(self) -> io::Result<PathBuf> {
        if !self.complete() {
            return Err(io::Error::other(format!(
                "{} of {} runs are done: the sweep is not complete",
                self.done.len(),
                self.runs
            )));
        }
        let text = self.sorted_text()?;
        let mut tmp = self.out.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        fs::write(&tmp, text)?;
        fs::rename(&tmp, &self.out)?;
        self.discard()?;
        Ok(self.out)
    }

    /// Removes the partial file (after the caller wrote the finished table itself, e.g. as
    /// Parquet).
    pub fn discard(&self) -> io::Result<()> {
        fs::remove_file(&self.partial)
    }
}
