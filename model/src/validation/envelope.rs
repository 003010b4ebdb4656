//! Check 16: the vibrator's envelope. Its four limits (stroke, piston
//! speed, force, power) are assumptions sized like a seismic vibrator's
//! (shared/src/vibrator.rs gives the sources), so each is varied about its
//! default, one at a time, at operating points where the stroke binds
//! (low frequency), where it nearly does, and where force and flow would
//! bind first (10 Hz). The ideal force source (no envelope) is the
//! reference. Info entries; the feasible region itself is a test
//! (plant/tests/integration/vibrator.rs, `feasible_region_is_min_of_force_stroke_and_flow`).

use surfvib_shared::vibrator::{
    DEFAULT_MAX_FORCE_KN, DEFAULT_MAX_PISTON_SPEED_M_S, DEFAULT_MAX_POWER_KW, DEFAULT_STROKE_M,
};

use super::{
    friction_name, kn, num, paper_config, run_offline, spec_of, Entry, Quality, Verdict,
    SECTION_ENVELOPE,
};
use crate::vibrator::VibratorSpec;

/// Operating points: amplitude (kN) and frequency (Hz).
pub const POINTS: [(f64, f64); 4] = [(30.0, 0.5), (50.0, 1.0), (50.0, 2.0), (50.0, 10.0)];

/// Each limit at about two thirds and twice its default (stroke: the
/// conventional seismic 50 mm and INOVA's low-frequency 90 mm, then
/// 100 mm).
pub const STROKES_M: [f64; 2] = [0.05, 0.1];
pub const SPEEDS_M_S: [f64; 2] = [0.3, 1.0];
pub const FORCES_KN: [f64; 2] = [40.0, 80.0];
pub const POWERS_KW: [f64; 2] = [15.0, 60.0];

fn times(q: Quality) -> (f64, f64) {
    (q.pick(30.0, 8.0), q.pick(10.0, 3.0))
}

/// The default envelope, SI.
pub fn default_spec() -> VibratorSpec {
    VibratorSpec {
        stroke: DEFAULT_STROKE_M,
        max_speed: DEFAULT_MAX_PISTON_SPEED_M_S,
        max_force: DEFAULT_MAX_FORCE_KN * 1e3,
        max_power: DEFAULT_MAX_POWER_KW * 1e3,
    }
}

/// The envelopes compared: a name and the envelope (`None`: ideal).
fn variants() -> Vec<(String, Option<VibratorSpec>)> {
    let d = default_spec();
    let mut v = vec![
        ("ideal force source".to_string(), None),
        ("default envelope".to_string(), Some(d)),
    ];
    for x in STROKES_M {
        v.push((
            format!("stroke {} mm", num(x * 1e3)),
            Some(VibratorSpec { stroke: x, ..d }),
        ));
    }
    for s in SPEEDS_M_S {
        v.push((
            format!("piston speed {} m/s", num(s)),
            Some(VibratorSpec { max_speed: s, ..d }),
        ));
    }
    for f in FORCES_KN {
        v.push((
            format!("force {} kN", num(f)),
            Some(VibratorSpec {
                max_force: f * 1e3,
                ..d
            }),
        ));
    }
    for p in POWERS_KW {
        v.push((
            format!("power {} kW", num(p)),
            Some(VibratorSpec {
                max_power: p * 1e3,
                ..d
            }),
        ));
    }
    v
}

/// Variants per group: the cases of [`group`] run in parallel.
pub const GROUP_SIZE: usize = 2;

/// How many groups [`group`] takes.
pub fn groups() -> usize {
    variants().len().div_ceil(GROUP_SIZE)
}

/// Mean WOB, RMS and where the envelope bound at every point, for the
/// variants of group `index` (ideal and default first, then each limit's
/// two values).
pub fn group(index: usize, q: Quality) -> Vec<Entry> {
    let (duration, settle) = times(q);
    let mut out = Vec::new();
    for (name, vibrator) in variants()
        .into_iter()
        .skip(index * GROUP_SIZE)
        .take(GROUP_SIZE)
    {
        for (amplitude_kn, frequency_hz) in POINTS {
            let mut cfg = paper_config();
            cfg.operation.amplitude_kn = amplitude_kn;
            cfg.operation.frequency_hz = frequency_hz;
            let mut spec = spec_of(&cfg);
            spec.vibrator = vibrator;
            let (r, _) = run_offline(&spec, duration, settle);
            let (envelope, peak_stroke) = match r.vibrator {
                Some((_, sat)) => (
                    sat.describe(r.stats.time),
                    format!("{:.1} mm", sat.peak_stroke * 1e3),
                ),
                None => ("ideal".to_string(), "-".to_string()),
            };
            let note = if index == 0 && out.is_empty() {
                format!(
                    "every row: paper case ({}, 60 kN nominal), {} s, statistics after {} s, one \
                     envelope limit changed from the default (stroke {} mm, piston speed {} m/s, \
                     force {} kN, power {} kW); envelope: the limit that cut the force longest and \
                     the share of the statistics time any limit did; peak stroke: the largest \
                     piston travel from its mount after the settle time",
                    friction_name(cfg.friction.model),
                    num(duration),
                    num(settle),
                    num(DEFAULT_STROKE_M * 1e3),
                    num(DEFAULT_MAX_PISTON_SPEED_M_S),
                    num(DEFAULT_MAX_FORCE_KN),
                    num(DEFAULT_MAX_POWER_KW)
                )
            } else {
                String::new()
            };
            out.push(Entry::new(
                SECTION_ENVELOPE,
                format!(
                    "{name}, {} kN @ {} Hz",
                    num(amplitude_kn),
                    num(frequency_hz)
                ),
                "",
                format!(
                    "mean WOB: {} | rms max: {:.3} g | envelope: {envelope} | peak stroke: {peak_stroke}",
                    kn(r.stats.wob_mean),
                    r.profile.rms_max_g(),
                ),
                Verdict::Info,
                note,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_variant_is_in_a_case() {
        let cases = super::super::all_cases()
            .iter()
            .filter(|c| c.name.starts_with("envelope,"))
            .count();
        assert_eq!(cases, super::groups());
    }
}
