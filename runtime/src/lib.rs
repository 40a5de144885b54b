//! spacehil's runtime: the lockstep loop that drives the plant over a port
//! ([`lockstep::run_node`]: handshake, publish, take the tick's command, step, End).
//! [`in_process::run_in_process`] runs plant, flight software and recorder in one process.
//! The [`supervisor::Supervisor`] launches a run's processes, watches them and names the one
//! that failed, as a typed `RunError`; [`failure`] gives the transport's errors their kind.
//! Statistics come from `spacehil-mission`, transports from `spacehil-bridge`.

mod console;
pub mod failure;
pub mod in_process;
pub mod lockstep;
pub mod output;
mod process;
pub mod run_id;
pub mod supervisor;
pub mod timing;
mod watched;

pub use failure::run_error;
pub use in_process::{run_in_process, InProcessOutcome};
pub use lockstep::{run_node, BadCommandPolicy, Failure, NodeOptions};
pub use run_id::fresh_run_id;
