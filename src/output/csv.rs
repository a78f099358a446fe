//! The offline simulator's CSV: one row per control period, one column per entry of
//! [`COLUMNS`] (declared in `fjr_core::columns`, which the Python module reads too).

pub use fjr_core::columns::{Cell, Column, COLUMNS};
use fjr_core::sim::{Sample, Scenario};
use std::fmt;
use std::io::{self, Write};
use std::path::Path;

/// Writes the header and one row per sample to `w`.
pub fn write_to(mut w: impl Write, samples: &[Sample], sc: &Scenario) -> io::Result<()> {
    write_line(&mut w, COLUMNS.iter().map(|c| c.name))?;
    for s in samples {
        write_line(&mut w, COLUMNS.iter().map(|c| (c.value)(s, sc)))?;
    }
    w.flush()
}

/// Writes the CSV file `path` (created or truncated).
pub fn write(path: &Path, samples: &[Sample], sc: &Scenario) -> io::Result<()> {
    write_to(
        io::BufWriter::new(std::fs::File::create(path)?),
        samples,
        sc,
    )
}

/// One line: the fields separated by commas.
fn write_line<D: fmt::Display>(
    w: &mut impl Write,
    fields: impl Iterator<Item = D>,
) -> io::Result<()> {
    for (i, f) in fields.enumerate() {
        if i > 0 {
            w.write_all(b",")?;
        }
        write!(w, "{f}")?;
    }
    w.write_all(b"\n")
}
