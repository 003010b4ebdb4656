//! The optional `[vibrator]` section: the surface vibrator as a hydraulic
//! machine with a stroke, flow (peak piston speed), force and power envelope.
//!
//! When the section is absent the plant keeps its ideal force source (the
//! commanded force is always delivered), so every existing run and number is
//! unchanged. When it is present, every key it omits takes the default below.
//!
//! The defaults are assumptions, not measurements of a drill-string
//! vibrator (none is published with its envelope). They are sized like a
//! seismic vibrator's actuator, the closest hydraulic machine with published
//! figures, and so that the plant's command range (up to 50 kN, 0.5-40 Hz)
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
//!   above the plant's command limit of 50 kN (`rt::actuator::Limits`), so a
//!   full command is delivered where stroke and flow allow.
//! - `max_power_kw = 30`: hydraulic power, supply pressure times flow
//!   (21 MPa x 86 L/min); on a pure wave load F v = F^2 / Z peaks at 26 kW for
//!   60 kN, so it binds only where the string's load is more than resistive.

use serde::{Deserialize, Serialize};

use crate::config::{num, Bound, Checks, Excitation, Range, MAX_FORCE_KN};

/// Default half-stroke, m (see the module docs for the source).
pub const DEFAULT_STROKE_M: f64 = 0.075;
/// Default peak piston speed, m/s.
pub const DEFAULT_MAX_PISTON_SPEED_M_S: f64 = 0.5;
/// Default dynamic force limit, kN.
pub const DEFAULT_MAX_FORCE_KN: f64 = 60.0;
/// Default hydraulic power limit, kW.
pub const DEFAULT_MAX_POWER_KW: f64 = 30.0;

/// Largest accepted hydraulic power, kW (10 MW: far beyond any rig's
/// hydraulics, so a unit slip such as W for kW is caught).
pub const MAX_POWER_KW: f64 = 10_000.0;

/// The vibrator's envelope (`[vibrator]`). Every key is optional; the
/// section itself is optional (absent: an ideal force source).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vibrator {
    /// Half-amplitude of the piston travel about its mean position, m, in
    /// (0, 1]. Default 0.075.
    #[serde(default = "default_stroke")]
    pub stroke_m: f64,
    /// Peak piston speed relative to its mount (the oil flow limit), m/s, in
    /// (0, 10]. Default 0.5.
    #[serde(default = "default_speed")]
    pub max_piston_speed_m_s: f64,
    /// Largest dynamic force about the static hook load, kN, in (0, 10000].
    /// Default 60.
    #[serde(default = "default_force")]
    pub max_force_kn: f64,
    /// Largest hydraulic power |F v|, kW, in (0, 10000]. Default 30.
    #[serde(default = "default_power")]
    pub max_power_kw: f64,
}

fn default_stroke() -> f64 {
    DEFAULT_STROKE_M
}
fn default_speed() -> f64 {
    DEFAULT_MAX_PISTON_SPEED_M_S
}
fn default_force() -> f64 {
    DEFAULT_MAX_FORCE_KN
}
fn default_power() -> f64 {
    DEFAULT_MAX_POWER_KW
}

impl Default for Vibrator {
    fn default() -> Vibrator {
        Vibrator {
            stroke_m: DEFAULT_STROKE_M,
            max_piston_speed_m_s: DEFAULT_MAX_PISTON_SPEED_M_S,
            max_force_kn: DEFAULT_MAX_FORCE_KN,
            max_power_kw: DEFAULT_MAX_POWER_KW,
        }
    }
}

impl Vibrator {
    /// Records every out-of-range value, naming the key. The envelope is that
    /// of a force actuator, so it needs `operation.excitation = "force"`.
    pub(crate) fn check(&self, c: &mut Checks, excitation: Excitation) {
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
        if excitation == Excitation::Displacement {
            c.fail(
                "vibrator",
                format!("{{ stroke_m = {} }}", num(self.stroke_m)),
                "applies to a force actuator only: remove [vibrator] or set \
                 operation.excitation = \"force\"",
            );
        }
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
    use crate::config::{Config, ConfigError, PAPER_TOML};

    fn with(section: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(&format!("{PAPER_TOML}\n{section}\n"), "test.toml")
    }

    #[test]
    fn absent_section_is_none() {
        assert_eq!(Config::paper_default().vibrator, None);
    }

    #[test]
    fn omitted_keys_take_the_defaults() {
        let cfg = with("[vibrator]\nstroke_m = 0.05").unwrap();
        let v = cfg.vibrator.unwrap();
        assert_eq!(v.stroke_m, 0.05);
        assert_eq!(v.max_piston_speed_m_s, super::DEFAULT_MAX_PISTON_SPEED_M_S);
        assert_eq!(v.max_force_kn, super::DEFAULT_MAX_FORCE_KN);
        assert_eq!(v.max_power_kw, super::DEFAULT_MAX_POWER_KW);
        // The section survives the recorded configuration.
        let back = Config::from_toml_str(&cfg.to_toml(), "back.toml").unwrap();
        assert_eq!(back.vibrator, cfg.vibrator);
    }

    #[test]
    fn bad_values_name_the_key() {
        for key in [
            "stroke_m",
            "max_piston_speed_m_s",
            "max_force_kn",
            "max_power_kw",
        ] {
            for bad in ["-1.0", "0.0", "nan", "inf", "1e9"] {
                let e = with(&format!("[vibrator]\n{key} = {bad}")).unwrap_err();
                let msg = e.to_string();
                match &e {
                    ConfigError::Invalid { field, .. } => {
                        assert_eq!(field, &format!("vibrator.{key}"), "{msg}")
                    }
                    other => panic!("{key} = {bad}: {other}"),
                }
                assert!(msg.contains("must be"), "{msg}");
            }
        }
    }

    #[test]
    fn unknown_key_is_refused() {
        let e = with("[vibrator]\nstroke_mm = 75").unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("stroke_mm"), "{e}");
    }

    #[test]
    fn displacement_excitation_is_refused() {
        let text = PAPER_TOML.replace("excitation = \"force\"", "excitation = \"displacement\"");
        let e = Config::from_toml_str(&format!("{text}\n[vibrator]\n"), "t.toml").unwrap_err();
        assert!(e.to_string().contains("vibrator"), "{e}");
    }
}
