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

/// The state of process `pid` (from `/proc/PID/stat`).
pub fn pid_state(pid: u32) -> PidState {
    if pid == 0 {
        return PidState::Gone;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            // "pid (comm) S ...": the state follows the last ')'.
            let state = stat
                .rsplit(')')
                .next()
                .and_then(|r| r.trim_start().chars().next());
            match state {
                Some('Z') | Some('X') | None => PidState::Gone,
                Some('T') | Some('t') => PidState::Stopped,
                _ => PidState::Alive,
            }
        }
        Err(_) => PidState::Gone,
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
