//! How long a receiver spins before it blocks, learnt from its own waits. Spinning pays
//! only when the answer comes within the spin and a core is free for it: the receiver
//! spins the policy's cap while most answers come within it, not at all while most come
//! later (the peer's work is longer than the cap: spinning would only burn a core), and
//! not for a while (doubling, 16 to 4096 waits) whenever the spinning thread lost its core
//! for longer than [`STOLEN`], a sign that the cores are busy and a spinner takes the time
//! its peer needs. A brief preemption (a launcher polling its children, an interrupt) is
//! not such a sign. Nor while the thread waits for a core more than [`BUSY`] of the time
//! (the kernel's run delay, looked at every [`WINDOW`] waits): two CPU-bound processes
//! per core keep a spinner's peer off its core far more than preemptions show. Blocking
//! is always right; spinning saves the wake-up.

use std::cell::Cell;
use std::time::{Duration, Instant};

/// The learnt state of one receiver (one per topic, used by one thread).
#[derive(Debug, Default)]
pub struct Spin {
    /// Running fraction of answers that came later than the cap (weight 1/16).
    slow: Cell<f64>,
    /// Waits left without spinning, after a preemption.
    skip: Cell<u32>,
    /// The next pause after a preemption, in waits.
    backoff: Cell<u32>,
    /// Waits since the window began.
    waits: Cell<u32>,
    /// When the window began, and the thread's run delay then (ns).
    window: Cell<Option<(Instant, u64)>>,
    /// Windows left without spinning, after one in which the thread waited for a core
    /// more than [`BUSY`] of the time.
    busy_left: Cell<u32>,
    /// The next pause after a busy window, in windows (1 to [`MAX_BUSY_BACKOFF`]).
    busy_backoff: Cell<u32>,
}

/// Waits per look at the run delay.
pub const WINDOW: u32 = 64;
/// The fraction of wall time spent waiting for a core above which the machine counts as
/// busy (idle: 0 to 2 %; two CPU hogs per core: 20 to 40 %).
pub const BUSY: f64 = 0.10;
/// The longest pause after busy windows, in windows: while a machine stays busy a
/// spinner looks again only now and then (a spinning window there is costly).
const MAX_BUSY_BACKOFF: u32 = 64;

const MIN_BACKOFF: u32 = 16;
const MAX_BACKOFF: u32 = 4096;

impl Spin {
    /// How long to spin in the next wait, with `cap` the policy's longest spin.
    pub fn budget(&self, cap: Duration) -> Duration {
        self.look_at_run_delay();
        if self.busy_left.get() > 0 {
            return Duration::ZERO;
        }
        if self.skip.get() > 0 {
            self.skip.set(self.skip.get() - 1);
            return Duration::ZERO;
        }
        if self.slow.get() > 0.5 {
            return Duration::ZERO;
        }
        cap
    }

    /// Every [`WINDOW`] waits: whether the thread waited for a core more than [`BUSY`] of
    /// the wall time since the last look.
    fn look_at_run_delay(&self) {
        let waits = self.waits.get() + 1;
        if waits < WINDOW && self.window.get().is_some() {
            self.waits.set(waits);
            return;
        }
        self.waits.set(0);
        if let Some(delay_ns) = run_delay_ns() {
            self.window_ends(Instant::now(), delay_ns);
        }
    }

