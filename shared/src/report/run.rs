//! `run-report.json` (and `surfvib run --json`): the plant's and the
//! controller's reports merged with a baseline, the same well without
//! vibration run offline. A value a process did not report is `None`
//! (`null`), never a made-up zero.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::controller::{ModbusReport, SampleLatency};
use super::{LatencySummary, RejectedByReason, VibratorReport};

/// The run report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// The run's instance id.
    pub instance: String,
    /// The plant's mode: "lockstep" or "real-time".
    pub mode: String,
    /// Law name, or "external".
    pub controller: String,
    /// How the controller waited for samples (`None`: external).
    pub wait: Option<String>,
    /// Where the config came from.
    pub config: String,
    /// The run directory.
    pub out: String,
    /// The launcher was interrupted (SIGINT/SIGTERM).
    pub interrupted: bool,
    /// Simulated time asked for, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub duration_s: f64,
    /// Statistics start after this much simulated time, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub settle_s: f64,
    /// Control period, ms.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub control_period_ms: f64,
    /// The plant's ticks.
    pub ticks: u64,
    /// Simulated time, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub sim_time_s: f64,
    /// Wall time of the plant's tick loop, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wall_time_s: f64,
    /// Simulated over wall time, 1.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub realtime_factor: f64,
    /// Wall time of the whole launcher, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub launcher_wall_time_s: f64,
    /// Mean weight on bit after `settle_s`, kN (`None`: no statistics).
    pub wob_mean_kn: Option<f64>,
    /// Standard deviation of the weight on bit, kN (`None`: no statistics).
    pub wob_std_kn: Option<f64>,
    /// Mean rate of penetration, m/h (`None`: no statistics).
    pub rop_mean_m_per_h: Option<f64>,
    /// Largest windowed RMS acceleration along the string, whole run, g.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub rms_max_g: f64,
    /// The same well without vibration (`None`: the run ended before
    /// `settle_s`).
    pub baseline: Option<BaselineReport>,
    /// WOB mean against the baseline's, % (`None`: no baseline).
    pub wob_gain_percent: Option<f64>,
    /// ROP mean against the baseline's, % (`None`: no baseline).
    pub rop_gain_percent: Option<f64>,
    /// Simulated time per vibration grade (key: grade number), s.
    pub time_in_grade_s: BTreeMap<u32, f64>,
    /// The highest grade with time in it (`None`: none).
    pub max_grade: Option<u32>,
    /// The plant's ticks after their deadline.
    pub overruns: u64,
    /// The plant's deadlines skipped to catch up, ticks.
    pub slipped_ticks: u64,
    /// The plant's watchdog trips.
    pub watchdog_trips: u64,
    /// Simulated time in the watchdog's safe state, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub watchdog_time_s: f64,
    /// Lockstep boundaries no command answered in time.
    pub lockstep_timeouts: u64,
    /// Records the plant's recorder had no room for.
    pub dropped_records: u64,
    /// Commands the controller published (`None`: external controller).
    pub commands_sent: Option<u64>,
    /// Commands the plant applied.
    pub commands_applied: u64,
    /// Commands the plant refused.
    pub commands_rejected: u64,
    /// The refusals by reason, commands.
    pub commands_rejected_by_reason: RejectedByReason,
    /// Commands answering an older sample than the newest applied.
    pub commands_stale: u64,
    /// Commands overwritten in the plant's buffer.
    pub commands_overwritten: u64,
    /// Samples the controller read (`None`: external controller).
    pub samples_seen: Option<u64>,
    /// Samples the controller skipped (`None`: external controller).
    pub samples_missed: Option<u64>,
    /// How the controller ended (`None`: external controller).
    pub controller_ending: Option<String>,
    /// Latency per path, us.
    pub latency_us: RunLatency,
    /// What the user should know about the run.
    pub warnings: Vec<String>,
    /// Lockstep: times the plant gave up waiting for a silent controller.
    pub lockstep_gave_up: u64,
    /// Watchdog trips after the first command, outages.
    pub controller_outages: u64,
    /// Simulated time of all outages, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub controller_outage_s: f64,
    /// Simulated time of the longest outage, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub controller_outage_longest_s: f64,
    /// Commands of another protocol version.
    pub commands_wrong_version: u64,
    /// Controllers the scenario's `controller_kill` events killed.
    pub controller_kills: u32,
    /// Controllers started again after a kill.
    pub controller_restarts: u32,
    /// `controller_hang` events applied.
    pub controller_hangs: u32,
    /// The plant's lockstep timeout when the launcher shortened it, ms.
    pub lockstep_timeout_ms: Option<f64>,
    /// Why it was shortened (`None` when it was not).
    pub lockstep_timeout_note: Option<String>,
    /// The scenario's event kinds the baseline applied.
    pub baseline_events_applied: Vec<String>,
    /// The plant's envelope and the seconds each limit bound (`None`: no
    /// `[vibrator]`, an ideal force source).
    pub vibrator: Option<VibratorReport>,
    /// The Modbus TCP device's counters and latencies (`--controller
    /// modbus` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modbus: Option<ModbusReport>,
    /// Where the launcher's wall time went, up to this report (`None`: a
    /// report written before the launcher measured it).
    #[serde(default)]
    pub timing: Option<RunTiming>,
}

