//! How a campaign's runs are executed: as process groups (`spacehil run`, the default)
//! or as threads of this process; both record a run the same way.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use serde::{Deserialize, Serialize};
use spacehil_config::Scenario;
use spacehil_mission::RunSummary;
use spacehil_recorder::in_process::ThreadLog;
use spacehil_recorder::LogOptions;
use spacehil_runtime::lockstep::{BadCommandPolicy, NodeOptions};
use spacehil_runtime::run_in_process;

use crate::campaign::{interrupted, log_run_id, INTERRUPTED};
use crate::{read_json, run_stem, write_json};

/// One run of a campaign.
pub struct Job<'a> {
    pub base: &'a Scenario,
    pub scenario_abs: &'a Path,
    /// The campaign folder.
    pub dir: &'a Path,
    pub campaign_seed: u64,
    pub campaign_id: &'a str,
    /// `--duration`, if given.
    pub duration: Option<f64>,
    pub index: u64,
    /// The run's own seed.
    pub seed: u64,
    /// Its log, unless `--no-logs`.
    pub log: Option<PathBuf>,
}

/// Executes one run and says how it went (the `runs/NNNNN.result.json` record).
pub trait RunExecutor: Sync {
    fn execute(&self, job: &Job) -> RunRecord;
}

/// Each run as a process group: `spacehil run` with the run's overrides.
pub struct ProcessGroups {
    /// The `spacehil` binary.
    pub exe: PathBuf,
    /// `--spin-us` of every run's participants.
    pub spin_us: u64,
}

/// Each run in a thread of this process.
pub struct Threads;

impl RunExecutor for ProcessGroups {
    fn execute(&self, job: &Job) -> RunRecord {
        run_process(job, &self.exe, self.spin_us)
    }
}

impl RunExecutor for Threads {
    fn execute(&self, job: &Job) -> RunRecord {
        run_thread(job)
    }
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
    }
}

/// A run as a process group: `spacehil run` with the run's overrides.
fn run_process(job: &Job, exe: &Path, spin_us: u64) -> RunRecord {
    let (scenario_abs, dir, campaign_seed) = (job.scenario_abs, job.dir, job.campaign_seed);
    let (index, seed, campaign_id) = (job.index, job.seed, job.campaign_id);
    let (duration, log) = (job.duration, job.log.as_deref());
    let t = Instant::now();
    let stem = run_stem(index);
    let summary_path = dir.join("runs").join(format!("{stem}.summary.json"));
    let _ = std::fs::remove_file(&summary_path);
    let mut cmd = Proc::new(exe);
    cmd.arg("run")
        .arg(scenario_abs)
        .arg("--overrides")
        .arg(dir.join("runs").join(format!("{stem}.json")))
        .args(["--run-id", &format!("{campaign_id}-{index}")])
        .arg("--summary-json")
        .arg(&summary_path)
        .args(["--spin-us", &spin_us.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0);
    if let Some(d) = duration {
        cmd.args(["--duration", &d.to_string()]);
    }
    if let Some(l) = log {
        // A resumed campaign runs an interrupted run again over its partial log.
        cmd.arg("--log").arg(l).arg("--force");
        cmd.args([
            "--log-run-id",
            &log_run_id(scenario_abs, campaign_seed, index),
        ]);
    }
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            return result_record(
                index,
                seed,
                None,
                Some(format!("cannot start: {e}")),
                0.0,
                None,
            )
        }
    };
    let (tx, rx) = mpsc::channel::<String>();
    if let Some(err) = child.stderr.take() {
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if !l.trim().is_empty() && !l.contains('%') && tx.send(l).is_err() {
                    break;
                }
            }
        });
    }
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Ok(s),
            Ok(None) if interrupted() => {
                // The run's whole process group: launcher, plant, GNC, recorder.
                // SAFETY: kill(2) on a process group we created; no memory is touched.
                unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
                let _ = child.wait();
                let _ = std::fs::remove_file(&summary_path);
                return result_record(
                    index,
                    seed,
                    None,
                    Some(INTERRUPTED.into()),
                    t.elapsed().as_secs_f64(),
                    None,
                );
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => break Err(e),
        }
    };
    std::thread::sleep(Duration::from_millis(5));
    let last = rx.try_iter().last().unwrap_or_default();
    let summary = read_json(&summary_path)
        .ok()
        .and_then(|v| serde_json::from_value::<RunSummary>(v).ok());
    let _ = std::fs::remove_file(&summary_path);
    let reason = match status {
        Ok(s) if s.success() => None,
        Ok(s) => Some(if last.is_empty() {
            format!("spacehil run ended with {s}")
        } else {
            last.trim_start_matches("error: ").to_string()
        }),
        Err(e) => Some(e.to_string()),
    };
    result_record(index, seed, summary, reason, t.elapsed().as_secs_f64(), log)
}

/// A run in this process (a thread of the pool).
fn run_thread(job: &Job) -> RunRecord {
    let (base, scenario_abs, dir) = (job.base, job.scenario_abs, job.dir);
    let (campaign_seed, index, seed) = (job.campaign_seed, job.index, job.seed);
    let (campaign_id, duration, log) = (job.campaign_id, job.duration, job.log.as_deref());
    let t = Instant::now();
    let go = || -> Result<(RunSummary, Option<String>)> {
        let draw = read_json(&dir.join("runs").join(format!("{}.json", run_stem(index))))?;
        let overrides = serde_json::from_value(draw["overrides"].clone())?;
        let mut s = base.with_overrides(&overrides)?;
        if let Some(d) = duration {
            s.spec.run.duration_s = d;
        }
        let run_id = format!("{campaign_id}-{index}");
        let mut opts = NodeOptions {
            run_id: run_id.clone(),
            ticks: s.control_ticks(),
            realtime: false,
            command_latency_ticks: 0,
            on_bad_command: BadCommandPolicy::Abort,
            require_recorder: false,
            startup_timeout: Duration::from_secs(10),
            stall_timeout: Duration::from_secs(1),
        };
        let thread_log = log.map(|p| {
            let mut metadata = std::collections::BTreeMap::new();
            metadata.insert("on_bad_command".to_string(), "abort".to_string());
            metadata.insert("flight_software".to_string(), "spacehil gnc".to_string());
            if let Some(d) = duration {
                metadata.insert("duration_s".to_string(), d.to_string());
            }
            ThreadLog {
                out: p.to_path_buf(),
                log_run_id: log_run_id(scenario_abs, campaign_seed, index),
                metadata,
                options: LogOptions::default(),
            }
        });
        let out =
            run_in_process(&s, &mut opts, thread_log, &mut |_, _| {}).map_err(|e| anyhow!(e))?;
        let reason = out.error.or(match out.log {
            Some(Err(e)) => Some(format!("recorder: {e}")),
            _ => None,
        });
        Ok((out.summary, reason))
    };
    match go() {
        Ok((summary, reason)) => result_record(
            index,
            seed,
            Some(summary),
            reason,
            t.elapsed().as_secs_f64(),
            log,
        ),
        Err(e) => result_record(
            index,
            seed,
            None,
            Some(e.to_string()),
            t.elapsed().as_secs_f64(),
            None,
        ),
    }
}
