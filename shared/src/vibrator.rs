//! The `[vibrator]` section: the surface vibrator's drive limits (what
//! the plant accepts as a command and how fast it follows one) and its
//! machine model, an ideal force source or a hydraulic machine with a
//! stroke, flow (peak piston speed), force and power envelope.
//!
//! The section is always there logically: a config without it, or with
//! only some of its keys, takes the defaults below. `model` decides whether
//! the envelope applies:
//!
//! - `"hydraulic"`: the envelope keys limit what the vibrator delivers. The
//!   default when `operation.excitation = "force"`;
//! - `"ideal"`: the commanded force is always delivered (the plant before
//!   the envelope existed). The default when `operation.excitation =
//!   "displacement"`, because the envelope is a force actuator's; an explicit
//!   `"hydraulic"` with displacement excitation is refused.
//!
//! The drive limits apply with either model. Their defaults are the plant's
//! long-standing ones (they were the `surfvib-plant` flags' defaults, and
//! the flags now override these keys): `max_amplitude_kn = 50`,
//! `min_frequency_hz = 0.5`, `max_frequency_hz = 40`,
//! `amplitude_rate_kn_per_s = 10` (a full 50 kN in 5 s, so a command never
//! jerks the string), `frequency_rate_hz_per_s = 5`. A scenario's
//! `actuator_limits` event changes them mid-run and takes the same ranges.
//!
//! The envelope defaults are assumptions, not measurements of a drill-string
//! vibrator (none is published with its envelope). They are sized like a
//! seismic vibrator's actuator, the closest hydraulic machine with published
//! figures, and so that the default drive range (up to 50 kN, 0.5-40 Hz)
//! meets the stroke at low frequency and the flow in the middle:
//!
//! - `stroke_m = 0.075` (half-amplitude about the mean): conventional seismic
//!   vibrators' reaction-mass strokes are about 3 in (7.6 cm) each way; INOVA's
//!   low-frequency vibrator extended it to 18.1 cm peak to peak, i.e. about
//!   +-9 cm (Z. Wei, "A new generation low frequency seismic vibrator", SEG
//!   2010). On the paper's pipe (Z = 138 kN s/m) it caps the force at about
//!   Z omega X = 65 kN at 1 Hz and 33 kN at 0.5 Hz.
//! - `max_piston_speed_m_s = 0.5`: a flow limit. A 60 kN actuator at 21 MPa
//!   (3000 psi) has a piston area of about 29 cm^2; 0.5 m/s of it is about
//!   86 L/min (23 gal/min), one large servo-valve's rated flow. It caps the
//!   force at Z v = 69 kN on the paper's pipe.
//! - `max_force_kn = 60`: the dynamic force about the static hook load, 20%
//!   above the default `max_amplitude_kn` of 50, so a full command is
//!   delivered where stroke and flow allow.
//! - `max_power_kw = 30`: hydraulic power, supply pressure times flow
//!   (21 MPa x 86 L/min); on a pure wave load F v = F^2 / Z peaks at 26 kW for
//!   60 kN, so it binds only where the string's load is more than resistive.

use serde::{Deserialize, Serialize};

use crate::checks::{shown as num, Bound, Checks, Range};
use crate::config::{Excitation, MAX_FORCE_KN};
use crate::scenario::DriveLimitKeys;

/// Default half-stroke, m (see the module docs for the source).
pub const DEFAULT_STROKE_M: f64 = 0.075;
/// Default peak piston speed, m/s.
pub const DEFAULT_MAX_PISTON_SPEED_M_S: f64 = 0.5;
/// Default dynamic force limit, kN.
pub const DEFAULT_MAX_FORCE_KN: f64 = 60.0;
/// Default hydraulic power limit, kW.
pub const DEFAULT_MAX_POWER_KW: f64 = 30.0;
/// Default largest commanded force amplitude, kN.
pub const DEFAULT_MAX_AMPLITUDE_KN: f64 = 50.0;
/// Default lowest commanded frequency, Hz.
pub const DEFAULT_MIN_FREQUENCY_HZ: f64 = 0.5;
/// Default highest commanded frequency, Hz.
pub const DEFAULT_MAX_FREQUENCY_HZ: f64 = 40.0;
/// Default amplitude rate limit, kN/s.
pub const DEFAULT_AMPLITUDE_RATE_KN_PER_S: f64 = 10.0;
/// Default frequency rate limit, Hz/s.
pub const DEFAULT_FREQUENCY_RATE_HZ_PER_S: f64 = 5.0;

