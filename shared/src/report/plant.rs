//! `plant-report.json`: what the plant process did, written when its run
//! ends (also embedded in the recording).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{LatencySummary, RejectedByReason, VibratorReport};

/// The plant's report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantReport {
    /// "lockstep" or "real-time".
    pub mode: String,
    /// Tick period, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub tick_s: f64,
    /// Control period, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub control_period_s: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Simulated time, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub sim_time_s: f64,
    /// Wall time of the tick loop, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wall_time_s: f64,
    /// Simulated over wall time, 1.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub realtime_factor: f64,
    /// Stopped by SIGINT/SIGTERM before the duration.
    pub stopped_early: bool,
    /// Where the model's state stopped being finite (the run ended there).
    pub diverged: Option<Diverged>,
    /// Ticks that started after their deadline, ticks.
    pub overruns: u64,
    /// Deadlines skipped to catch up, ticks.
    pub slipped_ticks: u64,
    /// Watchdog trips (no fresh command), trips.
    pub watchdog_trips: u64,
    /// Simulated time in the watchdog's safe state, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub watchdog_time_s: f64,
    /// Watchdog trips after the first command, outages.
    pub controller_outages: u64,
    /// Simulated time of all outages, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub controller_outage_s: f64,
    /// Simulated time of the longest outage, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub controller_outage_longest_s: f64,
    /// Commands applied.
    pub commands_applied: u64,
    /// Commands refused (every reason).
    pub commands_rejected: u64,
    /// The refusals by reason, commands.
    pub commands_rejected_by_reason: RejectedByReason,
    /// Commands overwritten in the plant's buffer (gaps in seq).
    pub commands_overwritten: u64,
    /// Commands answering an older sample than the newest applied.
    pub commands_stale: u64,
    /// Commands of another protocol version.
    pub commands_wrong_version: u64,
    /// Lockstep boundaries no command answered in time.
    pub lockstep_timeouts: u64,
    /// Lockstep: times the plant gave up waiting for a silent controller.
    pub lockstep_gave_up: u64,
    /// Commands lost to a scenario's `command_loss` window.
    pub commands_lost: u64,
    /// A controller sent at least one command.
    pub controller_seen: bool,
    /// Records the recorder's queue had no room for.
    pub dropped_records: u64,
    /// What the recorder wrote.
    pub recorded: Recorded,
    /// Statistics start after this much simulated time, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub settle_s: f64,
    /// Mean weight on bit after `settle_s`, kN.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wob_mean_kn: f64,
    /// Standard deviation of the weight on bit after `settle_s`, kN.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wob_std_kn: f64,
    /// Mean rate of penetration after `settle_s`, m/h.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub rop_mean_m_per_h: f64,
    /// Largest windowed RMS acceleration along the string, whole run, g.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub rms_max_g: f64,
    /// Simulated time per vibration grade (key: grade number), s.
    pub time_in_grade_s: BTreeMap<u32, f64>,
    /// Latency histograms, us.
    pub latency_us: PlantLatency,
    /// Where the tick loop's time went, per stage (missing in reports of
    /// older plants: all zero).
    #[serde(default)]
    pub tick_stages: TickStages,
    /// One line per real-time request: what was asked, whether granted.
    pub rt_setup: Vec<String>,
    /// The bound on every CPU's wake-up latency the plant held while it ran,
    /// us (`None`: none asked for, or refused; rt_setup says which).
    #[serde(default)]
    pub cpu_wake_latency_us: Option<u32>,
    /// The kernel's cpuidle driver, read when the plant asked for that
    /// bound (`None`: not asked, or the kernel has none; then idle CPUs halt
    /// whatever the bound, and rt_setup says so).
    #[serde(default)]
    pub cpu_idle_driver: Option<String>,
    /// Real time: how long the tick thread spun before each deadline instead
    /// of sleeping to it, us (`--spin-us`; `None` in lockstep, which keeps
    /// no deadlines, and in reports of older plants).
    #[serde(default)]
    pub deadline_spin_us: Option<f64>,
    /// The vibrator's envelope and the seconds each limit bound (`None`:
    /// no `[vibrator]`, an ideal force source).
    pub vibrator: Option<VibratorReport>,
}

/// Where and when the model diverged.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Diverged {
    /// The plant tick it happened in.
    pub tick: u64,
    /// The solver step it happened in.
    pub step: u64,
    /// Simulated time, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub time_s: f64,
    /// The first node not finite (index along the string).
    pub node: u64,
    /// Measured depth of that node, m.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub md_m: f64,
    /// The plant's error message.
    pub message: String,
}

/// The recorder's counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Recorded {
    /// Sample records written.
    pub samples: u64,
    /// Command records written.
    pub commands: u64,
    /// Ground-truth records written.
    pub ground_truth: u64,
    /// The recording's path(s).
    pub files: Vec<String>,
    /// The first write error, if any.
    pub error: Option<String>,
}

/// The plant's latency histograms, us.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantLatency {
    /// Tick start after its deadline, us.
    pub tick_lateness: LatencySummary,
    /// Tick compute time, us.
    pub tick_compute: LatencySummary,
    /// Controller -> plant command (one way), us.
    pub command: LatencySummary,
    /// Sample sent -> its command received, us.
    pub round_trip: LatencySummary,
}

/// The tick loop's time per stage (`surfvib_plant::rt::stages`): the
/// core's stages every tick, the process loop's every tick, `wait` once per
/// lockstep control boundary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TickStages {
    /// Scenario events, watchdog, actuator.
    pub events: StageTime,
    /// Solver steps and the finite-state check.
    pub solver: StageTime,
    /// Running RMS along the string: maxima by section, grade.
    pub rms: StageTime,
    /// Surface sensors, faults, surface RMS, telemetry, the sample.
    pub sensors: StageTime,
    /// Ground truth and run statistics.
    pub truth: StageTime,
    /// Draining and applying commands.
    pub commands: StageTime,
    /// Publishing settings, sample, notify and ground truth.
    pub publish: StageTime,
    /// Queueing the records for the recorder thread.
    pub record: StageTime,
    /// Lockstep: waiting at control boundaries for the answer.
    pub wait: StageTime,
}

/// One stage's times.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// Median, us.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub p50_us: f64,
    /// 99th percentile, us.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub p99_us: f64,
    /// Mean, us.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub mean_us: f64,
    /// Sum over the run, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub total_s: f64,
    /// Times recorded.
    pub count: u64,
}
