//! spacehil's flight-computer interface: the message layouts exchanged between the plant
//! and the flight software (fixed capacity, `#[repr(C)]`, no pointers; mirrored in
//! `include/spacehil.h`), the iceoryx2 and in-process transports and the lockstep
//! protocol's checks. Knows nothing of physics or scenarios.

pub mod auth;
pub mod check;
pub mod error;
pub mod ipc;
pub mod liveness;
pub mod msg;
pub mod ports;
pub mod reclaim;

pub use error::{BridgeError, Peer};
