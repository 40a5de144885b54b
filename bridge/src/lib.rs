//! The transports of spacehil's flight-computer interface: the iceoryx2 shared-memory
//! transport, the in-process one and the two sides of the lockstep protocol over them
//! (ports), with authentication, liveness and reclaiming a dead run's resources. The
//! messages themselves are declared in `spacehil-interface`. Knows nothing of physics or
//! scenarios.

pub mod auth;
pub mod error;
mod gnc_port;
pub mod ipc;
pub mod liveness;
mod node;
pub mod ports;
pub mod reclaim;
mod session;
pub mod spin;
pub mod timing;

pub use error::{BridgeError, Intruder, Intrusion, Peer};
