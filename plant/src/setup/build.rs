//! From a loaded config and the plant's options to everything a plant runs
//! on: the checked settings, the model, its telemetry channel, the scenario
//! timeline and the drive limits. The plant process, the benchmark harness
//! and the tests build their plants here, so they run the same plant.

use surfvib_shared::config::{Vibrator, MAX_FORCE_KN};
use surfvib_shared::flags::{at_most, non_negative, positive, shown, DAY_S};
use surfvib_shared::scenario::Event;
use surfvib_shared::vibrator::{
    MAX_AMPLITUDE_RATE_KN_PER_S, MAX_DRIVE_FREQUENCY_HZ, MAX_FREQUENCY_RATE_HZ_PER_S,
};

use super::{settle_s, DriveLimitFlags, Loaded, PlantOptions, SetupError};
use crate::model::telemetry::{TelemetryChannel, TelemetryConfig};
use crate::model::Model;
use crate::rt::actuator::{Actuator, DriveLimits};
use crate::rt::core::PlantCore;
use crate::rt::tick_loop::Settings;

/// A tick later than this many periods is not caught up: sim time slips.
const MAX_CATCHUP_TICKS: u64 = 10;

/// Everything a plant runs on, checked.
pub struct PlantSetup {
    pub model: Model,
    pub telemetry: TelemetryChannel,
    /// The scenario timeline (`scenario.events`; empty without a scenario).
    pub events: Vec<Event>,
    pub settings: Settings,
    pub limits: DriveLimits,
    /// The frequency the vibrator idles at before the first command, Hz.
    pub idle_frequency: f64,
}

impl PlantSetup {
    /// Checks `options` (each problem names its flag) and builds the plant
    /// of `loaded`.
    pub fn new(loaded: &Loaded, options: &PlantOptions) -> Result<PlantSetup, SetupError> {
        let o = options;
        let duration = at_most(
            "duration",
            positive("duration", o.duration, "s")?,
            DAY_S,
            "s",
        )?;
        let tick_s = at_most("tick-ms", positive("tick-ms", o.tick_ms, "ms")?, 1e3, "ms")? * 1e-3;
        let control_s = at_most(
            "control-period-ms",
            positive("control-period-ms", o.control_period_ms, "ms")?,
            DAY_S * 1e3,
            "ms",
        )? * 1e-3;
        let (spec, model) = loaded.model()?;
        let steps = tick_s / model.dt();
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return Err(SetupError(format!(
                "--tick-ms {} is not a whole number of solver steps of dt = {:.3e} s; use a multiple of {} ms or set numerics.dt_s",
                o.tick_ms,
                model.dt(),
                model.dt() * 1e3
            )));
        }
        let config = &loaded.config;
        let limits = drive_limits(&o.limits, &config.vibrator)?;
        let ns = |s: f64| (s * 1e9).round() as u64;
        // A timeout in ms, > 0 and at most a day, as ns.
        let timeout_ns = |flag: &str, ms: f64| -> Result<u64, String> {
            Ok(ns(at_most(
                flag,
                positive(flag, ms, "ms")?,
                DAY_S * 1e3,
                "ms",
            )? * 1e-3))
        };
        let settings = Settings {
            tick_ns: ns(tick_s),
            ticks: (duration / tick_s).round() as u64,
            control_ticks: (control_s / tick_s).round().max(1.0) as u64,
            lockstep: o.lockstep,
            lockstep_timeout_ns: timeout_ns("lockstep-timeout-ms", o.lockstep_timeout_ms)?,
            watchdog_ns: timeout_ns("watchdog-ms", o.watchdog_ms)?,
            spin_guard_ns: ns(at_most(
                "spin-us",
                non_negative("spin-us", o.spin_us, "us")?,
                1e6,
                "us",
            )? * 1e-6),
            max_catchup_ticks: MAX_CATCHUP_TICKS,
            wait_for_controller_ns: ns(at_most(
                "wait-for-controller-s",
                non_negative("wait-for-controller-s", o.wait_for_controller_s, "s")?,
                DAY_S,
                "s",
            )?),
            settle_ticks: (settle_s(duration) / tick_s).round() as u64,
            sections: spec.kickoff_landing,
            fault_nan_at_tick: None,
        };
        let telemetry = TelemetryChannel::new(TelemetryConfig::from_config(&config.telemetry))
            .map_err(|e| SetupError(format!("telemetry: {e}")))?;
        Ok(PlantSetup {
            telemetry,
            events: config
                .scenario
                .as_ref()
                .map_or_else(Vec::new, |s| s.events.clone()),
            idle_frequency: config.operation.frequency_hz.max(limits.min_frequency),
            model,
            settings,
            limits,
        })
    }

    /// The vibrator at rest, within the drive limits.
    pub fn actuator(&self) -> Actuator {
        Actuator::new(self.limits, self.idle_frequency)
    }

    /// The plant's per-tick logic with the scenario set, as the tick loop
    /// steps it (for in-process runs: harnesses and tests).
    pub fn into_core(self) -> Result<PlantCore, SetupError> {
        let actuator = self.actuator();
        let mut core = PlantCore::new(self.model, self.telemetry, actuator, self.settings.core());
        core.set_scenario(&self.events)?;
        if let Some(k) = self.settings.fault_nan_at_tick {
            core.poison_at(k);
        }
        Ok(core)
    }
}

