//! Replay: a log as a regression test.
//! - [`gnc`] plays the plant's side to a flight software: the logged Hello and
//!   Measurements go out tick by tick over shared memory; the commands that come back are
//!   compared, field by field, with the logged ones ([`gnc::replay_gnc`], over any port).
//! - [`plant`] plays the flight software's side to a plant: the logged commands go in
//!   ([`plant::ReplayPlantPort`]); every Truth and Measurement the plant publishes is
//!   compared with the logged one.

mod compare;
pub mod gnc;
pub mod plant;

use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Stdio};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::RunSecret;
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::IpcPlantPort;
use spacehil_config::Scenario;
use spacehil_mission::{FailureKind, RunError};
use spacehil_plant::Plant;
use spacehil_recorder::recorded::{extract_inputs, Recorded};
use spacehil_recorder::Log;
use spacehil_runtime::lockstep::{run_node, BadCommandPolicy, NodeOptions};
use spacehil_runtime::supervisor::{flight_software, kill_group, participant};
use spacehil_runtime::{fresh_run_id, run_error};

pub use compare::{Comparison, FieldDiff};

use crate::{Error, Scratch};

/// A log loaded for replay, with what the reader should know first.
pub struct Loaded {
    pub log: Log,
    pub recorded: Recorded,
    /// Why the replay may not be the whole run (a truncated log, a realtime run), for
    /// people.
    pub warnings: Vec<String>,
}

/// The log at `file`, decoded for replay.
pub fn load(file: &Path) -> Result<Loaded, Error> {
    let log = Log::read(file)?;
    let mut warnings = Vec::new();
    if let Some(why) = &log.truncated {
        warnings.push(format!(
            "{}: {why}; replaying what was flushed",
            file.display()
        ));
    }
    let recorded = Recorded::from_log(&log).map_err(|e| e.in_file(file))?;
    if recorded.hello.realtime != 0 {
        warnings.push(
            "the run was realtime: its commands depended on wall-clock deadlines; replay uses \
             them as logged"
                .into(),
        );
    }
    Ok(Loaded {
        log,
        recorded,
        warnings,
    })
}

