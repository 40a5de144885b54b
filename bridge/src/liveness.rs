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
