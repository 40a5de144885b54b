//! `spacehil run`: plant and flight software as two child processes (or in one process),
//! with a progress bar, a summary, and one-line reasons when something fails.

use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Stdio};
use std::time::Duration;

use anyhow::{anyhow, Result};
use serde_json::Value;
use spacehil_bridge::auth::{RunSecret, SECRET_ENV};
use spacehil_config::Scenario;
use spacehil_mission::{FailureKind, RunError, RunSummary};
use spacehil_recorder::in_process::ThreadLog;
use spacehil_recorder::live::LiveAddr;
use spacehil_recorder::LogOptions;
use spacehil_runtime::{fresh_run_id, run_in_process};

use super::output::check_output;
use super::progress::Progress;
pub use super::run_args::LogArgs;
use super::run_args::{gnc_command, log_metadata, plant_args, recorder_args};
use super::run_summary::print_summary;

use super::node::RunOptions;
use spacehil_runtime::supervisor::{
    signal_name, ConsoleOptions, ConsoleReport, Supervised, Supervisor,
};

/// `--live-wait-s`, checked.
fn live_wait(log: &LogArgs) -> Result<Duration> {
    Duration::try_from_secs_f64(log.live_wait_s).map_err(|_| {
        anyhow!(
            "--live-wait-s {}: expected a number of seconds, 0 or more",
            log.live_wait_s
        )
    })
}

/// Where a live run can be watched.
fn print_live(live: &Option<LiveAddr>) {
    if let Some(a) = live {
        eprintln!(
            "  live view  ws://{a} (in Foxglove or Lichtblick: Open connection, Foxglove WebSocket)"
        );
    }
}

/// The files a run reads: the scenario, its overrides, its robot, its meshes.
fn run_inputs(scenario: &Path, s: &Scenario, opts: &RunOptions) -> Vec<PathBuf> {
    let mut inputs = vec![scenario.to_path_buf(), s.robot_path.clone()];
    inputs.extend(opts.overrides.iter().cloned());
    inputs.extend(s.input_files());
    inputs
}

/// The summary's reports: --summary-json, and --junit.
fn write_summary(log: &LogArgs, s: &Scenario, name: &str, v: &RunSummary) -> Result<()> {
    if let Some(p) = &log.summary_json {
        std::fs::write(p, v.to_json()).map_err(|e| anyhow!("{}: {e}", p.display()))?;
    }
    if let Some(p) = &log.junit {
        let case = spacehil_mission::verdict::test_case("spacehil.run", name, &s.spec.success, v);
        write_junit(p, name, case)?;
    }
    Ok(())
}

