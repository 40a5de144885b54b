//! The progress bar of long runs and campaigns, on stderr.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Draws `[####----] 42%  tick k/n  ETA` on stderr.
pub struct Progress {
    /// Since when it counts: its making, or for ticks the first one (a run may wait for
    /// its flight software first).
    start: Option<Instant>,
    last_draw: Instant,
    tty: bool,
    last_pct: u64,
    unit: &'static str,
    /// Appended to the bar (e.g. a failure count).
    pub note: String,
}

impl Progress {
    pub fn new() -> Self {
        Self {
            start: None,
            ..Self::counting("tick")
        }
    }

    /// A bar counting `unit`s.
    pub fn counting(unit: &'static str) -> Self {
        Self {
            start: Some(Instant::now()),
            last_draw: Instant::now() - Duration::from_secs(1),
            tty: std::io::stderr().is_terminal(),
            last_pct: u64::MAX,
            unit,
            note: String::new(),
        }
    }

    pub fn update(&mut self, k: u64, n: u64) {
        self.start.get_or_insert_with(Instant::now);
        let pct = (k * 100).checked_div(n).unwrap_or(100);
        let due = if self.tty {
            self.last_draw.elapsed() > Duration::from_millis(100) || k == n
        } else {
            pct / 25 != self.last_pct / 25 || self.last_pct == u64::MAX
        };
        if !due || pct == self.last_pct {
            return;
        }
        self.last_pct = pct;
        self.last_draw = Instant::now();
        let width = 30;
        let filled = (pct as usize * width) / 100;
        let elapsed = self
            .start
            .get_or_insert_with(Instant::now)
            .elapsed()
            .as_secs_f64();
        let eta = if k > 0 {
            elapsed * (n - k) as f64 / k as f64
        } else {
            0.0
        };
        let bar = format!(
            "  [{}{}] {pct:>3}%  {} {k}/{n}  elapsed {elapsed:.1} s  ETA {eta:.1} s{}",
            "#".repeat(filled),
            "-".repeat(width - filled),
            self.unit,
            self.note
        );
        let mut err = std::io::stderr();
        if self.tty {
            let _ = write!(err, "\r{bar}");
            if k == n {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(err, "{bar}");
        }
        let _ = err.flush();
    }
}
