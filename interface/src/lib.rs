//! spacehil's flight-computer interface, declared once: every message (`#[repr(C)]`,
//! `bytemuck::Pod`) with its field table, the layouts and their hash, the log schemas'
//! facts, the generated C header (`include/spacehil.h`), Python module and F´ types, the protocol
//! checks a receiver makes and the stream digest. Knows nothing of transports, physics or files; the
//! `iceoryx2` feature adds `ZeroCopySend` to every message.

pub mod c_header;
pub mod check;
pub mod controller;
mod declare;
pub mod digest;
pub mod fpp;
pub mod layout;
pub mod messages;
pub mod py_module;

pub use controller::{Controller, Refusal};
pub use declare::{CEnum, Elem, Field, LogChannel, Message, MessageInfo, Prim};
pub use digest::{bytes_of, digest, digest_message, fnv1a, DIGEST_START};
pub use layout::{layout_hash, layouts, Layout, LOGGED, MESSAGES};
pub use messages::*;
