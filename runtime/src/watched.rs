//! One participant of a run as the launcher watches it: its process, how it ended or
//! whether it is stopped, and its stderr (its last words name what went wrong).

use std::io::{BufRead, BufReader};
use std::os::unix::process::ExitStatusExt;
use std::process::{Child, ExitStatus};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use spacehil_bridge::ipc::{pid_state, PidState};
use spacehil_mission::RunError;

use crate::process::{kill_group, signal_name, terminate_group};

/// Lines of one of a child's output streams, read on a thread.
pub fn lines_of(stream: impl std::io::Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// One participant as the launcher watches it.
pub struct Watched {
    pub role: &'static str,
    pub child: Child,
    /// The process that joined the run, if it is not `child` (a `--gnc-cmd` shell's child).
    pub joined_pid: Option<u32>,
    pub status: Option<ExitStatus>,
    pub exited_at: Option<Instant>,
    /// When it (or the process that joined) was first seen stopped by a signal, and for
    /// how long it stayed so.
    pub stopped_at: Option<Instant>,
    pub stopped_for: Duration,
    /// Since when it has been stopped, while it is.
    pub(crate) stopped_since: Option<Instant>,
    /// Killed by the launcher (it did not follow its peers).
    pub killed_by_launcher: bool,
    /// When the launcher sent it SIGTERM.
    pub terminated_at: Option<Instant>,
    /// Started through `sh -c` (a `--gnc-cmd`): an exit status of 128 + N then says that
    /// the program it ran died of signal N.
    pub shell: bool,
    stderr: Option<mpsc::Receiver<String>>,
    pub stderr_lines: Vec<String>,
    /// Why it failed, as it said in its `failure {json}` line (spacehil's own participants
    /// print one, see [`crate::supervisor::report_failure`]).
    pub failure: Option<RunError>,
}

/// How many of a participant's last stderr lines the launcher keeps (at least).
const KEPT_LINES: usize = 1000;

/// What a participant's `failure {json}` line starts with.
pub(crate) const FAILURE_LINE: &str = "failure {";

impl Watched {
    pub fn new(role: &'static str, mut child: Child) -> Self {
        let stderr = child.stderr.take().map(lines_of);
        Self::with_stderr(role, child, stderr)
    }

    /// One whose stderr lines come from `stderr` (a reader that keeps its console).
    pub fn with_stderr(
        role: &'static str,
        child: Child,
        stderr: Option<mpsc::Receiver<String>>,
    ) -> Self {
        Self {
            role,
            child,
            joined_pid: None,
            status: None,
            exited_at: None,
            stopped_at: None,
            stopped_for: Duration::ZERO,
            stopped_since: None,
            killed_by_launcher: false,
            terminated_at: None,
            shell: false,
            stderr,
            stderr_lines: Vec::new(),
            failure: None,
        }
    }

    /// The pid that takes part in the run.
    pub fn pid(&self) -> u32 {
        self.joined_pid.unwrap_or(self.child.id())
    }

    /// Looks at the process once: exited? stopped?
    pub fn poll(&mut self) {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
                self.exited_at = Some(Instant::now());
            }
        }
        if let Some(rx) = &self.stderr {
            let lines: Vec<String> = rx.try_iter().collect();
            for l in lines {
                self.take_line(l);
            }
        }
        let stopped = self.status.is_none()
            && (pid_state(self.child.id()) == PidState::Stopped
                || pid_state(self.pid()) == PidState::Stopped);
        match (stopped, self.stopped_since) {
            (true, None) => {
                let now = Instant::now();
                self.stopped_since = Some(now);
                self.stopped_at.get_or_insert(now);
            }
            (false, Some(t)) => {
                self.stopped_for += t.elapsed();
                self.stopped_since = None;
            }
            _ => {}
        }
    }

    /// Whether it is stopped now and has been for longer than `d`.
    pub fn stopped_longer_than(&self, d: Duration) -> bool {
        self.stopped_since.is_some_and(|t| t.elapsed() > d)
    }

    pub fn running(&self) -> bool {
        self.status.is_none()
    }

    pub fn ok(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }

    /// Killed by a signal that the launcher did not send (for a shell, the signal its
    /// program died of, from the shell's exit status 128 + N).
    pub fn killed_by(&self) -> Option<i32> {
        if self.killed_by_launcher {
            return None;
        }
        let s = self.status?;
        s.signal().or_else(|| self.shell_said_signal())
    }

    /// The signal a shell's program died of, from the shell's exit status.
    fn shell_said_signal(&self) -> Option<i32> {
        let code = self.status?.code()?;
        (self.shell && (129..=128 + 64).contains(&code)).then_some(code - 128)
    }

    /// `gnc (pid 42) was killed by SIGSEGV (not by spacehil)`, when it was.
    pub fn killed_text(&self) -> Option<String> {
        let sig = self.killed_by()?;
        let name = signal_name(sig);
        if self.status.and_then(|s| s.signal()).is_some() {
            return Some(format!(
                "{} was killed by {name} (not by spacehil)",
                self.who()
            ));
        }
        // Its shell told: the program it ran died of `sig`.
        let shell = self.child.id();
        let who = match self.joined_pid {
            Some(p) if p != shell => self.who(),
            _ => format!("{} (the program its shell, pid {shell}, ran)", self.role),
        };
        Some(format!(
            "{who} was killed by {name} (not by spacehil; the shell exited with status {})",
            128 + sig
        ))
    }

    /// Asks it to end (SIGTERM to its process group), once; [`Watched::kill`] follows if it
    /// does not.
    pub fn terminate(&mut self, why: &str) {
        if self.running() && self.terminated_at.is_none() {
            terminate_group(&self.child);
            self.terminated_at = Some(Instant::now());
            self.killed_by_launcher = true;
            self.stderr_lines.push(format!("{}: {why}", self.role));
        }
    }

    pub fn kill(&mut self, why: &str) {
        if let Some(t) = self.stopped_since.take() {
            self.stopped_for += t.elapsed();
        }
        if self.running() {
            kill_group(&mut self.child);
            self.status = self.child.try_wait().ok().flatten();
            self.exited_at = Some(Instant::now());
            self.killed_by_launcher = true;
            self.stderr_lines.push(format!("{}: {why}", self.role));
        }
    }

    /// Its last non-empty line of stderr, without an `error: ` prefix.
    pub fn last_words(&mut self) -> Option<String> {
        let mut pending = Vec::new();
        if let Some(rx) = &self.stderr {
            // The reader thread may still hold the last lines of a process just gone: an
            // exited process's stream ends (EOF) once the reader has them all, which on a
            // busy machine can take a while; a running one gets a short look.
            let wait = if self.status.is_some() {
                Duration::from_secs(1)
            } else {
                Duration::from_millis(50)
            };
            let deadline = Instant::now() + wait;
            while Instant::now() < deadline {
                match rx.recv_timeout(Duration::from_millis(10)) {
                    Ok(l) => pending.push(l),
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
        }
        for l in pending {
            self.take_line(l);
        }
        self.stderr_lines
            .iter()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(|l| l.trim_start_matches("error: ").to_string())
    }

    /// One line of its stderr: its typed failure, or a line for people.
    fn take_line(&mut self, line: String) {
        // Who the plant still waits for at start is news to the person at the launcher.
        if self.role == "plant" && line.starts_with("plant: waiting for ") {
            eprintln!("  {line}");
        }
        if line.starts_with(FAILURE_LINE) {
            if let Ok(e) = serde_json::from_str(&line["failure ".len()..]) {
                self.failure = Some(e);
                return;
            }
        }
        // The last lines say what went wrong: a chatty stderr keeps its last thousand.
        if self.stderr_lines.len() >= 2 * KEPT_LINES {
            self.stderr_lines.drain(..KEPT_LINES);
        }
        self.stderr_lines.push(line);
    }

    /// How it ended, for people.
    pub fn describe_status(&self) -> String {
        match self.status {
            Some(s) => match (s.code(), s.signal()) {
                (Some(c), _) => format!("exit code {c}"),
                (None, Some(sig)) => format!("killed by {}", signal_name(sig)),
                _ => "ended".into(),
            },
            None => "still running".into(),
        }
    }

    /// `role (pid N)`, with the shell that started it where that is another process.
    pub fn who(&self) -> String {
        match self.joined_pid {
            Some(p) if p != self.child.id() => format!(
                "{} (pid {p}, started by pid {})",
                self.role,
                self.child.id()
            ),
            _ => format!("{} (pid {})", self.role, self.child.id()),
        }
    }
}
