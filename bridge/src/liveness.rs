//! Whether a peer process is alive, stopped or gone, as the operating system says
//! (`/proc/PID/stat`), and the error that names a silent peer accordingly.

use std::time::Duration;

use crate::error::{BridgeError, Peer};

/// What the operating system says of a process.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PidState {
    /// Gone, or a zombie.
    Gone,
    /// Stopped by a signal (SIGSTOP, Ctrl-Z) or a debugger.
    Stopped,
    /// Running or sleeping.
    Alive,
}

/// The state of process `pid` (from `/proc/PID/stat`). Allocates nothing: it is asked
/// on every blocking slice of a lockstep wait.
pub fn pid_state(pid: u32) -> PidState {
    use std::io::{Read, Write};
    if pid == 0 {
        return PidState::Gone;
    }
    let mut path = [0u8; 32];
    let len = {
        let mut w = &mut path[..];
        if write!(w, "/proc/{pid}/stat").is_err() {
            return PidState::Gone;
        }
        32 - w.len()
    };
    let Ok(path) = std::str::from_utf8(&path[..len]) else {
        return PidState::Gone;
    };
    // Paths this short are made C strings on the stack.
    let Ok(mut file) = std::fs::File::open(path) else {
        return PidState::Gone;
    };
    // "pid (comm) S ...": the state follows the last ')', within the first bytes (comm is
    // at most 15 of them; no later field holds a ')').
    let mut stat = [0u8; 256];
    let Ok(n) = file.read(&mut stat) else {
        return PidState::Gone;
    };
    let stat = &stat[..n];
    let state = stat
        .iter()
        .rposition(|&b| b == b')')
        .and_then(|i| stat[i + 1..].iter().find(|b| !b.is_ascii_whitespace()));
    match state {
        Some(b'Z') | Some(b'X') | None => PidState::Gone,
        Some(b'T') | Some(b't') => PidState::Stopped,
        _ => PidState::Alive,
    }
}

/// The state letter and CPU time (user + system, in clock ticks) of process `pid`, from
/// `/proc/PID/stat`; None if it is gone. Allocates nothing.
pub fn pid_cpu(pid: u32) -> Option<(u8, u64)> {
    use std::io::{Read, Write};
    if pid == 0 {
        return None;
    }
    let mut path = [0u8; 32];
    let len = {
        let mut w = &mut path[..];
        write!(w, "/proc/{pid}/stat").ok()?;
        32 - w.len()
    };
    let mut file = std::fs::File::open(std::str::from_utf8(&path[..len]).ok()?).ok()?;
    let mut stat = [0u8; 512];
    let n = file.read(&mut stat).ok()?;
    let stat = &stat[..n];
    let rest = &stat[stat.iter().rposition(|&b| b == b')')? + 1..];
    // After "(comm)": state, then fields 4..; utime and stime are fields 14 and 15.
    let mut fields = rest
        .split(|b| b.is_ascii_whitespace())
        .filter(|f| !f.is_empty());
    let state = *fields.next()?.first()?;
    let number = |f: &[u8]| -> Option<u64> { std::str::from_utf8(f).ok()?.parse().ok() };
    let mut fields = fields.skip(10);
    let utime = number(fields.next()?)?;
    let stime = number(fields.next()?)?;
    Some((state, utime + stime))
}

/// Whether a silent peer is still at work: it used CPU time since the last look, or it
/// is runnable (waiting for a core on a busy machine). A lockstep wait on such a peer is
/// slow, not stalled.
#[derive(Debug)]
pub struct Progress {
    pid: u32,
    cpu: Option<u64>,
}

impl Progress {
    pub fn new(pid: u32) -> Self {
        Self { pid, cpu: None }
    }

    /// Whether the peer is at work since the last call (the first call can only tell
    /// from its state). A stopped or gone peer never is.
    pub fn at_work(&mut self) -> bool {
        let Some((state, cpu)) = pid_cpu(self.pid) else {
            return false;
        };
        let used = self.cpu.is_some_and(|before| cpu > before);
        self.cpu = Some(cpu);
        match state {
            b'T' | b't' | b'Z' | b'X' => false,
            b'R' => true,
            _ => used,
        }
    }

    /// Whether a lockstep wait that found the peer silent for `silent_for` (its stall
    /// bound `bound`) should wait another bound: the peer is at work, or this is the first
    /// look (which only takes the baseline), and the patience is not spent.
    pub fn bear_with(&mut self, silent_for: Duration, bound: Duration) -> bool {
        let first = self.cpu.is_none();
        let at_work = self.at_work();
        (first || at_work) && silent_for < bound * PATIENCE
    }
}

/// How long a lockstep wait bears with a peer at work before it counts as stalled anyway:
/// this many stall bounds.
pub const PATIENCE: u32 = 60;

/// Whether process `pid` is alive (not gone, not a zombie; perhaps stopped).
pub fn pid_alive(pid: u32) -> bool {
    pid_state(pid) != PidState::Gone
}

/// The error for a peer that did not answer within `waited`: stopped (by a signal or a
/// debugger) or merely silent.
pub fn silent_peer(peer: &Peer, waited: Duration) -> BridgeError {
    let waited_ms = waited.as_millis() as u64;
    match pid_state(peer.pid) {
        PidState::Gone => BridgeError::PeerDied(peer.clone()),
        PidState::Stopped => BridgeError::Frozen {
            peer: peer.clone(),
            waited_ms,
        },
        PidState::Alive => BridgeError::Stalled {
            peer: peer.clone(),
            waited_ms,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_tells_a_busy_peer_from_a_sleeping_one() {
        let mut busy = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .unwrap();
        let mut sleeping = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let (mut b, mut s) = (Progress::new(busy.id()), Progress::new(sleeping.id()));
        b.at_work();
        s.at_work();
        std::thread::sleep(Duration::from_millis(300));
        assert!(b.at_work(), "a spinning peer is at work");
        assert!(!s.at_work(), "a sleeping one is not");
        assert!(pid_cpu(busy.id()).unwrap().1 > 0);
        for c in [&mut busy, &mut sleeping] {
            c.kill().unwrap();
            c.wait().unwrap();
        }
        assert!(!b.at_work(), "nor a gone one");
    }

    #[test]
    fn pid_state_reads_proc() {
        assert_eq!(pid_state(std::process::id()), PidState::Alive);
        assert_eq!(pid_state(0), PidState::Gone);
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let pid = child.id();
        assert_eq!(pid_state(pid), PidState::Alive);
        // SAFETY: kill(2) on our own child; no memory is touched.
        unsafe { libc::kill(pid as i32, libc::SIGSTOP) };
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(pid_state(pid), PidState::Stopped);
        child.kill().unwrap();
        child.wait().unwrap();
        assert_eq!(pid_state(pid), PidState::Gone);
    }
}
