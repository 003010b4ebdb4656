//! Where a tick's time goes: one cycle-counter read per stage boundary
//! ([`cycles`], ~13 ns against a tick's microseconds), so it stays on in
//! every run, turned into ns by the two [`Stamp`]s (CLOCK_MONOTONIC) that
//! bracket the span, so a tick's stages add up to its measured time; and a
//! fixed-size histogram per stage (recording never allocates). A clock
//! read per boundary cost a lockstep tick ~0.8 us (perf on a 60 s lockstep
//! run here: 47 ms in `clock_gettime` over 60 000 ticks of ~5 us).
//!
//! The core's stages ([`Stage::Events`] .. [`Stage::Truth`]) are timed by
//! [`super::core::PlantCore::tick`]; the process loop adds its own
//! (commands, publishing, recording hand-off, lockstep waits). Timing never
//! feeds back into what a tick computes, so replay stays bit-identical.

use surfvib_shared::report::plant::{StageTime, TickStages};

use super::clock::{cycles, Stamp};
use super::metrics::Latency;

/// One stage of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Scenario events due, watchdog, actuator rate limits.
    Events = 0,
    /// The solver's steps and the check that the state is finite.
    Solver,
    /// The running RMS along the string: near-bit, section and string
    /// maxima, the grade.
    Rms,
    /// Surface sensors and their faults, surface RMS, telemetry, the
    /// vibrator's fields: the sample.
    Sensors,
    /// Ground truth and the run's statistics.
    Truth,
    /// Process loop: draining, checking and applying commands.
    Commands,
    /// Process loop: publishing settings, sample (and notify) and ground truth.
    Publish,
    /// Process loop: queueing the tick's records for the recorder thread.
    Record,
    /// Lockstep: waiting at a control boundary for the answering command
    /// (recorded once per boundary, not per tick).
    Wait,
}

/// How many stages there are.
pub const COUNT: usize = 9;

/// Every stage, in tick order.
pub const ALL: [Stage; COUNT] = [
    Stage::Events,
    Stage::Solver,
    Stage::Rms,
    Stage::Sensors,
    Stage::Truth,
    Stage::Commands,
    Stage::Publish,
    Stage::Record,
    Stage::Wait,
];

/// The stages [`super::core::PlantCore::tick`] times itself.
pub const CORE: [Stage; 5] = [
    Stage::Events,
    Stage::Solver,
    Stage::Rms,
    Stage::Sensors,
    Stage::Truth,
];

/// The stages the process loop ([`super::tick_loop`]) times around the
/// core's, every tick (the lockstep wait is timed at boundaries only).
pub const LOOP: [Stage; 3] = [Stage::Commands, Stage::Publish, Stage::Record];

impl Stage {
    /// The stage's name in reports and bench output.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Events => "events",
            Stage::Solver => "solver",
            Stage::Rms => "rms",
            Stage::Sensors => "sensors",
            Stage::Truth => "truth",
            Stage::Commands => "commands",
            Stage::Publish => "publish",
            Stage::Record => "record",
            Stage::Wait => "wait",
        }
    }
}

/// A lap timer in cycles: each lap is one [`cycles`] read.
#[derive(Debug, Clone, Copy)]
pub struct Laps {
    last: u64,
}

impl Laps {
    /// Laps from the stamp that starts the span.
    #[inline]
    pub fn from(start: &Stamp) -> Laps {
        Laps::from_cycles(start.cycles)
    }

    /// Laps from a cycle count.
    #[inline]
    pub fn from_cycles(start: u64) -> Laps {
        Laps { last: start }
    }

    /// The cycle count the last lap ended at (the start before any).
    #[inline]
    pub fn mark(&self) -> u64 {
        self.last
    }

    /// Cycles since the start or the previous lap.
    #[inline]
    pub fn lap(&mut self) -> u64 {
        self.lap_to(cycles())
    }

    /// Cycles from the start or the previous lap to `now` (the span's end
    /// stamp's cycles: the last lap ends where the span does).
    #[inline]
    pub fn lap_to(&mut self, now: u64) -> u64 {
        let d = now.saturating_sub(self.last);
        self.last = now;
        d
    }
}

/// One tick's time per stage, ns (0: not run in that tick); cycles while
/// the tick runs, until [`TickTimes::cycles_to_ns`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TickTimes(pub [u64; COUNT]);

impl TickTimes {
    #[inline]
    pub fn set(&mut self, s: Stage, ns: u64) {
        self.0[s as usize] = ns;
    }

    #[inline]
    pub fn get(&self, s: Stage) -> u64 {
        self.0[s as usize]
    }

    /// The stages in `stages`, counted in cycles between `start` and `end`,
    /// in ns.
    #[inline]
    pub fn cycles_to_ns(&mut self, stages: &[Stage], start: &Stamp, end: &Stamp) {
        let k = start.ns_per_cycle(end);
        for &s in stages {
            let c = self.get(s);
            self.set(s, (c as f64 * k).round() as u64);
        }
    }

