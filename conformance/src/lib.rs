//! Is a flight software fit for a HIL run, and does a run reproduce its log.
//!
//! - [`Battery`]: the checks a flight team runs on its binary before it trusts a HIL
//!   result. The plant runs in this process behind a probing port ([`probe`]: real
//!   iceoryx2 shared memory, the run's secret), the binary as its flight software; each
//!   check flies it once or more ([`flight`]), some with a fault injected, and gives a
//!   verdict with its reason ([`Check`]); [`junit`] writes them for CI systems.
//! - [`replay`]: a log as a regression test, against a flight software (the logged
//!   measurements in, its commands compared) or against the plant (the logged commands
//!   in, its truth and measurements compared).
//!
//! Plain functions over the scenario and the log; what to print is the caller's.

mod checks;
mod error;
pub mod flight;
pub mod junit;
pub mod probe;
pub mod replay;
mod scratch;

pub use checks::{Battery, Check, Report, ResponseTimes};
pub use error::Error;
pub use scratch::Scratch;
