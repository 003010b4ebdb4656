//! Command watchdog: no fresh command for `timeout` -> the vibrator goes to
//! its safe state (amplitude ramps to zero); it resumes when commands return.
//! Pure: the tick loop passes simulated or wall time in ns.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    timeout_ns: u64,
    last_fresh_ns: Option<u64>,
    tripped: bool,
    /// Healthy -> tripped transitions.
    pub trips: u64,
    /// Total time spent tripped after the first command, ns.
    pub tripped_ns: u64,
}

impl Watchdog {
    pub fn new(timeout_ns: u64) -> Watchdog {
        Watchdog {
            timeout_ns,
            last_fresh_ns: None,
            // Until a controller speaks, the vibrator is in its safe state.
            tripped: true,
            trips: 0,
            tripped_ns: 0,
        }
    }

    /// A fresh command arrived at `now`.
    #[inline]
    pub fn feed(&mut self, now_ns: u64) {
        self.last_fresh_ns = Some(now_ns);
    }

    /// Evaluates the watchdog at `now`, after a tick of `tick_ns`; true while tripped.
    #[inline]
    pub fn check(&mut self, now_ns: u64, tick_ns: u64) -> bool {
        let fresh = self
            .last_fresh_ns
            .is_some_and(|t| now_ns.saturating_sub(t) <= self.timeout_ns);
        if self.tripped && fresh {
            self.tripped = false;
        } else if !self.tripped && !fresh {
            self.tripped = true;
            self.trips += 1;
        }
        if self.tripped && self.last_fresh_ns.is_some() {
            self.tripped_ns += tick_ns;
        }
        self.tripped
    }

    pub fn tripped(&self) -> bool {
        self.tripped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_after_the_timeout_and_resumes() {
        let ms = 1_000_000;
        let mut w = Watchdog::new(500 * ms);
        assert!(w.check(0, ms), "safe until the first command");
        w.feed(10 * ms);
        assert!(!w.check(10 * ms, ms));
        assert!(!w.check(510 * ms, ms));
        assert!(w.check(511 * ms, ms));
        assert_eq!(w.trips, 1);
        w.feed(800 * ms);
        assert!(!w.check(800 * ms, ms));
        assert_eq!(w.trips, 1);
    }
}
