//! spacehil's runtime: the lockstep loop that drives the plant over a port
//! ([`lockstep::run_node`]: handshake, publish, take the tick's command, step, End).
//! [`in_process::run_in_process`] runs plant, flight software and recorder in one process.
//! The [`supervisor::Supervisor`] launches a run's processes, watches them and names the one
//! that failed. Statistics come from `spacehil-mission`, transports from `spacehil-bridge`.

pub mod in_process;
pub mod lockstep;
pub mod run_id;
pub mod supervisor;
mod watched;

pub use in_process::{run_in_process, InProcessOutcome};
pub use lockstep::{run_node, BadCommandPolicy, Failure, NodeOptions};
pub use run_id::fresh_run_id;
