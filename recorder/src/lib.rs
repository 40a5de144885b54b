//! The recorder: MCAP logs of runs (every interface message as CDR, plus Foxglove's
//! frame transforms and scene), reading them back, and what replay needs.

pub mod in_process;
pub mod json;
pub use spacehil_live as live;
mod error;
mod metadata;
pub mod node;
pub mod reader;
pub mod recorded;
pub mod scene;
pub mod schema;
mod sinks;
pub mod story;
pub mod table;
pub mod writer;

pub use error::{LogError, RecordError};
pub use reader::Log;
pub use writer::{LogOptions, LogSummary, LogWriter};
