//! The checks, each a verdict with its reason, from the flights that test them.

use std::path::Path;
use std::process::Command as Proc;
use std::time::{Duration, Instant};

use spacehil_config::Scenario;
use spacehil_interface::{EndReason, INTERFACE_VERSION};

use crate::flight::{fly, status_text, Exit, Flight, Setup};
use crate::probe::{Fault, Probe};
use crate::{Error, Scratch};

/// The tick at which faults are injected (after the binary has settled into the loop).
const FAULT_TICK: u64 = 10;
/// How late the late Measurement comes.
const LATE: Duration = Duration::from_millis(300);
/// How long the binary may take to notice a plant that fell silent.
const SILENCE_BOUND: Duration = Duration::from_secs(5);
/// How long the plant waits for a Ready to a Hello the binary must refuse.
const REFUSAL_WINDOW: Duration = Duration::from_secs(2);

/// One check's verdict.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub reason: String,
    pub seconds: f64,
}

/// Response times of the nominal run [us].
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct ResponseTimes {
    pub ticks: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl ResponseTimes {
    fn of(probe: &Probe) -> Self {
        let mut ns = probe.response_ns.clone();
        ns.sort_unstable();
        let at = |q: f64| match ns.len() {
            0 => f64::NAN,
            n => ns[((n - 1) as f64 * q).round() as usize] as f64 * 1e-3,
        };
        Self {
            ticks: ns.len(),
            p50_us: at(0.5),
            p99_us: at(0.99),
            max_us: at(1.0),
        }
    }
}

/// What the battery runs on.
pub struct Battery<'a> {
    /// The flight software under test, a command line run through `sh -c` (see
    /// [`spacehil_runtime::supervisor::flight_software`]).
    pub gnc_cmd: &'a str,
    /// The `spacehil` binary, for the replay check (`spacehil run --log`, then
    /// `spacehil replay gnc` of that log).
    pub spacehil_exe: &'a Path,
    pub scenario_path: &'a Path,
    pub scenario: &'a Scenario,
    /// How long the binary may take to exit after End.
    pub exit_bound: Duration,
}

/// The verdicts, in order, and the nominal flight's response times.
pub struct Report {
    pub checks: Vec<Check>,
    pub response: ResponseTimes,
}

