//! How long a receiver spins before it blocks, learnt from its own waits. Spinning pays
//! only when the answer comes within the spin and a core is free for it: the receiver
//! spins the policy's cap while most answers come within it, not at all while most come
//! later (the peer's work is longer than the cap: spinning would only burn a core), and
//! not for a while (doubling, 16 to 4096 waits) whenever the spinning thread was
//! preempted, a sign that the cores are busy and a spinner takes the time its peer needs.
//! Blocking is always right; spinning saves the wake-up.

use std::cell::Cell;
use std::time::Duration;

/// The learnt state of one receiver (one per topic, used by one thread).
#[derive(Debug, Default)]
pub struct Spin {
    /// Running fraction of answers that came later than the cap (weight 1/16).
    slow: Cell<f64>,
    /// Waits left without spinning, after a preemption.
    skip: Cell<u32>,
    /// The next pause after a preemption, in waits.
    backoff: Cell<u32>,
}

const MIN_BACKOFF: u32 = 16;
const MAX_BACKOFF: u32 = 4096;

impl Spin {
    /// How long to spin in the next wait, with `cap` the policy's longest spin.
    pub fn budget(&self, cap: Duration) -> Duration {
        if self.skip.get() > 0 {
            self.skip.set(self.skip.get() - 1);
            return Duration::ZERO;
        }
        if self.slow.get() > 0.5 {
            return Duration::ZERO;
        }
        cap
    }

    /// A wait answered after `answered` (`cap` the policy's longest spin), `preempted`
    /// while it spun or not.
    pub fn observe(&self, answered: Duration, cap: Duration, preempted: bool) {
        let slow = if answered > cap { 1.0 } else { 0.0 };
        self.slow
            .set(self.slow.get() + (slow - self.slow.get()) / 16.0);
        let backoff = self.backoff.get().max(MIN_BACKOFF);
        if preempted {
            self.skip.set(backoff);
            self.backoff.set((backoff * 2).min(MAX_BACKOFF));
        } else if self.skip.get() == 0 {
            self.backoff.set((backoff / 2).max(MIN_BACKOFF));
        }
    }
}

/// Involuntary context switches of the calling thread so far (preemptions).
pub fn preemptions() -> u64 {
    // SAFETY: getrusage(2) fills the struct it is given; RUSAGE_THREAD is the caller.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        if libc::getrusage(libc::RUSAGE_THREAD, &mut u) == 0 {
            u.ru_nivcsw as u64
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CAP: Duration = Duration::from_micros(300);

    #[test]
    fn the_budget_follows_fast_answers_and_stops_for_slow_ones() {
        let s = Spin::default();
        for _ in 0..64 {
            s.observe(Duration::from_micros(40), CAP, false);
        }
        assert_eq!(s.budget(CAP), CAP);
        for _ in 0..64 {
            s.observe(Duration::from_millis(2), CAP, false);
        }
        assert_eq!(s.budget(CAP), Duration::ZERO, "answers slower than the cap");
        for _ in 0..64 {
            s.observe(Duration::from_micros(40), CAP, false);
        }
        assert!(
            s.budget(CAP) > Duration::ZERO,
            "and back when they are fast again"
        );
    }

    #[test]
    fn a_preemption_stops_spinning_for_a_doubling_while() {
        let s = Spin::default();
        s.observe(Duration::from_micros(40), CAP, true);
        let paused = (0..100).take_while(|_| s.budget(CAP).is_zero()).count();
        assert_eq!(paused, MIN_BACKOFF as usize);
        s.observe(Duration::from_micros(40), CAP, true);
        let paused = (0..100).take_while(|_| s.budget(CAP).is_zero()).count();
        assert_eq!(paused, 2 * MIN_BACKOFF as usize);
    }
}
