//! Running a campaign: plan it, draw every run, run them J at a time (process groups or
//! threads), record each result, then write the outputs; merging shards; checking a
//! re-run against its campaign.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use crate::error::{CampaignError, Result};
use serde_json::{json, Value};
use spacehil_config::Scenario;
use spacehil_interface::digest::fnv1a;
use spacehil_multibody::Model;

use spacehil_mission::RunSummary;
use spacehil_mission::{FailureKind, RunError};
use spacehil_runtime::fresh_run_id;

use crate::dispersion::{draw_run, run_seed};
use crate::executor::{execute_with_retries, Job, ProcessGroups, RunExecutor, Threads};
use crate::record::{result_record, RunRecord, RunStatus};
use crate::results::{write_outputs, Aggregate};
use crate::stop::StopToken;
use crate::{read_json, run_stem, write_json};

/// A campaign: what to run, where, and how.
#[derive(Clone, Debug)]
pub struct Options {
    /// The scenario; its `[montecarlo]` table says what varies.
    pub scenario: PathBuf,
    /// The campaign folder (created; empty, or holding the same campaign, which resumes).
    pub out: PathBuf,
    /// Runs in the campaign (default: the scenario's `montecarlo.runs`).
    pub runs: Option<u64>,
    /// Runs at a time.
    pub jobs: usize,
    /// Campaign seed (default: `montecarlo.seed`, else `run.seed`).
    pub seed: Option<u64>,
    /// Every run in a thread of this process rather than as a process group.
    pub in_process: bool,
    /// Keep an MCAP log per run.
    pub logs: bool,
    /// Run only the runs of this shard.
    pub shard: Option<Shard>,
    /// Override of the scenario's duration [s].
    pub duration: Option<f64>,
    /// Run every run again, even those an earlier call finished in this folder.
    pub restart: bool,
    /// The `spacehil` binary a process-group run starts (`spacehil run`).
    pub exe: PathBuf,
    /// Stops the campaign: no more runs start, the running ones are stopped (see
    /// [`StopToken::on_signals`] for Ctrl-C).
    pub stop: StopToken,
}

/// Shard `index` of `count`: the runs k with k mod count = index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// `i/N`, with 0 <= i < N.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            CampaignError::Options(format!(
                "--shard {s}: expected I/N with 0 <= I < N, e.g. 0/4"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Who watches a campaign: its messages and its progress.
pub trait Observer {
    /// A line for the user: the plan, a warning, a run whose draw broke the scenario.
    fn note(&mut self, line: &str);
    /// `done` of `total` runs have finished, `failed` of them failed.
    fn progress(&mut self, done: u64, total: u64, failed: u64);
}

/// What a campaign came to.
pub struct Outcome {
    /// The summary and plots, over every run the folder holds.
    pub aggregate: Aggregate,
    /// Runs run by this call (not counting those kept from an earlier one).
    pub runs_run: usize,
    pub jobs: usize,
    /// "process groups" or "in-process".
    pub mode: &'static str,
    pub wall_s: f64,
    /// Stopped by SIGINT or SIGTERM: the outputs cover the runs done so far.
    pub interrupted: bool,
}

/// Whether run `index` is done in this folder (a resumed campaign skips it): completed,
/// or failed for what it simulates. A run that was interrupted, or failed for the machine,
/// runs again.
fn already_done(dir: &Path, index: u64) -> bool {
    RunRecord::read(
        &dir.join("runs")
            .join(format!("{}.result.json", run_stem(index))),
    )
    .is_ok_and(|r| r.settled())
}

/// The identity of a campaign: equal for every shard of it.
fn identity(
    s: &Scenario,
    scenario_abs: &Path,
    seed: u64,
    runs: u64,
    duration: Option<f64>,
) -> Value {
    json!({
        "scenario": scenario_abs.display().to_string(),
        "scenario_name": s.path.file_name().map(|f| f.to_string_lossy().to_string()),
        "scenario_digest": format!("{:016x}", fnv1a(spacehil_interface::DIGEST_START, s.text.as_bytes())),
        "seed": seed,
        "runs": runs,
        "duration_s": duration,
    })
}

fn joint_names(s: &Scenario) -> Result<Vec<String>> {
    let m =
        Model::from_urdf_file(&s.robot_path).map_err(|e| CampaignError::Robot(e.to_string()))?;
    Ok(m.joint_names().map(String::from).collect())
}