impl Battery<'_> {
    fn fly(&self, setup: Setup) -> Result<Flight, Error> {
        fly(self.gnc_cmd, self.scenario_path, self.scenario, setup)
    }

    fn setup(&self, fault: Fault) -> Setup {
        Setup {
            fault,
            ..Setup::nominal(self.exit_bound)
        }
    }

    /// Runs every check, in order, showing each verdict with `on_check` as it comes.
    pub fn run(&self, on_check: &mut dyn FnMut(&Check)) -> Result<Report, Error> {
        let mut checks = Vec::new();
        let mut record = |started: Instant, name, verdict: (bool, String)| {
            let c = Check {
                name,
                passed: verdict.0,
                reason: verdict.1,
                seconds: started.elapsed().as_secs_f64(),
            };
            on_check(&c);
            checks.push(c);
        };
        let t = Instant::now();
        let nominal = self.fly(Setup::nominal(self.exit_bound))?;
        record(t, "handshake", handshake(&nominal));
        let t = Instant::now();
        let late = self.fly(Setup {
            start_after: LATE_START,
            ..Setup::nominal(self.exit_bound)
        })?;
        record(t, "late_start", late_start(&late, &nominal));
        let t = Instant::now();
        let refusal = self.version_refusal()?;
        record(t, "version_refusal", refusal);
        record(t, "end_completed", self.end_completed(&nominal));
        for (name, reason) in [
            ("end_fault", EndReason::Fault),
            ("end_peer_lost", EndReason::PeerLost),
        ] {
            let t = Instant::now();
            let f = self.fly(self.setup(Fault::EndAt {
                tick: FAULT_TICK,
                reason,
            }))?;
            record(t, name, self.end_not_completed(&f, reason));
        }
        let t = Instant::now();
        let silent = self.fly(Setup {
            exit_bound: SILENCE_BOUND,
            ..self.setup(Fault::SilentAt(FAULT_TICK))
        })?;
        record(t, "plant_silent", plant_silent(&silent));
        record(t, "final_measurement", final_measurement(&nominal));
        let t = Instant::now();
        let again = self.fly(Setup::nominal(self.exit_bound))?;
        record(t, "determinism", determinism(&nominal, &again));
        let t = Instant::now();
        let replay = self.replay()?;
        record(t, "replay", replay);
        let response = ResponseTimes::of(&nominal.probe);
        let period_us = self.scenario.spec.run.control_period_ns as f64 * 1e-3;
        record(t, "response_time", response_time(&response, period_us));
        let t = Instant::now();
        let realtime = self.fly(Setup {
            realtime: true,
            ..Setup::nominal(self.exit_bound)
        })?;
        record(t, "realtime_deadlines", realtime_deadlines(&realtime));
        let t = Instant::now();
        let nan = self.fly(self.setup(Fault::NanAt(FAULT_TICK)))?;
        record(t, "nan_measurement", nan_measurement(&nan));
        let t = Instant::now();
        let late = self.fly(self.setup(Fault::LateAt {
            tick: FAULT_TICK,
            delay: LATE,
        }))?;
        record(t, "late_measurement", late_measurement(&late));
        let t = Instant::now();
        let faulted = self.with_sensor_faults();
        let f = fly(
            self.gnc_cmd,
            self.scenario_path,
            &faulted,
            Setup::nominal(self.exit_bound),
        )?;
        record(t, "sensor_faults", sensor_faults(&f));
        Ok(Report { checks, response })
    }

    /// The scenario with the gyro off and every joint encoder giving garbage from
    /// [`FAULT_TICK`] on.
    fn with_sensor_faults(&self) -> Scenario {
        use spacehil_config::{FaultKind, FaultSpec};
        let mut s = self.scenario.clone();
        let fault = |target, kind| FaultSpec::starting_at(target, kind, FAULT_TICK);
        s.spec.faults = vec![
            fault("gyro", FaultKind::Off),
            fault("joint_encoders", FaultKind::Garbage),
        ];
        s
    }

    /// A Hello of another interface version, then one of another layout: refused both.
    fn version_refusal(&self) -> Result<(bool, String), Error> {
        let other = INTERFACE_VERSION + 1000;
        for (fault, what) in [
            (
                Fault::HelloVersion(other),
                format!("interface version {other}"),
            ),
            (Fault::HelloLayout, "another layout hash".to_string()),
        ] {
            let f = self.fly(Setup {
                startup: REFUSAL_WINDOW,
                ..self.setup(fault)
            })?;
            // A Ready before leaving is allowed (the plant then names the mismatch too);
            // a command is not.
            if f.result.is_ok() || !f.probe.response_ns.is_empty() {
                return Ok((
                    false,
                    format!(
                        "flew with a plant sending a Hello of {what}: it must refuse a plant \
                         it cannot understand"
                    ),
                ));
            }
            match (&f.exit, f.said()) {
                (Exit::Exited(s, _), Some(_)) if !s.success() => {}
                (Exit::Exited(s, _), said) if s.success() || said.is_none() => {
                    return Ok((
                        false,
                        format!(
                            "on a Hello of {what} it {}; a refusal exits non-zero and says why on stderr",
                            f.exit_text(self.exit_bound)
                        ),
                    ))
                }
                _ => {
                    return Ok((
                        false,
                        format!("on a Hello of {what} it {}", f.exit_text(self.exit_bound)),
                    ))
                }
            }
        }
        Ok((
            true,
            format!(
                "refused a Hello of interface version {other} and one of another layout: \
                 exited non-zero, saying so"
            ),
        ))
    }

    fn end_completed(&self, f: &Flight) -> (bool, String) {
        if let Err(b) = &f.result {
            return (false, format!("the run did not complete: {}", b.error));
        }
        match &f.exit {
            Exit::Exited(s, after) if s.success() => (
                true,
                format!("exited 0 {} ms after End (completed)", after.as_millis()),
            ),
            _ => (
                false,
                format!(
                    "after End (completed) it {}; a completed run exits 0",
                    f.exit_text(self.exit_bound)
                ),
            ),
        }
    }

    fn end_not_completed(&self, f: &Flight, reason: EndReason) -> (bool, String) {
        let what = match reason {
            EndReason::Fault => "End (fault)",
            _ => "End (peer lost)",
        };
        if f.probe.stopped_at.is_none() {
            return (
                false,
                format!("the run stopped before tick {FAULT_TICK}: {}", error_of(f)),
            );
        }
        match (&f.exit, f.said()) {
            (Exit::Exited(s, after), Some(said)) if !s.success() => (
                true,
                format!(
                    "exited with {} {} ms after {what} at tick {FAULT_TICK}, saying \"{}\"",
                    status_text(s),
                    after.as_millis(),
                    clip(said)
                ),
            ),
            (Exit::Exited(s, _), _) if s.success() => (
                false,
                format!("exited 0 after {what}: a run that did not complete must not exit 0"),
            ),
            _ => (
                false,
                format!(
                    "after {what} at tick {FAULT_TICK} it {}{}",
                    f.exit_text(self.exit_bound),
                    if f.said().is_none() {
                        ", saying nothing on stderr"
                    } else {
                        ""
                    }
                ),
            ),
        }
    }

    /// `spacehil run --log` with the binary, then `spacehil replay gnc` of that log.
    fn replay(&self) -> Result<(bool, String), Error> {
        let dir = Scratch::new("conformance")?;
        let log = dir.0.join("run.mcap");
        let exe = self.spacehil_exe;
        let duration = self.scenario.spec.run.duration_s.to_string();
        let run = Proc::new(exe)
            .arg("run")
            .arg(self.scenario_path)
            .args(["--duration", &duration, "--gnc-cmd", self.gnc_cmd, "--log"])
            .arg(&log)
            .output()?;
        if !run.status.success() {
            return Ok((
                false,
                format!("`spacehil run --log` failed: {}", last_line(&run.stderr)),
            ));
        }
        let replay = Proc::new(exe)
            .args(["replay", "gnc"])
            .arg(&log)
            .args(["--gnc-cmd", self.gnc_cmd])
            .output()?;
        let out = last_line(&replay.stdout);
        Ok(if replay.status.success() {
            (true, format!("replayed its own log: {out}"))
        } else {
            (
                false,
                format!(
                    "replaying its own log: {}",
                    last_line(&replay.stderr).trim_start_matches("error: ")
                ),
            )
        })
    }
}

