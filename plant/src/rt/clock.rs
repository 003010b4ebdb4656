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

/// A free-running cycle counter (x86-64: the TSC, read without ordering;
/// elsewhere CLOCK_MONOTONIC ns). Only for splitting a span whose length
/// a pair of [`Stamp`]s gives in ns: a stage boundary read this way costs
/// ~13 ns here against ~40-65 ns for `clock_gettime` (whose vDSO reads the
/// TSC with the serialising `rdtscp`, waiting for the solver's loads
/// in flight), and a tick has a dozen boundaries.
#[inline]
pub fn cycles() -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: rdtsc has no preconditions on x86-64.
        unsafe { core::arch::x86_64::_rdtsc() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        now_ns()
    }
}

/// CLOCK_MONOTONIC and the cycle counter read together: two stamps turn
/// the cycles counted between them into ns, whatever the counter's rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    pub ns: u64,
    pub cycles: u64,
}

impl Stamp {
    #[inline]
    pub fn now() -> Stamp {
        Stamp {
            ns: now_ns(),
            cycles: cycles(),
        }
    }

    /// ns per cycle from `self` to `later` (0 when the counter did not
    /// move, so a split of nothing is nothing).
    #[inline]
    pub fn ns_per_cycle(&self, later: &Stamp) -> f64 {
        let c = later.cycles.saturating_sub(self.cycles);
        if c == 0 {
            0.0
        } else {
            later.ns.saturating_sub(self.ns) as f64 / c as f64
        }
    }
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

    #[test]
    fn two_stamps_give_the_counters_rate() {
        let a = Stamp::now();
        let deadline = a.ns + 2_000_000;
        sleep_until(deadline, 0);
        let b = Stamp::now();
        // Over 2 ms the counter moved, at a positive, finite rate.
        assert!(b.cycles > a.cycles, "{a:?} {b:?}");
        let k = a.ns_per_cycle(&b);
        assert!(k.is_finite() && k > 0.0, "{k} {a:?} {b:?}");
        // A span the counter did not move over splits nothing.
        assert_eq!(a.ns_per_cycle(&a), 0.0);
        let backwards = Stamp {
            ns: b.ns,
            cycles: a.cycles,
        };
        assert_eq!(b.ns_per_cycle(&backwards), 0.0);
    }
}
