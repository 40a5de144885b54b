//! spacehil's runtime: the lockstep loop that drives the plant over a port
//! ([`lockstep::run_node`]: handshake, publish, take the tick's command, step, End).
//! The [`supervisor::Supervisor`] launches a run's processes, watches them and names the one
//! that failed. Statistics come from `spacehil-mission`, transports from `spacehil-bridge`.

pub mod lockstep;
pub mod supervisor;

pub use lockstep::{run_node, BadCommandPolicy, Failure, NodeOptions};
