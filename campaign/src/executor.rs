//! How a campaign's runs are executed: as process groups (`spacehil run`, the default)
//! or as threads of this process; both record a run the same way.

use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use spacehil_config::Scenario;
use spacehil_mission::{FailureKind, RunError, RunSummary};
use spacehil_recorder::in_process::ThreadLog;
use spacehil_recorder::writer::launcher_metadata;
use spacehil_recorder::LogOptions;
use spacehil_runtime::lockstep::NodeOptions;
use spacehil_runtime::run_in_process;
use spacehil_runtime::supervisor::kill_group;

use crate::record::{interrupted, log_run_id, result_record};
pub use crate::record::{RunRecord, RunStatus};
use crate::stop::StopToken;
use crate::{read_json, run_stem};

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
    /// The campaign's: a stopped run is killed and recorded as interrupted.
    pub stop: &'a StopToken,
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

/// Most times one run is tried.
pub const MAX_ATTEMPTS: u32 = 3;

/// Runs `job`, again (up to [`MAX_ATTEMPTS`] times, after a growing pause) while it fails
/// for the machine rather than for what it simulates; the record says how often and why.
pub fn execute_with_retries(executor: &dyn RunExecutor, job: &Job) -> RunRecord {
    let mut retried_for = Vec::new();
    loop {
        let mut r = executor.execute(job);
        if !r.failed_for_the_machine()
            || retried_for.len() as u32 + 1 >= MAX_ATTEMPTS
            || job.stop.is_stopped()
        {
            r.attempts = retried_for.len() as u32 + 1;
            r.retried_for = retried_for;
            return r;
        }
        retried_for.extend(r.reason);
        std::thread::sleep(Duration::from_millis(200) * retried_for.len() as u32);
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
    let error_path = dir.join("runs").join(format!("{stem}.error.json"));
    let _ = std::fs::remove_file(&summary_path);
    let _ = std::fs::remove_file(&error_path);
    let mut cmd = Proc::new(exe);
    cmd.arg("run")
        .arg(scenario_abs)
        .arg("--overrides")
        .arg(dir.join("runs").join(format!("{stem}.json")))
        .args(["--run-id", &format!("{campaign_id}-{index}")])
        .arg("--summary-json")
        .arg(&summary_path)
        .arg("--error-json")
        .arg(&error_path)
        // The flight software's console beside the run's other files (a resumed campaign
        // writes over an interrupted run's).
        .arg("--gnc-output")
        .arg(dir.join("runs").join(format!("{stem}.gnc.txt")))
        .arg("--force")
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
        cmd.arg("--log").arg(l);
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
                Some(RunError::new(
                    FailureKind::Infrastructure,
                    None,
                    format!("cannot start: {e}"),
                )),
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
            Ok(None) if job.stop.is_stopped() => {
                // The run's whole process group: launcher, plant, GNC, recorder.
                kill_group(&mut child);
                let _ = std::fs::remove_file(&summary_path);
                let _ = std::fs::remove_file(&error_path);
                return result_record(
                    index,
                    seed,
                    None,
                    Some(interrupted()),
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
    let said = read_json(&error_path)
        .ok()
        .and_then(|v| serde_json::from_value::<RunError>(v).ok());
    let _ = std::fs::remove_file(&summary_path);
    let _ = std::fs::remove_file(&error_path);
    let error = match status {
        Ok(s) if s.success() => None,
        // The launcher says why (--error-json); a launcher that could not is the machine's.
        Ok(s) => Some(said.unwrap_or_else(|| {
            let kind = if s.signal().is_some() {
                FailureKind::Killed
            } else {
                FailureKind::Died
            };
            let message = if last.is_empty() {
                format!("spacehil run ended with {s}")
            } else {
                last.trim_start_matches("error: ").to_string()
            };
            RunError::new(kind, None, message)
        })),
        Err(e) => Some(RunError::new(
            FailureKind::Infrastructure,
            None,
            e.to_string(),
        )),
    };
    result_record(index, seed, summary, error, t.elapsed().as_secs_f64(), log)
}

/// A run in this process (a thread of the pool).
fn run_thread(job: &Job) -> RunRecord {
    let (base, scenario_abs, dir) = (job.base, job.scenario_abs, job.dir);
    let (campaign_seed, index, seed) = (job.campaign_seed, job.index, job.seed);
    let (campaign_id, duration, log) = (job.campaign_id, job.duration, job.log.as_deref());
    let t = Instant::now();
    let input = |e: &dyn std::fmt::Display| RunError::new(FailureKind::Input, None, e.to_string());
    let go = || -> Result<(RunSummary, Option<RunError>), RunError> {
        let draw = read_json(&dir.join("runs").join(format!("{}.json", run_stem(index))))
            .map_err(|e| input(&e))?;
        let overrides = serde_json::from_value(draw["overrides"].clone()).map_err(|e| input(&e))?;
        let mut s = base.with_overrides(&overrides).map_err(|e| input(&e))?;
        if let Some(d) = duration {
            s.spec.run.duration_s = d;
        }
        let run_id = format!("{campaign_id}-{index}");
        let mut opts = NodeOptions::in_process(&run_id, &s);
        let thread_log = log.map(|p| ThreadLog {
            out: Some(p.to_path_buf()),
            log_run_id: log_run_id(scenario_abs, campaign_seed, index),
            metadata: launcher_metadata("abort", "spacehil gnc", duration),
            options: LogOptions::default(),
        });
        let out = run_in_process(&s, &mut opts, thread_log, false, &mut |_, _| {})?;
        Ok((out.summary, out.error))
    };
    match go() {
        Ok((summary, error)) => result_record(
            index,
            seed,
            Some(summary),
            error,
            t.elapsed().as_secs_f64(),
            log,
        ),
        Err(error) => {
            let wall_s = t.elapsed().as_secs_f64();
            result_record(index, seed, None, Some(error), wall_s, None)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    /// Fails its first `failures` runs with `error`, then completes.
    struct Flaky {
        error: RunError,
        failures: u32,
        calls: AtomicU32,
    }

    impl RunExecutor for Flaky {
        fn execute(&self, job: &Job) -> RunRecord {
            let call = self.calls.fetch_add(1, Ordering::Relaxed);
            let summary = RunSummary {
                completed: true,
                ..RunSummary::default()
            };
            let error = (call < self.failures).then(|| self.error.clone());
            result_record(job.index, job.seed, Some(summary), error, 0.0, None)
        }
    }

    fn attempts(error: &RunError, failures: u32) -> RunRecord {
        let scenario = Scenario::from_file(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/scenarios/motion_sync.toml"
        )))
        .unwrap();
        let job = Job {
            base: &scenario,
            scenario_abs: Path::new("motion_sync.toml"),
            dir: Path::new("."),
            campaign_seed: 1,
            campaign_id: "t",
            duration: None,
            index: 4,
            seed: 9,
            log: None,
            stop: &StopToken::new(),
        };
        let flaky = Flaky {
            error: error.clone(),
            failures,
            calls: AtomicU32::new(0),
        };
        execute_with_retries(&flaky, &job)
    }

    #[test]
    fn a_run_that_failed_for_the_machine_is_retried_and_says_so() {
        let joined = RunError::new(
            FailureKind::NeverJoined,
            Some("gnc"),
            "plant: no gnc joined the run within 10000 ms (is it running with the same --run-id?)",
        );
        let r = attempts(&joined, 1);
        assert_eq!(r.status, RunStatus::Completed);
        assert_eq!((r.attempts, r.retried_for.len()), (2, 1));
        let r = attempts(&joined, 10);
        assert_eq!(r.status, RunStatus::Failed, "bounded");
        assert_eq!(r.attempts, MAX_ATTEMPTS);
        let physics = RunError::new(
            FailureKind::BadCommand,
            Some("gnc"),
            "plant: command rejected: joint_effort[0] is NaN at tick 5 (policy: abort)",
        );
        let r = attempts(&physics, 1);
        assert_eq!(
            (r.status, r.attempts),
            (RunStatus::Failed, 1),
            "never for physics"
        );
        assert_eq!(r.kind, Some(FailureKind::BadCommand));
        let json = serde_json::to_value(attempts(&joined, 0)).unwrap();
        assert!(json.get("attempts").is_none() && json.get("retried_for").is_none());
        assert!(json.get("kind").is_none() && json.get("failed_role").is_none());
    }
}
