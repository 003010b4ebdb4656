//! The reports the processes of a run write, as typed structs: the plant's
//! (`plant-report.json`), the controller's (`controller-report.json`) and
//! the launcher's run report (`run-report.json`, also `surfvib run --json`).
//!
//! The writer serializes the struct and every reader deserializes it, so a
//! renamed or missing key is a compile error or a refused file, never a
//! silent `null`. Field names are the JSON keys, which carry their units;
//! `Option` is a value that may be `null` (not measured, not reported).
//! A non-finite float is written as `null` (serde_json's rule); a plain
//! `f64` field reads such a `null` back as NaN ([`f64_or_nan`]), so one
//! non-finite number does not make a whole report unreadable.

pub mod controller;
pub mod plant;
pub mod run;

pub use controller::ControllerReport;
pub use plant::PlantReport;
pub use run::RunReport;

use serde::{Deserialize, Deserializer, Serialize};

/// Reads a plain `f64` field that was written from a non-finite value
/// (`null`, serde_json's spelling of NaN and the infinities) as NaN: the
/// reader then shows that one value as not a number instead of refusing
/// the report, and losing everything else in it.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Counts of the commands the plant's actuator refused, by reason.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RejectedByReason {
    /// NaN or infinite amplitude or frequency, commands.
    pub not_finite: u64,
    /// Amplitude negative or above the limit, commands.
    pub amplitude_out_of_range: u64,
    /// Frequency outside the limits of an enabled command, commands.
    pub frequency_out_of_range: u64,
    /// `enable` neither 0 nor 1, commands.
    pub bad_enable: u64,
    /// Answering a tick not sampled yet, commands.
    pub future_tick: u64,
    /// Another protocol version, commands.
    pub wrong_version: u64,
}

/// A plant latency histogram summarized (every value known: an empty
/// histogram reads 0 with `count` 0).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Median, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p50: f64,
    /// 90th percentile, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p90: f64,
    /// 99th percentile, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p99: f64,
    /// 99.9th percentile, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p999: f64,
    /// 99.99th percentile, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub p9999: f64,
    /// Largest value, us.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max: f64,
    /// Values recorded.
    pub count: u64,
}

/// The vibrator's envelope and what it did (the plant's `[vibrator]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VibratorReport {
    pub envelope: Envelope,
    /// Simulated time each limit cut the force.
    pub bound_s: BoundS,
    /// Largest piston excursion about the mean position, m.
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_stroke_m: f64,
    /// Largest piston speed, m/s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_piston_speed_m_s: f64,
    /// Largest dynamic force, kN.
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_force_kn: f64,
    /// Largest hydraulic power, kW.
    #[serde(deserialize_with = "f64_or_nan")]
    pub peak_power_kw: f64,
}

/// The vibrator's limits.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Half-stroke about the mean position, m.
    #[serde(deserialize_with = "f64_or_nan")]
    pub stroke_m: f64,
    /// Peak piston speed, m/s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_piston_speed_m_s: f64,
    /// Largest dynamic force about the static hook load, kN.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_force_kn: f64,
    /// Largest hydraulic power, kW.
    #[serde(deserialize_with = "f64_or_nan")]
    pub max_power_kw: f64,
}

/// Seconds of simulated time each vibrator limit bound.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundS {
    /// The stroke limit cut the force, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub stroke: f64,
    /// The piston speed (flow) limit cut the force, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub speed: f64,
    /// The force limit cut the force, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub force: f64,
    /// The power limit cut the force, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub power: f64,
    /// Any limit cut the force, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub any: f64,
    /// Stroke or speed exceeded because force or power could not hold it, s.
    #[serde(deserialize_with = "f64_or_nan")]
    pub overrun: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_number_reads_back_as_nan_and_the_rest_of_the_report_stays() {
        let written = PlantReport {
            mode: "lockstep".into(),
            ticks: 7,
            wob_mean_kn: f64::NAN,
            realtime_factor: f64::INFINITY,
            ..PlantReport::default()
        };
        let json = serde_json::to_string(&written).unwrap();
        assert!(json.contains("\"wob_mean_kn\":null"), "{json}");
        let read: PlantReport = serde_json::from_str(&json).unwrap();
        assert!(read.wob_mean_kn.is_nan());
        assert!(read.realtime_factor.is_nan());
        assert_eq!((read.mode.as_str(), read.ticks), ("lockstep", 7));
        // A missing key is still refused.
        let without = json.replace("\"wob_mean_kn\":null,", "");
        assert!(serde_json::from_str::<PlantReport>(&without).is_err());
    }
}
