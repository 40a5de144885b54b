//! The launcher's side of a run ([`Supervisor`]): starts each participant in its own process group (so a
//! `--gnc-cmd` shell and whatever it forks end together) with the parent-death signal set
//! (a killed launcher takes its children along) and the run's secret in its environment;
//! watches every process (exited, killed by a signal, stopped); and, when the run fails,
//! names the participant that failed first rather than the one that noticed it.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use spacehil_bridge::auth::{RunSecret, SECRET_ENV};
use spacehil_mission::{FailureKind, RunError, RunSummary};

use crate::console::Console;
pub use crate::console::{ConsoleOptions, ConsoleReport};
pub use crate::process::{kill_group, signal_name};
pub use crate::watched::{lines_of, Watched};

/// The signal that stopped the launcher (SIGINT, SIGTERM, SIGHUP), 0 while none did.
static INTERRUPT: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_interrupt(sig: libc::c_int) {
    INTERRUPT.store(sig, Ordering::Relaxed);
}

/// The environment variable that asks a participant for its `failure {json}` line.
pub const FAILURE_ENV: &str = "SPACEHIL_REPORT_FAILURE";

/// Tells the launcher why this participant failed, typed: a `failure {json}` line on
/// stderr, when a launcher asked for one ([`FAILURE_ENV`]); the launcher keeps it from
/// the lines it shows.
pub fn report_failure(e: &RunError) {
    if std::env::var_os(FAILURE_ENV).is_some() {
        eprintln!("failure {}", e.to_json());
    }
}

/// Ctrl-C, SIGTERM and SIGHUP stop the run in order (the children, in their own process
/// groups, do not see the terminal's Ctrl-C themselves).
pub fn catch_interrupts() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::signal(sig, on_interrupt as *const () as libc::sighandler_t);
        }
    }
}

/// The signal that interrupted the launcher, if one did.
pub fn interrupted() -> Option<i32> {
    match INTERRUPT.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// Sets up `cmd` as a participant of a run: its own process group, killed with its
/// launcher, the run's secret in [`SECRET_ENV`], stdin closed.
pub fn participant(cmd: &mut Command, secret: &RunSecret) {
    // SAFETY: getpid(2) has no preconditions.
    let launcher = unsafe { libc::getpid() };
    cmd.env(SECRET_ENV, secret.to_hex())
        .env(FAILURE_ENV, "1")
        .stdin(Stdio::null())
        .process_group(0);
    // SAFETY: only async-signal-safe calls between fork and exec (prctl, getppid).
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher died before the prctl: no signal will come.
            if libc::getppid() != launcher {
                return Err(std::io::Error::other("the launcher is gone"));
            }
            Ok(())
        });
    }
}

/// A flight software given as a command line (`spacehil run --gnc-cmd`): run through
/// `sh -c` with `{run_id}` and `{scenario}` replaced, and both in its environment
/// (SPACEHIL_RUN_ID, SPACEHIL_SCENARIO) too.
pub fn flight_software(line: &str, run_id: &str, scenario: &Path) -> Command {
    let line = line
        .replace("{run_id}", run_id)
        .replace("{scenario}", &scenario.display().to_string());
    let mut c = Command::new("sh");
    c.arg("-c")
        .arg(line)
        .env("SPACEHIL_RUN_ID", run_id)
        .env("SPACEHIL_SCENARIO", scenario);
    c
}