/// The config's drive limits (`[vibrator]`) with each flag that was given
/// in place of its key. A flag's value is checked against the key's range
/// and named as the flag; the config's own values were checked when it loaded.
fn drive_limits(flags: &DriveLimitFlags, config: &Vibrator) -> Result<DriveLimits, String> {
    let mut v = *config;
    // (flag, its value, the key it replaces, 0 allowed, largest, unit).
    let checks = [
        (
            "max-amplitude-kn",
            flags.max_amplitude_kn,
            &mut v.max_amplitude_kn,
            true,
            MAX_FORCE_KN,
            "kN",
        ),
        (
            "min-frequency-hz",
            flags.min_frequency_hz,
            &mut v.min_frequency_hz,
            false,
            MAX_DRIVE_FREQUENCY_HZ,
            "Hz",
        ),
        (
            "max-frequency-hz",
            flags.max_frequency_hz,
            &mut v.max_frequency_hz,
            false,
            MAX_DRIVE_FREQUENCY_HZ,
            "Hz",
        ),
        (
            "amplitude-rate-kn-per-s",
            flags.amplitude_rate_kn_per_s,
            &mut v.amplitude_rate_kn_per_s,
            false,
            MAX_AMPLITUDE_RATE_KN_PER_S,
            "kN/s",
        ),
        (
            "frequency-rate-hz-per-s",
            flags.frequency_rate_hz_per_s,
            &mut v.frequency_rate_hz_per_s,
            false,
            MAX_FREQUENCY_RATE_HZ_PER_S,
            "Hz/s",
        ),
    ];
    for (flag, given, key, zero_ok, max, unit) in checks {
        if let Some(x) = given {
            let x = if zero_ok {
                non_negative(flag, x, unit)?
            } else {
                positive(flag, x, unit)?
            };
            *key = at_most(flag, x, max, unit)?;
        }
    }
    if v.min_frequency_hz > v.max_frequency_hz {
        // Name each side as the user set it: a flag, or the config's key.
        let side = |flag: Option<f64>, key: &str, x: f64| match flag {
            Some(_) => format!("--{} {}", key.replace('_', "-"), shown(x)),
            None => format!("the config's vibrator.{key} = {}", shown(x)),
        };
        return Err(format!(
            "{} must not exceed {}",
            side(
                flags.min_frequency_hz,
                "min_frequency_hz",
                v.min_frequency_hz
            ),
            side(
                flags.max_frequency_hz,
                "max_frequency_hz",
                v.max_frequency_hz
            )
        ));
    }
    Ok(DriveLimits::from_config(&v))
}
