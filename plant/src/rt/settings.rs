//! What the plant tells its controllers about itself: the
//! [`PlantSettings`] payload of the settings service, built from the loop's
//! settings, the drive limits, the telemetry channel and the model (pure).
//!
//! A controller reads it instead of repeating the plant's flags (control
//! period, tick, limits), so the two cannot disagree; docs/controller-contract.md
//! describes every field.

use surfvib_shared::config::TelemetryMode;
use surfvib_shared::units::STANDARD_GRAVITY;
use surfvib_shared::wire::{
    PlantSettings, FLAG_ENVELOPE, FLAG_LOCKSTEP, PROTOCOL_VERSION, TELEMETRY_IDEAL,
    TELEMETRY_MUD_PULSE, TELEMETRY_WIRED,
};

use super::actuator::DriveLimits;
use super::tick_loop::{Settings, LOCKSTEP_GIVE_UP};
use crate::model::telemetry::TelemetryConfig;
use crate::model::Model;

/// The settings at the start of a run (revision 1).
pub fn at_start(
    s: &Settings,
    limits: &DriveLimits,
    idle_frequency_hz: f64,
    telemetry: &TelemetryConfig,
    model: &Model,
) -> PlantSettings {
    let tick_s = s.tick_ns as f64 * 1e-9;
    let mut flags = 0;
    if s.lockstep {
        flags |= FLAG_LOCKSTEP;
    }
    let mut envelope = [0.0; 4];
    if let Some(v) = model.vibrator_spec() {
        flags |= FLAG_ENVELOPE;
        envelope = [v.stroke, v.max_speed, v.max_force, v.max_power];
    }
    let published = PlantSettings {
        protocol_version: PROTOCOL_VERSION,
        flags,
        revision: 1,
        tick_s,
        control_period_s: (s.control_ticks * s.tick_ns) as f64 * 1e-9,
        control_period_ticks: s.control_ticks,
        ticks: s.ticks,
        duration_s: s.ticks as f64 * tick_s,
        watchdog_s: s.watchdog_ns as f64 * 1e-9,
        lockstep_timeout_s: if s.lockstep {
            s.lockstep_timeout_ns as f64 * 1e-9
        } else {
            0.0
        },
        lockstep_give_up: LOCKSTEP_GIVE_UP,
        idle_frequency_hz,
        telemetry_mode: match telemetry.mode {
            TelemetryMode::Ideal => TELEMETRY_IDEAL,
            TelemetryMode::Wired => TELEMETRY_WIRED,
            TelemetryMode::MudPulse => TELEMETRY_MUD_PULSE,
        },
        reserved: 0,
        telemetry_refresh_s: telemetry.refresh_interval_s(),
        telemetry_latency_s: telemetry.latency_s,
        telemetry_stale_after_s: telemetry.stale_after_s,
        wob_average_s: telemetry.wob_average_s,
        rms_window_s: model.rms_window_s(),
        gravity_m_s2: STANDARD_GRAVITY,
        envelope_stroke_m: envelope[0],
        envelope_max_speed_m_s: envelope[1],
        envelope_max_force_n: envelope[2],
        envelope_max_power_w: envelope[3],
        top_impedance_n_s_m: model.top_impedance(),
        ..PlantSettings::default()
    };
    with_limits(&published, limits, 1)
}

/// `published` with the drive limits `limits`, as revision `revision`.
pub fn with_limits(
    published: &PlantSettings,
    limits: &DriveLimits,
    revision: u64,
) -> PlantSettings {
    PlantSettings {
        revision,
        max_amplitude_n: limits.max_amplitude,
        min_frequency_hz: limits.min_frequency,
        max_frequency_hz: limits.max_frequency,
        amplitude_rate_n_per_s: limits.amplitude_rate,
        frequency_rate_hz_per_s: limits.frequency_rate,
        ..*published
    }
}

