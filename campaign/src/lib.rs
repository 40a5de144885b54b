//! Monte Carlo campaigns of a scenario: dispersed runs in parallel, with a summary, a CSV,
//! plots and a report; sharded for clusters and merged afterwards.
//!
//! - [`dispersion`]: what varies, as a table of `{name, apply}` entries (the names and
//!   what they vary are `config::DISPERSIONS`); each draws from its own random stream.
//! - [`executor`]: the [`RunExecutor`] trait and its two executors, [`ProcessGroups`]
//!   (each run as `spacehil run`) and [`Threads`] (each run in a thread of this process),
//!   each taking one [`Job`] and returning a typed [`RunRecord`].
//! - [`driver`]: plan, draw every run, execute them `jobs` at a time, write outputs
//!   ([`run`]); [`merge`] combines shards; [`check_rerun`] compares a re-run with its record.
//! - [`record`]: a run's typed [`RunRecord`]; [`stop`]: the [`StopToken`] that stops it.
//! - [`results`]: the campaign's summary, CSV, report and plots from its run records.
//!
//! A campaign folder holds `campaign.json` (what was run), `runs/NNNNN.json` (each run's
//! seed and overrides: `spacehil run --from-mc DIR --index K` re-runs it),
//! `runs/NNNNN.result.json` (how it went), `logs/NNNNN.mcap` and the outputs.

pub mod dispersion;
pub mod driver;
pub mod executor;
pub mod record;
pub mod results;
pub mod stop;

mod error;

pub use driver::{check_rerun, merge, run, Observer, Options, Outcome, Shard};
pub use error::CampaignError;
pub use executor::{Job, ProcessGroups, RunExecutor, RunRecord, RunStatus, Threads};
pub use record::log_run_id;
pub use stop::StopToken;

use std::path::{Path, PathBuf};

use crate::error::Result;
use serde_json::Value;

/// A run's file name stem.
pub fn run_stem(index: u64) -> String {
    format!("{index:05}")
}

/// Reads a JSON file, saying which on failure.
pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| CampaignError::file(path, e))?;
    serde_json::from_str(&text).map_err(|e| CampaignError::file(path, e))
}

/// Writes pretty JSON.
pub fn write_json(path: &Path, v: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(v).map_err(|e| CampaignError::file(path, e))?;
    std::fs::write(path, text + "\n").map_err(|e| CampaignError::file(path, e))
}

/// What `run --from-mc DIR --index K` runs: the campaign's scenario, the run's overrides
/// file, and the campaign's duration override.
pub fn from_mc(dir: &Path, index: u64) -> Result<(PathBuf, PathBuf, Option<f64>)> {
    let c = read_json(&dir.join("campaign.json")).map_err(|e| {
        CampaignError::Folder(format!("{e} (is {} a campaign folder?)", dir.display()))
    })?;
    let scenario = PathBuf::from(c["scenario"].as_str().ok_or_else(|| {
        CampaignError::Folder(format!(
            "{}: campaign.json names no scenario",
            dir.display()
        ))
    })?);
    let overrides = dir.join("runs").join(format!("{}.json", run_stem(index)));
    if !overrides.exists() {
        let runs = c["runs"].as_u64().unwrap_or(0);
        return Err(CampaignError::Folder(format!(
            "{}: no run {index} in this folder (the campaign has runs 0..{}; a shard holds only its own)",
            dir.display(),
            runs.saturating_sub(1)
        )));
    }
    Ok((scenario, overrides, c["duration_s"].as_f64()))
}