/// Largest accepted hydraulic power, kW (10 MW: far beyond any rig's
/// hydraulics, so a unit slip such as W for kW is caught).
pub const MAX_POWER_KW: f64 = 10_000.0;
/// Largest accepted drive frequency, Hz (also the `surfvib-plant` flags').
pub const MAX_DRIVE_FREQUENCY_HZ: f64 = 1_000.0;
/// Largest accepted amplitude rate limit, kN/s (a 10 MN swing in 10 ms:
/// any larger number is a unit slip).
pub const MAX_AMPLITUDE_RATE_KN_PER_S: f64 = 1e6;
/// Largest accepted frequency rate limit, Hz/s.
pub const MAX_FREQUENCY_RATE_HZ_PER_S: f64 = 1e4;

/// The drive limits' allowed ranges, shared by `[vibrator]` and the
/// scenario's `actuator_limits` event so that both accept the same values.
pub(crate) const DRIVE_AMPLITUDE: Range = Range::closed(0.0, MAX_FORCE_KN);
pub(crate) const DRIVE_FREQUENCY: Range =
    Range::new(Bound::Excl(0.0), Bound::Incl(MAX_DRIVE_FREQUENCY_HZ));
pub(crate) const DRIVE_AMPLITUDE_RATE: Range =
    Range::new(Bound::Excl(0.0), Bound::Incl(MAX_AMPLITUDE_RATE_KN_PER_S));
pub(crate) const DRIVE_FREQUENCY_RATE: Range =
    Range::new(Bound::Excl(0.0), Bound::Incl(MAX_FREQUENCY_RATE_HZ_PER_S));

/// What the vibrator is as a machine (`vibrator.model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VibratorModel {
    /// A hydraulic machine: the stroke, piston speed, force and power
    /// envelope limits what it delivers.
    Hydraulic,
    /// An ideal force source: the commanded force is always delivered.
    Ideal,
}

impl VibratorModel {
    /// The name as written in TOML.
    pub fn name(self) -> &'static str {
        match self {
            VibratorModel::Hydraulic => "hydraulic",
            VibratorModel::Ideal => "ideal",
        }
    }
}

/// The vibrator (`[vibrator]`): its model, envelope and drive limits. Every
/// key is optional, and so is the section (absent: every default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
// A key left out takes its value from `Vibrator::default()`.
#[serde(deny_unknown_fields, default)]
pub struct Vibrator {
    /// `"hydraulic"` or `"ideal"`. Absent: `"hydraulic"` with force
    /// excitation, `"ideal"` with displacement excitation (see
    /// [`Vibrator::effective_model`]). Kept absent rather than filled in, so
    /// that a config inheriting this section from a `base` follows its own
    /// excitation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<VibratorModel>,
    /// Half-amplitude of the piston travel about its mean position, m, in
    /// (0, 1]. Default 0.075.
    pub stroke_m: f64,
    /// Peak piston speed relative to its mount (the oil flow limit), m/s, in
    /// (0, 10]. Default 0.5.
    pub max_piston_speed_m_s: f64,
    /// Largest dynamic force about the static hook load, kN, in (0, 10000].
    /// Default 60.
    pub max_force_kn: f64,
    /// Largest hydraulic power |F v|, kW, in (0, 10000]. Default 30.
    pub max_power_kw: f64,
    /// Largest commanded force amplitude, kN, in [0, 10000] (0: the
    /// vibrator is off). Default 50.
    pub max_amplitude_kn: f64,
    /// Lowest commanded frequency, Hz, in (0, 1000]. Default 0.5.
    pub min_frequency_hz: f64,
    /// Highest commanded frequency, Hz, in (0, 1000], at least
    /// `min_frequency_hz`. Default 40.
    pub max_frequency_hz: f64,
    /// How fast the applied amplitude follows a command, kN/s, in (0, 1e6].
    /// Default 10.
    pub amplitude_rate_kn_per_s: f64,
    /// How fast the applied frequency follows a command, Hz/s, in (0, 1e4].
    /// Default 5.
    pub frequency_rate_hz_per_s: f64,
}

