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
}
