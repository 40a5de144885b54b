//! `spacehil replay gnc` and `spacehil replay plant`: a log as a regression test.

use spacehil_bridge::auth::RunSecret;
use std::path::Path;
use std::process::{Command as Proc, Stdio};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use serde_json::json;
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::IpcPlantPort;
use spacehil_config::Scenario;
use spacehil_plant::Plant;
use spacehil_recorder::replay::{
    extract_inputs, replay_gnc, Comparison, Recorded, ReplayPlantPort,
};
use spacehil_recorder::Log;
use spacehil_runtime::lockstep::{run_node, BadCommandPolicy, NodeOptions};

use spacehil_runtime::fresh_run_id;

/// A scratch folder removed on drop.
pub(crate) struct Scratch(pub std::path::PathBuf);

impl Scratch {
    pub fn new(what: &str) -> Result<Self> {
        let d = std::env::temp_dir().join(format!("spacehil-{what}-{}", fresh_run_id()));
        std::fs::create_dir_all(&d)?;
        Ok(Self(d))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn load(file: &Path) -> Result<(Log, Recorded)> {
    let log = Log::read(file).map_err(|e| anyhow!("{e}"))?;
    if let Some(why) = &log.truncated {
        eprintln!(
            "warning: {}: {why}; replaying what was flushed",
            file.display()
        );
    }
    let rec = Recorded::from_log(&log).map_err(|e| anyhow!("{}: {e}", file.display()))?;
    if rec.hello.realtime != 0 {
        eprintln!(
            "warning: the run was realtime: its commands depended on wall-clock deadlines; replay uses them as logged"
        );
    }
    Ok((log, rec))
}

fn finish(file: &Path, cmp: &Comparison, what: &str, as_json: bool) -> Result<()> {
    if as_json {
        let fields: Vec<_> = cmp
            .fields
            .iter()
            .map(|f| {
                json!({"field": f.field, "max_abs": if f.max_abs.is_nan() { None } else { Some(f.max_abs) },
                       "first_tick": f.first_tick, "ticks": f.ticks_differing})
            })
            .collect();
        println!(
            "{}",
            json!({"identical": cmp.identical(), "compared": cmp.compared,
                   "first_tick": cmp.first_tick(), "fields": fields, "missing": cmp.missing})
        );
    } else {
        print!("{what}: {}", cmp.report());
    }
    if cmp.identical() {
        Ok(())
    } else {
        let f = file.display();
        Err(match cmp.first_tick() {
            Some(t) => anyhow!("{f}: {what} differs from the log (first at tick {t})"),
            None => anyhow!(
                "{f}: {what} do not match the log: {} (a damaged or cut-short log, or one \
                 from another build)",
                if cmp.missing.is_empty() {
                    "fields differ".to_string()
                } else {
                    cmp.missing.join("; ")
                }
            ),
        })
    }
}

/// `spacehil replay gnc`.
pub fn gnc(
    file: &Path,
    gnc_cmd: Option<&str>,
    tolerance: f64,
    peer_timeout_ms: u64,
    as_json: bool,
) -> Result<()> {
    let (log, rec) = load(file)?;
    let scratch = Scratch::new("replay")?;
    let scenario = extract_inputs(&log, &scratch.0).map_err(|e| anyhow!("{e}"))?;
    let run_id = fresh_run_id();
    let duration_s = rec.hello.ticks as f64 * rec.hello.control_period_ns as f64 * 1e-9;
    let seed = rec.hello.seed.to_string();
    let secret = RunSecret::generate().map_err(|e| anyhow!("{e}"))?;
    let mut cmd = match gnc_cmd {
        Some(line) => super::node::foreign_gnc(line, &run_id, &scenario),
        None => {
            let mut c = Proc::new(std::env::current_exe()?);
            c.args(["gnc", "--scenario"])
                .arg(&scenario)
                .args(["--run-id", &run_id, "--seed", &seed])
                .args(["--duration", &duration_s.to_string()])
                .args(["--peer-timeout-ms", &peer_timeout_ms.to_string()]);
            c
        }
    };
    cmd.stdout(Stdio::null()).stderr(Stdio::inherit());
    spacehil_runtime::supervisor::participant(&mut cmd, &secret);
    let mut child = cmd
        .spawn()
        .map_err(|e| anyhow!("cannot start the flight software: {e}"))?;
    let stall = Duration::from_millis(peer_timeout_ms);
    let policy = WaitPolicy {
        spin: Duration::from_micros(50),
        stall_timeout: stall,
    };
    let result = IpcPlantPort::new(&run_id, policy, None, Some(secret))
        .map_err(|e| e.to_string())
        .and_then(|mut port| {
            replay_gnc(
                &rec,
                &mut port,
                &run_id,
                tolerance,
                Duration::from_secs(10),
                stall,
                &mut |_, _| {},
            )
        });
    let t = Instant::now();
    while child.try_wait()?.is_none() && t.elapsed() < stall + Duration::from_secs(1) {
        std::thread::sleep(Duration::from_millis(5));
    }
    if child.try_wait()?.is_none() {
        spacehil_runtime::supervisor::kill_group(&mut child);
    }
    let status = child.try_wait()?;
    let cmp = result.map_err(|e| match status {
        Some(s) if !s.success() => anyhow!("replay gnc: {e}; the flight software exited with {s}"),
        _ => anyhow!("replay gnc: {e}"),
    })?;
    finish(file, &cmp, "commands", as_json)
}

fn policy_of(log: &Log) -> Result<BadCommandPolicy> {
    let name = log
        .run()
        .and_then(|r| r.get("on_bad_command"))
        .map(|s| s.as_str())
        .unwrap_or("abort");
    match name {
        "abort" => Ok(BadCommandPolicy::Abort),
        "hold-last" => Ok(BadCommandPolicy::HoldLast),
        "zero" => Ok(BadCommandPolicy::ZeroTorque),
        other => Err(anyhow!("the log's on_bad_command {other} is unknown")),
    }
}

/// `spacehil replay plant`.
pub fn plant(file: &Path, tolerance: f64, as_json: bool) -> Result<()> {
    let (log, rec) = load(file)?;
    let scratch = Scratch::new("replay")?;
    let path = extract_inputs(&log, &scratch.0).map_err(|e| anyhow!("{e}"))?;
    let mut s = Scenario::from_file(&path)?;
    s.spec.run.seed = rec.hello.seed;
    let mut plant = Plant::new(&s)?;
    let mut port = ReplayPlantPort::new(&rec, tolerance);
    let opts = NodeOptions {
        run_id: "replay".into(),
        ticks: rec.hello.ticks.min(ReplayPlantPort::ticks(&rec)),
        realtime: false,
        command_latency_ticks: rec.hello.command_latency_ticks,
        on_bad_command: policy_of(&log)?,
        require_recorder: false,
        startup_timeout: Duration::from_secs(1),
        stall_timeout: Duration::from_secs(1),
    };
    let result = run_node(&mut plant, &s, &mut port, &opts, &mut |_, _| {});
    let logged_end = log
        .summary()
        .and_then(|m| m.get("end_reason").cloned())
        .unwrap_or_else(|| "none".into());
    if let Err(b) = result {
        let e = b.error;
        if logged_end == "completed" {
            return Err(anyhow!("replay plant: the plant stopped: {e}"));
        }
        eprintln!("the plant stopped as the logged run did ({logged_end}): {e}");
    }
    finish(file, &port.comparison, "truth and measurements", as_json)
}
