//! Command watchdog: no fresh command for `timeout` -> the vibrator goes to
//! its safe state (amplitude ramps to zero); it resumes when commands return.
//! Pure: the tick loop passes simulated or wall time in ns.
//!
//! An *outage* is what the report counts for a controller that died or
//! hung: one per trip after the first command, lasting from the last fresh
//! command before the trip to the first fresh one after it (or to the end
//! of the run), so it includes the `timeout` the watchdog waited.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    timeout_ns: u64,
    last_fresh_ns: Option<u64>,
    tripped: bool,
    /// Healthy -> tripped transitions.
    pub trips: u64,
    /// Total time spent tripped after the first command, ns.
    pub tripped_ns: u64,
    /// The open outage started at this last fresh command, ns.
    outage_from_ns: Option<u64>,
    /// Closed outages: total and longest, ns.
    outage_total_ns: u64,
    outage_longest_ns: u64,
}

/// The outages of a run (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outages {
    pub count: u64,
    pub total_ns: u64,
    pub longest_ns: u64,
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
            outage_from_ns: None,
            outage_total_ns: 0,
            outage_longest_ns: 0,
        }
    }

    /// A fresh command arrived at `now`.
    #[inline]
    pub fn feed(&mut self, now_ns: u64) {
        if let Some(from) = self.outage_from_ns.take() {
            let d = now_ns.saturating_sub(from);
            self.outage_total_ns += d;
            self.outage_longest_ns = self.outage_longest_ns.max(d);
        }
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
            self.outage_from_ns = self.last_fresh_ns;
        }
        if self.tripped && self.last_fresh_ns.is_some() {
            self.tripped_ns += tick_ns;
        }
        self.tripped
    }

    pub fn tripped(&self) -> bool {
        self.tripped
    }

    /// The outages up to `now` (an open one counts until `now`).
    pub fn outages(&self, now_ns: u64) -> Outages {
        let open = self.outage_from_ns.map_or(0, |f| now_ns.saturating_sub(f));
        Outages {
            count: self.trips,
            total_ns: self.outage_total_ns + open,
            longest_ns: self.outage_longest_ns.max(open),
        }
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

    #[test]
    fn an_outage_runs_from_the_last_fresh_command_to_the_next() {
        let ms = 1_000_000;
        let mut w = Watchdog::new(500 * ms);
        w.check(0, ms);
        assert_eq!(
            w.outages(0).count,
            0,
            "waiting for the first command is no outage"
        );
        w.feed(100 * ms);
        for t in 101..=2000 {
            w.check(t * ms, ms);
        }
        let open = w.outages(2000 * ms);
        assert_eq!(
            (open.count, open.total_ns),
            (1, 1900 * ms),
            "open until now"
        );
        w.feed(2100 * ms);
        w.check(2101 * ms, ms);
        for t in 2102..=3000 {
            w.check(t * ms, ms);
        }
        w.feed(3200 * ms);
        let o = w.outages(4000 * ms);
        assert_eq!(o.count, 2);
        assert_eq!(o.total_ns, 2000 * ms + 1100 * ms);
        assert_eq!(o.longest_ns, 2000 * ms);
    }
}
