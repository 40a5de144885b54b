//! `spacehil plant` and `spacehil gnc`: the two sides of a run as standalone processes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, Result};
use spacehil_bridge::auth::{RunSecret, SECRET_ENV};
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::{end_text, IpcGncPort, IpcPlantPort};
use spacehil_config::{Override, Scenario};
use spacehil_mission::{FailureKind, RunError};
use spacehil_plant::Plant;
use spacehil_runtime::lockstep::{run_node, BadCommandPolicy, NodeOptions};
use spacehil_runtime::run_error;
use spacehil_runtime::supervisor::report_failure;

/// Options shared by the plant process and the in-process runner.
#[derive(Clone, Debug, clap::Args)]
pub struct RunOptions {
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replace numbers in the scenario: a JSON object of dotted keys to values
    /// (`{"servicer.joint_positions.joint2": 31.5, "run.seed": 7}`), or a Monte Carlo run
    /// record with such an object under "overrides". Applied before --duration and --seed.
    #[arg(long, value_name = "FILE.json")]
    pub overrides: Option<PathBuf>,
    /// Pace ticks to the wall clock (late commands are deadline misses; the last is held).
    /// The log then also keeps each tick's timing (/timing).
    #[arg(long)]
    pub realtime: bool,
    /// Keep each tick's timing in the log in lockstep too (/timing: the flight software's
    /// response time; the timing summary in the log's metadata). Wall-clock figures: the
    /// log then differs from run to run in these.
    #[arg(long)]
    pub log_timing: bool,
    /// Apply each command this many control ticks after the tick it was computed for.
    #[arg(long, default_value_t = 0)]
    pub latency_ticks: u32,
    /// What to do with a rejected command (wrong tick, NaN/Inf, wrong length or version).
    #[arg(long, value_enum, default_value_t = BadCommand::Abort)]
    pub on_bad_command: BadCommand,
    /// Longest silence of a peer before it counts as stalled [ms]. In lockstep a silent
    /// peer that is at work (using CPU time, or runnable on busy cores) is waited for up
    /// to 60 times as long; realtime runs keep the bound.
    #[arg(long, default_value_t = 1000)]
    pub peer_timeout_ms: u64,
    /// Require a recorder in the handshake and send it every sample losslessly.
    #[arg(long)]
    pub require_recorder: bool,
    /// Longest a full recorder buffer may block the plant before the run fails [ms].
    #[arg(long, default_value_t = 1000)]
    pub recorder_timeout_ms: u64,
    /// How long to wait for the other participants to join at start [s]: the plant for
    /// its flight software (and recorder), a flight software for its plant. Either may
    /// start first; a waiting plant says so every few seconds.
    #[arg(long, value_name = "S", default_value_t = 60.0, value_parser = seconds)]
    pub startup_timeout_s: f64,
    /// The same in milliseconds (what a launcher passes on to its participants); wins
    /// over --startup-timeout-s.
    #[arg(long, hide = true)]
    pub startup_timeout_ms: Option<u64>,
    /// Busy-wait at most this long before blocking when waiting for a peer [us]. Each
    /// receiver spins only while it pays: not while answers take longer than this, nor
    /// for a while after it was preempted (busy cores). 0 never spins.
    #[arg(long, default_value_t = 300)]
    pub spin_us: u64,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum BadCommand {
    Abort,
    HoldLast,
    Zero,
}

/// A number of seconds, 0 or more.
fn seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..1e9).contains(&s) => Ok(s),
        _ => Err(format!(
            "expected a number of seconds, 0 or more (e.g. 60), not {text:?}"
        )),
    }
}

impl RunOptions {
    /// How long the participants wait for each other at start.
    pub fn startup_timeout(&self) -> Duration {
        match self.startup_timeout_ms {
            Some(ms) => Duration::from_millis(ms),
            None => Duration::from_secs_f64(self.startup_timeout_s),
        }
    }

    pub fn set_startup_timeout(&mut self, d: Duration) {
        self.startup_timeout_ms = Some(d.as_millis() as u64);
    }

    /// `--startup-timeout-ms N` for a participant this launcher starts.
    pub fn startup_args(&self) -> [String; 2] {
        [
            "--startup-timeout-ms".into(),
            self.startup_timeout().as_millis().to_string(),
        ]
    }

    pub fn policy(&self) -> WaitPolicy {
        WaitPolicy {
            spin: Duration::from_micros(self.spin_us),
            stall_timeout: Duration::from_millis(self.peer_timeout_ms),
        }
    }

    /// The scenario with the overrides applied.
    pub fn scenario(&self, path: &Path) -> Result<Scenario> {
        let mut s = Scenario::from_file(path)?;
        if let Some(o) = &self.overrides {
            s = s.with_overrides(&read_overrides(o)?)?;
        }
        if let Some(d) = self.duration {
            s.set_duration_s(d).map_err(|e| anyhow!("--{e}"))?;
        }
        if let Some(seed) = self.seed {
            s.spec.run.seed = seed;
        }
        Ok(s)
    }

    pub fn node_options(&self, s: &Scenario, run_id: &str) -> NodeOptions {
        NodeOptions {
            run_id: run_id.to_string(),
            ticks: s.control_ticks(),
            realtime: self.realtime,
            command_latency_ticks: self.latency_ticks,
            on_bad_command: match self.on_bad_command {
                BadCommand::Abort => BadCommandPolicy::Abort,
                BadCommand::HoldLast => BadCommandPolicy::HoldLast,
                BadCommand::Zero => BadCommandPolicy::ZeroTorque,
            },
            require_recorder: self.require_recorder,
            startup_timeout: self.startup_timeout(),
            stall_timeout: Duration::from_millis(self.peer_timeout_ms),
        }
    }
}

