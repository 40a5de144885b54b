//! The plant's timing of each tick, for the recorder (`rec/timing`) when the log keeps it
//! (realtime runs, or `--log-timing`): between the plant and the recorder only, not part
//! of the flight-computer interface.

/// Tick `tick`'s timing on the plant's wall clock.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickTiming {
    pub tick: u64,
    /// From the Measurement's publish to its Command's arrival [ns]; [`NO_RESPONSE`] when
    /// none came by the deadline (realtime).
    pub response_ns: u64,
    /// Realtime: how late the bench clock woke for this tick [ns] (0 in lockstep).
    pub wake_late_ns: u64,
}

/// [`TickTiming::response_ns`] of a tick whose command did not come in time.
pub const NO_RESPONSE: u64 = u64::MAX;

// SAFETY: repr(C), three u64, no pointers: the same bytes mean the same in any process.
unsafe impl iceoryx2::prelude::ZeroCopySend for TickTiming {
    unsafe fn type_name() -> &'static str {
        "spacehil_TickTiming"
    }
}
