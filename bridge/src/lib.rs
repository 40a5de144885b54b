//! spacehil's flight-computer interface: the message layouts exchanged between the plant
//! and the flight software. Fixed capacity, `#[repr(C)]`, no pointers, so that they can
//! cross a process boundary as they are. (Transports and the lockstep protocol come with
//! the bridge issue.)

pub mod msg;