impl Default for Vibrator {
    fn default() -> Vibrator {
        Vibrator {
            model: None,
            stroke_m: DEFAULT_STROKE_M,
            max_piston_speed_m_s: DEFAULT_MAX_PISTON_SPEED_M_S,
            max_force_kn: DEFAULT_MAX_FORCE_KN,
            max_power_kw: DEFAULT_MAX_POWER_KW,
            max_amplitude_kn: DEFAULT_MAX_AMPLITUDE_KN,
            min_frequency_hz: DEFAULT_MIN_FREQUENCY_HZ,
            max_frequency_hz: DEFAULT_MAX_FREQUENCY_HZ,
            amplitude_rate_kn_per_s: DEFAULT_AMPLITUDE_RATE_KN_PER_S,
            frequency_rate_hz_per_s: DEFAULT_FREQUENCY_RATE_HZ_PER_S,
        }
    }
}

impl Vibrator {
    /// The model in force: `model` when given, else the one that fits the
    /// excitation (the envelope is a force actuator's).
    pub fn effective_model(&self, excitation: Excitation) -> VibratorModel {
        self.model.unwrap_or(match excitation {
            Excitation::Force => VibratorModel::Hydraulic,
            Excitation::Displacement => VibratorModel::Ideal,
        })
    }

    /// The drive limits as an `actuator_limits` event would give them
    /// (every key), kN and Hz as written.
    pub fn drive(&self) -> DriveLimitKeys {
        DriveLimitKeys {
            max_amplitude_kn: Some(self.max_amplitude_kn),
            min_frequency_hz: Some(self.min_frequency_hz),
            max_frequency_hz: Some(self.max_frequency_hz),
            amplitude_rate_kn_per_s: Some(self.amplitude_rate_kn_per_s),
            frequency_rate_hz_per_s: Some(self.frequency_rate_hz_per_s),
        }
    }

    /// Records every out-of-range value, naming the key.
    pub(crate) fn check(&self, c: &mut Checks, excitation: Excitation) {
        if self.model == Some(VibratorModel::Hydraulic) && excitation == Excitation::Displacement {
            c.fail(
                "vibrator.model",
                "\"hydraulic\"",
                "applies to a force actuator only: set vibrator.model = \"ideal\" (or leave \
                 it out) or operation.excitation = \"force\"",
            );
        }
        c.number(
            "vibrator.stroke_m",
            self.stroke_m,
            Range::new(Bound::Excl(0.0), Bound::Incl(1.0)),
            " m",
            " (half the piston travel; seismic vibrators ~0.075-0.09)",
        );
        c.number(
            "vibrator.max_piston_speed_m_s",
            self.max_piston_speed_m_s,
            Range::new(Bound::Excl(0.0), Bound::Incl(10.0)),
            " m/s",
            "",
        );
        c.number(
            "vibrator.max_force_kn",
            self.max_force_kn,
            Range::new(Bound::Excl(0.0), Bound::Incl(MAX_FORCE_KN)),
            " kN",
            "",
        );
        c.number(
            "vibrator.max_power_kw",
            self.max_power_kw,
            Range::new(Bound::Excl(0.0), Bound::Incl(MAX_POWER_KW)),
            " kW",
            "",
        );
        check_drive(c, "vibrator", &self.drive());
    }
}

