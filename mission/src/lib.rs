//! The task's truth metrics, one definition for the plant, the flight software, the
//! recorder and the campaign: the desired end-effector pose ([`CaptureTask`]), its error
//! split as in Fig. 4 of *Design of a versatile space manipulator functional engineering
//! simulator for IOS* ([`PoseError`]), Eq. 7 ([`SettleTracker`]) and the run's statistics
//! ([`RunStats`], observed on the Truth stream, with the capture phase's [`GraspStats`])
//! and summary ([`RunSummary`], serde), and why a run failed ([`RunError`]). Knows
//! nothing of IPC or files.

mod capture;
mod grasp;
pub mod junit;
mod outcome;
mod pose_error;
mod settle;
mod stats;
mod summary;
pub mod verdict;

pub use capture::CaptureTask;
pub use grasp::{GraspStats, GraspSummary, GRASP_CONFIRM_S};
pub use outcome::{FailureKind, RunError};
pub use pose_error::PoseError;
pub use settle::SettleTracker;
pub use stats::RunStats;
pub use summary::{
    ContactPairSummary, ContactSummary, FaultReport, FinalError, FlexOffset, FlexSummary,
    IntegrationSummary, Latencies, ReferenceError, RunSummary, TimingSummary, SERIES_PERIOD_NS,
};
