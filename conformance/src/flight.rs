//! One flight of the binary under test: the plant in this process behind a [`Probe`], the
//! binary as its flight software (a participant with the run's secret), then a bounded
//! wait for the binary to exit.

use std::io::Read;
use std::path::Path;
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::RunSecret;
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::IpcPlantPort;
use spacehil_config::Scenario;
use spacehil_mission::RunSummary;
use spacehil_plant::Plant;
use spacehil_runtime::lockstep::{run_node, BadCommandPolicy, Failure, NodeOptions};
use spacehil_runtime::supervisor::{flight_software, kill_group, participant};

use crate::probe::{Fault, Probe};
use crate::Error;

/// How the plant runs a flight.
#[derive(Clone, Copy, Debug)]
pub struct Setup {
    pub fault: Fault,
    pub realtime: bool,
    /// How long the plant waits for the binary's Ready.
    pub startup: Duration,
    /// How long the binary may take to exit once the run is over for it.
    pub exit_bound: Duration,
    /// How long after the plant's Hello the binary is started (a flight computer that
    /// boots after the bench).
    pub start_after: Duration,
}

impl Setup {
    pub fn nominal(exit_bound: Duration) -> Self {
        Self {
            fault: Fault::None,
            realtime: false,
            startup: Duration::from_secs(10),
            exit_bound,
            start_after: Duration::ZERO,
        }
    }
}

/// What became of the binary.
#[derive(Debug)]
pub enum Exit {
    /// It exited with this status, this long after the run was over for it.
    Exited(ExitStatus, Duration),
    /// Still running at the bound: killed.
    Killed,
}

pub struct Flight {
    pub result: Result<RunSummary, Box<Failure>>,
    pub probe: Probe,
    pub exit: Exit,
    /// The binary's stderr (its last 2 KiB).
    pub stderr: String,
}

impl Flight {
    /// The run's summary, completed or not.
    pub fn summary(&self) -> &RunSummary {
        match &self.result {
            Ok(s) => s,
            Err(b) => &b.summary,
        }
    }

    /// `exited with status 1 after 12 ms` / `killed: still running after 2.0 s`.
    pub fn exit_text(&self, bound: Duration) -> String {
        match &self.exit {
            Exit::Exited(s, after) => {
                format!(
                    "exited with {} after {} ms",
                    status_text(s),
                    after.as_millis()
                )
            }
            Exit::Killed => format!(
                "still running {:.1} s after the run was over for it (killed)",
                bound.as_secs_f64()
            ),
        }
    }

    /// The last line the binary wrote on stderr, if any.
    pub fn said(&self) -> Option<&str> {
        self.stderr.lines().rev().find(|l| !l.trim().is_empty())
    }
}

/// `status 1` or `signal 9`.
pub fn status_text(s: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("status {c}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => s.to_string(),
    }
}

/// Reads `child`'s stderr on a thread (so it never blocks on a full pipe).
fn drain_stderr(child: &mut Child) -> std::thread::JoinHandle<String> {
    let pipe = child.stderr.take();
    std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(mut p) = pipe {
            let _ = p.read_to_string(&mut text);
        }
        let cut = text.len().saturating_sub(2048);
        let cut = (cut..text.len())
            .find(|&i| text.is_char_boundary(i))
            .unwrap_or(0);
        text[cut..].to_string()
    })
}

/// Flies `gnc_cmd` once on `scenario` as `setup` says.
pub fn fly(
    gnc_cmd: &str,
    scenario_path: &Path,
    scenario: &Scenario,
    setup: Setup,
) -> Result<Flight, Error> {
    let run_id = spacehil_runtime::fresh_run_id();
    let secret = RunSecret::generate().map_err(|e| Error::Setup(e.to_string()))?;
    let ticks = scenario.control_ticks();
    let policy = WaitPolicy {
        spin: Duration::from_micros(300),
        stall_timeout: Duration::from_secs(1),
    };
    let port = IpcPlantPort::new(&run_id, policy, None, Some(secret.clone()))
        .map_err(|e| Error::Setup(format!("conformance: the plant's ports: {e}")))?;
    let mut probe = Probe::new(port, &run_id, setup.fault, ticks);
    let mut plant = Plant::new(scenario).map_err(|e| Error::Scenario(e.to_string()))?;
    let line = if setup.start_after.is_zero() {
        gnc_cmd.to_string()
    } else {
        // The plant's handshake starts as the shell does: it sleeps first.
        format!("sleep {:.3}; {gnc_cmd}", setup.start_after.as_secs_f64())
    };
    let mut cmd = flight_software(&line, &run_id, scenario_path);
    cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    participant(&mut cmd, &secret);
    let mut child = cmd
        .spawn()
        .map_err(|e| Error::Setup(format!("cannot start the flight software `{gnc_cmd}`: {e}")))?;
    let stderr = drain_stderr(&mut child);
    let opts = NodeOptions {
        run_id: run_id.clone(),
        ticks,
        realtime: setup.realtime,
        command_latency_ticks: 0,
        on_bad_command: BadCommandPolicy::Abort,
        require_recorder: false,
        startup_timeout: setup.startup,
        stall_timeout: policy.stall_timeout,
    };
    let result = run_node(&mut plant, scenario, &mut probe, &opts, &mut |_, _| {});
    let over = probe.stopped_at.unwrap_or_else(Instant::now);
    let exit = loop {
        if let Some(status) = child.try_wait()? {
            break Exit::Exited(status, over.elapsed());
        }
        if over.elapsed() > setup.exit_bound {
            kill_group(&mut child);
            break Exit::Killed;
        }
        // Seldom: a silent plant must also be idle, or the binary rightly waits for a
        // plant at work (bridge/README.md, "stalled").
        std::thread::sleep(Duration::from_millis(20));
    };
    // The binary's children may hold the pipe: wait for them only briefly.
    let drained = Instant::now();
    while !stderr.is_finished() && drained.elapsed() < Duration::from_millis(200) {
        std::thread::sleep(Duration::from_millis(2));
    }
    let stderr = if stderr.is_finished() {
        stderr.join().unwrap_or_default()
    } else {
        String::new()
    };
    Ok(Flight {
        result,
        probe,
        exit,
        stderr,
    })
}
