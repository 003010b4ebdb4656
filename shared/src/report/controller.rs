//! `controller-report.json`: what `surfvib-controller` did, written at its
//! end whatever the ending.

use serde::{Deserialize, Serialize};

/// The controller's report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerReport {
    /// The control law's name.
    pub law: String,
    /// How it waited for samples: "busy", "event" or "listener".
    pub wait: String,
    /// The run's instance id.
    pub instance: String,
    /// Control period, ms.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub period_ms: f64,
    /// The plant's settings as the controller read them.
    pub plant_settings: PlantSettingsSeen,
    /// "final", "stopped", "plant_gone", "protocol_mismatch" or "failed".
    pub ending: String,
    /// Commands published.
    pub commands_sent: u64,
    /// Samples read.
    pub samples_seen: u64,
    /// Samples skipped (gaps in their ticks).
    pub samples_missed: u64,
    /// Times the plant started again under the controller.
    pub plant_restarts: u64,
    /// The newest sample's tick when the loop ended (where a stop came).
    pub last_tick: Option<u64>,
    /// The newest sample's simulated time when the loop ended, s.
    pub last_sim_time_s: Option<f64>,
    /// "SIGINT" or "SIGTERM" when a signal stopped it.
    pub stopped_by_signal: Option<String>,
    /// How long no sample came before the plant counted as gone, s.
    pub plant_silent_s: Option<f64>,
    /// Latency histograms, us.
    pub latency_us: ControllerLatency,
    /// The Modbus TCP device's counters (`--law modbus` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modbus: Option<ModbusReport>,
}

/// What the Modbus TCP device (a PLC as the controller) saw.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModbusReport {
    /// The address it listened on.
    pub listen: String,
    /// Word order of its 32-bit floats: "big" or "little".
    pub word_order: String,
    /// Heartbeat timeout, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub heartbeat_timeout_s: f64,
    /// Setpoint writes (enable, amplitude, frequency) accepted.
    pub setpoint_writes: u64,
    /// Heartbeat changes seen.
    pub heartbeats: u64,
    /// Writes refused with exception 3: a setpoint out of range or NaN, an
    /// enable other than 0 or 1 (and reads of 0 or more than 125 registers).
    pub rejected_values: u64,
    /// Requests refused with exception 2: an address outside the map, or a
    /// write of half a float.
    pub rejected_addresses: u64,
    /// Requests refused with exception 1: a function code not served.
    pub rejected_functions: u64,
    /// Writes refused with exception 6: another client holds the write.
    pub rejected_busy: u64,
    /// Control steps answered with "no vibration" before the first
    /// heartbeat (no PLC yet).
    pub steps_before_first_heartbeat: u64,
    /// Control steps without a command because the heartbeat was stale
    /// (the plant's watchdog then acts).
    pub steps_heartbeat_stale: u64,
    /// Times the heartbeat went stale.
    pub heartbeat_losses: u64,
    /// From an accepted setpoint write to the command that carries it, us.
    pub write_to_command_us: SampleLatency,
    /// From an accepted setpoint write to the plant's sample saying it
    /// applied the command carrying it, us: the PLC's write-to-actuator
    /// delay, up to the tick that reports it.
    pub write_to_applied_us: SampleLatency,
}

/// The plant's settings the controller ran with.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantSettingsSeen {
    /// The settings' revision.
    pub revision: u64,
    /// Plant tick, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub tick_s: f64,
    /// Control period, s.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub control_period_s: f64,
    /// Largest amplitude a command may ask for, kN.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub max_amplitude_kn: f64,
    /// Lowest frequency of an enabled command, Hz.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub min_frequency_hz: f64,
    /// Highest frequency of an enabled command, Hz.
    #[serde(deserialize_with = "super::f64_or_nan")]
    pub max_frequency_hz: f64,
}

/// The controller's latency histograms, us.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerLatency {
    /// Plant -> controller sample (one way), us.
    pub sample: SampleLatency,
}

/// A controller latency histogram summarized (`None`: nothing recorded,
/// `count` 0).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SampleLatency {
    /// Median, us.
    pub p50: Option<f64>,
    /// 90th percentile, us.
    pub p90: Option<f64>,
    /// 99th percentile, us.
    pub p99: Option<f64>,
    /// 99.9th percentile, us.
    pub p999: Option<f64>,
    /// Largest value, us.
    pub max: Option<f64>,
    /// Values recorded.
    pub count: u64,
}
