//! The tick clock: CLOCK_MONOTONIC in nanoseconds and absolute-deadline sleep.
//!
//! Deadlines are absolute (`clock_nanosleep(TIMER_ABSTIME)`), so the loop's
//! phase never drifts however long each tick takes. An optional spin guard
//! sleeps until `guard` before the deadline and spins the rest, trading a
//! core for lower wake-up jitter.

/// CLOCK_MONOTONIC now, ns.
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`; with a spin
/// guard, sleeps until `deadline - guard` and spins the rest. Returns the
/// wake-up time.
#[inline]
pub fn sleep_until(deadline_ns: u64, spin_guard_ns: u64) -> u64 {
    let sleep_to = deadline_ns.saturating_sub(spin_guard_ns);
    if now_ns() < sleep_to {
        let ts = libc::timespec {
            tv_sec: (sleep_to / 1_000_000_000) as libc::time_t,
            tv_nsec: (sleep_to % 1_000_000_000) as libc::c_long,
        };
        // EINTR (a signal) just ends the sleep early; the loop re-checks.
        // SAFETY: `ts` is valid; a null remainder is allowed with TIMER_ABSTIME.
        unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
    }
    loop {
        let now = now_ns();
        if now >= deadline_ns {
            return now;
        }
        std::hint::spin_loop();
    }
}

/// A short relative sleep, for polling loops that must leave the core to a
/// peer process (lockstep waits).
#[inline]
pub fn nap(ns: u64) {
    let ts = libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is valid.
    unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, 0, &ts, std::ptr::null_mut()) };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_never_early() {
        let a = now_ns();
        let deadline = a + 2_000_000;
        let woke = sleep_until(deadline, 100_000);
        assert!(woke >= deadline, "woke {woke} before deadline {deadline}");
        assert!(now_ns() >= woke);
        // A deadline in the past returns at once.
        let past = sleep_until(a, 0);
        assert!(past >= a);
    }
}
