//! Everything `fjr` writes for people and tools: the simulator's CSV ([`csv`]), the PNG plot of a
//! run ([`plot`]), the metrics JSON ([`write_json`]) and the text the commands print ([`report`]:
//! summaries, metric tables, the live status line of `fjr launch`).

pub mod csv;
pub mod plot;
pub mod replay;
pub mod report;

use anyhow::{Context as _, Result};
use std::path::Path;

/// Writes `value` as pretty-printed JSON to `path` (e.g. a run's metrics).
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("writing {}", path.display()))
}