/// Why a run failed, naming the participant that failed first. Evidence, strongest first:
/// killed by a signal nobody in the run sent; stopped (SIGSTOP, Ctrl-Z, a debugger) long
/// enough for its peers to give up; then what the plant (which every sample passes
/// through) said; then the first to fail.
/// A stop counts when it lasted at least `min_stop` (a shorter one is no fault).
pub fn blame(parts: &mut [Watched], min_stop: Duration) -> Option<RunError> {
    let mut killed: Vec<&Watched> = parts.iter().filter(|w| w.killed_by().is_some()).collect();
    killed.sort_by_key(|w| w.exited_at);
    if let Some(w) = killed.first() {
        let role = w.role;
        let first = w.killed_text().unwrap_or_default();
        // What the plant saw of it (the tick it got to), when the plant lived to say.
        let seen = parts
            .iter_mut()
            .find(|p| p.role == "plant" && p.role != role && !p.ok())
            .and_then(|p| {
                let words = p.last_words()?;
                plant_names(p, role).then_some(words)
            });
        let message = match seen {
            Some(l) => format!("{first}; {l}"),
            None => first,
        };
        return Some(RunError::new(FailureKind::Killed, Some(role), message));
    }
    let stopped_long = |w: &Watched| w.stopped_since.is_some() || w.stopped_for >= min_stop;
    let mut stopped: Vec<&Watched> = parts.iter().filter(|w| stopped_long(w)).collect();
    stopped.sort_by_key(|w| w.stopped_at);
    let any_failed = parts.iter().any(|w| !w.ok());
    if let (Some(w), true) = (stopped.first(), any_failed) {
        let (who, for_s) = (w.who(), w.stopped_for.as_secs_f64());
        let message = if w.running() || w.stopped_since.is_some() {
            format!("{who} was stopped (SIGSTOP, Ctrl-Z or a debugger) and never resumed")
        } else {
            format!(
                "{who} was stopped (SIGSTOP, Ctrl-Z or a debugger) for {for_s:.1} s, longer than its peers wait"
            )
        };
        return Some(RunError::new(FailureKind::Stopped, Some(w.role), message));
    }
    let plant_failed = parts
        .iter()
        .any(|w| w.role == "plant" && !w.ok() && !w.killed_by_launcher);
    if plant_failed {
        let plant = parts.iter_mut().find(|w| w.role == "plant")?;
        let words = plant
            .last_words()
            .unwrap_or_else(|| format!("{} ended with {}", plant.who(), plant.describe_status()));
        let said = plant.failure.clone();
        let plant_view = match said {
            Some(e) => RunError {
                message: words.clone(),
                ..e
            },
            None => RunError::new(FailureKind::Died, Some("plant"), words.clone()),
        };
        // A peer that gave up with a reason of its own says more than "it died".
        let named = parts.iter_mut().find(|w| {
            w.role != "plant"
                && plant_view.role.as_deref() == Some(w.role)
                && w.status.is_some_and(|s| s.code().is_some_and(|c| c != 0))
        });
        if let Some(w) = named {
            if let Some(own) = w.last_words() {
                let kind = w.failure.as_ref().map_or(FailureKind::Failed, |e| e.kind);
                let message = format!("{own} (the plant reported: {words})");
                return Some(RunError::new(kind, Some(w.role), message));
            }
        }
        return Some(plant_view);
    }
    let mut failed: Vec<&mut Watched> = parts.iter_mut().filter(|w| !w.ok()).collect();
    failed.sort_by_key(|w| (w.killed_by_launcher, w.exited_at));
    let w = failed.into_iter().next()?;
    let status = w.describe_status();
    let who = w.who();
    let words = w.last_words();
    Some(match (words, w.failure.clone()) {
        (Some(l), Some(e)) => RunError { message: l, ..e },
        (Some(l), None) => RunError::new(FailureKind::Failed, Some(w.role), l),
        (None, _) => RunError::new(
            FailureKind::Died,
            Some(w.role),
            format!("{who} ended with {status} and printed nothing"),
        ),
    })
}

/// Whether the plant's failure names the participant `role`.
fn plant_names(plant: &Watched, role: &str) -> bool {
    plant
        .failure
        .as_ref()
        .is_some_and(|e| e.role.as_deref() == Some(role))
}

/// How often the launcher looks up which processes joined the run.
const LOOKUP_EVERY: Duration = Duration::from_millis(100);

/// Learns the processes that joined the run (a --gnc-cmd shell's child, say) from their
/// iceoryx2 nodes.
fn learn_joined(parts: &mut [Watched], run_id: &str, out: &mut Supervised) {
    for (role, pid) in spacehil_bridge::ipc::participants_of(run_id) {
        if let Some(w) = parts.iter_mut().find(|w| w.role == role) {
            w.joined_pid = Some(pid);
            if role == "recorder" {
                out.recorder_created_file = true;
            }
        }
    }
}

/// What [`supervise`] saw.
pub struct Supervised {
    pub summary: Option<RunSummary>,
    pub interrupted: Option<i32>,
    /// What the recorder printed on stdout (its `recorded {json}` line).
    pub recorder_lines: Vec<String>,
    /// Whether the recorder got as far as creating its file (it joined the run).
    pub recorder_created_file: bool,
}

