//! The launcher after its children have ended: a stop signal then must not
//! kill it halfway through adding the run report to the recording.
//!
//! During the run tokio's handlers catch SIGINT/SIGTERM/SIGHUP; they stay
//! installed when the runtime is gone, so afterwards those signals would be
//! swallowed unseen. [`catch_stop_signals`] puts a flag in their place: the
//! copy of the recording that adds the run report looks at it after every
//! piece it copies and abandons the copy (the original stays as it was),
//! the pictures are skipped if not drawn yet, and the launcher exits 130 as
//! for any interrupted run.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// From now on SIGINT, SIGTERM and SIGHUP only raise [`stop_asked`].
pub fn catch_stop_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only stores to an atomic (async-signal-safe);
        // the sigaction struct is zeroed, then filled in.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// A stop signal came since [`catch_stop_signals`].
pub fn stop_asked() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Fault injection (tests, docs/reliability.md): with
/// `SURFVIB_FAULT_STOP_IN_REWRITE=N` the launcher stops itself (SIGSTOP)
/// once it has copied N pieces (`recording::COPY_PIECE` bytes) into the new
/// recording, so a test can signal it at a known moment of the copy.
pub fn rewrite_fault() -> Option<u64> {
    std::env::var("SURFVIB_FAULT_STOP_IN_REWRITE")
        .ok()?
        .parse()
        .ok()
}

/// What the copy asks after each piece copied: go on unless a stop
/// signal came (SIGSTOPping first at the fault-injection count).
pub fn keep_copying(fault_at: Option<u64>) -> impl FnMut(u64) -> bool {
    move |n| {
        if fault_at == Some(n) {
            // SAFETY: raise(2) with a valid signal number.
            unsafe { libc::raise(libc::SIGSTOP) };
        }
        !stop_asked()
    }
}
