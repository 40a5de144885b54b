//! A whole run in this process: plant and our flight software in this thread over the
//! in-memory port and, with a log, a recorder thread behind a tee. The same loop and
//! messages as a run of processes, hence the same log.

use spacehil_bridge::ports::InProcessPort;
use spacehil_config::Scenario;
use spacehil_mission::{FailureKind, RunError, RunSummary};
use spacehil_plant::Plant;
use spacehil_recorder::in_process::{Kept, TeePort, ThreadLog};
use spacehil_recorder::{LogSummary, RecordError};

use crate::failure::record_error;
use crate::lockstep::{run_node, NodeOptions};

/// What an in-process run gave.
pub struct InProcessOutcome {
    pub summary: RunSummary,
    /// Why it stopped early, if it did (also in `summary.error`).
    pub error: Option<RunError>,
    /// The recorder thread's result, when logging.
    pub log: Option<Result<LogSummary, RecordError>>,
    /// Every message of the run, when asked to keep them.
    pub kept: Option<Kept>,
}

/// One run with plant and GNC in this thread and, with `log` or `keep`, a recorder thread
/// that writes the log and keeps the messages.
pub fn run_in_process(
    s: &Scenario,
    node_opts: &mut NodeOptions,
    log: Option<ThreadLog>,
    keep: bool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<InProcessOutcome, RunError> {
    let input = |e: String| RunError::new(FailureKind::Input, None, e);
    let mut plant = Plant::new(s).map_err(|e| input(e.to_string()))?;
    let controller = spacehil_gnc::Gnc::new(s).map_err(|e| input(format!("gnc: {e}")))?;
    let inner = InProcessPort::new(controller, &node_opts.run_id);
    let (result, teed) = if log.is_none() && !keep {
        let mut port = inner;
        (
            run_node(&mut plant, s, &mut port, node_opts, progress),
            None,
        )
    } else {
        // The same Hello as with a recorder process, so the same log.
        node_opts.require_recorder |= log.is_some();
        let (mut port, writer) = TeePort::new(inner, s, log, keep);
        let r = run_node(&mut plant, s, &mut port, node_opts, progress);
        drop(port);
        let w = writer.join().map_err(|_| {
            RunError::new(
                FailureKind::Failed,
                Some("recorder"),
                "the recorder thread panicked",
            )
        })?;
        (r, Some(w))
    };
    let (recorded, kept) = teed.map_or((None, None), |t| (t.log, t.kept));
    let (mut summary, mut error) = match result {
        Ok(summary) => (summary, None),
        Err(f) => (f.summary, Some(f.error)),
    };
    // A log that could not be written fails the run, and is why it failed: the plant then
    // only saw the recorder thread gone. A log cut short by the plant's own failure is not.
    let written = match &recorded {
        Some(Err(e)) if !matches!(e, RecordError::Incomplete(_)) => Some(e),
        _ => None,
    };
    if let Some(e) = written {
        let e = record_error(e).prefixed("recorder: ");
        summary.error = Some(e.clone());
        error = Some(e);
    }
    // The plant's statistics see no telemetry: the grasp the flight software detected is
    // the recorder's, or the kept telemetry's.
    if let Some(g) = summary.grasp.as_mut() {
        let logged = recorded.as_ref().and_then(|r| r.as_ref().ok());
        g.detected_s = logged
            .and_then(|l| l.grasp.as_ref()?.detected_s)
            .or_else(|| {
                let grasped = spacehil_interface::GncPhase::Grasped as u32;
                let t = kept
                    .as_ref()?
                    .telemetry
                    .iter()
                    .find(|t| t.phase == grasped)?;
                Some(t.header.t_ns as f64 * 1e-9)
            });
    }
    Ok(InProcessOutcome {
        summary,
        error,
        log: recorded,
        kept,
    })
}
