//! What both ends of a run agree on before any port is made: the topics' buffer depths,
//! and the check of the plant's Hello that the flight software and the recorder make.

use spacehil_interface::{Hello, HELLO_AUTHENTICATED};
use std::time::Duration;

use crate::auth::{verify, RunSecret};
use crate::error::BridgeError;

/// Buffer sizes: commands and measurements are one per tick; Hello is kept for late joiners.
pub const CMD_BUFFER: usize = 16;
pub const TICK_BUFFER: usize = 16;

/// Subscriber buffer of the recorder's topics.
pub const RECORDER_BUFFER: usize = 64;

/// Whether a Hello comes from a plant of this run: sealed with the secret this side holds,
/// or, without a secret, from an unauthenticated run.
pub fn check_hello_auth(secret: Option<&RunSecret>, hello: &Hello) -> Result<(), BridgeError> {
    match secret {
        None if hello.flags & HELLO_AUTHENTICATED != 0 => Err(BridgeError::Mismatch(format!(
            "the plant (pid {}) runs an authenticated run: this side needs the run's secret in \
             {} (the launcher sets it for --gnc-cmd; for a plant started by hand, export the \
             same value to both)",
            hello.pid,
            crate::auth::SECRET_ENV
        ))),
        Some(_) if !verify(secret, hello) => Err(BridgeError::Intruder(format!(
            "a Hello claiming to be the plant (pid {}) without this run's secret",
            hello.pid
        ))),
        _ => Ok(()),
    }
}

/// How long a handshake waits before it first says who it waits for, and then how often.
pub const WAITING_SAID_AFTER: Duration = Duration::from_secs(2);
pub const WAITING_SAID_EVERY: Duration = Duration::from_secs(5);

/// The line a waiting participant prints: who waits, for whom, in which run, how long left.
pub fn waiting_line(who: &str, for_whom: &str, run_id: &str, left: Duration) -> String {
    format!(
        "{who}: waiting for {for_whom} to join run {run_id} ({:.0} s left)",
        left.as_secs_f64().ceil()
    )
}