/// Checks drive limits against the ranges `[vibrator]` and the scenario's
/// `actuator_limits` event share, naming each `{prefix}.{key}`; a key that
/// is `None` was not given. `max_frequency_hz` must be at least
/// `min_frequency_hz` when both are given and valid.
pub(crate) fn check_drive(c: &mut Checks, prefix: &str, d: &DriveLimitKeys) {
    let f = |key: &str| format!("{prefix}.{key}");
    if let Some(x) = d.max_amplitude_kn {
        c.number(
            &f("max_amplitude_kn"),
            x,
            DRIVE_AMPLITUDE,
            " kN",
            " (0 turns the vibrator off)",
        );
    }
    let lo = d
        .min_frequency_hz
        .filter(|&x| c.number(&f("min_frequency_hz"), x, DRIVE_FREQUENCY, " Hz", ""));
    let hi = d
        .max_frequency_hz
        .filter(|&x| c.number(&f("max_frequency_hz"), x, DRIVE_FREQUENCY, " Hz", ""));
    if let (Some(lo), Some(hi)) = (lo, hi) {
        if hi < lo {
            c.fail(
                f("max_frequency_hz"),
                num(hi),
                format!("must be at least {} = {}", f("min_frequency_hz"), num(lo)),
            );
        }
    }
    if let Some(x) = d.amplitude_rate_kn_per_s {
        c.number(
            &f("amplitude_rate_kn_per_s"),
            x,
            DRIVE_AMPLITUDE_RATE,
            " kN/s",
            "",
        );
    }
    if let Some(x) = d.frequency_rate_hz_per_s {
        c.number(
            &f("frequency_rate_hz_per_s"),
            x,
            DRIVE_FREQUENCY_RATE,
            " Hz/s",
            "",
        );
    }
}

/// The largest force amplitude (N) an envelope allows at `frequency_hz` on
/// a wave (resistive) load `F = Z v` at the top, `z` = A sqrt(E rho)
/// (N s/m): `min(F_max, Z omega X_max, Z v_max, sqrt(P_max Z))`. On a wave
/// load the top moves `F / (Z omega)` (the stroke term), at `F / Z` (the
/// flow term), and the power peaks at `F^2 / Z`. Standing waves on a finite
/// string make the real motion larger or smaller than this, so it is an
/// estimate; the plant applies the envelope on the real motion. A term
/// whose numbers are not finite and positive does not cap.
pub fn wave_load_force_cap(
    stroke_m: f64,
    max_speed_m_s: f64,
    max_force_n: f64,
    max_power_w: f64,
    z: f64,
    frequency_hz: f64,
) -> f64 {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let mut cap = f64::INFINITY;
    if ok(max_force_n) {
        cap = cap.min(max_force_n);
    }
    if ok(z) {
        if ok(stroke_m) && ok(frequency_hz) {
            cap = cap.min(z * std::f64::consts::TAU * frequency_hz * stroke_m);
        }
        if ok(max_speed_m_s) {
            cap = cap.min(z * max_speed_m_s);
        }
        if ok(max_power_w) {
            cap = cap.min((max_power_w * z).sqrt());
        }
    }
    cap
}

#[cfg(test)]
mod tests {
    use super::VibratorModel;
    use crate::config::{Config, ConfigError, PAPER_TOML};

    fn with(section: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(&format!("{PAPER_TOML}\n{section}\n"), "test.toml")
    }

    fn displacement() -> String {
        PAPER_TOML.replace("excitation = \"force\"", "excitation = \"displacement\"")
    }

    /// (field, value) of a validation error; panics on any other error.
    fn invalid(e: &ConfigError) -> (&str, &str) {
        match e {
            ConfigError::Invalid { field, value, .. } => (field, value),
            other => panic!("not a validation error: {other}"),
        }
    }