    /// Sum of the core's stages, ns.
    pub fn core_ns(&self) -> u64 {
        CORE.iter().map(|&s| self.get(s)).sum()
    }
}

/// A histogram and an exact total per stage.
#[derive(Debug, Clone)]
pub struct StageHistograms {
    hist: [Latency; COUNT],
    total_ns: [u64; COUNT],
}

impl Default for StageHistograms {
    fn default() -> Self {
        StageHistograms {
            // Two significant digits (1%) are plenty to aim a change and
            // keep nine histograms at about 25 kB each.
            hist: std::array::from_fn(|_| Latency::coarse()),
            total_ns: [0; COUNT],
        }
    }
}

impl StageHistograms {
    /// Records one stage's time, ns.
    #[inline]
    pub fn record(&mut self, s: Stage, ns: u64) {
        self.hist[s as usize].record(ns);
        self.total_ns[s as usize] += ns;
    }

    /// Records the core's stages of one tick.
    #[inline]
    pub fn record_core(&mut self, t: &TickTimes) {
        for s in CORE {
            self.record(s, t.get(s));
        }
    }

    /// The histogram of one stage.
    pub fn stage(&self, s: Stage) -> &Latency {
        &self.hist[s as usize]
    }

    /// Exact total of one stage, ns.
    pub fn total_ns(&self, s: Stage) -> u64 {
        self.total_ns[s as usize]
    }

    /// Median, p99, mean, total and count of one stage.
    pub fn time(&self, s: Stage) -> StageTime {
        let h = &self.hist[s as usize];
        let count = h.count();
        let us = |ns: u64| ns as f64 * 1e-3;
        StageTime {
            p50_us: if count == 0 {
                0.0
            } else {
                us(h.quantile_ns(0.5))
            },
            p99_us: if count == 0 {
                0.0
            } else {
                us(h.quantile_ns(0.99))
            },
            mean_us: self.total_ns[s as usize] as f64 * 1e-3 / count.max(1) as f64,
            total_s: self.total_ns[s as usize] as f64 * 1e-9,
            count,
        }
    }

    /// The report's summary of every stage.
    pub fn summary(&self) -> TickStages {
        TickStages {
            events: self.time(Stage::Events),
            solver: self.time(Stage::Solver),
            rms: self.time(Stage::Rms),
            sensors: self.time(Stage::Sensors),
            truth: self.time(Stage::Truth),
            commands: self.time(Stage::Commands),
            publish: self.time(Stage::Publish),
            record: self.time(Stage::Record),
            wait: self.time(Stage::Wait),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_summary_has_its_median_total_and_count() {
        let mut h = StageHistograms::default();
        for ns in [1_000, 2_000, 3_000] {
            h.record(Stage::Solver, ns);
        }
        let t = h.time(Stage::Solver);
        assert_eq!(t.count, 3);
        assert!((t.p50_us - 2.0).abs() < 0.03, "{t:?}");
        assert!((t.mean_us - 2.0).abs() < 1e-12, "{t:?}");
        assert!((t.total_s - 6e-6).abs() < 1e-18, "{t:?}");
        let none = h.time(Stage::Wait);
        assert_eq!((none.count, none.p50_us, none.total_s), (0, 0.0, 0.0));
        assert_eq!(h.summary().solver, t);
    }

    #[test]
    fn stages_counted_in_cycles_share_the_span_in_ns() {
        let start = Stamp {
            ns: 1_000,
            cycles: 10_000,
        };
        let end = Stamp {
            ns: 4_000,
            cycles: 16_000,
        };
        let mut t = TickTimes::default();
        t.set(Stage::Solver, 4_000);
        t.set(Stage::Rms, 1_500);
        t.set(Stage::Truth, 500);
        t.set(Stage::Publish, 7);
        t.cycles_to_ns(&CORE, &start, &end);
        assert_eq!(
            (t.get(Stage::Solver), t.get(Stage::Rms), t.get(Stage::Truth)),
            (2_000, 750, 250)
        );
        assert_eq!(t.core_ns(), 3_000);
        // Stages not named stay as they were.
        assert_eq!(t.get(Stage::Publish), 7);
        // A counter that did not move splits nothing.
        let mut z = TickTimes::default();
        z.set(Stage::Solver, 5);
        z.cycles_to_ns(&CORE, &start, &start);
        assert_eq!(z.get(Stage::Solver), 0);
    }

    #[test]
    fn names_are_distinct_and_indices_follow_the_order() {
        for (i, s) in ALL.iter().enumerate() {
            assert_eq!(*s as usize, i);
            assert!(ALL[..i].iter().all(|o| o.name() != s.name()));
        }
    }
}