    /// A window ends at `now`, the thread's run delay then `delay_ns`; the next begins.
    fn window_ends(&self, now: Instant, delay_ns: u64) {
        if let Some((t0, delay0_ns)) = self.window.get() {
            let wall_ns = now.duration_since(t0).as_nanos() as f64;
            let waited_ns = delay_ns.saturating_sub(delay0_ns) as f64;
            let backoff = self.busy_backoff.get().max(1);
            if wall_ns > 0.0 && waited_ns > BUSY * wall_ns {
                self.busy_left.set(backoff);
                self.busy_backoff.set((backoff * 2).min(MAX_BUSY_BACKOFF));
            } else if self.busy_left.get() > 0 {
                self.busy_left.set(self.busy_left.get() - 1);
            } else {
                self.busy_backoff.set((backoff / 2).max(1));
            }
        }
        self.window.set(Some((now, delay_ns)));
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

/// The calling thread's run delay so far (ns runnable but waiting for a core), from
/// `/proc/thread-self/schedstat`. Allocates nothing (a path this short is made a C string
/// on the stack). `None` where it is not there.
pub fn run_delay_ns() -> Option<u64> {
    use std::io::Read;
    let mut buf = [0u8; 96];
    let n = std::fs::File::open("/proc/thread-self/schedstat")
        .ok()?
        .read(&mut buf)
        .ok()?;
    // "<run ns> <delay ns> <slices>\n"
    let text = std::str::from_utf8(&buf[..n]).ok()?;
    text.split_ascii_whitespace().nth(1)?.parse().ok()
}

/// How long a spinning thread may be off its core before the spin counts as preempted:
/// far more than a brief interruption, far less than a scheduler slice given to a
/// competing process (milliseconds).
pub const STOLEN: Duration = Duration::from_micros(100);

/// The calling thread's scheduling so far: involuntary context switches and CPU time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Usage {
    preemptions: u64,
    cpu_us: i64,
}

impl Usage {
    /// Now, for the calling thread.
    pub fn now() -> Self {
        // SAFETY: getrusage(2) fills the struct it is given; RUSAGE_THREAD is the caller.
        unsafe {
            let mut u: libc::rusage = std::mem::zeroed();
            if libc::getrusage(libc::RUSAGE_THREAD, &mut u) != 0 {
                return Self::default();
            }
            let us = |t: libc::timeval| t.tv_sec * 1_000_000 + t.tv_usec;
            Self {
                preemptions: u.ru_nivcsw as u64,
                cpu_us: us(u.ru_utime) + us(u.ru_stime),
            }
        }
    }

    /// Whether the thread, over `wall` since `self`, was preempted and kept off its core
    /// for longer than [`STOLEN`].
    pub fn lost_core(&self, wall: Duration) -> bool {
        let now = Self::now();
        if now.preemptions == self.preemptions {
            return false;
        }
        let cpu = Duration::from_micros((now.cpu_us - self.cpu_us).max(0) as u64);
        wall.saturating_sub(cpu) > STOLEN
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
    fn the_run_delay_is_read_and_grows_only() {
        let a = run_delay_ns().expect("/proc/thread-self/schedstat");
        std::thread::sleep(Duration::from_millis(2));
        let b = run_delay_ns().unwrap();
        assert!(b >= a);
    }

    #[test]
    fn a_thread_that_waits_for_a_core_stops_spinning() {
        let s = Spin::default();
        let t0 = Instant::now();
        s.window_ends(t0, 1_000_000);
        assert_eq!(s.budget(CAP), CAP);
        // 3 ms of 10 waiting for a core: busy, no spin.
        s.window_ends(t0 + Duration::from_millis(10), 4_000_000);
        assert_eq!(s.budget(CAP), Duration::ZERO, "busy: no spin");
        // 0.1 ms of the next 10: idle again, spin.
        s.window_ends(t0 + Duration::from_millis(20), 4_100_000);
        assert_eq!(s.budget(CAP), CAP, "idle again: spin");
        // Busy twice in a row: two windows without spinning, then spin again.
        let mut t = t0 + Duration::from_millis(20);
        let mut d = 4_100_000;
        for _ in 0..2 {
            t += Duration::from_millis(10);
            d += 3_000_000;
            s.window_ends(t, d);
        }
        let mut paused = 0;
        while s.budget(CAP).is_zero() {
            paused += 1;
            t += Duration::from_millis(10);
            d += 100_000;
            s.window_ends(t, d);
        }
        assert_eq!(paused, 4, "a second busy window in a row doubles the pause");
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