/// Watches the participants until all have ended: shows progress, reads the plant's
/// summary, and stops those that do not follow a peer that ended. In startup (before the
/// first tick) a participant that fails ends the run at once: the others would only wait
/// out their startup bound.
fn supervise(
    parts: &mut [Watched],
    plant_out: &mpsc::Receiver<String>,
    peer_timeout: Duration,
    run_id: &str,
    progress: &mut dyn FnMut(u64, u64),
    tell_recorder: &dyn Fn(&str),
) -> Supervised {
    let mut out = Supervised {
        summary: None,
        interrupted: None,
        recorder_lines: Vec::new(),
        recorder_created_file: false,
    };
    let recorder_out = parts
        .iter_mut()
        .find(|w| w.role == "recorder")
        .and_then(|w| w.child.stdout.take())
        .map(lines_of);
    let mut last_lookup = Instant::now() - LOOKUP_EVERY;
    let mut ticking = false;
    let mut first_exit: Option<Instant> = None;
    let mut told = false;
    let follow_bound = peer_timeout + Duration::from_secs(2);
    let startup_grace = Duration::from_millis(300);
    loop {
        for line in plant_out.try_iter() {
            if let Some(rest) = line.strip_prefix("progress ") {
                if !ticking {
                    ticking = true;
                    learn_joined(parts, run_id, &mut out);
                    // Who answered Hello (a --gnc-cmd shell's child, say), once.
                    let joined: Vec<String> = parts
                        .iter()
                        .filter(|w| w.role != "plant")
                        .map(|w| format!("{} pid {}", w.role, w.pid()))
                        .collect();
                    eprintln!("  ticking; joined: {}", joined.join(", "));
                }
                let mut it = rest
                    .split_whitespace()
                    .filter_map(|x| x.parse::<u64>().ok());
                if let (Some(k), Some(n)) = (it.next(), it.next()) {
                    progress(k, n);
                }
            } else if let Some(rest) = line.strip_prefix("summary ") {
                out.summary = parse_summary(rest);
            }
        }
        if parts.iter().any(|w| w.joined_pid.is_none()) && last_lookup.elapsed() > LOOKUP_EVERY {
            last_lookup = Instant::now();
            learn_joined(parts, run_id, &mut out);
        }
        for w in parts.iter_mut() {
            w.poll();
        }
        if out.interrupted.is_none() {
            if let Some(sig) = interrupted() {
                out.interrupted = Some(sig);
                // The plant first: the flight software and the recorder notice it is gone
                // and end (the recorder closes the log with what it has).
                if let Some(p) = parts.iter_mut().find(|w| w.role == "plant") {
                    p.kill(&format!("stopped by {}", signal_name(sig)));
                }
                tell_recorder(&format!("interrupted by {}", signal_name(sig)));
                told = true;
                first_exit.get_or_insert(Instant::now());
            }
        }
        if parts.iter().all(|w| !w.running()) {
            break;
        }
        if parts.iter().any(|w| !w.running()) {
            first_exit.get_or_insert(Instant::now());
        }
        let failed_now = parts.iter().any(|w| !w.running() && !w.ok());
        // The recorder hears first who failed, as the launcher saw it: it may next see
        // only the plant go (stopped by the launcher) and must not blame it.
        if failed_now && !told {
            told = true;
            if let Some(verdict) = first_failure(parts) {
                tell_recorder(&verdict);
            }
        }
        end_what_cannot_finish(parts, failed_now);
        if let Some(t) = first_exit {
            let bound = if failed_now && !ticking {
                startup_grace
            } else if failed_now {
                FAILED_BOUND
            } else {
                follow_bound
            };
            // The recorder gets a little longer: once it has Hello it closes the log with
            // why the run ended, as soon as it sees the plant gone.
            let recorder_bound = if failed_now && ticking {
                bound
            } else {
                bound.max(startup_grace * 5).min(follow_bound)
            };
            let elapsed = t.elapsed();
            for w in parts.iter_mut() {
                let b = if w.role == "recorder" {
                    recorder_bound
                } else {
                    bound
                };
                if elapsed > b && w.terminated_at.is_none() {
                    w.terminate("stopped by the launcher (it did not end after its peers)");
                }
                if w.terminated_at.is_some_and(|t| t.elapsed() > TERM_GRACE) {
                    w.kill("killed by the launcher (it did not end on SIGTERM)");
                }
            }
            if parts.iter().all(|w| !w.running()) {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // Every participant has exited: their streams end once the reader threads have passed
    // on what was left in the pipes (on a busy machine that can take a while; a stream
    // still held open by a process they left behind is given up after the bound).
    let deadline = Instant::now() + DRAIN_BOUND;
    for line in drain(plant_out, deadline) {
        if let Some(rest) = line.strip_prefix("summary ") {
            out.summary = parse_summary(rest);
        }
    }
    if let Some(rx) = recorder_out {
        out.recorder_lines = drain(&rx, deadline);
    }
    out
}

/// Ends at once the participants that cannot finish anything: one that a peer named as
/// dead, stalled or stopped, and one still stopped (SIGSTOP) once a peer gave up or the
/// plant is gone (rather than wait out the bound).
fn end_what_cannot_finish(parts: &mut [Watched], failed_now: bool) {
    let named: Vec<&'static str> = parts
        .iter()
        .filter(|w| !w.running() && !w.ok())
        .filter_map(|w| {
            let role = w.failure.as_ref()?.role.as_deref()?;
            ["plant", "gnc", "recorder"]
                .into_iter()
                .find(|r| *r == role && *r != w.role)
        })
        .collect();
    for role in named {
        if let Some(w) = parts.iter_mut().find(|w| w.role == role && w.running()) {
            w.kill("stopped by the launcher (a peer named it as failed)");
        }
    }
    let plant_gone = parts.iter().any(|w| w.role == "plant" && !w.running());
    if plant_gone || failed_now {
        for w in parts.iter_mut().filter(|w| w.running()) {
            if w.stopped_longer_than(Duration::from_millis(200)) {
                w.kill(
                    "stopped by the launcher (it was stopped by a signal after the plant ended)",
                );
            }
        }
    }
}

/// The first participant that failed, as the launcher sees it now: killed by a signal
/// (with its pid and the signal), or how it ended and what it said.
fn first_failure(parts: &mut [Watched]) -> Option<String> {
    let mut failed: Vec<&mut Watched> = parts
        .iter_mut()
        .filter(|w| !w.running() && !w.ok() && !w.killed_by_launcher)
        .collect();
    failed.sort_by_key(|w| w.exited_at);
    let w = failed.into_iter().next()?;
    if let Some(t) = w.killed_text() {
        return Some(t);
    }
    let status = w.describe_status();
    let who = w.who();
    Some(match w.failure.as_ref() {
        Some(e) => e.message.clone(),
        None => format!("{who} ended with {status}"),
    })
}

/// How long the others may take to end once a participant failed mid-run (the recorder
/// closes its log on the plant's End in a few ms), before SIGTERM; and how long after
/// SIGTERM before SIGKILL. Together within the 1.5 s stop bound of a named failure.
const FAILED_BOUND: Duration = Duration::from_millis(900);
const TERM_GRACE: Duration = Duration::from_millis(300);

/// How long the launcher waits for the last lines of participants that have exited.
const DRAIN_BOUND: Duration = Duration::from_secs(5);

/// The lines left in `rx` until its stream ends, or until `deadline`.
fn drain(rx: &mpsc::Receiver<String>, deadline: Instant) -> Vec<String> {
    let mut lines = Vec::new();
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(l) => lines.push(l),
            Err(_) => break,
        }
    }
    lines
}

/// The plant's `summary {json}` line, typed. The plant is this same binary, so a line that
/// does not parse is a bug: it is said, not hidden.
fn parse_summary(json: &str) -> Option<RunSummary> {
    match serde_json::from_str(json) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("spacehil: the plant's summary line did not parse ({e}); no summary");
            None
        }
    }
}