    const ENVELOPE_KEYS: [&str; 4] = [
        "stroke_m",
        "max_piston_speed_m_s",
        "max_force_kn",
        "max_power_kw",
    ];
    const DRIVE_KEYS: [&str; 5] = [
        "max_amplitude_kn",
        "min_frequency_hz",
        "max_frequency_hz",
        "amplitude_rate_kn_per_s",
        "frequency_rate_hz_per_s",
    ];

    #[test]
    fn an_absent_section_takes_every_default() {
        // The embedded paper config lists the section only in comments.
        let paper = Config::paper_default();
        assert_eq!(paper.vibrator, super::Vibrator::default());
        assert_eq!(paper.vibrator_model(), VibratorModel::Hydraulic);
        let v = paper.vibrator;
        assert_eq!(v.model, None);
        assert_eq!(v.max_amplitude_kn, 50.0);
        assert_eq!(v.min_frequency_hz, 0.5);
        assert_eq!(v.max_frequency_hz, 40.0);
        assert_eq!(v.amplitude_rate_kn_per_s, 10.0);
        assert_eq!(v.frequency_rate_hz_per_s, 5.0);
    }

    #[test]
    fn omitted_keys_take_the_defaults() {
        let cfg = with("[vibrator]\nstroke_m = 0.05\nmax_frequency_hz = 20").unwrap();
        let v = cfg.vibrator;
        assert_eq!(v.stroke_m, 0.05);
        assert_eq!(v.max_frequency_hz, 20.0);
        assert_eq!(v.max_piston_speed_m_s, super::DEFAULT_MAX_PISTON_SPEED_M_S);
        assert_eq!(v.max_force_kn, super::DEFAULT_MAX_FORCE_KN);
        assert_eq!(v.max_power_kw, super::DEFAULT_MAX_POWER_KW);
        assert_eq!(v.max_amplitude_kn, super::DEFAULT_MAX_AMPLITUDE_KN);
        assert_eq!(v.min_frequency_hz, super::DEFAULT_MIN_FREQUENCY_HZ);
        assert_eq!(
            v.amplitude_rate_kn_per_s,
            super::DEFAULT_AMPLITUDE_RATE_KN_PER_S
        );
        assert_eq!(
            v.frequency_rate_hz_per_s,
            super::DEFAULT_FREQUENCY_RATE_HZ_PER_S
        );
    }

    #[test]
    fn every_key_survives_the_recorded_configuration() {
        let cfg = with(
            "[vibrator]\nmodel = \"ideal\"\nstroke_m = 0.05\nmax_piston_speed_m_s = 0.4\n\
             max_force_kn = 55\nmax_power_kw = 25\nmax_amplitude_kn = 30\n\
             min_frequency_hz = 2\nmax_frequency_hz = 20\namplitude_rate_kn_per_s = 4\n\
             frequency_rate_hz_per_s = 1.5",
        )
        .unwrap();
        let text = cfg.to_toml();
        for key in ENVELOPE_KEYS.iter().chain(&DRIVE_KEYS).chain(&["model"]) {
            assert!(
                text.contains(&format!("\n{key} = ")),
                "{key} missing:\n{text}"
            );
        }
        let back = Config::from_toml_str(&text, "back.toml").unwrap();
        assert_eq!(back.vibrator, cfg.vibrator);
        assert_eq!(back.vibrator_model(), VibratorModel::Ideal);
        // Defaults come out explicitly too.
        let paper = Config::paper_default();
        let back = Config::from_toml_str(&paper.to_toml(), "back.toml").unwrap();
        assert_eq!(back, paper);
    }

