//! A campaign's record of one run (`runs/NNNNN.result.json`): how it went, its summary,
//! its attempts, and the run id its log carries. Below the executors that make records and
//! the results that read them.

use std::path::Path;

use anyhow::{anyhow, Result};
use serde::{Deserialize, Serialize};
use spacehil_mission::RunSummary;

use crate::{read_json, write_json};

/// The reason recorded for a run stopped by an interrupt (it runs again on resumption).
pub(crate) const INTERRUPTED: &str = "interrupted";

/// The run id in run K's log: the same in every mode and in a `--from-mc` re-run.
pub fn log_run_id(scenario: &Path, campaign_seed: u64, index: u64) -> String {
    let stem = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let mut id = format!("{stem}-mc{campaign_seed}-{index}");
    id.truncate(31);
    id
}

/// Whether a run completed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    Completed,
    Failed,
}

/// How one run went, as stored in `runs/NNNNN.result.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    pub index: u64,
    /// The run's own seed.
    pub seed: u64,
    pub status: RunStatus,
    /// Why it failed (or was stopped).
    pub reason: Option<String>,
    /// The run's summary, when it got as far as one.
    pub summary: Option<RunSummary>,
    pub wall_s: f64,
    /// Its log, if one was kept.
    pub log: Option<String>,
    /// How many times it ran: more than once after failures of the machine (a peer that
    /// never joined, a transport error), whose reasons are in `retried_for`.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub attempts: u32,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub retried_for: Vec<String>,
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

impl RunRecord {
    /// The record of `path`, typed; an error names the file.
    pub fn read(path: &Path) -> Result<RunRecord> {
        serde_json::from_value(read_json(path)?)
            .map_err(|e| anyhow!("{}: not a run record: {e}", path.display()))
    }

    /// Writes it to `path` (keys sorted).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, &serde_json::to_value(self)?)
    }
}

/// How one run went: completed when it ended without a reason and its summary says so.
pub(crate) fn result_record(
    index: u64,
    seed: u64,
    summary: Option<RunSummary>,
    reason: Option<String>,
    wall_s: f64,
    log: Option<&Path>,
) -> RunRecord {
    let completed = reason.is_none() && summary.as_ref().is_some_and(|s| s.completed);
    RunRecord {
        index,
        seed,
        status: if completed {
            RunStatus::Completed
        } else {
            RunStatus::Failed
        },
        reason,
        summary,
        wall_s,
        log: log.map(|p| p.display().to_string()),
        attempts: 1,
        retried_for: Vec::new(),
    }
}