/// The drive limits `published` holds.
pub fn limits_of(published: &PlantSettings) -> DriveLimits {
    DriveLimits {
        max_amplitude: published.max_amplitude_n,
        min_frequency: published.min_frequency_hz,
        max_frequency: published.max_frequency_hz,
        amplitude_rate: published.amplitude_rate_n_per_s,
        frequency_rate: published.frequency_rate_hz_per_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelSpec;
    use surfvib_shared::config::Config;

    fn settings(lockstep: bool) -> Settings {
        Settings {
            tick_ns: 2_000_000,
            ticks: 5_000,
            control_ticks: 25,
            lockstep,
            lockstep_timeout_ns: 1_000_000_000,
            watchdog_ns: 500_000_000,
            spin_guard_ns: 0,
            max_catchup_ticks: 10,
            wait_for_controller_ns: 0,
            settle_ticks: 0,
            sections: None,
            fault_nan_at_tick: None,
        }
    }

    #[test]
    fn every_field_comes_from_the_plant_in_si() {
        let config = Config::paper_default();
        let model = Model::new(&ModelSpec::from_config(&config, None).unwrap()).unwrap();
        let telemetry = TelemetryConfig::mud_pulse();
        let limits = DriveLimits::from_config(&config.vibrator);
        let p = at_start(&settings(true), &limits, 10.0, &telemetry, &model);
        assert_eq!(p.protocol_version, PROTOCOL_VERSION);
        assert_eq!(p.revision, 1);
        assert_eq!(p.flags & FLAG_LOCKSTEP, FLAG_LOCKSTEP);
        assert_eq!(
            p.flags & FLAG_ENVELOPE,
            FLAG_ENVELOPE,
            "hydraulic by default"
        );
        assert_eq!(
            (p.tick_s, p.control_period_ticks, p.ticks),
            (0.002, 25, 5_000)
        );
        assert!((p.control_period_s - 0.05).abs() < 1e-12);
        assert!((p.duration_s - 10.0).abs() < 1e-9);
        assert_eq!((p.watchdog_s, p.lockstep_timeout_s), (0.5, 1.0));
        assert_eq!(p.lockstep_give_up, LOCKSTEP_GIVE_UP);
        assert_eq!(p.max_amplitude_n, 50e3);
        assert_eq!((p.min_frequency_hz, p.max_frequency_hz), (0.5, 40.0));
        assert_eq!(p.amplitude_rate_n_per_s, 10e3);
        assert_eq!(p.frequency_rate_hz_per_s, 5.0);
        assert_eq!(p.idle_frequency_hz, 10.0);
        assert_eq!(p.telemetry_mode, TELEMETRY_MUD_PULSE);
        assert!((p.telemetry_refresh_s - 30.5).abs() < 1e-12);
        assert_eq!(p.telemetry_latency_s, 3.0);
        assert!((p.rms_window_s - 1.0).abs() < 1e-3, "{}", p.rms_window_s);
        assert_eq!(p.gravity_m_s2, 9.80665);
        assert_eq!(p.envelope_stroke_m, 0.075);
        assert_eq!(p.envelope_max_force_n, 60e3);
        assert_eq!(p.top_impedance_n_s_m, model.top_impedance());
        let real_time = at_start(&settings(false), &limits, 10.0, &telemetry, &model);
        assert_eq!(real_time.flags & FLAG_LOCKSTEP, 0);
        assert_eq!(real_time.lockstep_timeout_s, 0.0, "no waiting in real time");
    }

    #[test]
    fn a_change_of_limits_is_a_new_revision_of_the_same_settings() {
        let config = Config::paper_default();
        let model = Model::new(&ModelSpec::from_config(&config, None).unwrap()).unwrap();
        let limits = DriveLimits::from_config(&config.vibrator);
        let p = at_start(
            &settings(false),
            &limits,
            10.0,
            &TelemetryConfig::ideal(),
            &model,
        );
        let derated = DriveLimits {
            max_amplitude: 20e3,
            ..limits
        };
        let q = with_limits(&p, &derated, 2);
        assert_eq!((q.revision, q.max_amplitude_n), (2, 20e3));
        assert_eq!(limits_of(&q), derated);
        assert_eq!(limits_of(&p), limits);
        assert_eq!(
            q,
            PlantSettings {
                revision: 2,
                max_amplitude_n: 20e3,
                ..p
            }
        );
    }
}