/// The overrides in a JSON file: an object of dotted keys to numbers (or arrays of them),
/// or such an object under "overrides".
pub fn read_overrides(path: &Path) -> Result<BTreeMap<String, Override>> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let obj = v.get("overrides").unwrap_or(&v);
    serde_json::from_value(obj.clone()).map_err(|e| {
        anyhow!(
            "{}: expected an object of dotted scenario keys to numbers or arrays of numbers: {e}",
            path.display()
        )
    })
}

/// The plant process. With `progress`, prints `progress K N` lines and a final
/// `summary {json}` line on stdout for the launcher; a failure is also reported typed
/// (see [`report_failure`]).
pub fn plant(scenario: &Path, run_id: &str, opts: &RunOptions, progress: bool) -> Result<()> {
    let input = |e: anyhow::Error| RunError::new(FailureKind::Input, None, e.to_string());
    let s = opts.scenario(scenario).map_err(input)?;
    let mut plant = Plant::new(&s).map_err(|e| input(e.into()))?;
    let recorder = opts
        .require_recorder
        .then(|| Duration::from_millis(opts.recorder_timeout_ms));
    let secret = RunSecret::from_env()
        .map_err(|e| RunError::new(FailureKind::Input, None, format!("plant: {e}")))?;
    if secret.is_none() {
        eprintln!(
            "plant: warning: no {SECRET_ENV}: any local process may join run {run_id} \
             (`spacehil run` sets one; export the same value to every participant)"
        );
    }
    let mut port = IpcPlantPort::new(run_id, opts.policy(), recorder, secret)
        .map_err(|e| reported(run_error(&e).prefixed("plant: ")))?
        .announce_waiting();
    if opts.realtime || opts.log_timing {
        port = port
            .log_timing(Duration::from_millis(opts.recorder_timeout_ms))
            .map_err(|e| reported(run_error(&e).prefixed("plant: ")))?;
    }
    let node_opts = opts.node_options(&s, run_id);
    let step = (node_opts.ticks / 100).max(1);
    let mut report = |k: u64, n: u64| {
        if progress && (k.is_multiple_of(step) || k == n) {
            println!("progress {k} {n}");
        }
    };
    let result = run_node(&mut plant, &s, &mut port, &node_opts, &mut report);
    let (summary, err) = match result {
        Ok(s) => (s, None),
        Err(f) => (f.summary, Some(f.error)),
    };
    if progress {
        println!("summary {}", summary.to_json());
    }
    match err {
        None => Ok(()),
        Some(e) => Err(reported(e.prefixed("plant: "))),
    }
}

/// `e`, reported to the launcher, as this process's error.
pub(crate) fn reported(e: RunError) -> anyhow::Error {
    report_failure(&e);
    e.into()
}

/// The flight-software process: the joint-space PD hold until the GNC issue lands.
/// Zero commands, no computation: the peer for transport benchmarks.
struct Echo;

impl spacehil_interface::Controller for Echo {
    fn on_hello(
        &mut self,
        _hello: &spacehil_interface::Hello,
    ) -> Result<(), spacehil_interface::Refusal> {
        Ok(())
    }

    fn on_measurement(
        &mut self,
        _m: &spacehil_interface::Measurement,
        _cmd: &mut spacehil_interface::Command,
    ) {
    }
}

pub fn gnc(
    scenario: &Path,
    run_id: &str,
    opts: &RunOptions,
    echo: bool,
    connect: Option<&str>,
) -> Result<()> {
    let Some(endpoint) = connect else {
        return serve_gnc(scenario, run_id, opts, echo);
    };
    // The bench may start later: wait for it as long as it waits for this host.
    let wait = opts
        .startup_timeout()
        .max(Duration::from_secs(super::gateway::REMOTE_WAIT_S));
    let mut gateway =
        super::gateway::start_flight_side(endpoint, run_id, wait, opts.peer_timeout_ms)?;
    let mut opts = opts.clone();
    opts.set_startup_timeout(wait);
    let (scenario, run_id) = (scenario.to_path_buf(), run_id.to_string());
    let flight = std::thread::spawn(move || serve_gnc(&scenario, &run_id, &opts, echo));
    // A gateway that gives up (no bench, a lost link) ends the flight software with it.
    gateway.watch(|| flight.is_finished())?;
    let flown = flight
        .join()
        .unwrap_or_else(|_| Err(anyhow!("gnc: the flight software's thread panicked")));
    let relayed = gateway.finish(Duration::from_secs(3));
    flown.and(relayed)
}

/// Our flight software on this host's run `run_id`.
fn serve_gnc(scenario: &Path, run_id: &str, opts: &RunOptions, echo: bool) -> Result<()> {
    let s = opts.scenario(scenario)?;
    let secret = RunSecret::from_env().map_err(|e| anyhow!("gnc: {e}"))?;
    let mut port = IpcGncPort::new(run_id, opts.policy(), secret)
        .map_err(|e| reported(run_error(&e).prefixed("gnc: ")))?
        .announce_waiting();
    let mut gnc_controller;
    let mut echo_controller = Echo;
    let controller: &mut dyn spacehil_interface::Controller = if echo {
        &mut echo_controller
    } else {
        gnc_controller = spacehil_gnc::Gnc::new(&s).map_err(|e| anyhow!("gnc: {e}"))?;
        &mut gnc_controller
    };
    let outcome = port
        .serve(controller, opts.startup_timeout())
        .map_err(|e| reported(run_error(&e).prefixed("gnc: ")))?;
    if outcome.end.reason != spacehil_interface::EndReason::Completed as u32 {
        return Err(anyhow!(
            "gnc: the plant ended the run: {}",
            end_text(&outcome.end)
        ));
    }
    Ok(())
}
