//! `spacehil montecarlo`: a campaign of dispersed runs of one scenario, in parallel, with a
//! summary, a CSV, plots and a report; sharded for clusters and merged afterwards.
//!
//! A campaign folder holds `campaign.json` (what was run), `runs/NNNNN.json` (each run's
//! seed and overrides: `spacehil run --from-mc DIR --index K` re-runs it),
//! `runs/NNNNN.result.json` (how it went), `logs/NNNNN.mcap` and the outputs.

pub mod campaign;
pub mod dispersion;
mod executor;
pub mod plot;
pub mod results;

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};
use serde_json::Value;

/// Options of a campaign.
#[derive(Clone, Debug, clap::Args)]
pub struct McArgs {
    /// Scenario TOML file; its [montecarlo] table says what varies.
    pub scenario: Option<PathBuf>,
    /// Runs in the campaign (default: montecarlo.runs of the scenario).
    #[arg(long)]
    pub runs: Option<u64>,
    /// Runs at a time.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Campaign seed (default: montecarlo.seed, else run.seed of the scenario).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Campaign folder (created; must be empty or hold the same campaign, which then
    /// resumes: runs already done are kept, see --restart).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Plant and GNC of every run in this process (threads), not as process groups.
    #[arg(long)]
    pub in_process: bool,
    /// Keep no MCAP log per run.
    #[arg(long)]
    pub no_logs: bool,
    /// Run only the runs k with k mod N = i (0-based), for a job array: `--shard i/N`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run every run again, even those an earlier (interrupted) call of the same campaign
    /// finished in this folder.
    #[arg(long)]
    pub restart: bool,
}

/// `montecarlo merge`.
#[derive(Clone, Debug, clap::Subcommand)]
pub enum McCommand {
    /// Combine the shards of one campaign (folders written with --shard) into one folder
    /// with the outputs of the whole campaign.
    Merge {
        /// Shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the merged campaign.
        #[arg(long)]
        out: PathBuf,
    },
}

/// A run's file name stem.
pub fn run_stem(index: u64) -> String {
    format!("{index:05}")
}

/// Reads a JSON file, saying which on failure.
pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// Writes pretty JSON.
pub fn write_json(path: &Path, v: &Value) -> Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(v)? + "\n")
        .map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// What `run --from-mc DIR --index K` runs: the campaign's scenario, the run's overrides
/// file, and the campaign's duration override.
pub fn from_mc(dir: &Path, index: u64) -> Result<(PathBuf, PathBuf, Option<f64>)> {
    let c = read_json(&dir.join("campaign.json"))
        .map_err(|e| anyhow!("{e} (is {} a campaign folder?)", dir.display()))?;
    let scenario = PathBuf::from(
        c["scenario"]
            .as_str()
            .ok_or_else(|| anyhow!("{}: campaign.json names no scenario", dir.display()))?,
    );
    let overrides = dir.join("runs").join(format!("{}.json", run_stem(index)));
    if !overrides.exists() {
        let runs = c["runs"].as_u64().unwrap_or(0);
        return Err(anyhow!(
            "{}: no run {index} in this folder (the campaign has runs 0..{}; a shard holds only its own)",
            dir.display(),
            runs.saturating_sub(1)
        ));
    }
    Ok((scenario, overrides, c["duration_s"].as_f64()))
}

pub fn run(args: &McArgs, sub: &Option<McCommand>) -> Result<()> {
    match sub {
        Some(McCommand::Merge { dirs, out }) => campaign::merge(dirs, out),
        None => campaign::campaign(args),
    }
}