/// A run's processes under watch: spawned as participants (own process group, killed with
/// the launcher, the run's secret in their environment), watched until all have ended, and,
/// when the run failed, the one that failed first named.
pub struct Supervisor {
    run_id: String,
    secret: RunSecret,
    peer_timeout: Duration,
    parts: Vec<Watched>,
    /// The plant's stdout: `progress K N` lines and its `summary {json}`.
    plant_out: Option<mpsc::Receiver<String>>,
    /// The recorder's stdin, when it logs the flight software's console.
    recorder_stdin: Option<std::process::ChildStdin>,
    console_to_recorder: bool,
    console: Option<Console>,
}

impl Supervisor {
    /// A supervisor of run `run_id`, whose participants call a peer lost after
    /// `peer_timeout`. Ctrl-C, SIGTERM and SIGHUP stop the run in order from now on.
    pub fn new(run_id: &str, secret: RunSecret, peer_timeout: Duration) -> Self {
        catch_interrupts();
        Self {
            run_id: run_id.to_string(),
            secret,
            peer_timeout,
            parts: Vec::new(),
            plant_out: None,
            recorder_stdin: None,
            console_to_recorder: false,
            console: None,
        }
    }

    /// The recorder started from now on gets the flight software's console on its stdin
    /// (`spacehil recorder --console-stdin`).
    pub fn console_to_recorder(&mut self) {
        self.console_to_recorder = true;
    }