/// Which flight software a log is replayed against.
pub enum Flight<'a> {
    /// spacehil's own (`spacehil gnc` of this binary).
    Ours { spacehil_exe: &'a Path },
    /// A command line run through `sh -c`, as `spacehil run --gnc-cmd` runs it.
    Command(&'a str),
}

/// The logged measurements fed to `flight` (a process of its own, with a fresh run id and
/// secret), its commands compared with the logged ones within `tolerance` (0: bit for
/// bit); a flight software silent for `peer_timeout` fails the replay.
pub fn gnc(
    loaded: &Loaded,
    flight: Flight,
    tolerance: f64,
    peer_timeout: Duration,
) -> Result<Comparison, Error> {
    let rec = &loaded.recorded;
    let scratch = Scratch::new("replay")?;
    let scenario = extract_inputs(&loaded.log, &scratch.0)?;
    let run_id = fresh_run_id();
    let mut cmd = flight_command(&flight, rec, &scenario, &run_id, peer_timeout);
    let secret = RunSecret::generate().map_err(|e| Error::Setup(e.to_string()))?;
    cmd.stdout(Stdio::null()).stderr(Stdio::inherit());
    participant(&mut cmd, &secret);
    let mut child = cmd
        .spawn()
        .map_err(|e| Error::Setup(format!("cannot start the flight software: {e}")))?;
    let policy = WaitPolicy {
        spin: Duration::from_micros(50),
        stall_timeout: peer_timeout,
    };
    let result = IpcPlantPort::new(&run_id, policy, None, Some(secret))
        .map_err(|e| run_error(&e))
        .and_then(|mut port| {
            gnc::replay_gnc(
                rec,
                &mut port,
                &run_id,
                tolerance,
                Duration::from_secs(10),
                peer_timeout,
                &mut |_, _| {},
            )
        });
    let t = Instant::now();
    while child.try_wait()?.is_none() && t.elapsed() < peer_timeout + Duration::from_secs(1) {
        std::thread::sleep(Duration::from_millis(5));
    }
    if child.try_wait()?.is_none() {
        kill_group(&mut child);
    }
    let status = child.try_wait()?;
    result.map_err(|e| {
        let e = match status {
            Some(s) if !s.success() => {
                let message = format!("{e}; the flight software exited with {s}");
                RunError { message, ..e }
            }
            _ => e,
        };
        Error::Run(e.prefixed("replay gnc: "))
    })
}

/// The process of `flight` for a replay of `rec` from `scenario` under `run_id`.
fn flight_command(
    flight: &Flight,
    rec: &Recorded,
    scenario: &Path,
    run_id: &str,
    peer_timeout: Duration,
) -> Proc {
    match flight {
        Flight::Command(line) => flight_software(line, run_id, scenario),
        Flight::Ours { spacehil_exe } => {
            let duration_s = rec.hello.ticks as f64 * rec.hello.control_period_ns as f64 * 1e-9;
            let mut c = Proc::new(spacehil_exe);
            c.args(["gnc", "--scenario"])
                .arg(scenario)
                .args(["--run-id", run_id, "--seed", &rec.hello.seed.to_string()])
                .args(["--duration", &duration_s.to_string()])
                .args(["--peer-timeout-ms", &peer_timeout.as_millis().to_string()]);
            c
        }
    }
}

/// How the plant re-ran a log.
pub struct PlantReplay {
    pub comparison: Comparison,
    /// Why the plant stopped early, when the logged run stopped early too (the logged
    /// end reason, and the plant's failure).
    pub stopped_as_logged: Option<(String, RunError)>,
}

/// The plant of the log's own scenario, seed and options, driven by the logged commands;
/// its truth and measurements compared with the logged ones within `tolerance`.
pub fn plant(loaded: &Loaded, tolerance: f64) -> Result<PlantReplay, Error> {
    let (log, rec) = (&loaded.log, &loaded.recorded);
    let scratch = Scratch::new("replay")?;
    let path: PathBuf = extract_inputs(log, &scratch.0)?;
    let mut s = Scenario::from_file(&path).map_err(|e| Error::Scenario(e.to_string()))?;
    s.spec.run.seed = rec.hello.seed;
    let mut plant = Plant::new(&s).map_err(|e| Error::Scenario(e.to_string()))?;
    let mut port = plant::ReplayPlantPort::new(rec, tolerance);
    let opts = NodeOptions {
        run_id: "replay".into(),
        ticks: rec.hello.ticks.min(plant::ReplayPlantPort::ticks(rec)),
        realtime: false,
        command_latency_ticks: rec.hello.command_latency_ticks,
        on_bad_command: policy_of(log)?,
        require_recorder: false,
        startup_timeout: Duration::from_secs(1),
        stall_timeout: Duration::from_secs(1),
    };
    let result = run_node(&mut plant, &s, &mut port, &opts, &mut |_, _| {});
    let logged_end = log
        .summary()
        .and_then(|m| m.get("end_reason").cloned())
        .unwrap_or_else(|| "none".into());
    let stopped_as_logged = match result {
        Ok(_) => None,
        Err(f) if logged_end == "completed" => {
            return Err(Error::Run(
                f.error.prefixed("replay plant: the plant stopped: "),
            ))
        }
        Err(f) => Some((logged_end, f.error)),
    };
    Ok(PlantReplay {
        comparison: port.comparison,
        stopped_as_logged,
    })
}

/// The log's bad-command policy.
fn policy_of(log: &Log) -> Result<BadCommandPolicy, Error> {
    let name = log
        .run()
        .and_then(|r| r.get("on_bad_command"))
        .map(|s| s.as_str())
        .unwrap_or("abort");
    match name {
        "abort" => Ok(BadCommandPolicy::Abort),
        "hold-last" => Ok(BadCommandPolicy::HoldLast),
        "zero" => Ok(BadCommandPolicy::ZeroTorque),
        other => Err(Error::Log(spacehil_recorder::LogError::Malformed(format!(
            "the log's on_bad_command {other} is unknown"
        )))),
    }
}

/// A replay's own failure that is no run's: the flight software sent nothing in time.
pub(crate) fn silent(k: u64, waited: Duration) -> RunError {
    RunError::new(
        FailureKind::Stalled,
        Some("gnc"),
        format!(
            "the flight software sent no command for tick {k} within {} ms",
            waited.as_millis()
        ),
    )
}
