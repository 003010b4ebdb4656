//! # surfvib-testkit
//!
//! Helpers shared by the workspace's test binaries, used only as a
//! dev-dependency (never published, never in a shipped binary).
//!
//! [`Counting`] is a global allocator that forwards every call to the
//! system allocator unchanged and counts what it is asked for: the number
//! of allocations (`alloc`, `alloc_zeroed` and `realloc` each count one)
//! per thread and over all threads, and the largest single allocation of a
//! thread. A test binary installs it with one line and reads the counters
//! around the code it checks:
//!
//! ```
//! #[global_allocator]
//! static ALLOCATOR: surfvib_testkit::Counting = surfvib_testkit::Counting;
//!
//! fn main() {
//!     let before = surfvib_testkit::allocations();
//!     let v = std::hint::black_box(vec![1u8; 10]);
//!     assert_eq!(surfvib_testkit::allocations() - before, 1);
//!     assert_eq!(v.len(), 10);
//! }
//! ```
//!
//! Tests run in parallel threads, so [`allocations`] (this thread's) is the
//! one to use unless the code checked may allocate on threads of its own
//! ([`all_allocations`]).
//! Every reader panics if `Counting` is not the global allocator, so a test
//! binary that forgets the line fails instead of counting nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The counting global allocator (see the crate documentation).
pub struct Counting;

/// Set by the first allocation that goes through [`Counting`].
static INSTALLED: AtomicBool = AtomicBool::new(false);
static ALL_THREADS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static THIS_THREAD: Cell<u64> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

/// Counts one allocation of `size` bytes. `try_with`: a thread's locals
/// may already be gone while it exits and frees (or allocates) its last.
fn note(size: usize) {
    INSTALLED.store(true, Ordering::Relaxed);
    ALL_THREADS.fetch_add(1, Ordering::Relaxed);
    let _ = THIS_THREAD.try_with(|c| c.set(c.get() + 1));
    let _ = LARGEST.try_with(|c| c.set(c.get().max(size)));
}

// SAFETY: every call is forwarded to the system allocator unchanged; the
// bookkeeping only touches atomics and const-initialised thread-locals,
// which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: forwarded as is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: forwarded as is.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: forwarded as is.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded as is.
        unsafe { System.dealloc(ptr, layout) }
    }
}

fn assert_installed() {
    assert!(
        INSTALLED.load(Ordering::Relaxed),
        "surfvib_testkit::Counting is not this test binary's #[global_allocator]"
    );
}

/// Allocations this thread has made so far.
pub fn allocations() -> u64 {
    assert_installed();
    THIS_THREAD.with(Cell::get)
}

/// Allocations every thread of the process has made so far.
pub fn all_allocations() -> u64 {
    assert_installed();
    ALL_THREADS.load(Ordering::Relaxed)
}

/// `f()` and the largest single allocation (bytes) this thread made in it.
pub fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    assert_installed();
    LARGEST.with(|c| c.set(0));
    let r = f();
    (r, LARGEST.with(Cell::get))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[global_allocator]
    static ALLOCATOR: Counting = Counting;

    #[test]
    fn counts_this_threads_allocations_and_the_largest() {
        let before = allocations();
        let all_before = all_allocations();
        let (v, largest) = largest_allocation(|| {
            let mut v: Vec<u8> = Vec::with_capacity(1000);
            v.extend_from_slice(&[1; 3000]); // a realloc to at least 3000 bytes
            std::hint::black_box(v)
        });
        assert_eq!(allocations() - before, 2);
        assert!(all_allocations() - all_before >= 2);
        assert!(largest >= 3000 && largest == v.capacity(), "{largest}");
        let before = allocations();
        let x = std::hint::black_box(3u64) * 7;
        assert_eq!((x, allocations() - before), (21, 0));
    }
}