/// The launcher's wall time by stage, s, up to the run report. The report
/// is then added to the recording, which it cannot time itself: the log's
/// last line and `surfvib bench run` give that remainder.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunTiming {
    /// Checks of the input, the run directory and its config, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub plan_s: f64,
    /// The processes' start-up before the plant's first tick and their
    /// shut-down after its last (recording summary, their reports): the
    /// processes' wall time less the tick loop's, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub start_stop_s: f64,
    /// The plant's tick loop (its `wall_time_s`), s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub run_s: f64,
    /// Compute time of the no-vibration baseline on its own thread, s
    /// (`None`: no baseline).
    pub baseline_s: Option<f64>,
    /// The baseline ran beside the plant (lockstep runs whose length was
    /// known before they started) rather than after it.
    pub baseline_beside_run: bool,
    /// The baseline was read from the cache of earlier runs' baselines
    /// (same executable, config, survey, duration and settle), not computed.
    #[serde(default)]
    pub baseline_cached: bool,
    /// How long the launcher waited for the baseline after the processes
    /// ended, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub baseline_wait_s: f64,
    /// Drawing the run's pictures from the recording, s (`None`: none drawn).
    pub plots_s: Option<f64>,
    /// Reading the processes' reports and building this one, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub report_s: f64,
    /// From the processes' end to this report, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub post_run_s: f64,
    /// From the launcher's start to this report, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub total_s: f64,
    /// Nodes times the solver steps the plant made.
    pub node_steps: u64,
    /// The tick loop's wall time per node-step, ns (the kernel alone:
    /// `surfvib bench solver`).
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub run_ns_per_node_step: f64,
    /// `total_s` per node-step, ns.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub total_ns_per_node_step: f64,
}

/// The offline run without vibration the run is compared with.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BaselineReport {
    /// How it was made.
    pub what: String,
    /// Mean weight on bit, kN.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wob_mean_kn: f64,
    /// Standard deviation of the weight on bit, kN.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub wob_std_kn: f64,
    /// Mean rate of penetration, m/h.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub rop_mean_m_per_h: f64,
    /// Largest windowed RMS acceleration along the string, g.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub rms_max_g: f64,
}

/// The run's latency paths (see `LATENCY_PATHS` in the launcher), us.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunLatency {
    /// Plant -> controller sample, one way (`None`: external controller).
    pub sample: Option<SampleLatency>,
    /// Controller -> plant command, one way.
    pub command: LatencySummary,
    /// Sample sent -> its command received.
    pub round_trip: LatencySummary,
    /// Plant tick start after its deadline.
    pub tick_lateness: LatencySummary,
    /// Plant tick compute time.
    pub tick_compute: LatencySummary,
}
