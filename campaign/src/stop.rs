//! Stopping a campaign: a [`StopToken`] the caller holds and the campaign's threads read
//! (start no more runs, stop the running ones). The library installs no signal handler of
//! its own: a caller that wants Ctrl-C (or a batch system's SIGTERM) to stop a campaign
//! asks for a token that watches them, [`StopToken::on_signals`]. Every token starts
//! unstopped, so a campaign after an interrupted one in the same process runs.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// SIGINT and SIGTERM received since the process installed the handler.
static SIGNALS: AtomicU64 = AtomicU64::new(0);

extern "C" fn on_signal(_: libc::c_int) {
    SIGNALS.fetch_add(1, Ordering::Relaxed);
}

/// Asks a campaign to stop; cheap to clone (the clones are one token).
#[derive(Clone, Debug, Default)]
pub struct StopToken {
    stopped: Arc<AtomicBool>,
    /// With [`StopToken::on_signals`]: the signals counted when the token was made.
    signals_at_start: Option<u64>,
}

impl StopToken {
    /// A token only [`StopToken::stop`] stops.
    pub fn new() -> StopToken {
        StopToken::default()
    }

    /// A token that a SIGINT or SIGTERM received from now on stops too. Installs handlers
    /// for both that only count them; a caller that had handlers of its own (Python)
    /// restores them when done.
    pub fn on_signals() -> StopToken {
        // SAFETY: the handler only adds to an atomic, which is async-signal-safe; it is
        // installed on every call, since a caller may have restored its own since.
        unsafe {
            libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
            libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
        }
        StopToken {
            stopped: Arc::new(AtomicBool::new(false)),
            signals_at_start: Some(SIGNALS.load(Ordering::Relaxed)),
        }
    }

    /// Stops the campaign holding this token (or a clone of it).
    pub fn stop(&self) {
        self.stopped.store(true, Ordering::Relaxed);
    }

    /// Whether it was stopped, or a signal it watches came since it was made.
    pub fn is_stopped(&self) -> bool {
        self.stopped.load(Ordering::Relaxed)
            || self
                .signals_at_start
                .is_some_and(|at| SIGNALS.load(Ordering::Relaxed) > at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_starts_unstopped_even_after_an_earlier_one_stopped() {
        let first = StopToken::new();
        let clone = first.clone();
        clone.stop();
        assert!(first.is_stopped(), "clones are one token");
        assert!(!StopToken::new().is_stopped());
    }

    #[test]
    fn a_signal_stops_the_tokens_made_before_it_not_those_made_after() {
        let before = StopToken::on_signals();
        let plain = StopToken::new();
        // SAFETY: raise(3) delivers SIGTERM to this thread, whose handler only counts.
        unsafe { libc::raise(libc::SIGTERM) };
        assert!(before.is_stopped());
        assert!(!plain.is_stopped(), "a plain token watches no signal");
        assert!(
            !StopToken::on_signals().is_stopped(),
            "the next campaign starts afresh"
        );
    }
}
