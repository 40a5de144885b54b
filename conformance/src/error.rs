//! Why a conformance battery or a replay could not be carried out (a failed check is a
//! verdict, not an error).

use std::fmt;

use spacehil_mission::RunError;
use spacehil_recorder::LogError;

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// The scenario cannot make a run.
    Scenario(String),
    /// The log could not be read, or its inputs extracted.
    Log(LogError),
    /// The machine refused: a process start, shared memory, a scratch folder.
    Setup(String),
    /// The run (or the replay) failed.
    Run(RunError),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Scenario(m) | Error::Setup(m) => f.write_str(m),
            Error::Log(e) => write!(f, "{e}"),
            Error::Run(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<LogError> for Error {
    fn from(e: LogError) -> Self {
        Error::Log(e)
    }
}

impl From<RunError> for Error {
    fn from(e: RunError) -> Self {
        Error::Run(e)
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Setup(e.to_string())
    }
}
