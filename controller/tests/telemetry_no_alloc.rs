//! The telemetry channel runs inside the plant's real-time tick: after
//! construction, `tick` and the reads allocate nothing, in every mode and
//! through a dropout. (Its own test binary, with a global allocator that
//! counts the allocations of the thread that asks it to.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use surfvib_plant::model::telemetry::{Telemetry, TelemetryConfig};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the test's thread only: the harness's own threads may allocate.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ticking_never_allocates() {
    for cfg in [
        TelemetryConfig::ideal(),
        TelemetryConfig::wired(),
        TelemetryConfig::mud_pulse(),
    ] {
        let mut tm = Telemetry::new(cfg).unwrap();
        let mut sink = 0.0;
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        COUNTING.with(|c| c.set(true));
        for k in 1..200_000u64 {
            let t = k as f64 * 1e-3;
            tm.set_dropout((50_000..60_000).contains(&k));
            tm.tick(t, 1e5 + (t * 3.0).sin() * 1e4, 2.0);
            sink += tm.wob(t).value + tm.downhole_rms(t).age_s.min(1e3);
        }
        COUNTING.with(|c| c.set(false));
        let after = ALLOCATIONS.load(Ordering::Relaxed);
        assert!(sink.is_finite());
        assert_eq!(after - before, 0, "{:?} allocated", cfg.mode);
        assert!(tm.delivered_count() > 0);
    }
}