    #[test]
    fn bad_values_name_the_key() {
        let cases = ENVELOPE_KEYS
            .iter()
            .map(|k| (*k, &["-1.0", "0.0", "nan", "inf", "-inf", "1e9"][..]))
            .chain([
                // 0 turns the vibrator off: allowed.
                ("max_amplitude_kn", &["-1.0", "nan", "inf", "1e9"][..]),
                (
                    "min_frequency_hz",
                    &["-1.0", "0.0", "nan", "inf", "1e9"][..],
                ),
                (
                    "max_frequency_hz",
                    &["-1.0", "0.0", "nan", "inf", "1e9"][..],
                ),
                (
                    "amplitude_rate_kn_per_s",
                    &["-1.0", "0.0", "nan", "inf", "1e9"][..],
                ),
                (
                    "frequency_rate_hz_per_s",
                    &["-1.0", "0.0", "nan", "inf", "1e9"][..],
                ),
            ]);
        for (key, bads) in cases {
            for bad in bads {
                let e = with(&format!("[vibrator]\n{key} = {bad}")).unwrap_err();
                let msg = e.to_string();
                let (field, value) = invalid(&e);
                assert_eq!(field, format!("vibrator.{key}"), "{msg}");
                assert_eq!(value, bad.trim_end_matches(".0"), "{msg}");
                assert!(msg.contains("must be"), "{msg}");
                assert!(
                    msg.contains(" in (") || msg.contains(" in ["),
                    "the range is named: {msg}"
                );
            }
        }
        assert!(with("[vibrator]\nmax_amplitude_kn = 0").is_ok());
    }

    #[test]
    fn the_drive_ranges_are_the_plant_flags() {
        // The largest value each key takes is what the plant's flags took.
        assert!(with(
            "[vibrator]\nmax_amplitude_kn = 10000\nmax_frequency_hz = 1000\n\
             amplitude_rate_kn_per_s = 1e6\nfrequency_rate_hz_per_s = 1e4"
        )
        .is_ok());
    }

    #[test]
    fn min_frequency_above_max_is_refused() {
        let e = with("[vibrator]\nmin_frequency_hz = 30\nmax_frequency_hz = 20").unwrap_err();
        assert_eq!(invalid(&e), ("vibrator.max_frequency_hz", "20"));
        assert!(
            e.to_string().contains("vibrator.min_frequency_hz = 30"),
            "{e}"
        );
        // Against the default of the other key, too.
        let e = with("[vibrator]\nmin_frequency_hz = 50").unwrap_err();
        assert_eq!(invalid(&e), ("vibrator.max_frequency_hz", "40"));
        assert!(with("[vibrator]\nmin_frequency_hz = 20\nmax_frequency_hz = 20").is_ok());
    }

    #[test]
    fn unknown_key_and_model_are_refused() {
        let e = with("[vibrator]\nstroke_mm = 75").unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("stroke_mm"), "{e}");
        let e = with("[vibrator]\nmodel = \"electric\"").unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("hydraulic"), "{e}");
    }

    #[test]
    fn the_model_follows_the_excitation_unless_given() {
        let ideal = Config::from_toml_str(&displacement(), "t.toml").unwrap();
        assert_eq!(ideal.vibrator_model(), VibratorModel::Ideal);
        // A section without `model` is fine with displacement: it is ideal.
        let cfg = Config::from_toml_str(
            &format!("{}\n[vibrator]\nstroke_m = 0.05\n", displacement()),
            "t.toml",
        )
        .unwrap();
        assert_eq!(cfg.vibrator_model(), VibratorModel::Ideal);
        let cfg = with("[vibrator]\nmodel = \"ideal\"").unwrap();
        assert_eq!(cfg.vibrator_model(), VibratorModel::Ideal);
        let cfg = with("[vibrator]\nmodel = \"hydraulic\"").unwrap();
        assert_eq!(cfg.vibrator_model(), VibratorModel::Hydraulic);
    }

    #[test]
    fn explicit_hydraulic_with_displacement_is_refused() {
        let text = format!("{}\n[vibrator]\nmodel = \"hydraulic\"\n", displacement());
        let e = Config::from_toml_str(&text, "t.toml").unwrap_err();
        assert_eq!(invalid(&e), ("vibrator.model", "\"hydraulic\""));
        assert!(e.to_string().contains("force actuator"), "{e}");
    }
}