fn write_junit(path: &Path, name: &str, case: spacehil_mission::junit::TestCase) -> Result<()> {
    use spacehil_mission::junit::{junit, TestSuite};
    let xml = junit(&[TestSuite {
        name: format!("spacehil run: {name}"),
        cases: vec![case],
    }]);
    std::fs::write(path, xml).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// The run in this process: plant and GNC in this thread, a recorder thread with --log.
fn run_here(
    s: &Scenario,
    opts: &RunOptions,
    run_id: &str,
    log_run_id: String,
    gnc_cmd: &Option<String>,
    log: &LogArgs,
) -> Result<()> {
    let mut node_opts = opts.node_options(s, run_id);
    let live_wait = live_wait(log)?;
    let name = log_run_id.clone();
    let thread_log = log.recorder().then(|| ThreadLog {
        out: log.log.clone(),
        log_run_id,
        metadata: log_metadata(opts, gnc_cmd),
        options: LogOptions {
            flush_every_ns: (log.flush_every_s * 1e9).round() as i64,
            live: log.live.clone(),
            live_wait,
            ..Default::default()
        },
    });
    print_live(&log.live);
    let mut bar = Progress::new();
    let out = run_in_process(s, &mut node_opts, thread_log, false, &mut |k, n| {
        bar.update(k, n)
    })
    .map_err(|e| anyhow!(e))?;
    let (mut summary, err, recorded) = (out.summary, out.error, out.log);
    summary.error = summary.error.take().or_else(|| err.clone());
    print_summary(run_id, &summary);
    write_summary(log, s, &name, &summary)?;
    if let (Some(path), Some(w)) = (&log.log, &recorded) {
        match w {
            Ok(l) => println!(
                "  log        {} ({} messages, {:.1} MB)",
                path.display(),
                l.messages,
                std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) as f64 / 1e6
            ),
            Err(e) => println!("  log        {}: {e}", path.display()),
        }
    }
    match err {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

/// What became of the log, from the recorder's last words.
/// The recorder's `recorded {json}` line, when it printed one.
fn recorded(outcome: &Supervised) -> Option<Value> {
    outcome
        .recorder_lines
        .iter()
        .filter_map(|l| l.strip_prefix("recorded "))
        .filter_map(|r| serde_json::from_str(r).ok())
        .next_back()
}

fn report_log(sup: &mut Supervisor, path: &Path, outcome: &Supervised) {
    if sup.part("recorder").is_none() {
        return;
    }
    match &recorded(outcome) {
        Some(r) => println!(
            "  log        {} ({} messages, {:.1} MB{}); view it in Foxglove, inspect with `spacehil log info {}`",
            path.display(),
            r["messages"].as_u64().unwrap_or(0),
            r["bytes"].as_f64().unwrap_or(0.0) / 1e6,
            if r["lost"].is_null() { String::new() } else { format!(", {}", r["lost"].as_str().unwrap_or("")) },
            path.display()
        ),
        // The recorder failed on its own (a full disk, say): its words say why.
        None if sup.part("recorder").is_some_and(|r| !r.ok() && !r.killed_by_launcher) => {
            let r = sup.part("recorder").expect("started");
            let why = r
                .last_words()
                .unwrap_or_else(|| format!("recorder: {}", r.describe_status()));
            println!(
                "  log        {}: the recorder failed ({why}); `spacehil log info` reads what was flushed",
                path.display()
            )
        }
        None if path.exists() && outcome.recorder_created_file => {
            let r = sup.part("recorder").expect("started");
            let why = r
                .last_words()
                .unwrap_or_else(|| format!("recorder: {}", r.describe_status()));
            println!(
                "  log        {} was not closed by the recorder ({why}); `spacehil log info` reads what was flushed",
                path.display()
            )
        }
        None => println!(
            "  log        none written: the run stopped before the recorder opened {}",
            path.display()
        ),
    }
}

/// Flight software on another host, reached through the gateway (`--remote-gnc`).
#[derive(Clone, Debug)]
pub struct Remote {
    /// Where the bench side listens: tcp/ADDR:PORT.
    pub endpoint: String,
    /// How long to wait for the flight host to join.
    pub wait: Duration,
}

pub fn run(
    scenario: &Path,
    opts: &RunOptions,
    run_id: Option<String>,
    in_process: bool,
    gnc_cmd: Option<String>,
    remote: Option<Remote>,
    log: &LogArgs,
) -> Result<()> {
    with_failure_reports(scenario, opts, log, || {
        run_checked(scenario, opts, run_id, in_process, gnc_cmd, remote, log)
    })
}

/// `go`, and when it fails: with --error-json why, typed, in that file; with --junit a
/// failed test case when the run got no summary to judge (both checked writable first).
fn with_failure_reports(
    scenario: &Path,
    opts: &RunOptions,
    log: &LogArgs,
    go: impl FnOnce() -> Result<()>,
) -> Result<()> {
    if log.error_json.is_none() && log.junit.is_none() {
        return go();
    }
    let inputs = match opts.scenario(scenario) {
        Ok(s) => run_inputs(scenario, &s, opts),
        Err(_) => vec![scenario.to_path_buf()],
    };
    for (flag, path) in [("--error-json", &log.error_json), ("--junit", &log.junit)] {
        if let Some(path) = path {
            check_output(flag, path, &inputs, log.force)?;
            let _ = std::fs::remove_file(path);
        }
    }
    let result = go();
    if let Err(e) = &result {
        // What went wrong before a run could start is in its input (or the options).
        let typed = e
            .downcast_ref::<RunError>()
            .cloned()
            .unwrap_or_else(|| RunError::new(FailureKind::Input, None, e.to_string()));
        if let Some(path) = &log.error_json {
            std::fs::write(path, typed.to_json() + "\n")
                .map_err(|w| anyhow!("{}: {w} (the run failed: {e})", path.display()))?;
        }
        if let Some(path) = log.junit.as_ref().filter(|p| !p.exists()) {
            let name = scenario
                .file_stem()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_else(|| "run".into());
            let case = spacehil_mission::junit::TestCase {
                classname: "spacehil.run".into(),
                name: name.clone(),
                failure: Some((format!("the run failed: {}", typed.message), String::new())),
                ..Default::default()
            };
            write_junit(path, &name, case)?;
        }
    }
    result
}

/// [`run`], after its --error-json file is known to be writable.
fn run_checked(
    scenario: &Path,
    opts: &RunOptions,
    run_id: Option<String>,
    in_process: bool,
    gnc_cmd: Option<String>,
    remote: Option<Remote>,
    log: &LogArgs,
) -> Result<()> {
    let s = opts.scenario(scenario)?;
    // The log names the run by the id given, else by scenario and seed: the IPC run id
    // of an unnamed run is fresh each time and stays out of the (reproducible) log.
    let log_run_id = log
        .log_run_id
        .clone()
        .or(run_id.clone())
        .unwrap_or_else(|| {
            let stem = scenario
                .file_stem()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_else(|| "run".into());
            format!("{stem}-seed{}", s.spec.run.seed)
        });
    let run_id = run_id.unwrap_or_else(fresh_run_id);
    spacehil_bridge::ipc::check_run_id(&run_id)?;
    let inputs = run_inputs(scenario, &s, opts);
    if let Some(path) = &log.log {
        check_output("--log", path, &inputs, log.force)?;
    }
    if let Some(path) = &log.summary_json {
        check_output("--summary-json", path, &inputs, log.force)?;
    }
    if log.live.as_ref().is_some_and(|a| a.port == 0) {
        return Err(anyhow!(
            "--live: give the port the viewer will connect to, e.g. --live 8765"
        ));
    }
    if in_process && gnc_cmd.is_some() {
        return Err(anyhow!(
            "--gnc-cmd runs a separate flight-software process: drop --in-process"
        ));
    }
    let ticks = s.control_ticks();
    eprintln!(
        "spacehil run {run_id}: {} ({} ticks of {} ms, {}{})",
        scenario.display(),
        ticks,
        s.spec.run.control_period_ns as f64 * 1e-6,
        if opts.realtime {
            "realtime"
        } else {
            "lockstep"
        },
        if in_process { ", in-process" } else { "" }
    );
    if in_process {
        return run_here(&s, opts, &run_id, log_run_id, &gnc_cmd, log);
    }
    run_processes(
        scenario,
        &s,
        opts,
        &run_id,
        &log_run_id,
        &gnc_cmd,
        remote.as_ref(),
        log,
    )
}

/// The run as processes: plant, flight software and (with --log) recorder, supervised.
#[allow(clippy::too_many_arguments)]
fn run_processes(
    scenario: &Path,
    s: &Scenario,
    opts: &RunOptions,
    run_id: &str,
    log_run_id: &str,
    gnc_cmd: &Option<String>,
    remote: Option<&Remote>,
    log: &LogArgs,
) -> Result<()> {
    let exe = std::env::current_exe()?;
    let scenario_abs = std::fs::canonicalize(scenario)?;
    // A remote run's secret must be known on both hosts: the one exported here, else a
    // fresh one shown in the flight host's command.
    let (secret, exported) = match (remote, RunSecret::from_env()?) {
        (Some(_), Some(s)) => (s, true),
        _ => (RunSecret::generate()?, false),
    };
    let mut opts = opts.clone();
    if let Some(r) = remote {
        // The flight host joins when someone starts it; its flight software's silence is
        // judged there first (the link timeout later), so that the right one is named.
        opts.set_startup_timeout(opts.startup_timeout().max(r.wait));
        opts.peer_timeout_ms += LINK_TIMEOUT_MS;
    }
    // The plant waits for the recorder's Ready while the recorder waits for a viewer.
    opts.set_startup_timeout(opts.startup_timeout() + live_wait(log)?);
    let opts = &opts;
    let hint = secret_hint(&secret, exported);
    // What an earlier run under this id left goes before anyone of this run joins.
    spacehil_bridge::ipc::reclaim_run(run_id).map_err(|e| spacehil_runtime::run_error(&e))?;
    let overrides_args: Vec<String> = match &opts.overrides {
        Some(o) => vec![
            "--overrides".into(),
            std::fs::canonicalize(o)?.display().to_string(),
        ],
        None => vec![],
    };
    let plant_args = plant_args(&scenario_abs, opts, run_id, &overrides_args, log.recorder());
    let mut sup = Supervisor::new(run_id, secret, Duration::from_millis(opts.peer_timeout_ms));
    // A local flight software's console is kept (a remote one's is on its host).
    let console = match remote {
        Some(_) => None,
        None => Some(console_options(scenario, s, opts, run_id, log)?),
    };
    if log.recorder() {
        let mut args = recorder_args(
            &scenario_abs,
            opts,
            run_id,
            log_run_id,
            log,
            gnc_cmd,
            &overrides_args,
        );
        if console.is_some() {
            args.push("--console-stdin".into());
            sup.console_to_recorder();
        }
        let mut cmd = Proc::new(&exe);
        cmd.args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        sup.spawn("recorder", "recorder", cmd)?;
    }
    let mut cmd = Proc::new(&exe);
    cmd.args(&plant_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    sup.spawn("plant", "plant", cmd)?;
    let mut cmd = match remote {
        Some(r) => super::gateway::bench_command(
            &r.endpoint,
            run_id,
            r.wait,
            opts.peer_timeout_ms - LINK_TIMEOUT_MS,
        )?,
        None => gnc_command(&exe, &scenario_abs, run_id, opts, gnc_cmd, &overrides_args),
    };
    cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    let what = if remote.is_some() {
        "gateway to the remote flight software"
    } else {
        "flight software"
    };
    sup.spawn_keeping("gnc", what, cmd, console)?;
    eprintln!("  {}", sup.pids());
    print_live(&log.live);
    if let Some(r) = remote {
        print_flight_host_command(r, run_id, &hint, scenario);
    }
    let mut bar = Progress::new();
    let outcome = sup.watch(&mut |k, n| bar.update(k, n));
    let console = sup.console_report(Duration::from_secs(2));
    let failure = failure(&mut sup, &outcome);
    let mut summary = outcome.summary.clone();
    if let Some(v) = summary.as_mut() {
        // Who failed first, as the launcher saw it (the plant names only what it saw).
        v.error = failure.clone();
        // The plant sees no telemetry: the grasp the flight software detected is the
        // recorder's.
        if let Some(g) = v.grasp.as_mut() {
            g.detected_s = recorded(&outcome).and_then(|r| r["grasp_detected_s"].as_f64());
        }
    }
    if let Some(v) = &summary {
        print_summary(run_id, v);
        write_summary(log, s, log_run_id, v)?;
    }
    if let Some(path) = &log.log {
        report_log(&mut sup, path, &outcome);
    }
    if let Some(c) = &console {
        report_console(c);
    }
    if remote.is_some() {
        report_link(&mut sup);
    }
    match failure {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

/// Where the flight software's console goes, checked like the other outputs.
fn console_options(
    scenario: &Path,
    s: &Scenario,
    opts: &RunOptions,
    run_id: &str,
    log: &LogArgs,
) -> Result<ConsoleOptions> {
    let path = log.gnc_output(run_id);
    let inputs = run_inputs(scenario, s, opts);
    // The temporary folder's file is this run's own (its id is fresh).
    let force = log.force || (log.gnc_output.is_none() && log.log.is_none());
    check_output("--gnc-output", &path, &inputs, force)?;
    let max_mb = log.gnc_output_max_mb;
    if !(max_mb.is_finite() && max_mb >= 0.0) {
        return Err(anyhow!(
            "--gnc-output-max-mb {max_mb}: expected a number of megabytes, 0 or more"
        ));
    }
    Ok(ConsoleOptions {
        path,
        max_bytes: (max_mb * 1e6) as u64,
    })
}

/// Where the flight software's console went.
fn report_console(c: &ConsoleReport) {
    let what = match (c.lines, c.dropped) {
        (0, 0) => "the flight software printed nothing".to_string(),
        (n, 0) => format!("{n} lines of the flight software's stdout and stderr"),
        (n, d) => format!(
            "{n} lines of the flight software's stdout and stderr; {d} more left out past \
             --gnc-output-max-mb"
        ),
    };
    match &c.error {
        Some(e) => println!("  console    not kept: {e}"),
        None => println!("  console    {} ({what})", c.path.display()),
    }
}

/// Why a supervised run failed, if it did: interrupted, or who failed first.
fn failure(sup: &mut Supervisor, outcome: &Supervised) -> Option<RunError> {
    if let Some(sig) = outcome.interrupted {
        let message = format!(
            "interrupted by {}: the run was stopped{}",
            signal_name(sig),
            outcome
                .summary
                .as_ref()
                .map(|v| format!(" after tick {}", v.ticks_done))
                .unwrap_or_default()
        );
        return Some(RunError::new(FailureKind::Interrupted, None, message));
    }
    if sup.all_ok() {
        return None;
    }
    Some(
        sup.blame()
            .unwrap_or_else(|| RunError::new(FailureKind::Died, None, "the run failed")),
    )
}

/// The link timeout of the gateway (its default) [ms].
const LINK_TIMEOUT_MS: u64 = 1000;

/// How the flight host gets the run's secret: the value exported here, or this run's.
fn secret_hint(secret: &RunSecret, exported: bool) -> String {
    if exported {
        format!("{SECRET_ENV}=<the value exported here>")
    } else {
        format!("{SECRET_ENV}={}", secret.to_hex())
    }
}

/// Tells the user what to start on the flight host.
fn print_flight_host_command(r: &Remote, run_id: &str, secret: &str, scenario: &Path) {
    let (_, port) = r.endpoint.rsplit_once(':').unwrap_or(("", "PORT"));
    eprintln!(
        "  waiting up to {} s for the flight host; start there (with this bench's address):\n    \
         {secret} spacehil gnc --scenario {} --run-id {run_id} --connect tcp/BENCH_ADDRESS:{port}\n  \
         or `spacehil gateway --connect tcp/BENCH_ADDRESS:{port} --run-id {run_id}` and any flight \
         software with that run id",
        r.wait.as_secs(),
        scenario.display()
    );
}

/// The link's round trips, from the gateway's `link {json}` line.
fn report_link(sup: &mut Supervisor) {
    let Some(gw) = sup.part("gnc") else { return };
    let _ = gw.last_words();
    let link: Option<Value> = gw
        .stderr_lines
        .iter()
        .filter_map(|l| l.strip_prefix("link "))
        .filter_map(|r| serde_json::from_str(r).ok())
        .next_back();
    if let Some(l) = link {
        println!(
            "  link       {}: round trip p50 {:.0} us, p99 {:.0} us, max {:.0} us over {} ticks",
            l["endpoint"].as_str().unwrap_or("?"),
            l["p50_us"].as_f64().unwrap_or(f64::NAN),
            l["p99_us"].as_f64().unwrap_or(f64::NAN),
            l["max_us"].as_f64().unwrap_or(f64::NAN),
            l["ticks"].as_u64().unwrap_or(0)
        );
    }
}
