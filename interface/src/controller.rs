//! Flight software as the plant sees it, whatever carries the messages.

use std::fmt;

use crate::messages::{Command, Hello, Measurement, Telemetry};

/// Why a flight software refuses a run (the plant's Hello does not fit it), for people:
/// `Err("needs 7 joints".into())`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refusal(pub String);

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Refusal {}

impl From<String> for Refusal {
    fn from(s: String) -> Self {
        Refusal(s)
    }
}

impl From<&str> for Refusal {
    fn from(s: &str) -> Self {
        Refusal(s.to_string())
    }
}

/// Flight software as the plant sees it: answers Hello, turns measurements into commands.
pub trait Controller {
    /// Called once with the plant's Hello; an error refuses the run.
    fn on_hello(&mut self, hello: &Hello) -> Result<(), Refusal>;
    /// One cycle: fill `cmd`'s payload (its header is set by the caller).
    fn on_measurement(&mut self, m: &Measurement, cmd: &mut Command);
    /// Telemetry of the last cycle, published with every command (none by default).
    fn telemetry(&self) -> Option<&Telemetry> {
        None
    }
}
