//! The control-law benchmark behind `surfvib bench control` and
//! `surfvib bench merge`: every law over the scenario library, scored
//! against the best safe fixed setting (the oracle).
//!
//! - [`harness`]: one run in-process, the plant core and the law in
//!   lockstep (no processes, no I/O);
//! - [`external`]: one run of a law in another process (`--external CMD`),
//!   a real lockstep `surfvib run` scored from its report and recording;
//! - [`jobs`]: the settings of a benchmark, its (scenario, case, seed) jobs
//!   in a fixed order, shards of them, and the runs as JSON;
//! - [`score`]: safety, settle time, total variation, seed aggregation,
//!   oracle and ranking (pure, unit-tested);
//! - [`report`]: the scored report (JSON), its text table, CSV and markdown.
//!
//! A sharded run and a merge go through the same path as a whole run: the
//! runs are written to JSON and scored from it, so `merge` of the shards
//! gives the same report as one unsharded run.

pub mod external;
pub mod harness;
pub mod jobs;
pub mod report;
pub mod score;

/// The per-tick and per-command figures of a run that [`RunMetrics`]
/// keeps, gathered the same way by the in-process harness and from an
/// external run's recording (so the two give the same numbers).
#[derive(Debug, Clone, Default)]
pub struct Gatherer {
    block_ticks: u64,
    block_sum: f64,
    block_n: u64,
    amplitudes: Vec<f64>,
    frequencies: Vec<f64>,
    metrics: RunMetrics,
}

impl Gatherer {
    /// For a run of `tick_s` ticks.
    pub fn new(tick_s: f64) -> Gatherer {
        Gatherer {
            block_ticks: (harness::BLOCK_S / tick_s).round().max(1.0) as u64,
            ..Gatherer::default()
        }
    }

    /// The ground truth of tick `tick`: the peak RMS, and the WOB into
    /// blocks of [`harness::BLOCK_S`] from tick 1 on.
    pub fn truth(&mut self, tick: u64, wob_n: f64, rms_max_m_s2: f64) {
        let m = &mut self.metrics;
        m.rms_peak_m_s2 = m.rms_peak_m_s2.max(rms_max_m_s2);
        if tick > 0 {
            self.block_sum += wob_n;
            self.block_n += 1;
            if self.block_n == self.block_ticks {
                m.wob_blocks_n.push(self.block_sum / self.block_n as f64);
                (self.block_sum, self.block_n) = (0.0, 0);
            }
        }
    }

    /// A command the law sent (a disabled one counts as amplitude 0).
    pub fn command(&mut self, c: &surfvib_shared::wire::Command) {
        let on = c.enable != 0;
        self.amplitudes.push(if on { c.amplitude_n } else { 0.0 });
        self.frequencies.push(c.frequency_hz);
        self.metrics.commands += 1;
    }

    /// The metrics so far, with the commands' total variation; the caller
    /// fills in the plant's statistics.
    pub fn finish(mut self) -> RunMetrics {
        self.metrics.tv_amplitude_n = score::total_variation(&self.amplitudes);
        self.metrics.tv_frequency_hz = score::total_variation(&self.frequencies);
        self.metrics
    }
}

/// What one run measured (SI; ground truth unless named otherwise).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunMetrics {
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Mean WOB and ROP after the settle time (as the run report), N, m/s.
    pub wob_mean_n: f64,
    pub rop_mean_m_s: f64,
    /// Time at each grade of the largest RMS along the string, s.
    pub time_in_grade_s: Vec<f64>,
    /// Largest RMS along the string at any time, m/s^2.
    pub rms_peak_m_s2: f64,
    /// Mean WOB of each [`harness::BLOCK_S`] block from t = 0, N.
    pub wob_blocks_n: Vec<f64>,
    /// Commands the law sent.
    pub commands: u64,
    /// Total variation of the commanded amplitude (N) and frequency (Hz);
    /// a disabled command counts as amplitude 0.
    pub tv_amplitude_n: f64,
    pub tv_frequency_hz: f64,
    pub watchdog_trips: u64,
    /// Time the vibrator's envelope cut the commanded force (any limit), s;
    /// 0 for an ideal force source.
    pub envelope_bound_s: f64,
}