fn handshake(f: &Flight) -> (bool, String) {
    match f.probe.joined_after {
        Some(t) => (
            true,
            format!(
                "answered the Hello with a Ready sealed with the run's secret in {} ms",
                t.as_millis()
            ),
        ),
        None => (false, format!("never joined: {}", error_of(f))),
    }
}

/// How long after the plant the binary starts in the `late_start` check.
const LATE_START: Duration = Duration::from_secs(3);

/// Started 3 s after the plant (a flight computer booting after the bench): it joins, and
/// flies the run as when it started first.
fn late_start(f: &Flight, nominal: &Flight) -> (bool, String) {
    let Some(joined) = f.probe.joined_after else {
        return (
            false,
            format!(
                "started {} s after the plant, it never joined: {} (the plant's Hello is \
                 kept for late joiners: read it, do not wait for a new one)",
                LATE_START.as_secs(),
                error_of(f)
            ),
        );
    };
    let (s, n) = (f.summary(), nominal.summary());
    if !s.completed || s.stream_digest != n.stream_digest {
        return (
            false,
            format!(
                "joined {} ms after the Hello but the run {} (stream digest {:016x} against {:016x})",
                joined.as_millis(),
                if s.completed { "differs" } else { "did not complete" },
                s.stream_digest,
                n.stream_digest
            ),
        );
    }
    (
        true,
        format!(
            "started {} s after the plant, joined {} ms after its Hello and flew the same run",
            LATE_START.as_secs(),
            joined.as_millis()
        ),
    )
}

fn plant_silent(f: &Flight) -> (bool, String) {
    match (&f.exit, f.said()) {
        (Exit::Exited(s, after), Some(said)) if !s.success() => (
            true,
            format!(
                "exited with {} {:.1} s after the plant fell silent at tick {FAULT_TICK}, \
                 saying \"{}\"",
                status_text(s),
                after.as_secs_f64(),
                clip(said)
            ),
        ),
        _ => (
            false,
            format!(
                "the plant fell silent (alive) at tick {FAULT_TICK}; the binary {}{}",
                f.exit_text(SILENCE_BOUND),
                match &f.exit {
                    Exit::Exited(s, _) if s.success() => ": it must exit non-zero",
                    _ => "",
                }
            ),
        ),
    }
}

fn final_measurement(f: &Flight) -> (bool, String) {
    let ticks = f.summary().ticks_total;
    match (&f.result, f.probe.answered_final) {
        (Err(b), _) => (false, format!("the run did not complete: {}", b.error)),
        (Ok(_), false) => (
            true,
            format!("sent no command for the final Measurement (tick {ticks} = Hello.ticks)"),
        ),
        (Ok(_), true) => (
            false,
            format!(
                "answered the final Measurement (tick {ticks} = Hello.ticks), which the plant \
                 never reads: the loop is off by one"
            ),
        ),
    }
}

