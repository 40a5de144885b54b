//! Bridge errors: one line each, naming the peer where there is one.

use std::fmt;

/// A participant as seen by the other side.
#[derive(Clone, Debug, PartialEq)]
pub struct Peer {
    pub role: &'static str,
    pub pid: u32,
    /// Last tick received from (or sent to) it.
    pub last_tick: u64,
}

impl fmt::Display for Peer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} (pid {}, last tick {})",
            self.role, self.pid, self.last_tick
        )
    }
}

/// A process that tried to take part in a run without the right to: ignored, and named.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Intruder {
    /// Its process (the publisher's, as iceoryx2 knows it; 0 if it was already gone).
    pub pid: u32,
    pub what: Intrusion,
}

/// What an [`Intruder`] tried.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Intrusion {
    /// It answered Hello with a Ready not sealed with the run's secret, as this role.
    UnsealedReady(&'static str),
    /// It sent a command, not from the flight software that joined.
    ForeignCommand,
}

impl fmt::Display for Intruder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.what {
            Intrusion::UnsealedReady(role) => write!(
                f,
                "process {} answered as {role} without this run's secret: ignored",
                self.pid
            ),
            Intrusion::ForeignCommand => write!(
                f,
                "process {} sent a command, not the flight software that joined: dropped",
                self.pid
            ),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum BridgeError {
    /// iceoryx2 refused something.
    Ipc(String),
    /// The peer process is gone.
    PeerDied(Peer),
    /// The peer is alive but did not answer in time.
    Stalled { peer: Peer, waited_ms: u64 },
    /// The peer is stopped (SIGSTOP, Ctrl-Z, a debugger) and did not answer in time.
    Frozen { peer: Peer, waited_ms: u64 },
    /// A process that is not part of the run tried to take part, or holds its services.
    Intruder(String),
    /// The run id's role is taken by a live process.
    RunIdInUse {
        run_id: String,
        role: String,
        pid: u32,
    },
    /// Nobody answered the handshake.
    NoPeer { role: &'static str, waited_ms: u64 },
    /// Interface version or layout mismatch at the handshake.
    Mismatch(String),
    /// A message that failed the interface's checks (magic, version, kind, run, layout).
    Rejected(spacehil_interface::check::Rejected),
    /// A lossless receiver (the recorder) did not drain its buffer in time.
    NotDraining { topic: String, waited_ms: u64 },
}

impl fmt::Display for BridgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BridgeError::Ipc(m) => write!(f, "iceoryx2: {m}"),
            BridgeError::PeerDied(p) => write!(f, "peer {p} died"),
            BridgeError::Stalled { peer, waited_ms } => {
                write!(f, "peer {peer} stalled: no answer for {waited_ms} ms")
            }
            BridgeError::Frozen { peer, waited_ms } => write!(
                f,
                "peer {peer} is stopped (SIGSTOP, Ctrl-Z or a debugger): no answer for {waited_ms} ms"
            ),
            BridgeError::Intruder(m) => write!(f, "intruder: {m}"),
            BridgeError::RunIdInUse { run_id, role, pid } => write!(
                f,
                "run id \"{run_id}\" is in use: its {role} is process {pid}, still alive \
                 (choose another --run-id, or end that run)"
            ),
            BridgeError::NoPeer { role, waited_ms } => write!(
                f,
                "no {role} joined the run within {waited_ms} ms (is it running with the same --run-id?)"
            ),
            BridgeError::Mismatch(m) => write!(f, "interface mismatch: {m}"),
            BridgeError::Rejected(r) => write!(f, "interface mismatch: {r}"),
            BridgeError::NotDraining { topic, waited_ms } => write!(
                f,
                "recorder stopped draining \"{topic}\": its buffer stayed full for {waited_ms} ms"
            ),
        }
    }
}

impl BridgeError {
    /// The role of the participant this error blames, if it names one.
    pub fn blamed_role(&self) -> Option<&str> {
        match self {
            BridgeError::PeerDied(p)
            | BridgeError::Stalled { peer: p, .. }
            | BridgeError::Frozen { peer: p, .. } => Some(p.role),
            BridgeError::NoPeer { role, .. } => Some(role),
            BridgeError::NotDraining { .. } => Some("recorder"),
            _ => None,
        }
    }
}

impl std::error::Error for BridgeError {}
