//! The recorder's errors: recording a run ([`RecordError`]) and reading a log
//! ([`LogError`]). One line each, for people; the variant says what failed.

use std::fmt;
use std::path::PathBuf;

use spacehil_bridge::BridgeError;

/// Why a run could not be recorded.
#[derive(Clone, Debug, PartialEq)]
pub enum RecordError {
    /// The transport refused something (iceoryx2), or a peer broke the protocol.
    Transport(BridgeError),
    /// No plant published Hello within the startup bound.
    NoPlant { run_id: String, waited_ms: u64 },
    /// The plant's Hello did not check out (interface, run id, secret, recorder expected).
    Hello(String),
    /// The scene (the robot's meshes) could not be built.
    Scene(String),
    /// The live view could not start (its port is taken, say).
    Live(spacehil_live::LiveError),
    /// The log could not be made or written (the file system, MCAP).
    Write(String),
    /// The run ended before it could be recorded whole (in process: no Hello, no End).
    Incomplete(String),
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Transport(e) => write!(f, "{e}"),
            RecordError::NoPlant { run_id, waited_ms } => write!(
                f,
                "no plant published Hello on run {run_id} within {waited_ms} ms (is the plant \
                 running with --require-recorder?)"
            ),
            RecordError::Live(e) => write!(f, "{e}"),
            RecordError::Hello(m)
            | RecordError::Scene(m)
            | RecordError::Write(m)
            | RecordError::Incomplete(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RecordError {}

impl From<BridgeError> for RecordError {
    fn from(e: BridgeError) -> Self {
        RecordError::Transport(e)
    }
}

impl From<spacehil_live::LiveError> for RecordError {
    fn from(e: spacehil_live::LiveError) -> Self {
        RecordError::Live(e)
    }
}

impl From<mcap::McapError> for RecordError {
    fn from(e: mcap::McapError) -> Self {
        // The file system's own reason (no space left, a quota) says what to do.
        match &e {
            mcap::McapError::Io(io) => RecordError::Write(format!("writing the log: {io}")),
            _ => RecordError::Write(format!("MCAP: {e}")),
        }
    }
}

/// Why a log could not be read (or its inputs extracted).
#[derive(Clone, Debug, PartialEq)]
pub enum LogError {
    /// The file system refused: the file named, and why.
    Io { path: PathBuf, error: String },
    /// Not a spacehil log, or damaged beyond reading: what was expected.
    Malformed(String),
}

impl LogError {
    /// The same error, naming `path` (a malformed file's name before what is wrong).
    pub fn in_file(self, path: &std::path::Path) -> LogError {
        match self {
            LogError::Malformed(m) => LogError::Malformed(format!("{}: {m}", path.display())),
            io => io,
        }
    }

    pub(crate) fn io(path: &std::path::Path, e: std::io::Error) -> LogError {
        LogError::Io {
            path: path.to_path_buf(),
            error: e.to_string(),
        }
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LogError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            LogError::Malformed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for LogError {}