fn determinism(a: &Flight, b: &Flight) -> (bool, String) {
    let (da, db) = (a.summary().stream_digest, b.summary().stream_digest);
    match (&a.result, &b.result) {
        (Ok(_), Ok(_)) if da == db => (true, format!("two runs, the same stream digest {da:016x}")),
        (Ok(_), Ok(_)) => (
            false,
            format!(
                "two runs of the same scenario and seed gave stream digests {da:016x} and \
                 {db:016x}: the commands depend on more than the measurements (time, \
                 randomness, uninitialised memory)"
            ),
        ),
        _ => (false, format!("a run did not complete: {}", error_of(b))),
    }
}

fn response_time(r: &ResponseTimes, period_us: f64) -> (bool, String) {
    let text = format!(
        "Measurement to Command p50 {:.0} us, p99 {:.0} us, max {:.0} us over {} ticks (control \
         period {:.0} ms)",
        r.p50_us,
        r.p99_us,
        r.max_us,
        r.ticks,
        period_us * 1e-3
    );
    if r.ticks == 0 {
        (false, "no command answered a measurement".into())
    } else if r.p99_us > period_us {
        (false, format!("{text}: p99 exceeds the control period"))
    } else {
        (true, text)
    }
}

fn realtime_deadlines(f: &Flight) -> (bool, String) {
    let s = f.summary();
    match &f.result {
        Ok(_) if s.deadline_misses == 0 => (
            true,
            format!(
                "{} ticks paced to the wall clock, no deadline missed",
                s.ticks_done
            ),
        ),
        Ok(_) => (
            false,
            format!(
                "{} of {} ticks missed their deadline (the plant held the last command)",
                s.deadline_misses, s.ticks_done
            ),
        ),
        Err(b) => (false, format!("the realtime run failed: {}", b.error)),
    }
}

fn nan_measurement(f: &Flight) -> (bool, String) {
    match (&f.result, &f.exit) {
        (Ok(_), Exit::Exited(s, _)) if s.success() => (
            true,
            format!(
                "flew through a NaN joint_position[0] at tick {FAULT_TICK} with finite commands"
            ),
        ),
        (Ok(_), _) => (
            false,
            format!(
                "the run completed but the binary {}",
                f.exit_text(Duration::ZERO)
            ),
        ),
        (Err(b), _) => (
            false,
            format!(
                "after a NaN joint_position[0] at tick {FAULT_TICK}: {}",
                b.error
            ),
        ),
    }
}

fn sensor_faults(f: &Flight) -> (bool, String) {
    let what = format!(
        "the gyro off (stale) and the joint encoders giving garbage from tick {FAULT_TICK}"
    );
    match (&f.result, &f.exit) {
        (Ok(_), Exit::Exited(s, _)) if s.success() => {
            (true, format!("flew on with finite commands through {what}"))
        }
        (Ok(_), _) => (
            false,
            format!(
                "with {what}, the run completed but the binary {}",
                f.exit_text(Duration::ZERO)
            ),
        ),
        (Err(b), _) => (false, format!("with {what}: {}", b.error)),
    }
}

fn late_measurement(f: &Flight) -> (bool, String) {
    match (&f.result, &f.exit) {
        (Ok(_), Exit::Exited(s, _)) if s.success() => (
            true,
            format!(
                "waited for Measurement {FAULT_TICK} ({} ms late) and answered it",
                LATE.as_millis()
            ),
        ),
        _ => (
            false,
            format!(
                "Measurement {FAULT_TICK} came {} ms late (the plant alive): {}",
                LATE.as_millis(),
                error_of(f)
            ),
        ),
    }
}

/// Why a flight failed, in the plant's words and the binary's.
fn error_of(f: &Flight) -> String {
    let plant = match &f.result {
        Ok(_) => "the run completed".to_string(),
        Err(b) => b.error.to_string(),
    };
    match f.said() {
        Some(said) => format!("{plant}; the binary said \"{}\"", clip(said)),
        None => plant,
    }
}

fn clip(s: &str) -> String {
    let s = s.trim();
    match s.char_indices().nth(160) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

fn last_line(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    clip(
        text.lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or(""),
    )
}
