//! spacehil's runtime: the lockstep loop that drives the plant over a port
//! ([`lockstep::run_node`]: handshake, publish, take the tick's command, step, End).
//! Statistics come from `spacehil-mission`, transports from `spacehil-bridge`.

pub mod lockstep;

pub use lockstep::{run_node, BadCommandPolicy, Failure, NodeOptions};