/// Prepares the folder: new, or a campaign with the same identity (a shard re-run).
fn prepare(dir: &Path, ident: &Value) -> Result<()> {
    let c = dir.join("campaign.json");
    if c.exists() {
        let old = read_json(&c)?;
        for k in ["scenario_digest", "seed", "runs", "duration_s"] {
            if old[k] != ident[k] {
                return Err(CampaignError::Folder(format!(
                    "{} holds another campaign ({k} differs: {} vs {}); use an empty folder",
                    dir.display(),
                    old[k],
                    ident[k]
                )));
            }
        }
    } else if dir.exists()
        && std::fs::read_dir(dir)
            .map_err(|e| CampaignError::file(dir, e))?
            .next()
            .is_some()
    {
        return Err(CampaignError::Folder(format!(
            "{} is not empty and holds no campaign; use an empty or new folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir.join("runs"))
        .map_err(|e| CampaignError::file(&dir.join("runs"), e))?;
    Ok(())
}

/// A campaign as its options and the scenario's `[montecarlo]` table set it.
struct Plan<'a> {
    scenario: &'a Path,
    base: Scenario,
    runs: u64,
    /// The campaign seed.
    seed: u64,
    jobs: usize,
    shard: (u64, u64),
}

fn plan<'a>(a: &'a Options, obs: &mut dyn Observer) -> Result<Plan<'a>> {
    let scenario = &a.scenario;
    let base = Scenario::from_file(scenario)?;
    let mc = base.spec.montecarlo.clone().unwrap_or_default();
    if base.spec.montecarlo.is_none() {
        obs.note(&format!(
            "warning: {} has no [montecarlo] table: the runs differ only in their seeds",
            scenario.display()
        ));
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CampaignError::Options(format!(
                "--duration {d}: expected a positive number of seconds"
            )));
        }
    }
    let runs = a.runs.or(mc.runs).ok_or_else(|| {
        CampaignError::Options(
            "how many runs? give --runs N or set runs in the scenario's [montecarlo] table"
                .to_string(),
        )
    })?;
    if runs == 0 {
        return Err(CampaignError::Options(
            "--runs 0: expected at least one run".to_string(),
        ));
    }
    let seed = a.seed.or(mc.seed).unwrap_or(base.spec.run.seed);
    let jobs = a.jobs.max(1);
    let (shard_i, shard_n) = a.shard.map_or((0, 1), |s| (s.index, s.count));
    Ok(Plan {
        scenario,
        base,
        runs,
        seed,
        jobs,
        shard: (shard_i, shard_n),
    })
}

/// Draws every run of this shard into `runs/`: the runs to do (a draw that breaks the
/// scenario is recorded as failed, with why) and how many were already done.
fn draw_all(
    a: &Options,
    p: &Plan,
    dir: &Path,
    obs: &mut dyn Observer,
) -> Result<(Vec<u64>, usize)> {
    let (base, seed) = (&p.base, p.seed);
    let (shard_i, shard_n) = p.shard;
    let joints = joint_names(base)?;
    let mut indices: Vec<u64> = Vec::new();
    let mut resumed = 0;
    let all: Vec<u64> = (0..p.runs).filter(|k| k % shard_n == shard_i).collect();
    for &k in &all {
        let d = draw_run(base, &joints, seed, k);
        write_json(
            &dir.join("runs").join(format!("{}.json", run_stem(k))),
            &d.to_json(),
        )?;
        // A draw that breaks the scenario is a failed run (with why), not a lost one.
        match base.with_overrides(&d.overrides) {
            Ok(_) if !a.restart && already_done(dir, k) => resumed += 1,
            Ok(_) => indices.push(k),
            Err(e) => {
                let why = format!("its dispersed values break the scenario: {e}");
                obs.note(&format!("  run {k}: {why}"));
                let e = RunError::new(FailureKind::Input, None, why);
                let r = result_record(k, d.seed, None, Some(e), 0.0, None);
                r.write(
                    &dir.join("runs")
                        .join(format!("{}.result.json", run_stem(k))),
                )?;
            }
        }
    }
    Ok((indices, resumed))
}

