//! Test support shared by spacehil's crates (a dev-dependency only): the command-line
//! tests' harness ([`cli`]), checked edits of scenario text ([`Edit`]) and an allocation
//! counter.
//!
//! [`Counting`] is a global allocator that counts heap allocations, per thread and in
//! total, for the "no allocation in a step or a cycle" tests:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;
//! let before = spacehil_testkit::allocations();
//! ```

pub mod cli;
mod edit;

pub use edit::Edit;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, counting.
pub struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations of this thread only: the test harness's own threads may allocate
    /// meanwhile (seen on a loaded CI machine).
    static THREAD_ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; counting touches
// only an atomic and a const-initialised thread local (no allocation).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        let _ = THREAD_ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Heap allocations made so far by the calling thread.
pub fn allocations() -> usize {
    THREAD_ALLOCS.with(|c| c.get())
}

/// Heap allocations made so far by the whole binary.
pub fn all_allocations() -> usize {
    ALLOCS.load(Ordering::Relaxed)
}

/// The cargo profile folder the running test was built into (`target/debug` or
/// `target/release`): where its siblings, the examples and the libraries, are.
pub fn profile_dir() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // target/<profile>/deps/<test>-<hash>
    exe.parent()
        .and_then(|deps| deps.parent())
        .expect("a test binary in target/<profile>/deps")
        .to_path_buf()
}
