//! A campaign's record of one run (`runs/NNNNN.result.json`): how it went, its summary,
//! its attempts, and the run id its log carries. Below the executors that make records and
//! the results that read them.

use std::path::Path;

use crate::error::{CampaignError, Result};
use serde::{Deserialize, Serialize};
use spacehil_mission::{FailureKind, RunError, RunSummary};

use crate::{read_json, write_json};

/// The failure recorded for a run stopped by an interrupt (it runs again on resumption).
pub(crate) fn interrupted() -> RunError {
    RunError::new(FailureKind::Interrupted, None, "interrupted")
}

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
    /// Why it failed (or was stopped), for people.
    pub reason: Option<String>,
    /// How it failed (absent from the JSON of a completed run); whether it is retried
    /// follows from this alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<FailureKind>,
    /// The participant that failed, when one did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_role: Option<String>,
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
            .map_err(|e| CampaignError::file(path, format!("not a run record: {e}")))
    }

    /// Writes it to `path` (keys sorted).
    pub fn write(&self, path: &Path) -> Result<()> {
        let v = serde_json::to_value(self).map_err(|e| CampaignError::file(path, e))?;
        write_json(path, &v)
    }
}

impl RunRecord {
    /// Whether it failed for the machine it ran on (a campaign runs it again).
    pub fn failed_for_the_machine(&self) -> bool {
        self.status == RunStatus::Failed && self.kind.is_some_and(FailureKind::retryable)
    }

    /// Whether a resumed campaign keeps it: completed, or failed for what it simulates. An
    /// interrupted run, one that failed for the machine, and a record that does not say
    /// how it failed run again.
    pub fn settled(&self) -> bool {
        self.status == RunStatus::Completed
            || self
                .kind
                .is_some_and(|k| !k.retryable() && k != FailureKind::Interrupted)
    }
}

/// How one run went: completed when it ended without an error and its summary says so.
pub(crate) fn result_record(
    index: u64,
    seed: u64,
    summary: Option<RunSummary>,
    error: Option<RunError>,
    wall_s: f64,
    log: Option<&Path>,
) -> RunRecord {
    let completed = error.is_none() && summary.as_ref().is_some_and(|s| s.completed);
    let (reason, kind, failed_role) = match error {
        Some(e) => (Some(e.message), Some(e.kind), e.role),
        None => (None, None, None),
    };
    RunRecord {
        index,
        seed,
        status: if completed {
            RunStatus::Completed
        } else {
            RunStatus::Failed
        },
        reason,
        kind,
        failed_role,
        summary,
        wall_s,
        log: log.map(|p| p.display().to_string()),
        attempts: 1,
        retried_for: Vec::new(),
    }
}
