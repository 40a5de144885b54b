//! Flight software as the plant sees it, whatever carries the messages.

use crate::messages::{Command, Hello, Measurement, Telemetry};

/// Flight software as the plant sees it: answers Hello, turns measurements into commands.
pub trait Controller {
    /// Called once with the plant's Hello; an error refuses the run.
    fn on_hello(&mut self, hello: &Hello) -> Result<(), String>;
    /// One cycle: fill `cmd`'s payload (its header is set by the caller).
    fn on_measurement(&mut self, m: &Measurement, cmd: &mut Command);
    /// Telemetry of the last cycle, published with every command (none by default).
    fn telemetry(&self) -> Option<&Telemetry> {
        None
    }
}