/// Runs `indices` `jobs` at a time with `executor`, recording each result as it comes.
fn execute(
    a: &Options,
    p: &Plan,
    dir: &Path,
    scenario_abs: &Path,
    indices: &[u64],
    executor: &dyn RunExecutor,
    obs: &mut dyn Observer,
) {
    let (base, seed, jobs, logs) = (&p.base, p.seed, p.jobs, a.logs);
    let campaign_id = fresh_run_id();
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<RunRecord>();
    let mut failed = 0;
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(indices.len()) {
            let tx = tx.clone();
            let (next, indices, dir, base, campaign_id, scenario_abs) =
                (&next, indices, dir, base, &campaign_id, scenario_abs);
            scope.spawn(move || loop {
                if a.stop.is_stopped() {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&k) = indices.get(i) else { break };
                let seed_k = run_seed(seed, k) & i64::MAX as u64;
                let log = logs.then(|| dir.join("logs").join(format!("{}.mcap", run_stem(k))));
                let r = execute_with_retries(
                    executor,
                    &Job {
                        base,
                        scenario_abs,
                        dir,
                        campaign_seed: seed,
                        campaign_id,
                        duration: a.duration,
                        index: k,
                        seed: seed_k,
                        log,
                        stop: &a.stop,
                    },
                );
                if tx.send(r).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        let mut done = 0;
        obs.progress(0, indices.len() as u64, 0);
        for r in rx {
            if r.status != RunStatus::Completed {
                failed += 1;
            }
            let _ = r.write(
                &dir.join("runs")
                    .join(format!("{}.result.json", run_stem(r.index))),
            );
            done += 1;
            obs.progress(done, indices.len() as u64, failed);
        }
    });
}

/// Runs the campaign `a` into its folder: plans it, draws every run, executes the runs
/// not yet done `jobs` at a time, and writes the outputs. `a.stop` stops it cleanly (the
/// same call resumes it).
pub fn run(a: &Options, obs: &mut dyn Observer) -> Result<Outcome> {
    let p = plan(a, obs)?;
    let (scenario, seed, runs, jobs) = (p.scenario, p.seed, p.runs, p.jobs);
    let shard = a.shard.map(|s| (s.index, s.count));
    let dir = &a.out;
    let scenario_abs =
        std::fs::canonicalize(scenario).map_err(|e| CampaignError::file(scenario, e))?;
    let ident = identity(&p.base, &scenario_abs, seed, runs, a.duration);
    prepare(dir, &ident)?;
    let dir = std::fs::canonicalize(dir).map_err(|e| CampaignError::file(dir, e))?;
    let mut c = ident.clone();
    c["shard"] = json!(a.shard.map(|s| s.to_string()));
    write_json(&dir.join("campaign.json"), &c)?;
    let (indices, resumed) = draw_all(a, &p, &dir, obs)?;
    if a.logs {
        std::fs::create_dir_all(dir.join("logs"))
            .map_err(|e| CampaignError::file(&dir.join("logs"), e))?;
    }
    let mode = if a.in_process {
        "in-process"
    } else {
        "process groups"
    };
    obs.note(&format!(
        "spacehil montecarlo: {} runs to run of {} (campaign seed {seed}{}), {jobs} at a time, {mode}, into {}",
        indices.len(),
        scenario.display(),
        a.shard.map(|s| format!(", shard {s} of {runs} runs")).unwrap_or_default(),
        dir.display()
    ));
    if resumed > 0 {
        obs.note(&format!(
            "  {resumed} runs already done in {} are kept (--restart runs them again)",
            dir.display()
        ));
    }
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    // Spinning peers only pay when every process of every run has a core of its own.
    let spin_us = if 2 * jobs <= cores { 300 } else { 0 };
    let process_groups = ProcessGroups {
        exe: a.exe.clone(),
        spin_us,
    };
    let executor: &dyn RunExecutor = if a.in_process {
        &Threads
    } else {
        &process_groups
    };
    let start = Instant::now();
    execute(a, &p, &dir, &scenario_abs, &indices, executor, obs);
    let wall_s = start.elapsed().as_secs_f64();
    let interrupted = a.stop.is_stopped();
    if !interrupted {
        let timing = json!({
            "runs": indices.len(), "jobs": jobs, "mode": mode, "logs": a.logs, "wall_s": wall_s,
            "runs_per_minute": indices.len() as f64 / wall_s * 60.0, "cores": cores,
        });
        write_json(&dir.join("timing.json"), &timing)?;
    }
    Ok(Outcome {
        aggregate: write_outputs(&dir, &ident, &p.base, shard)?,
        runs_run: indices.len(),
        jobs,
        mode,
        wall_s,
        interrupted,
    })
}

/// Combines the shards of one campaign (folders written with a [`Shard`]) into `out`,
/// with the outputs of the whole campaign.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Aggregate> {
    let mut ident: Option<Value> = None;
    let mut sources: Vec<(u64, PathBuf)> = Vec::new();
    for d in dirs {
        let c = read_json(&d.join("campaign.json")).map_err(|e| {
            CampaignError::Folder(format!("{e} (is {} a campaign folder?)", d.display()))
        })?;
        let mut id = c.clone();
        if let Some(o) = id.as_object_mut() {
            o.remove("shard");
        }
        match &ident {
            None => ident = Some(id),
            Some(first) if *first != id => {
                return Err(CampaignError::Folder(format!(
                    "{} is a shard of another campaign (scenario, seed, runs or duration differ)",
                    d.display()
                )))
            }
            _ => {}
        }
        for e in std::fs::read_dir(d.join("runs"))
            .map_err(|e| CampaignError::file(&d.join("runs"), e))?
        {
            let p = e.map_err(|e| CampaignError::file(d, e))?.path();
            let name = p
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default();
            if let Some(stem) = name.strip_suffix(".result.json") {
                let k: u64 = stem.parse().map_err(|_| {
                    CampaignError::Folder(format!("{}: unexpected file", p.display()))
                })?;
                if sources.iter().any(|(j, _)| *j == k) {
                    return Err(CampaignError::Folder(format!(
                        "run {k} is in two of the folders"
                    )));
                }
                sources.push((k, d.clone()));
            }
        }
    }
    let ident = ident.ok_or_else(|| CampaignError::Options("no folders to merge".to_string()))?;
    let scenario = ident["scenario"].as_str().unwrap_or_default();
    let base = Scenario::from_file(scenario).map_err(CampaignError::Scenario)?;
    let want = ident["scenario_digest"].as_str().unwrap_or_default();
    let have = format!(
        "{:016x}",
        fnv1a(spacehil_interface::DIGEST_START, base.text.as_bytes())
    );
    if want != have {
        return Err(CampaignError::Folder(format!(
            "{scenario} changed since the campaign ran (its digest differs)"
        )));
    }
    prepare(out, &ident)?;
    write_json(&out.join("campaign.json"), &ident)?;
    sources.sort();
    for (k, d) in &sources {
        let stem = run_stem(*k);
        for f in [format!("{stem}.json"), format!("{stem}.result.json")] {
            std::fs::copy(d.join("runs").join(&f), out.join("runs").join(&f))
                .map_err(|e| CampaignError::file(&out.join("runs").join(&f), e))?;
        }
    }
    write_outputs(out, &ident, &base, None)
}

/// After `run --from-mc DIR --index K`: the re-run's stream digest against the campaign's,
/// as a line for the user; an error when they differ.
pub fn check_rerun(dir: &Path, index: u64, summary: &Path) -> Result<String> {
    let now: RunSummary = serde_json::from_value(read_json(summary)?)
        .map_err(|e| CampaignError::file(summary, format!("not a run summary: {e}")))?;
    let rec = dir
        .join("runs")
        .join(format!("{}.result.json", run_stem(index)));
    let Ok(then) = RunRecord::read(&rec) else {
        return Ok(format!(
            "  (the campaign has no result for run {index} to compare with)"
        ));
    };
    let (a, b) = (now.stream_digest, then.summary.map(|s| s.stream_digest));
    match b {
        None => Ok(format!(
            "  (run {index} of the campaign failed before it had a digest: {})",
            then.reason.as_deref().unwrap_or("no reason recorded")
        )),
        Some(b) if a == b => Ok(format!(
            "  identical to run {index} of the campaign (stream digest {a:016x})"
        )),
        Some(b) => Err(CampaignError::Rerun(format!(
            "this re-run DIFFERS from run {index} of the campaign (stream digest {a:016x} vs {b:016x}): another binary or a changed scenario?"
        ))),
    }
}