    /// Starts `cmd` as the participant `role` ("plant", "gnc" or "recorder"; stdout and
    /// stderr as `cmd` sets them, the plant's piped). If it cannot start, the participants
    /// already started are stopped and the error names `what` failed to start.
    pub fn spawn(&mut self, role: &'static str, what: &str, cmd: Command) -> Result<(), RunError> {
        self.spawn_keeping(role, what, cmd, None)
    }

    /// Starts the participant `role` as [`Supervisor::spawn`] does, its console (stdout and
    /// stderr, both piped) kept as `console` says, and copied to the recorder when it
    /// takes it.
    pub fn spawn_keeping(
        &mut self,
        role: &'static str,
        what: &str,
        mut cmd: Command,
        console: Option<ConsoleOptions>,
    ) -> Result<(), RunError> {
        let shell = cmd.get_program() == "sh";
        participant(&mut cmd, &self.secret);
        if role == "recorder" && self.console_to_recorder {
            cmd.stdin(Stdio::piped());
        }
        if console.is_some() {
            cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        }
        match cmd.spawn() {
            Ok(mut child) => {
                if role == "plant" {
                    self.plant_out = child.stdout.take().map(lines_of);
                }
                if role == "recorder" {
                    self.recorder_stdin = child.stdin.take();
                }
                let mut watched = match console {
                    Some(opts) => {
                        let to_recorder = self.recorder_stdin.take();
                        let (c, stderr) = Console::start(&mut child, opts, to_recorder);
                        self.console = Some(c);
                        Watched::with_stderr(role, child, Some(stderr))
                    }
                    None => Watched::new(role, child),
                };
                watched.shell = shell;
                self.parts.push(watched);
                Ok(())
            }
            Err(e) => {
                for w in self.parts.iter_mut() {
                    w.kill("stopped by the launcher");
                }
                Err(RunError::new(
                    FailureKind::Infrastructure,
                    Some(role),
                    format!("cannot start the {what}: {e}"),
                ))
            }
        }
    }

    /// `plant pid P, gnc pid G, recorder pid R`, in that order.
    pub fn pids(&self) -> String {
        let order = |w: &&Watched| {
            ["plant", "gnc", "recorder"]
                .iter()
                .position(|r| *r == w.role)
        };
        let mut shown: Vec<&Watched> = self.parts.iter().collect();
        shown.sort_by_key(order);
        let pids: Vec<String> = shown
            .iter()
            .map(|w| format!("{} pid {}", w.role, w.child.id()))
            .collect();
        pids.join(", ")
    }

    /// Watches until every participant has ended, reporting the plant's progress.
    pub fn watch(&mut self, progress: &mut dyn FnMut(u64, u64)) -> Supervised {
        let plant_out = self.plant_out.take().unwrap_or_else(|| mpsc::channel().1);
        let console = self.console.as_ref();
        supervise(
            &mut self.parts,
            &plant_out,
            self.peer_timeout,
            &self.run_id,
            progress,
            &|verdict| {
                if let Some(c) = console {
                    c.tell_recorder(verdict);
                }
            },
        )
    }

    /// The participant `role`, if started.
    pub fn part(&mut self, role: &str) -> Option<&mut Watched> {
        self.parts.iter_mut().find(|w| w.role == role)
    }

    /// Whether every participant exited 0.
    pub fn all_ok(&mut self) -> bool {
        self.parts.iter_mut().all(|w| w.ok())
    }

    /// What became of the kept console, once its streams ended (at most `bound` after the
    /// participants did).
    pub fn console_report(&mut self, bound: Duration) -> Option<ConsoleReport> {
        self.console.take()?.finish(bound)
    }

    /// Who failed first, and why, after [`Supervisor::watch`].
    pub fn blame(&mut self) -> Option<RunError> {
        blame(&mut self.parts, self.peer_timeout / 2)
    }
}
