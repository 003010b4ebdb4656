//! The run configuration: a TOML schema with unknown keys rejected.
//!
//! Units are part of every key name (`_m`, `_kn`, `_deg`, ...). The plant
//! converts to SI once, at model construction. [`Config::paper_default`] is the
//! paper's well, embedded from `configs/paper.toml`, so every command runs
//! without arguments.
//!
//! # Loading
//!
//! [`Config::from_toml_str`] (or [`Config::from_toml_bytes`] /
//! [`Config::from_file`]) parses and then validates. Parsing refuses unknown
//! keys, wrong types and missing fields with a [`ConfigError::Parse`] that
//! carries the line and column and the toml crate's own message (which names
//! the offending key and, for an unknown key, lists the expected ones).
//!
//! # Validation
//!
//! [`Config::validate`] happens once, after parsing, and reports the first
//! problem as a [`ConfigError::Invalid`] naming the field as a dotted path
//! (`string.sections[0].id_m`), the value and what is allowed;
//! [`Config::validate_all`] returns every problem. The rules are physical
//! plausibility, not solver stability (the time-step limit depends on the mesh
//! and is checked by the plant):
//!
//! - every number is finite: TOML has `nan` and `inf` literals, and a NaN
//!   would otherwise pass every `<` comparison and poison the simulation;
//! - lengths, densities, moduli and rates are positive, within ranges wide
//!   enough for any real rig (e.g. mud below 3000 kg/m3, Young's modulus
//!   1e9..1e12 Pa) so that a unit slip (mm for m, GPa for Pa) is caught;
//! - relations hold: kickoff < landing <= TD, ID < OD, mud lighter than the
//!   pipe, mu_static >= mu_dynamic, a nonzero excitation amplitude has a
//!   nonzero frequency, for a profile well the string lengths add up to TD,
//!   and a mud-pulse telemetry frame has at least one bit.
//!
//! A relation is only checked once both of its operands passed their own
//! checks, so the first error is always the field that is actually wrong.
//!
//! # Scenarios
//!
//! An optional `[scenario]` section ([`crate::scenario`]) makes a config a
//! scenario: run mode, duration, controller, a timeline of events and the
//! expected outcome. It is validated with the rest (its depths against the
//! well's TD), and its `base = "file.toml"` lets the file give only the
//! sections that differ from another config: the loaders read the base
//! (relative to `origin`'s directory) and take from it every section the
//! scenario leaves out, whole.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::{KnownTd, Scenario};
pub use crate::vibrator::{Vibrator, VibratorModel};

/// The embedded default configuration: the paper's well.
pub const PAPER_TOML: &str = include_str!("../../configs/paper.toml");

/// The origin used in messages about [`PAPER_TOML`].
pub const PAPER_ORIGIN: &str = "<embedded paper.toml>";

/// Why a configuration was refused.
///
/// `Display` gives one line for a user: where (the origin, plus `line:column`
/// when toml reports a span), the field as a dotted path, the value and what
/// is allowed.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read at all.
    #[error("{origin}: cannot read the configuration: {source}")]
    Io {
        /// The path that was read.
        origin: String,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not UTF-8, which TOML requires.
    #[error(
        "{origin}:{line}: not UTF-8 text (invalid byte at offset {offset}); \
         a TOML configuration must be UTF-8"
    )]
    NotUtf8 {
        /// Where the bytes came from (a file path, or a description).
        origin: String,
        /// Byte offset of the first invalid byte.
        offset: usize,
        /// 1-based line of the first invalid byte.
        line: usize,
    },
    /// TOML syntax error, unknown key, wrong type or missing field.
    #[error("{}: {message}{}", location(origin, *line, *column), key_suffix(key.as_deref()))]
    Parse {
        /// Where the text came from (a file path, or `<embedded paper.toml>`).
        origin: String,
        /// 1-based line of the offending text, when toml reports a span.
        line: Option<usize>,
        /// 1-based column (in characters) of the offending text, when toml reports a span.
        column: Option<usize>,
        /// Dotted path toml was reading, when it reports one: the key for a
        /// wrong type (`friction.mu_static`), the enclosing table for an
        /// unknown or missing key (`friction`). Array indices are not
        /// included (`string.sections.od_m`); the line tells which element.
        key: Option<String>,
        /// The toml crate's message, on one line. For an unknown key it names
        /// the key and lists the expected ones; for a missing one it names it.
        message: String,
    },
    /// Parsed, but physically impossible or outside the plausible range.
    #[error("{}{field} = {value} {allowed}", origin_prefix(origin.as_deref()))]
    Invalid {
        /// Where the configuration came from; `None` when validating a
        /// [`Config`] built in code.
        origin: Option<String>,
        /// The field as a dotted path, e.g. `string.sections[0].od_m`.
        field: String,
        /// The offending value as written in TOML (`nan`, `inf`, `2500`, `"..."`, `(absent)`).
        value: String,
        /// What is allowed, phrased to follow the value: `must be > 0 m`,
        /// `must be less than od_m = 0.127`, ...
        allowed: String,
    },
}

impl ConfigError {
    /// The same error, attributed to `origin` if it had none (validation
    /// does not know where the configuration came from; the loader does).
    fn with_origin(self, origin: &str) -> ConfigError {
        match self {
            ConfigError::Invalid {
                origin: None,
                field,
                value,
                allowed,
            } => ConfigError::Invalid {
                origin: Some(origin.to_owned()),
                field,
                value,
                allowed,
            },
            other => other,
        }
    }
}

fn location(origin: &str, line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("{origin}:{l}:{c}"),
        (Some(l), None) => format!("{origin}:{l}"),
        _ => origin.to_owned(),
    }
}

fn key_suffix(key: Option<&str>) -> String {
    key.map(|k| format!(" (in `{k}`)")).unwrap_or_default()
}

fn origin_prefix(origin: Option<&str>) -> String {
    origin.map(|o| format!("{o}: ")).unwrap_or_default()
}

/// A number as a user would write it in TOML: `nan`/`inf` are TOML's
/// spellings, and very large or small magnitudes use an exponent so that
/// 2.1e11 Pa does not print as twelve digits.
pub(crate) fn num(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        let a = x.abs();
        if a != 0.0 && !(1e-3..1e6).contains(&a) {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    }
}

/// Largest nominal WOB and force amplitude a config may ask for, kN.
pub const MAX_FORCE_KN: f64 = 10_000.0;

/// A whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The well path (`[well.profile]` or `well.survey`). Required.
    pub well: Well,
    /// The drilling fluid (`[fluid]`): buoyancy and viscous drag. Required.
    pub fluid: Fluid,
    /// The drill string (`[[string.sections]]`), from the bit up. Required.
    pub string: DrillString,
    /// The wall friction law and its parameters (`[friction]`). Required.
    pub friction: Friction,
    /// The bit's rate-of-penetration law (`[bit]`). Required.
    pub bit: Bit,
    /// How the string is driven from the surface (`[operation]`). Required.
    pub operation: Operation,
    /// Discretisation (`[numerics]`). Optional: defaults to h = 5 m, a time
    /// step from the stability limit and a 1 s RMS window.
    #[serde(default)]
    pub numerics: Numerics,
    /// How downhole values (WOB, near-bit RMS) reach the surface
    /// (`[telemetry]`). Optional: defaults to an ideal channel.
    #[serde(default)]
    pub telemetry: Telemetry,
    /// The vibrator's model, envelope and drive limits (`[vibrator]`, see
    /// [`crate::vibrator`]). Optional: absent, every key takes its default
    /// (a hydraulic vibrator with force excitation, the plant's usual drive
    /// limits); see [`Config::vibrator_model`].
    #[serde(default)]
    pub vibrator: Vibrator,
    /// How to run it, its timeline of events and the expected outcome
    /// (`[scenario]`, see [`crate::scenario`]). Optional: a plain config has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<Scenario>,
}

/// A scenario file that names a `base`: every section but `[scenario]` may
/// be left to the base.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialConfig {
    scenario: Scenario,
    well: Option<Well>,
    fluid: Option<Fluid>,
    string: Option<DrillString>,
    friction: Option<Friction>,
    bit: Option<Bit>,
    operation: Option<Operation>,
    numerics: Option<Numerics>,
    telemetry: Option<Telemetry>,
    vibrator: Option<Vibrator>,
}

/// How many files a chain of `scenario.base` may have (this one included).
const MAX_BASE_CHAIN: usize = 8;

/// The well path: either a planar profile or a survey file.
///
/// At least one must be given; when both are, the survey is used, but the
/// profile is still validated so that a recorded configuration never carries
/// a silently broken table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Well {
    /// Vertical, constant build, hold. Used when `survey` is absent.
    pub profile: Option<Profile>,
    /// Path of a survey CSV (`md_m,inc_deg,azi_deg`, header required),
    /// relative to the config file. Overrides `profile`. Must not be empty.
    pub survey: Option<String>,
}

/// The paper's profile: vertical to kickoff, constant build to landing, hold to TD.
///
/// All depths are measured depth (along the hole) from the surface, in m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Kickoff point: end of the vertical section, m MD, >= 0 (the paper: 1290 m).
    pub kickoff_md_m: f64,
    /// Landing point: end of the build section, m MD, > kickoff (the paper: 2190 m).
    pub landing_md_m: f64,
    /// Build rate between kickoff and landing, deg per 30 m, > 0 (the paper:
    /// 0.0524 rad/30 m = 3.002 deg/30 m). The inclination at landing is
    /// `build_rate * (landing - kickoff) / 30` and is held to TD; it may not
    /// exceed 180 deg.
    pub build_rate_deg_per_30m: f64,
    /// Total depth (bit depth) along the hole, m MD, >= landing (the paper: 4200 m).
    pub td_md_m: f64,
    /// Azimuth of the plane of the well, deg clockwise from north, in
    /// [0, 360). Default 0. The mechanics are planar, so it only labels output
    /// and lets a profile be compared with a survey.
    #[serde(default)]
    pub azimuth_deg: f64,
}

/// The drilling fluid around and inside the string.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Mud density, kg/m3, in [0, 3000) (water 1000, heaviest muds ~2600; the
    /// paper: 1170). Sets the buoyant weight of the string, so it must be
    /// below every section's density or the string would float.
    pub mud_density_kg_m3: f64,
    /// Viscous fluid drag per unit length and unit velocity, N s/m^2 (the
    /// paper's c), >= 0. Not given by the paper; 0 means undamped.
    pub drag_n_s_per_m2: f64,
}

/// The drill string: tubular sections stacked from the bit to the surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrillString {
    /// Sections from the bit up; at least one. The last (top) one may omit
    /// `length_m` and then fills the string to the surface. For a profile
    /// well the lengths must add up to `td_md_m`.
    pub sections: Vec<Section>,
}

/// One uniform tubular section (drill pipe, heavy-weight pipe, collars, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Section {
    /// A label for reports and plots; no effect on the mechanics. Default "".
    #[serde(default)]
    pub name: String,
    /// Outer diameter, m, in (0, 1] (the paper: 0.127). Sets the displaced
    /// mud volume and, with `id_m`, the steel area.
    pub od_m: f64,
    /// Inner diameter, m, in [0, od_m) (the paper: 0.1086); 0 for a solid bar.
    pub id_m: f64,
    /// Section length along the string, m, > 0. May be omitted only on the
    /// last (top) section, which then fills to the surface.
    pub length_m: Option<f64>,
    /// Density of the pipe material, kg/m3, in (0, 25000) (steel 7850,
    /// tungsten carbide ~15600). Must exceed the mud density.
    pub density_kg_m3: f64,
    /// Young's modulus of the pipe material, Pa, in [1e9, 1e12] (steel 2.1e11,
    /// aluminium 7e10). With the density it sets the axial wave speed.
    pub youngs_modulus_pa: f64,
}

/// Which friction law acts between string and wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    /// Elastoplastic (Dupont et al. 2002), the default: elastic below the
    /// breakaway force, sliding at mu N, no drift under small oscillations;
    /// `breakaway_ratio = 1` is the spring-slider (Jenkins) element.
    Elastoplastic,
    /// The paper's discretised scheme, eqs. (15)-(18) as printed:
    /// sgn(u_k - u_{k-1}) mu N, no stick state (sgn(0) = 0).
    Paper,
    /// Dahl's bristle model (the paper's eq. 11) with mu switching from static
    /// to dynamic at `v_critical_m_s`. Drifts under a bias plus a small
    /// oscillation: kept for sensitivity studies.
    Dahl,
    /// LuGre with a Stribeck curve from mu_static to mu_dynamic.
    Lugre,
    /// Coulomb with a Karnopp stick window.
    Coulomb,
}

impl FrictionModel {
    /// Every law, the default first.
    pub const ALL: [FrictionModel; 5] = [
        FrictionModel::Elastoplastic,
        FrictionModel::Paper,
        FrictionModel::Dahl,
        FrictionModel::Lugre,
        FrictionModel::Coulomb,
    ];

    /// The law's name in a config file.
    pub fn name(self) -> &'static str {
        match self {
            FrictionModel::Elastoplastic => "elastoplastic",
            FrictionModel::Paper => "paper",
            FrictionModel::Dahl => "dahl",
            FrictionModel::Lugre => "lugre",
            FrictionModel::Coulomb => "coulomb",
        }
    }
}

/// How the wall contact (normal) force is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalForce {
    /// Buoyant weight normal to the hole only (w sin alpha): the paper's totals.
    Gravity,
    /// Eq. (10): tension x curvature plus gravity, signs from geometry.
    Full,
}

/// Friction between the string and the borehole wall.
///
/// Every parameter is validated whatever the model, so that switching
/// `model` never activates a broken value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// The friction law (`"elastoplastic"`, `"paper"`, `"dahl"`, `"lugre"` or
    /// `"coulomb"`).
    pub model: FrictionModel,
    /// How the wall contact force is computed (`"gravity"` or `"full"`).
    pub normal_force: NormalForce,
    /// Static friction coefficient, dimensionless, in [mu_dynamic, 2] (the paper: 0.30).
    pub mu_static: f64,
    /// Dynamic (sliding) friction coefficient, dimensionless, >= 0 (the paper: 0.25).
    pub mu_dynamic: f64,
    /// Elastoplastic, paper and Dahl: speed below which mu is mu_static, m/s,
    /// > 0. Default 0.01 (the paper).
    #[serde(default = "defaults::v_critical")]
    pub v_critical_m_s: f64,
    /// Elastoplastic, Dahl and LuGre: pre-sliding displacement (z_max, the
    /// elastic travel to the sliding force mu_dynamic F_normal), m, in (0, 1).
    /// Default 2e-5. The tangential stiffness is K = mu_dynamic * F_normal /
    /// this; it must leave the contact stable at the time step (checked when
    /// the model is built).
    #[serde(default = "defaults::presliding")]
    pub presliding_m: f64,
    /// Elastoplastic: breakaway displacement over pre-sliding displacement,
    /// z_ba / z_max, in (0, 1]. Default 1 (the spring-slider: elastic up to
    /// the friction limit, no drift); below 1 the transition creeps.
    #[serde(default = "defaults::breakaway_ratio")]
    pub breakaway_ratio: f64,
    /// Elastoplastic: damping of the elastic contact (Dupont's sigma1) as a
    /// fraction of critical for one node's mass on its wall stiffness,
    /// dimensionless, in [0, 2]. Default 0.5 (Canudas de Wit et al. 1995:
    /// sigma1 = sqrt(sigma0) for a unit mass). Without it the stuck contact
    /// rings at sqrt(k/m) and the RMS acceleration depends on the grid.
    #[serde(default = "defaults::contact_damping_ratio")]
    pub contact_damping_ratio: f64,
    /// LuGre: Stribeck velocity, m/s, > 0. Default 0.01.
    #[serde(default = "defaults::stribeck")]
    pub stribeck_velocity_m_s: f64,
    /// LuGre: bristle damping as a fraction of critical for one node's mass on
    /// its bristle stiffness (sigma1), dimensionless, in [0, 2]. Default 0.
    #[serde(default)]
    pub lugre_damping_ratio: f64,
    /// Coulomb: speed below which a node may stick (Karnopp window), m/s, > 0.
    /// Default 1e-4.
    #[serde(default = "defaults::karnopp")]
    pub karnopp_window_m_s: f64,
}

/// The bit: rate of penetration as a function of weight on bit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bit {
    /// K' in ROP = K' (WOB - WOB_cri)^a above WOB_cri, with WOB in kN and ROP
    /// in m/s; >= 0 (the paper: 5e-5, i.e. 14.4 m/h at 100 kN). 0 disables drilling.
    pub rop_coefficient_m_per_s_per_kn: f64,
    /// WOB_cri: weight on bit below which the bit does not drill, kN, >= 0 (the paper: 20).
    pub wob_critical_kn: f64,
    /// a: exponent of the ROP law, dimensionless, in (0, 5] (the paper: 1).
    pub wob_exponent: f64,
}

/// How the top of the string is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Excitation {
    /// Hook load per eq. (12) plus amplitude x sin(phase).
    Force,
    /// Top displacement = amplitude x sin(phase), hook held otherwise.
    Displacement,
}

/// The surface operation: nominal weight on bit and the vibrator's excitation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operation {
    /// Weight on bit the hook load is set for, kN, in [0, 10000] (the paper: 60).
    pub nominal_wob_kn: f64,
    /// What the vibrator drives (`"force"` or `"displacement"`).
    pub excitation: Excitation,
    /// Force excitation amplitude, kN, in [0, 10000]. Default 0 (no vibration). Used
    /// when `excitation = "force"`.
    #[serde(default)]
    pub amplitude_kn: f64,
    /// Displacement excitation amplitude, m, in [0, 1). Default 0. Used when
    /// `excitation = "displacement"`.
    #[serde(default)]
    pub displacement_amplitude_m: f64,
    /// Excitation frequency, Hz, in [0, 1000]. Default 0. Must be > 0 when
    /// either amplitude is nonzero (axial oscillation tools run ~3-20 Hz).
    #[serde(default)]
    pub frequency_hz: f64,
}

/// Discretisation of the string and of time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Space step h, m, in (0, 100]. Default 5 (the paper).
    #[serde(default = "defaults::dx")]
    pub dx_m: f64,
    /// Time step tau, s, > 0. Absent (the default): chosen from the stability
    /// limit. When given, the plant checks it against that limit.
    #[serde(default)]
    pub dt_s: Option<f64>,
    /// Window of the running RMS acceleration, s, in (0, 60]. Default 1.
    #[serde(default = "defaults::rms_window")]
    pub rms_window_s: f64,
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            dx_m: defaults::dx(),
            dt_s: None,
            rms_window_s: defaults::rms_window(),
        }
    }
}

/// The kind of downhole-to-surface telemetry channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TelemetryMode {
    /// Every tick, no delay, no quantisation: a test bench, not a rig.
    #[default]
    Ideal,
    /// Wired drill pipe: a sample every `sample_interval_s`, delivered
    /// `latency_s` later, unquantised.
    Wired,
    /// Mud-pulse MWD: frames of `sync_bits` + the fields + `filler_bits` at
    /// `bit_rate_bps`, each value quantised, delivered at the end of its frame
    /// plus `latency_s`.
    MudPulse,
}

/// The telemetry channel that carries downhole weight on bit and near-bit
/// RMS acceleration to the surface (surface values are available every tick).
///
/// Every field is optional and every field is validated whatever the mode,
/// so switching `mode` never activates a broken value; a field that does not
/// apply to the mode is ignored. With the defaults a mud-pulse frame is
/// 24 + 10 + 8 + 80 = 122 bits, 30.5 s at 4 bit/s: a downhole value refreshes
/// every ~30 s (field practice: 10-60 s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Telemetry {
    /// `"ideal"`, `"wired"` or `"mud_pulse"`. Default `"ideal"`.
    #[serde(default)]
    pub mode: TelemetryMode,
    /// Delay from the end of a transmission to its arrival at the surface, s,
    /// in [0, 60]. Default by mode: wired 0.05, mud_pulse 3 (pressure-pulse
    /// travel up the mud column); ideal ignores it.
    #[serde(default)]
    pub latency_s: Option<f64>,
    /// Wired: time between samples, s, in [0.001, 60]. Default 0.01. The
    /// plant samples at most once per tick.
    #[serde(default = "defaults::sample_interval")]
    pub sample_interval_s: f64,
    /// Mud pulse: bit rate, bit/s, in [0.5, 20]. Default 4 (mud pulse runs
    /// 1-12 bit/s).
    #[serde(default = "defaults::bit_rate")]
    pub bit_rate_bps: f64,
    /// Mud pulse: synchronisation bits that open every frame, in [0, 1000].
    /// Default 24.
    #[serde(default = "defaults::sync_bits")]
    pub sync_bits: u32,
    /// Mud pulse: bits of other MWD data sharing the frame (after the
    /// fields), in [0, 10000]. Default 80.
    #[serde(default = "defaults::filler_bits")]
    pub filler_bits: u32,
    /// Mud pulse: bits of the WOB field, in [0, 32]; 0 means WOB is not
    /// transmitted. Default 10.
    #[serde(default = "defaults::wob_bits")]
    pub wob_bits: u32,
    /// Mud pulse: full scale of the WOB field, kN, in (0, 10000]; WOB is
    /// quantised uniformly over [0, full scale] and clamped. Default 400.
    #[serde(default = "defaults::wob_range")]
    pub wob_range_kn: f64,
    /// Mud pulse: bits of the near-bit RMS field, in [0, 32]; 0 means it is
    /// not transmitted. Default 8.
    #[serde(default = "defaults::rms_bits")]
    pub rms_bits: u32,
    /// Mud pulse: full scale of the RMS field, g, in (0, 100]; quantised
    /// uniformly over [0, full scale] and clamped. Default 5.
    #[serde(default = "defaults::rms_range")]
    pub rms_range_g: f64,
    /// Time without any arrival after which a delivered value is no longer
    /// valid (a dropout), s, in (0, 3600]. Default by mode: 3 frame periods
    /// for mud_pulse, 1 for ideal and wired.
    #[serde(default)]
    pub stale_after_s: Option<f64>,
    /// Averaging window of the downhole WOB the tool reports (a running mean
    /// over this window is what gets sampled), s, in [0, 60]; 0 sends the
    /// instantaneous WOB. Default 1, like the RMS window: WOB ripples at the
    /// excitation frequency and a sparse instantaneous sample would alias it.
    #[serde(default = "defaults::wob_average")]
    pub wob_average_s: f64,
}

impl Default for Telemetry {
    fn default() -> Self {
        Telemetry {
            mode: TelemetryMode::default(),
            latency_s: None,
            sample_interval_s: defaults::sample_interval(),
            bit_rate_bps: defaults::bit_rate(),
            sync_bits: defaults::sync_bits(),
            filler_bits: defaults::filler_bits(),
            wob_bits: defaults::wob_bits(),
            wob_range_kn: defaults::wob_range(),
            rms_bits: defaults::rms_bits(),
            rms_range_g: defaults::rms_range(),
            stale_after_s: None,
            wob_average_s: defaults::wob_average(),
        }
    }
}

impl Telemetry {
    /// The default channel of a mode (every other field at its default).
    pub fn of_mode(mode: TelemetryMode) -> Telemetry {
        Telemetry {
            mode,
            ..Telemetry::default()
        }
    }

    /// `latency_s` or the mode's default, s: 0 for ideal (which has no
    /// delay whatever is written), 0.05 wired, 3 mud_pulse.
    pub fn effective_latency_s(&self) -> f64 {
        match self.mode {
            TelemetryMode::Ideal => 0.0,
            TelemetryMode::Wired => self.latency_s.unwrap_or(0.05),
            TelemetryMode::MudPulse => self.latency_s.unwrap_or(3.0),
        }
    }

    /// Bits in one mud-pulse frame: sync + WOB + RMS + filler.
    pub fn frame_bits(&self) -> u64 {
        u64::from(self.sync_bits)
            + u64::from(self.wob_bits)
            + u64::from(self.rms_bits)
            + u64::from(self.filler_bits)
    }

    /// Duration of one mud-pulse frame, s (frame bits / bit rate).
    pub fn frame_period_s(&self) -> f64 {
        self.frame_bits() as f64 / self.bit_rate_bps
    }

    /// `stale_after_s` or the mode's default, s: 3 frame periods for
    /// mud_pulse, 1 otherwise.
    pub fn effective_stale_after_s(&self) -> f64 {
        self.stale_after_s.unwrap_or(match self.mode {
            TelemetryMode::MudPulse => 3.0 * self.frame_period_s(),
            TelemetryMode::Ideal | TelemetryMode::Wired => 1.0,
        })
    }
}

mod defaults {
    pub fn v_critical() -> f64 {
        0.01
    }
    pub fn presliding() -> f64 {
        2.0e-5
    }
    pub fn breakaway_ratio() -> f64 {
        1.0
    }
    pub fn contact_damping_ratio() -> f64 {
        0.5
    }
    pub fn stribeck() -> f64 {
        0.01
    }
    pub fn karnopp() -> f64 {
        1.0e-4
    }
    pub fn dx() -> f64 {
        5.0
    }
    pub fn rms_window() -> f64 {
        1.0
    }
    pub fn sample_interval() -> f64 {
        0.01
    }
    pub fn bit_rate() -> f64 {
        4.0
    }
    pub fn sync_bits() -> u32 {
        24
    }
    pub fn filler_bits() -> u32 {
        80
    }
    pub fn wob_bits() -> u32 {
        10
    }
    pub fn wob_range() -> f64 {
        400.0
    }
    pub fn rms_bits() -> u32 {
        8
    }
    pub fn rms_range() -> f64 {
        5.0
    }
    pub fn wob_average() -> f64 {
        1.0
    }
}

impl Config {
    /// The paper's well (the embedded `configs/paper.toml`), parsed and validated.
    ///
    /// # Panics
    ///
    /// Only if the embedded file is broken, which the tests rule out.
    pub fn paper_default() -> Config {
        Config::from_toml_str(PAPER_TOML, PAPER_ORIGIN)
            .expect("embedded configs/paper.toml is valid")
    }

    /// Parses TOML text and validates it; `origin` names the text in messages
    /// (a file path, or [`PAPER_ORIGIN`]).
    ///
    /// Unknown keys, wrong types and missing fields give a
    /// [`ConfigError::Parse`] with line and column; a parsed but impossible
    /// value gives the first [`ConfigError::Invalid`] of [`Config::validate`],
    /// attributed to `origin`.
    ///
    /// A `scenario.base` is resolved against the directory of `origin`, so
    /// pass the path the text was read from (as [`Config::from_file`] does);
    /// see [`crate::scenario`] for how its sections are inherited.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        Config::load_str(text, origin, &mut Vec::new())
    }

    /// Like [`Config::from_toml_str`] for raw bytes (a file's contents):
    /// bytes that are not UTF-8 give [`ConfigError::NotUtf8`] with the offset
    /// and line of the first bad byte.
    pub fn from_toml_bytes(bytes: &[u8], origin: &str) -> Result<Config, ConfigError> {
        Config::load_bytes(bytes, origin, &mut Vec::new())
    }

    /// Reads, parses and validates a configuration file; messages name the
    /// file by `path`. A survey named in it is relative to the file's
    /// directory and is not read here; a `scenario.base` is read (relative
    /// to the file's directory too).
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let origin = path.display().to_string();
        let bytes = crate::input_file::read(path, crate::input_file::CONFIG).map_err(|e| {
            ConfigError::Io {
                origin: origin.clone(),
                source: e.into(),
            }
        })?;
        Config::from_toml_bytes(&bytes, &origin)
    }

    /// `chain`: the files of the `scenario.base` chain being loaded, canonical.
    fn load_bytes(
        bytes: &[u8],
        origin: &str,
        chain: &mut Vec<PathBuf>,
    ) -> Result<Config, ConfigError> {
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let offset = e.valid_up_to();
            ConfigError::NotUtf8 {
                origin: origin.to_owned(),
                offset,
                line: 1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count(),
            }
        })?;
        Config::load_str(text, origin, chain)
    }

    fn load_str(text: &str, origin: &str, chain: &mut Vec<PathBuf>) -> Result<Config, ConfigError> {
        // Editors on Windows like to prepend a BOM; it is not TOML but it is
        // not the user's mistake either.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let cfg = if has_base(text) {
            let partial: PartialConfig =
                toml::from_str(text).map_err(|e| parse_error(&e, text, origin))?;
            Config::inherit(partial, origin, chain)?
        } else {
            toml::from_str(text).map_err(|e| parse_error(&e, text, origin))?
        };
        cfg.validate().map_err(|e| e.with_origin(origin))?;
        Ok(cfg)
    }

    /// Loads the base of `partial` (read from `origin`) and fills in the
    /// sections `partial` does not give.
    fn inherit(
        partial: PartialConfig,
        origin: &str,
        chain: &mut Vec<PathBuf>,
    ) -> Result<Config, ConfigError> {
        let base = partial.scenario.base.clone().unwrap_or_default();
        let refuse = |allowed: String| ConfigError::Invalid {
            origin: Some(origin.to_owned()),
            field: "scenario.base".to_owned(),
            value: format!("{base:?}"),
            allowed,
        };
        if base.trim().is_empty() {
            return Err(refuse(
                "must name a config file, relative to this one".to_owned(),
            ));
        }
        let here = Path::new(origin);
        let base_path = here.parent().unwrap_or(Path::new("")).join(&base);
        let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        let me = canonical(here);
        if !chain.contains(&me) {
            chain.push(me);
        }
        let key = canonical(&base_path);
        if chain.contains(&key) {
            let names: Vec<String> = chain
                .iter()
                .chain([&key])
                .map(|p| p.display().to_string())
                .collect();
            return Err(refuse(format!(
                "must not lead back to a file of its own chain: {}",
                names.join(" -> ")
            )));
        }
        if chain.len() >= MAX_BASE_CHAIN {
            return Err(refuse(format!(
                "makes a chain of more than {MAX_BASE_CHAIN} files; inherit from a complete config"
            )));
        }
        let bytes =
            crate::input_file::read(&base_path, crate::input_file::CONFIG).map_err(|e| {
                refuse(format!(
                    "must name a readable config file, relative to this one: cannot read {}: {e}",
                    base_path.display()
                ))
            })?;
        chain.push(key);
        let parent = Config::load_bytes(&bytes, &base_path.display().to_string(), chain)?;
        chain.pop();
        let well = partial.well.unwrap_or_else(|| {
            // The base's survey is relative to the base file; make it
            // relative to this one.
            let mut w = parent.well;
            if let Some(survey) = &w.survey {
                let dir = Path::new(&base).parent().unwrap_or(Path::new(""));
                w.survey = Some(dir.join(survey).to_string_lossy().into_owned());
            }
            w
        });
        Ok(Config {
            well,
            fluid: partial.fluid.unwrap_or(parent.fluid),
            string: partial.string.unwrap_or(parent.string),
            friction: partial.friction.unwrap_or(parent.friction),
            bit: partial.bit.unwrap_or(parent.bit),
            operation: partial.operation.unwrap_or(parent.operation),
            numerics: partial.numerics.unwrap_or(parent.numerics),
            telemetry: partial.telemetry.unwrap_or(parent.telemetry),
            vibrator: partial.vibrator.unwrap_or(parent.vibrator),
            scenario: Some(Scenario {
                base: None,
                ..partial.scenario
            }),
        })
    }

    /// Checks every physical constraint (see the module docs) and returns the
    /// first failure, in file order. The error has no origin; the loaders add it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.validate_all().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every constraint failure, in file order; empty when the configuration
    /// is valid. Every element is a [`ConfigError::Invalid`] without origin.
    pub fn validate_all(&self) -> Vec<ConfigError> {
        let mut c = Checks::default();
        let profile_td = self.check_well(&mut c);
        self.check_fluid(&mut c);
        self.check_string(&mut c, profile_td);
        self.check_friction(&mut c);
        self.check_bit(&mut c);
        self.check_operation(&mut c);
        self.check_numerics(&mut c);
        self.check_telemetry(&mut c);
        self.vibrator.check(&mut c, self.operation.excitation);
        if let Some(scenario) = &self.scenario {
            scenario.check(&mut c, self.known_td(profile_td).as_ref());
        }
        c.errors
    }

    /// The vibrator's model in force: `vibrator.model`, or when it is
    /// omitted `"hydraulic"` with force excitation and `"ideal"` with
    /// displacement excitation.
    pub fn vibrator_model(&self) -> VibratorModel {
        self.vibrator.effective_model(self.operation.excitation)
    }

    /// The TD the scenario's depths are checked against, when the config
    /// alone fixes it: the profile's (without a survey), or with a survey
    /// the sum of the section lengths when every section has one (the plant
    /// requires it to match the survey's TD).
    fn known_td(&self, profile_td: Option<f64>) -> Option<KnownTd> {
        if let Some(td) = profile_td {
            return Some(KnownTd {
                td_m: td,
                source: format!("well.profile.td_md_m = {}", num(td)),
            });
        }
        self.well.survey.as_ref()?;
        let lengths: Option<Vec<f64>> = self.string.sections.iter().map(|s| s.length_m).collect();
        let lengths = lengths?;
        if !lengths.iter().all(|l| l.is_finite() && *l > 0.0) {
            return None;
        }
        let td: f64 = lengths.iter().sum();
        Some(KnownTd {
            td_m: td,
            source: format!(
                "the sum of string.sections[].length_m = {}, which the survey's TD must equal",
                num(td)
            ),
        })
    }

    /// The configuration as TOML, for recording the resolved configuration
    /// next to a run's output; [`Config::from_toml_str`] reads it back to an
    /// equal `Config` (defaults come out explicitly).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect(
            "a Config is only tables, strings, floats and enums, all of which TOML can hold",
        )
    }

    /// Returns the TD the string must reach when the profile defines the
    /// well (no survey) and its TD is itself valid.
    fn check_well(&self, c: &mut Checks) -> Option<f64> {
        let w = &self.well;
        if w.profile.is_none() && w.survey.is_none() {
            c.fail(
                "well.profile",
                "(absent)",
                "must be given when well.survey is absent: add a [well.profile] table \
                 or well.survey = \"survey.csv\"",
            );
        }
        if let Some(s) = &w.survey {
            if s.trim().is_empty() {
                c.fail(
                    "well.survey",
                    format!("{s:?}"),
                    "must name a survey CSV file (md_m,inc_deg,azi_deg), relative to the config file",
                );
            }
        }
        let td = w.profile.as_ref().and_then(|p| check_profile(c, p));
        td.filter(|_| w.survey.is_none())
    }

    fn check_fluid(&self, c: &mut Checks) {
        let f = &self.fluid;
        let mud = f.mud_density_kg_m3;
        if c.number(
            "fluid.mud_density_kg_m3",
            mud,
            MUD_DENSITY,
            " kg/m3",
            " (water 1000, heaviest muds ~2600)",
        ) {
            // A section whose density is itself wrong is reported there, not here.
            let floating =
                self.string.sections.iter().enumerate().find(|(_, s)| {
                    SECTION_DENSITY.contains(s.density_kg_m3) && mud >= s.density_kg_m3
                });
            if let Some((i, s)) = floating {
                c.fail(
                    "fluid.mud_density_kg_m3",
                    num(mud),
                    format!(
                        "must be less than string.sections[{i}].density_kg_m3 = {} \
                         (in mud this heavy the string would float)",
                        num(s.density_kg_m3)
                    ),
                );
            }
        }
        c.number(
            "fluid.drag_n_s_per_m2",
            f.drag_n_s_per_m2,
            Range::at_least(0.0),
            " N s/m^2",
            "",
        );
    }

    fn check_string(&self, c: &mut Checks, profile_td: Option<f64>) {
        let sections = &self.string.sections;
        let Some(last) = sections.len().checked_sub(1) else {
            c.fail(
                "string.sections",
                "[]",
                "must list at least one section: add [[string.sections]] with od_m, id_m, \
                 density_kg_m3 and youngs_modulus_pa",
            );
            return;
        };
        let mut lengths_ok = true;
        let mut given_sum = 0.0;
        let mut top_omitted = false;
        for (i, s) in sections.iter().enumerate() {
            let p = format!("string.sections[{i}]");
            let od_ok = c.number(&format!("{p}.od_m"), s.od_m, OD, " m", "");
            let id_field = format!("{p}.id_m");
            if c.number(&id_field, s.id_m, Range::at_least(0.0), " m", "")
                && od_ok
                && s.id_m >= s.od_m
            {
                c.fail(
                    id_field,
                    num(s.id_m),
                    format!("must be less than od_m = {}", num(s.od_m)),
                );
            }
            let len_field = format!("{p}.length_m");
            match s.length_m {
                Some(l) => {
                    if c.number(&len_field, l, Range::above(0.0), " m", "") {
                        given_sum += l;
                    } else {
                        lengths_ok = false;
                    }
                }
                None if i == last => top_omitted = true,
                None => {
                    lengths_ok = false;
                    c.fail(
                        len_field,
                        "(absent)",
                        format!(
                            "may be omitted only on the last (top) section, string.sections[{last}], \
                             which fills to the surface; give a length in m"
                        ),
                    );
                }
            }
            c.number(
                &format!("{p}.density_kg_m3"),
                s.density_kg_m3,
                SECTION_DENSITY,
                " kg/m3",
                " (steel 7850)",
            );
            c.number(
                &format!("{p}.youngs_modulus_pa"),
                s.youngs_modulus_pa,
                YOUNGS_MODULUS,
                " Pa",
                " (steel 2.1e11, aluminium 7e10)",
            );
        }

        // With a survey the TD is only known once the file is read, so the
        // plant checks the total there.
        let Some(td) = profile_td.filter(|_| lengths_ok) else {
            return;
        };
        const FIELD: &str = "sum of string.sections[].length_m";
        if top_omitted {
            // The top section must keep a positive length, like any other.
            if given_sum >= td {
                c.fail(
                    FIELD,
                    num(given_sum),
                    format!(
                        "must be less than well.profile.td_md_m = {} (by {} m too much) so that the \
                         top section string.sections[{last}], which omits length_m, has a positive \
                         length",
                        num(td),
                        num(given_sum - td)
                    ),
                );
            }
        } else {
            let diff = given_sum - td;
            if diff.abs() > LENGTH_TOLERANCE_M {
                c.fail(
                    FIELD,
                    num(given_sum),
                    format!(
                        "must equal well.profile.td_md_m = {} when every section has a length \
                         (it is {} m too {}); or omit length_m on the top section \
                         string.sections[{last}] so that it fills to the surface",
                        num(td),
                        num(diff.abs()),
                        if diff > 0.0 { "long" } else { "short" }
                    ),
                );
            }
        }
    }

    fn check_friction(&self, c: &mut Checks) {
        let f = &self.friction;
        let ms_ok = c.number("friction.mu_static", f.mu_static, MU, "", "");
        let md_ok = c.number("friction.mu_dynamic", f.mu_dynamic, MU, "", "");
        if ms_ok && md_ok && f.mu_static < f.mu_dynamic {
            c.fail(
                "friction.mu_static",
                num(f.mu_static),
                format!(
                    "must be at least friction.mu_dynamic = {} (sliding friction cannot exceed \
                     static friction)",
                    num(f.mu_dynamic)
                ),
            );
        }
        c.number(
            "friction.v_critical_m_s",
            f.v_critical_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
        c.number(
            "friction.presliding_m",
            f.presliding_m,
            Range::open(0.0, 1.0),
            " m",
            " (default 2e-5; published proxies give 5e-6 to 1e-4)",
        );
        c.number(
            "friction.breakaway_ratio",
            f.breakaway_ratio,
            Range::new(Bound::Excl(0.0), Bound::Incl(1.0)),
            "",
            " (1 = spring-slider)",
        );
        c.number(
            "friction.contact_damping_ratio",
            f.contact_damping_ratio,
            Range::closed(0.0, 2.0),
            "",
            " (fraction of critical)",
        );
        c.number(
            "friction.stribeck_velocity_m_s",
            f.stribeck_velocity_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
        c.number(
            "friction.lugre_damping_ratio",
            f.lugre_damping_ratio,
            Range::closed(0.0, 2.0),
            "",
            " (fraction of critical)",
        );
        c.number(
            "friction.karnopp_window_m_s",
            f.karnopp_window_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
    }

    fn check_bit(&self, c: &mut Checks) {
        let b = &self.bit;
        c.number(
            "bit.rop_coefficient_m_per_s_per_kn",
            b.rop_coefficient_m_per_s_per_kn,
            ROP_COEFFICIENT,
            " m/s per kN^a",
            "",
        );
        c.number(
            "bit.wob_critical_kn",
            b.wob_critical_kn,
            WOB_CRITICAL,
            " kN",
            "",
        );
        c.number("bit.wob_exponent", b.wob_exponent, WOB_EXPONENT, "", "");
    }

    fn check_operation(&self, c: &mut Checks) {
        let o = &self.operation;
        // 10 MN (1000 t): far above any rig's setting, and low enough that
        // the solver's sums stay finite.
        c.number(
            "operation.nominal_wob_kn",
            o.nominal_wob_kn,
            Range::closed(0.0, MAX_FORCE_KN),
            " kN",
            "",
        );
        let amp_ok = c.number(
            "operation.amplitude_kn",
            o.amplitude_kn,
            Range::closed(0.0, MAX_FORCE_KN),
            " kN",
            "",
        );
        let disp_ok = c.number(
            "operation.displacement_amplitude_m",
            o.displacement_amplitude_m,
            Range::new(Bound::Incl(0.0), Bound::Excl(1.0)),
            " m",
            "",
        );
        let freq_ok = c.number(
            "operation.frequency_hz",
            o.frequency_hz,
            Range::closed(0.0, 1000.0),
            " Hz",
            "",
        );
        // Both amplitudes are checked whatever the excitation: a nonzero
        // amplitude without a frequency is a mistake either way.
        let driven = [
            ("operation.amplitude_kn", o.amplitude_kn, amp_ok),
            (
                "operation.displacement_amplitude_m",
                o.displacement_amplitude_m,
                disp_ok,
            ),
        ]
        .into_iter()
        .find(|&(_, a, ok)| ok && a > 0.0);
        if let (true, Some((name, a, _))) = (freq_ok && o.frequency_hz == 0.0, driven) {
            c.fail(
                "operation.frequency_hz",
                num(o.frequency_hz),
                format!("must be > 0 Hz when {name} = {} is nonzero", num(a)),
            );
        }
    }

    fn check_numerics(&self, c: &mut Checks) {
        let n = &self.numerics;
        c.number(
            "numerics.dx_m",
            n.dx_m,
            Range::new(Bound::Excl(0.0), Bound::Incl(100.0)),
            " m",
            " (the paper: 5)",
        );
        if let Some(dt) = n.dt_s {
            c.number(
                "numerics.dt_s",
                dt,
                Range::above(0.0),
                " s",
                " (or omit it to use the stability limit)",
            );
        }
        c.number(
            "numerics.rms_window_s",
            n.rms_window_s,
            Range::new(Bound::Excl(0.0), Bound::Incl(60.0)),
            " s",
            "",
        );
    }

    fn check_telemetry(&self, c: &mut Checks) {
        check_telemetry(c, "telemetry", &self.telemetry);
    }
}

/// Checks a telemetry table; `prefix` is its dotted path (`telemetry`, or
/// `scenario.events[3]` for a telemetry event).
pub(crate) fn check_telemetry(c: &mut Checks, prefix: &str, t: &Telemetry) {
    if let Some(latency) = t.latency_s {
        c.number(
            &format!("{prefix}.latency_s"),
            latency,
            Range::closed(0.0, 60.0),
            " s",
            " (mud pulse ~3, wired drill pipe sub-second)",
        );
    }
    c.number(
        &format!("{prefix}.sample_interval_s"),
        t.sample_interval_s,
        Range::closed(1e-3, 60.0),
        " s",
        "",
    );
    c.number(
        &format!("{prefix}.bit_rate_bps"),
        t.bit_rate_bps,
        Range::closed(0.5, 20.0),
        " bit/s",
        " (mud pulse runs 1-12 bit/s)",
    );
    c.count(&format!("{prefix}.sync_bits"), t.sync_bits, 1000);
    c.count(&format!("{prefix}.filler_bits"), t.filler_bits, 10_000);
    c.count(&format!("{prefix}.wob_bits"), t.wob_bits, 32);
    c.number(
        &format!("{prefix}.wob_range_kn"),
        t.wob_range_kn,
        Range::new(Bound::Excl(0.0), Bound::Incl(10_000.0)),
        " kN",
        "",
    );
    c.count(&format!("{prefix}.rms_bits"), t.rms_bits, 32);
    c.number(
        &format!("{prefix}.rms_range_g"),
        t.rms_range_g,
        Range::new(Bound::Excl(0.0), Bound::Incl(100.0)),
        " g",
        "",
    );
    if t.frame_bits() == 0 {
        c.fail(
            format!("{prefix}.sync_bits"),
            "0",
            "must be > 0 when wob_bits, rms_bits and filler_bits are all 0 \
             (a mud-pulse frame needs at least one bit)",
        );
    }
    if let Some(stale) = t.stale_after_s {
        c.number(
            &format!("{prefix}.stale_after_s"),
            stale,
            Range::new(Bound::Excl(0.0), Bound::Incl(3600.0)),
            " s",
            " (or omit it: 3 frame periods for mud_pulse, 1 s otherwise)",
        );
    }
    c.number(
        &format!("{prefix}.wob_average_s"),
        t.wob_average_s,
        Range::closed(0.0, 60.0),
        " s",
        " (0 sends the instantaneous WOB)",
    );
}

/// Whether the text names a `scenario.base` (a string). Text that does not
/// parse has none: the full parse then reports the problem.
fn has_base(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| {
        t.get("scenario")
            .and_then(toml::Value::as_table)
            .and_then(|s| s.get("base"))
            .is_some_and(toml::Value::is_str)
    })
}

/// Returns `td_md_m` when it passed its own checks.
fn check_profile(c: &mut Checks, p: &Profile) -> Option<f64> {
    const KICKOFF: &str = "well.profile.kickoff_md_m";
    const LANDING: &str = "well.profile.landing_md_m";
    const BUILD: &str = "well.profile.build_rate_deg_per_30m";
    const TD: &str = "well.profile.td_md_m";
    let (k, l, td, b) = (
        p.kickoff_md_m,
        p.landing_md_m,
        p.td_md_m,
        p.build_rate_deg_per_30m,
    );
    let k_ok = c.number(KICKOFF, k, Range::at_least(0.0), " m MD", "");
    let l_ok = c.number(LANDING, l, Range::ANY, " m MD", "");
    let order_ok = k_ok && l_ok && k < l;
    if k_ok && l_ok && !order_ok {
        c.fail(
            KICKOFF,
            num(k),
            format!(
                "must be less than {LANDING} = {} (kickoff must be above landing)",
                num(l)
            ),
        );
    }
    if c.number(BUILD, b, Range::above(0.0), " deg/30 m", "") && order_ok {
        let inclination = b * (l - k) / 30.0;
        if inclination > 180.0 {
            c.fail(
                BUILD,
                num(b),
                format!(
                    "must be at most {} deg/30 m for this kickoff and landing: it builds {:.1} deg, \
                     more than 180",
                    num(180.0 * 30.0 / (l - k)),
                    inclination
                ),
            );
        }
    }
    let mut td_ok = c.number(TD, td, Range::above(0.0), " m MD", "");
    if td_ok && l_ok && td < l {
        td_ok = false;
        c.fail(
            TD,
            num(td),
            format!("must be at least {LANDING} = {} (TD above landing)", num(l)),
        );
    }
    c.number(
        "well.profile.azimuth_deg",
        p.azimuth_deg,
        Range::new(Bound::Incl(0.0), Bound::Excl(360.0)),
        " deg",
        "",
    );
    td_ok.then_some(td)
}

/// How closely the section lengths must add up to TD when all are given, m:
/// enough for decimal round-off in the file, far below any mesh step.
const LENGTH_TOLERANCE_M: f64 = 1e-6;
const MUD_DENSITY: Range = Range::new(Bound::Incl(0.0), Bound::Excl(3000.0));
const SECTION_DENSITY: Range = Range::open(0.0, 25000.0);
/// Wide enough for aluminium to exotic composites, narrow enough to catch a
/// modulus written in GPa or MPa.
const YOUNGS_MODULUS: Range = Range::closed(1e9, 1e12);
const OD: Range = Range::new(Bound::Excl(0.0), Bound::Incl(1.0));
pub(crate) const MU: Range = Range::closed(0.0, 2.0);
pub(crate) const ROP_COEFFICIENT: Range = Range::at_least(0.0);
pub(crate) const WOB_CRITICAL: Range = Range::at_least(0.0);
pub(crate) const WOB_EXPONENT: Range = Range::new(Bound::Excl(0.0), Bound::Incl(5.0));

#[derive(Debug, Clone, Copy)]
pub(crate) enum Bound {
    Free,
    Incl(f64),
    Excl(f64),
}

/// An allowed interval of finite numbers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Range {
    lo: Bound,
    hi: Bound,
}

impl Range {
    pub(crate) const ANY: Range = Range::new(Bound::Free, Bound::Free);

    pub(crate) const fn new(lo: Bound, hi: Bound) -> Range {
        Range { lo, hi }
    }
    pub(crate) const fn at_least(lo: f64) -> Range {
        Range::new(Bound::Incl(lo), Bound::Free)
    }
    pub(crate) const fn above(lo: f64) -> Range {
        Range::new(Bound::Excl(lo), Bound::Free)
    }
    pub(crate) const fn open(lo: f64, hi: f64) -> Range {
        Range::new(Bound::Excl(lo), Bound::Excl(hi))
    }
    pub(crate) const fn closed(lo: f64, hi: f64) -> Range {
        Range::new(Bound::Incl(lo), Bound::Incl(hi))
    }

    /// Written so that NaN fails every comparison and so is never contained.
    pub(crate) fn contains(&self, x: f64) -> bool {
        let lo_ok = match self.lo {
            Bound::Free => true,
            Bound::Incl(a) => x >= a,
            Bound::Excl(a) => x > a,
        };
        let hi_ok = match self.hi {
            Bound::Free => true,
            Bound::Incl(b) => x <= b,
            Bound::Excl(b) => x < b,
        };
        x.is_finite() && lo_ok && hi_ok
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.lo, self.hi) {
            (Bound::Free, Bound::Free) => Ok(()),
            (Bound::Incl(a), Bound::Free) => write!(f, " >= {}", num(a)),
            (Bound::Excl(a), Bound::Free) => write!(f, " > {}", num(a)),
            (Bound::Free, Bound::Incl(b)) => write!(f, " <= {}", num(b)),
            (Bound::Free, Bound::Excl(b)) => write!(f, " < {}", num(b)),
            (lo, hi) => {
                let (open, a) = match lo {
                    Bound::Incl(a) => ('[', a),
                    Bound::Excl(a) => ('(', a),
                    Bound::Free => unreachable!("handled above"),
                };
                let (close, b) = match hi {
                    Bound::Incl(b) => (']', b),
                    Bound::Excl(b) => (')', b),
                    Bound::Free => unreachable!("handled above"),
                };
                write!(f, " in {open}{}, {}{close}", num(a), num(b))
            }
        }
    }
}

/// Accumulates validation failures in the order the checks run.
#[derive(Default)]
pub(crate) struct Checks {
    pub(crate) errors: Vec<ConfigError>,
}

impl Checks {
    pub(crate) fn fail(
        &mut self,
        field: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.errors.push(ConfigError::Invalid {
            origin: None,
            field: field.into(),
            value: value.into(),
            allowed: allowed.into(),
        });
    }

    /// Records a failure unless the whole number `n` is at most `max`; returns whether it is.
    pub(crate) fn count(&mut self, field: &str, n: u32, max: u32) -> bool {
        let ok = n <= max;
        if !ok {
            self.fail(field, n.to_string(), format!("must be in [0, {max}] bits"));
        }
        ok
    }

    /// Records a failure unless `x` is finite and in `range`; returns whether it is.
    /// `unit` and `note` follow the range in the message (" m", " (steel 7850)").
    pub(crate) fn number(
        &mut self,
        field: &str,
        x: f64,
        range: Range,
        unit: &str,
        note: &str,
    ) -> bool {
        let ok = range.contains(x);
        if !ok {
            let allowed = if x.is_finite() {
                format!("must be{range}{unit}{note}")
            } else {
                format!("must be a finite number{range}{unit}{note}")
            };
            self.fail(field, num(x), allowed);
        }
        ok
    }
}

fn parse_error(err: &toml::de::Error, text: &str, origin: &str) -> ConfigError {
    let (line, column) = match err.span() {
        Some(span) => {
            let (l, c) = line_column(text, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    // toml keeps the key path private and prints it only when it has no
    // source text to point into, so ask for that rendering.
    let mut bare = err.clone();
    bare.set_input(None);
    let key = bare
        .to_string()
        .lines()
        .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`').map(str::to_owned))
        .filter(|k| !k.is_empty());
    let message = err
        .message()
        .lines()
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    // toml spans an error inside an array of tables by the whole array (its
    // first header); an event's error names its index, so point at its header.
    let (line, column) = event_index(&message)
        .and_then(|i| event_header_line(text, i))
        .map_or((line, column), |l| (Some(l), Some(1)));
    ConfigError::Parse {
        origin: origin.to_owned(),
        line,
        column,
        key,
        message,
    }
}

/// N of a message that starts `scenario.events[N]`.
fn event_index(message: &str) -> Option<usize> {
    let rest = message.strip_prefix("scenario.events[")?;
    rest[..rest.find(']')?].parse().ok()
}

/// 1-based line of the header of the `i`-th `[[scenario.events]]` table,
/// when the events are written as an array of tables.
fn event_header_line(text: &str, i: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| {
            let code = l.split('#').next().unwrap_or("");
            let compact: String = code.chars().filter(|c| !c.is_whitespace()).collect();
            compact == "[[scenario.events]]"
        })
        .nth(i)
        .map(|(n, _)| n + 1)
}

/// 1-based line and character column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const ORIGIN: &str = "test.toml";

    fn parse(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(text, ORIGIN)
    }

    /// `PAPER_TOML` with `from` (which must occur exactly once) replaced by `to`.
    fn paper_with(from: &str, to: &str) -> String {
        assert_eq!(
            PAPER_TOML.matches(from).count(),
            1,
            "{from:?} in paper.toml"
        );
        PAPER_TOML.replacen(from, to, 1)
    }

    /// 1-based line of the first occurrence of `needle` in `text`.
    fn line_of(text: &str, needle: &str) -> usize {
        let at = text.find(needle).expect("needle present");
        text[..at].matches('\n').count() + 1
    }

    fn expect_parse(text: &str) -> (Option<usize>, Option<usize>, Option<String>, String, String) {
        match parse(text) {
            Err(e @ ConfigError::Parse { .. }) => {
                let shown = e.to_string();
                let ConfigError::Parse {
                    line,
                    column,
                    key,
                    message,
                    ..
                } = e
                else {
                    unreachable!()
                };
                (line, column, key, message, shown)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    fn two_sections(lengths: [Option<f64>; 2]) -> impl Fn(&mut Config) {
        move |c: &mut Config| {
            let s = c.string.sections[0].clone();
            c.string.sections = lengths
                .iter()
                .map(|&length_m| Section {
                    length_m,
                    ..s.clone()
                })
                .collect();
        }
    }

    #[test]
    fn paper_default_parses_and_validates() {
        let c = Config::paper_default();
        assert!(c.validate_all().is_empty(), "{:?}", c.validate_all());
        let p = c.well.profile.expect("the paper's well is a profile");
        assert_eq!(
            (p.kickoff_md_m, p.landing_md_m, p.td_md_m),
            (1290.0, 2190.0, 4200.0)
        );
        let s = &c.string.sections[0];
        assert_eq!((s.od_m, s.id_m, s.length_m), (0.127, 0.1086, None));
        assert_eq!((c.friction.mu_static, c.friction.mu_dynamic), (0.30, 0.25));
        // The paper's build rate lands the well horizontal.
        let inc = p.build_rate_deg_per_30m * (p.landing_md_m - p.kickoff_md_m) / 30.0;
        assert!((inc - 90.0).abs() < 0.1, "{inc}");
    }

    #[test]
    fn to_toml_round_trips() {
        let c = Config::paper_default();
        let text = c.to_toml();
        assert_eq!(parse(&text).expect("re-parses"), c, "{text}");

        // Every optional field set, so that Some/None both survive.
        let mut full = c.clone();
        full.well.survey = Some("surveys/well a.csv".into());
        full.numerics.dt_s = Some(5e-5);
        full.string.sections = vec![
            Section {
                name: "collars".into(),
                od_m: 0.1651,
                id_m: 0.0714,
                length_m: Some(120.5),
                density_kg_m3: 7850.0,
                youngs_modulus_pa: 2.1e11,
            },
            c.string.sections[0].clone(),
        ];
        full.operation.amplitude_kn = 12.5;
        full.friction.model = FrictionModel::Lugre;
        full.friction.normal_force = NormalForce::Full;
        full.operation.excitation = Excitation::Displacement;
        let text = full.to_toml();
        assert_eq!(parse(&text).expect("re-parses"), full, "{text}");
    }

    #[test]
    fn unknown_top_level_key_names_it_with_line() {
        let text = format!("# one\n# two\nno_such_section = 1\n{PAPER_TOML}");
        let (line, column, _, message, shown) = expect_parse(&text);
        assert!(message.contains("no_such_section"), "{message}");
        assert_eq!((line, column), (Some(3), Some(1)), "{shown}");
        assert!(shown.starts_with("test.toml:3:1: "), "{shown}");
        assert!(!shown.contains('\n'), "{shown}");
    }

    #[test]
    fn unknown_nested_key_names_it_and_the_expected_ones() {
        let text = paper_with("mu_static = 0.30", "mu_statc = 0.30");
        let (line, column, _, message, shown) = expect_parse(&text);
        assert!(message.contains("mu_statc"), "{message}");
        assert!(
            message.contains("mu_static"),
            "expected keys listed: {message}"
        );
        assert_eq!(line, Some(line_of(&text, "mu_statc")), "{shown}");
        assert_eq!(column, Some(1), "{shown}");
    }

    #[test]
    fn unknown_key_in_array_of_tables_is_refused() {
        let text = paper_with("od_m = 0.127", "od_m = 0.127\nwall_mm = 9.2");
        let (line, _, _, message, shown) = expect_parse(&text);
        assert!(message.contains("wall_mm"), "{message}");
        assert_eq!(line, Some(line_of(&text, "wall_mm")), "{shown}");
    }

    #[test]
    fn wrong_type_points_at_the_value() {
        let text = paper_with("od_m = 0.127", "od_m = \"wide\"");
        let (line, column, key, message, shown) = expect_parse(&text);
        assert_eq!(line, Some(line_of(&text, "\"wide\"")), "{shown}");
        assert_eq!(column, Some(8), "{shown}");
        assert!(
            message.contains("string") || message.contains("invalid type"),
            "{message}"
        );
        // The key path is a bonus toml gives; when present it must be this key.
        if let Some(key) = key {
            assert!(key.ends_with("od_m"), "{key}");
        }
    }

    #[test]
    fn bad_enum_value_lists_the_variants() {
        let text = paper_with("model = \"elastoplastic\"", "model = \"stribeck\"");
        let (line, _, _, message, _) = expect_parse(&text);
        assert!(
            message.contains("stribeck") && message.contains("lugre"),
            "{message}"
        );
        assert_eq!(line, Some(line_of(&text, "stribeck")));
    }

    #[test]
    fn syntax_error_has_line_and_column_on_one_line() {
        let text = paper_with("[fluid]", "[fluid");
        let (line, column, _, _, shown) = expect_parse(&text);
        assert_eq!(line, Some(line_of(&text, "[fluid")), "{shown}");
        assert!(column.is_some(), "{shown}");
        assert!(!shown.contains('\n'), "{shown}");
    }

    #[test]
    fn missing_fields_are_named() {
        let (_, _, _, message, shown) = expect_parse("");
        assert!(message.contains("missing field `well`"), "{message}");
        assert!(shown.starts_with("test.toml"), "{shown}");

        let at = PAPER_TOML.find("[bit]").unwrap();
        let end = PAPER_TOML.find("[operation]").unwrap();
        let text = format!("{}{}", &PAPER_TOML[..at], &PAPER_TOML[end..]);
        let (_, _, _, message, _) = expect_parse(&text);
        assert!(message.contains("missing field `bit`"), "{message}");

        let text = paper_with("mu_dynamic = 0.25\n", "");
        let (_, _, _, message, _) = expect_parse(&text);
        assert!(message.contains("mu_dynamic"), "{message}");
    }

    #[test]
    fn integers_are_accepted_for_floats_and_defaults_fill_in() {
        let text = paper_with("td_md_m = 4200.0", "td_md_m = 4200");
        assert_eq!(parse(&text).unwrap().well.profile.unwrap().td_md_m, 4200.0);

        let at = PAPER_TOML.find("[numerics]").unwrap();
        let c = parse(&PAPER_TOML[..at]).expect("numerics is optional");
        assert_eq!(c.numerics, Numerics::default());
        assert_eq!(c.friction.karnopp_window_m_s, 1e-4);
    }

    #[test]
    fn bom_is_tolerated() {
        let text = format!("\u{feff}{PAPER_TOML}");
        assert_eq!(parse(&text).unwrap(), Config::paper_default());
    }

    #[test]
    fn garbage_bytes_are_an_error_not_a_panic() {
        match Config::from_toml_bytes(b"\x00\xff\xfe garbage [[[", ORIGIN) {
            Err(
                e @ ConfigError::NotUtf8 {
                    offset: 1, line: 1, ..
                },
            ) => {
                let shown = e.to_string();
                assert!(
                    shown.contains("test.toml") && shown.contains("UTF-8"),
                    "{shown}"
                );
            }
            other => panic!("{other:?}"),
        }
        // Valid UTF-8 but not TOML.
        assert!(matches!(
            Config::from_toml_bytes(b"\x00 garbage [[[", ORIGIN),
            Err(ConfigError::Parse { .. })
        ));
        let mut bytes = PAPER_TOML.as_bytes().to_vec();
        bytes.extend_from_slice(b"\n# caf\xe9\n");
        match Config::from_toml_bytes(&bytes, ORIGIN) {
            Err(ConfigError::NotUtf8 { offset, line, .. }) => {
                assert_eq!(offset, bytes.len() - 2);
                assert_eq!(line, PAPER_TOML.matches('\n').count() + 2);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn from_file_reads_and_names_the_file() {
        let missing = Path::new("/nonexistent/surfvib/paper.toml");
        match Config::from_file(missing) {
            Err(e @ ConfigError::Io { .. }) => {
                assert!(e
                    .to_string()
                    .starts_with("/nonexistent/surfvib/paper.toml: "))
            }
            other => panic!("{other:?}"),
        }
        let path = std::env::temp_dir().join(format!("surfvib-config-{}.toml", std::process::id()));
        std::fs::write(&path, paper_with("mu_static = 0.30", "mu_static = 0.1")).unwrap();
        let result = Config::from_file(&path);
        std::fs::remove_file(&path).unwrap();
        let shown = result.unwrap_err().to_string();
        assert!(
            shown.starts_with(&format!("{}: friction.mu_static = 0.1 ", path.display())),
            "{shown}"
        );
    }

    #[test]
    fn truncated_or_corrupted_text_never_panics() {
        let bytes = PAPER_TOML.as_bytes();
        let check = |b: &[u8]| match Config::from_toml_bytes(b, ORIGIN) {
            Ok(c) => assert!(c.validate().is_ok()),
            Err(e) => {
                let shown = e.to_string();
                assert!(shown.starts_with(ORIGIN), "{shown}");
                assert!(!shown.contains('\n'), "not one line: {shown:?}");
            }
        };
        let mut refused = 0;
        for end in 0..=bytes.len() {
            check(&bytes[..end]);
            refused += usize::from(Config::from_toml_bytes(&bytes[..end], ORIGIN).is_err());
        }
        // Only prefixes that end inside [numerics] (which is optional) or in
        // the commented [vibrator] after it can parse.
        let required = PAPER_TOML.find("\n# The vibrator").unwrap_or(bytes.len());
        assert!(
            refused > required * 9 / 10,
            "{refused} of {required} (of {})",
            bytes.len()
        );
        for at in (0..bytes.len()).step_by(7) {
            for b in [b'=', b'[', b']', b'"', b'\n', b'.', b'-', b'x', 0xff] {
                let mut m = bytes.to_vec();
                m[at] = b;
                check(&m);
            }
        }
    }

    /// One validation case: mutate the paper's configuration, expect the
    /// first error on `field` with `value`, and `also` in the message.
    struct Case {
        field: &'static str,
        value: &'static str,
        also: &'static [&'static str],
        mutate: Box<dyn Fn(&mut Config)>,
    }

    fn case(
        field: &'static str,
        value: &'static str,
        also: &'static [&'static str],
        mutate: impl Fn(&mut Config) + 'static,
    ) -> Case {
        Case {
            field,
            value,
            also,
            mutate: Box::new(mutate),
        }
    }

    fn profile(c: &mut Config) -> &mut Profile {
        c.well.profile.as_mut().unwrap()
    }

    fn s0(c: &mut Config) -> &mut Section {
        &mut c.string.sections[0]
    }

    fn cases() -> Vec<Case> {
        vec![
            // well
            case("well.profile", "(absent)", &["well.survey"], |c| {
                c.well.profile = None
            }),
            case("well.survey", "\"  \"", &["CSV"], |c| {
                c.well.survey = Some("  ".into())
            }),
            case("well.profile.kickoff_md_m", "-1", &[">= 0"], |c| {
                profile(c).kickoff_md_m = -1.0
            }),
            case(
                "well.profile.kickoff_md_m",
                "2500",
                &["must be less than well.profile.landing_md_m = 2190 (kickoff"],
                |c| profile(c).kickoff_md_m = 2500.0,
            ),
            case("well.profile.kickoff_md_m", "2190", &["landing"], |c| {
                profile(c).kickoff_md_m = 2190.0
            }),
            case("well.profile.td_md_m", "2000", &["2190"], |c| {
                profile(c).td_md_m = 2000.0
            }),
            case("well.profile.build_rate_deg_per_30m", "0", &["> 0"], |c| {
                profile(c).build_rate_deg_per_30m = 0.0
            }),
            case("well.profile.build_rate_deg_per_30m", "-3", &["> 0"], |c| {
                profile(c).build_rate_deg_per_30m = -3.0
            }),
            case(
                "well.profile.build_rate_deg_per_30m",
                "7",
                &["210.0 deg", "at most 6 deg/30 m"],
                |c| profile(c).build_rate_deg_per_30m = 7.0,
            ),
            case("well.profile.azimuth_deg", "360", &["[0, 360)"], |c| {
                profile(c).azimuth_deg = 360.0
            }),
            case("well.profile.azimuth_deg", "-1", &["[0, 360)"], |c| {
                profile(c).azimuth_deg = -1.0
            }),
            // fluid
            case(
                "fluid.mud_density_kg_m3",
                "3000",
                &["[0, 3000) kg/m3"],
                |c| c.fluid.mud_density_kg_m3 = 3000.0,
            ),
            case("fluid.mud_density_kg_m3", "-1", &["[0, 3000)"], |c| {
                c.fluid.mud_density_kg_m3 = -1.0
            }),
            case(
                "fluid.mud_density_kg_m3",
                "1170",
                &["string.sections[0].density_kg_m3 = 1100", "float"],
                |c| s0(c).density_kg_m3 = 1100.0,
            ),
            case("fluid.drag_n_s_per_m2", "-5", &[">= 0"], |c| {
                c.fluid.drag_n_s_per_m2 = -5.0
            }),
            // string
            case("string.sections", "[]", &["at least one"], |c| {
                c.string.sections.clear()
            }),
            case(
                "string.sections[0].id_m",
                "0.13",
                &["string.sections[0].id_m = 0.13 must be less than od_m = 0.127"],
                |c| s0(c).id_m = 0.13,
            ),
            case("string.sections[0].id_m", "-0.01", &[">= 0"], |c| {
                s0(c).id_m = -0.01
            }),
            case("string.sections[0].od_m", "1.5", &["(0, 1] m"], |c| {
                s0(c).od_m = 1.5
            }),
            case("string.sections[0].od_m", "0", &["(0, 1] m"], |c| {
                s0(c).od_m = 0.0
            }),
            case("string.sections[0].length_m", "0", &["> 0 m"], |c| {
                s0(c).length_m = Some(0.0)
            }),
            case(
                "string.sections[0].length_m",
                "-10",
                &["> 0 m"],
                two_sections([Some(-10.0), None]),
            ),
            case(
                "string.sections[0].length_m",
                "(absent)",
                &["only on the last (top) section, string.sections[1]"],
                two_sections([None, None]),
            ),
            case(
                "string.sections[0].density_kg_m3",
                "0",
                &["(0, 25000)"],
                |c| s0(c).density_kg_m3 = 0.0,
            ),
            case(
                "string.sections[0].density_kg_m3",
                "30000",
                &["(0, 25000) kg/m3"],
                |c| s0(c).density_kg_m3 = 30000.0,
            ),
            case(
                "string.sections[0].youngs_modulus_pa",
                "210",
                &["[1e9, 1e12] Pa"],
                |c| s0(c).youngs_modulus_pa = 210.0,
            ),
            case(
                "string.sections[0].youngs_modulus_pa",
                "2.1e8",
                &["[1e9, 1e12] Pa"],
                |c| s0(c).youngs_modulus_pa = 2.1e8,
            ),
            case(
                "sum of string.sections[].length_m",
                "4300",
                &["well.profile.td_md_m = 4200", "100 m", "string.sections[1]"],
                two_sections([Some(4300.0), None]),
            ),
            case(
                "sum of string.sections[].length_m",
                "4200",
                &["positive length"],
                two_sections([Some(4200.0), None]),
            ),
            case(
                "sum of string.sections[].length_m",
                "4100",
                &[
                    "must equal well.profile.td_md_m = 4200",
                    "100 m too short",
                    "omit length_m",
                ],
                two_sections([Some(3000.0), Some(1100.0)]),
            ),
            case(
                "sum of string.sections[].length_m",
                "4200.001",
                &["0.001", "too long"],
                |c| s0(c).length_m = Some(4200.001),
            ),
            // friction
            case(
                "friction.mu_static",
                "0.2",
                &["at least friction.mu_dynamic = 0.25"],
                |c| c.friction.mu_static = 0.2,
            ),
            case("friction.mu_static", "2.5", &["[0, 2]"], |c| {
                c.friction.mu_static = 2.5
            }),
            case("friction.mu_dynamic", "-0.1", &["[0, 2]"], |c| {
                c.friction.mu_dynamic = -0.1
            }),
            case("friction.v_critical_m_s", "0", &["> 0 m/s"], |c| {
                c.friction.v_critical_m_s = 0.0
            }),
            case("friction.presliding_m", "0", &["(0, 1) m"], |c| {
                c.friction.presliding_m = 0.0
            }),
            case("friction.presliding_m", "1", &["(0, 1) m"], |c| {
                c.friction.presliding_m = 1.0
            }),
            case("friction.stribeck_velocity_m_s", "-1", &["> 0"], |c| {
                c.friction.stribeck_velocity_m_s = -1.0
            }),
            case("friction.lugre_damping_ratio", "2.5", &["[0, 2]"], |c| {
                c.friction.lugre_damping_ratio = 2.5
            }),
            case("friction.lugre_damping_ratio", "-0.1", &["[0, 2]"], |c| {
                c.friction.lugre_damping_ratio = -0.1
            }),
            case("friction.karnopp_window_m_s", "0", &["> 0 m/s"], |c| {
                c.friction.karnopp_window_m_s = 0.0
            }),
            // bit
            case(
                "bit.rop_coefficient_m_per_s_per_kn",
                "-1e-5",
                &[">= 0"],
                |c| c.bit.rop_coefficient_m_per_s_per_kn = -1e-5,
            ),
            case("bit.wob_critical_kn", "-1", &[">= 0 kN"], |c| {
                c.bit.wob_critical_kn = -1.0
            }),
            case("bit.wob_exponent", "0", &["(0, 5]"], |c| {
                c.bit.wob_exponent = 0.0
            }),
            case("bit.wob_exponent", "6", &["(0, 5]"], |c| {
                c.bit.wob_exponent = 6.0
            }),
            // operation
            case("operation.nominal_wob_kn", "-60", &["[0, 10000] kN"], |c| {
                c.operation.nominal_wob_kn = -60.0
            }),
            case("operation.amplitude_kn", "-1", &["[0, 10000] kN"], |c| {
                c.operation.amplitude_kn = -1.0
            }),
            case(
                "operation.displacement_amplitude_m",
                "1",
                &["[0, 1) m"],
                |c| c.operation.displacement_amplitude_m = 1.0,
            ),
            case(
                "operation.displacement_amplitude_m",
                "-0.1",
                &["[0, 1) m"],
                |c| c.operation.displacement_amplitude_m = -0.1,
            ),
            case("operation.frequency_hz", "-1", &["[0, 1000] Hz"], |c| {
                c.operation.frequency_hz = -1.0
            }),
            case("operation.frequency_hz", "2000", &["[0, 1000] Hz"], |c| {
                c.operation.frequency_hz = 2000.0
            }),
            case(
                "operation.frequency_hz",
                "0",
                &["operation.amplitude_kn = 5 is nonzero"],
                |c| {
                    c.operation.amplitude_kn = 5.0;
                    c.operation.frequency_hz = 0.0;
                },
            ),
            case(
                "operation.frequency_hz",
                "0",
                &["operation.displacement_amplitude_m = 0.01 is nonzero"],
                |c| {
                    c.operation.displacement_amplitude_m = 0.01;
                    c.operation.frequency_hz = 0.0;
                },
            ),
            // numerics
            case("numerics.dx_m", "0", &["(0, 100] m"], |c| {
                c.numerics.dx_m = 0.0
            }),
            case("numerics.dx_m", "200", &["(0, 100] m"], |c| {
                c.numerics.dx_m = 200.0
            }),
            case("numerics.dt_s", "0", &["> 0 s"], |c| {
                c.numerics.dt_s = Some(0.0)
            }),
            case("numerics.dt_s", "-5e-5", &["> 0 s"], |c| {
                c.numerics.dt_s = Some(-5e-5)
            }),
            case("numerics.rms_window_s", "0", &["(0, 60] s"], |c| {
                c.numerics.rms_window_s = 0.0
            }),
            case("numerics.rms_window_s", "100", &["(0, 60] s"], |c| {
                c.numerics.rms_window_s = 100.0
            }),
            // telemetry
            case("telemetry.latency_s", "-1", &["[0, 60] s"], |c| {
                c.telemetry.latency_s = Some(-1.0)
            }),
            case(
                "telemetry.latency_s",
                "120",
                &["[0, 60] s", "mud pulse"],
                |c| c.telemetry.latency_s = Some(120.0),
            ),
            case(
                "telemetry.sample_interval_s",
                "1e-4",
                &["[0.001, 60] s"],
                |c| c.telemetry.sample_interval_s = 1e-4,
            ),
            case("telemetry.bit_rate_bps", "0.1", &["[0.5, 20] bit/s"], |c| {
                c.telemetry.bit_rate_bps = 0.1
            }),
            case("telemetry.bit_rate_bps", "100", &["1-12 bit/s"], |c| {
                c.telemetry.bit_rate_bps = 100.0
            }),
            case("telemetry.sync_bits", "1001", &["[0, 1000] bits"], |c| {
                c.telemetry.sync_bits = 1001
            }),
            case(
                "telemetry.filler_bits",
                "20000",
                &["[0, 10000] bits"],
                |c| c.telemetry.filler_bits = 20_000,
            ),
            case("telemetry.wob_bits", "33", &["[0, 32] bits"], |c| {
                c.telemetry.wob_bits = 33
            }),
            case("telemetry.wob_range_kn", "0", &["(0, 10000] kN"], |c| {
                c.telemetry.wob_range_kn = 0.0
            }),
            case("telemetry.rms_bits", "40", &["[0, 32] bits"], |c| {
                c.telemetry.rms_bits = 40
            }),
            case("telemetry.rms_range_g", "-5", &["(0, 100] g"], |c| {
                c.telemetry.rms_range_g = -5.0
            }),
            case("telemetry.sync_bits", "0", &["at least one bit"], |c| {
                c.telemetry = Telemetry {
                    sync_bits: 0,
                    filler_bits: 0,
                    wob_bits: 0,
                    rms_bits: 0,
                    ..Telemetry::default()
                }
            }),
            case(
                "telemetry.stale_after_s",
                "0",
                &["(0, 3600] s", "omit"],
                |c| c.telemetry.stale_after_s = Some(0.0),
            ),
            case("telemetry.wob_average_s", "61", &["[0, 60] s"], |c| {
                c.telemetry.wob_average_s = 61.0
            }),
        ]
    }

    fn assert_first_error(c: &Config, field: &str, value: &str, also: &[&str]) {
        let err = c.validate().expect_err(field);
        let shown = err.to_string();
        match &err {
            ConfigError::Invalid {
                origin: None,
                field: f,
                value: v,
                ..
            } => {
                assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
            }
            other => panic!("{other:?}"),
        }
        assert!(shown.starts_with(&format!("{field} = {value} ")), "{shown}");
        for a in also {
            assert!(shown.contains(a), "{a:?} not in {shown:?}");
        }
        assert!(!shown.contains('\n'), "{shown}");
    }

    #[test]
    fn each_rule_names_field_and_value() {
        let cases = cases();
        assert!(cases.len() > 50);
        for Case {
            field,
            value,
            also,
            mutate,
        } in cases
        {
            let mut c = Config::paper_default();
            mutate(&mut c);
            assert_first_error(&c, field, value, also);
        }
    }

    /// Reaches one float field of a configuration.
    type Accessor = fn(&mut Config) -> &mut f64;

    /// Every float field, by dotted path.
    fn float_fields() -> Vec<(&'static str, Accessor)> {
        vec![
            ("well.profile.kickoff_md_m", |c| {
                &mut profile(c).kickoff_md_m
            }),
            ("well.profile.landing_md_m", |c| {
                &mut profile(c).landing_md_m
            }),
            ("well.profile.build_rate_deg_per_30m", |c| {
                &mut profile(c).build_rate_deg_per_30m
            }),
            ("well.profile.td_md_m", |c| &mut profile(c).td_md_m),
            ("well.profile.azimuth_deg", |c| &mut profile(c).azimuth_deg),
            ("fluid.mud_density_kg_m3", |c| {
                &mut c.fluid.mud_density_kg_m3
            }),
            ("fluid.drag_n_s_per_m2", |c| &mut c.fluid.drag_n_s_per_m2),
            ("string.sections[0].od_m", |c| &mut s0(c).od_m),
            ("string.sections[0].id_m", |c| &mut s0(c).id_m),
            ("string.sections[0].length_m", |c| {
                s0(c).length_m.insert(4200.0)
            }),
            ("string.sections[0].density_kg_m3", |c| {
                &mut s0(c).density_kg_m3
            }),
            ("string.sections[0].youngs_modulus_pa", |c| {
                &mut s0(c).youngs_modulus_pa
            }),
            ("friction.mu_static", |c| &mut c.friction.mu_static),
            ("friction.mu_dynamic", |c| &mut c.friction.mu_dynamic),
            ("friction.v_critical_m_s", |c| {
                &mut c.friction.v_critical_m_s
            }),
            ("friction.presliding_m", |c| &mut c.friction.presliding_m),
            ("friction.stribeck_velocity_m_s", |c| {
                &mut c.friction.stribeck_velocity_m_s
            }),
            ("friction.lugre_damping_ratio", |c| {
                &mut c.friction.lugre_damping_ratio
            }),
            ("friction.karnopp_window_m_s", |c| {
                &mut c.friction.karnopp_window_m_s
            }),
            ("bit.rop_coefficient_m_per_s_per_kn", |c| {
                &mut c.bit.rop_coefficient_m_per_s_per_kn
            }),
            ("bit.wob_critical_kn", |c| &mut c.bit.wob_critical_kn),
            ("bit.wob_exponent", |c| &mut c.bit.wob_exponent),
            ("operation.nominal_wob_kn", |c| {
                &mut c.operation.nominal_wob_kn
            }),
            ("operation.amplitude_kn", |c| &mut c.operation.amplitude_kn),
            ("operation.displacement_amplitude_m", |c| {
                &mut c.operation.displacement_amplitude_m
            }),
            ("operation.frequency_hz", |c| &mut c.operation.frequency_hz),
            ("numerics.dx_m", |c| &mut c.numerics.dx_m),
            ("numerics.dt_s", |c| c.numerics.dt_s.insert(5e-5)),
            ("numerics.rms_window_s", |c| &mut c.numerics.rms_window_s),
            ("telemetry.latency_s", |c| c.telemetry.latency_s.insert(3.0)),
            ("telemetry.sample_interval_s", |c| {
                &mut c.telemetry.sample_interval_s
            }),
            ("telemetry.bit_rate_bps", |c| &mut c.telemetry.bit_rate_bps),
            ("telemetry.wob_range_kn", |c| &mut c.telemetry.wob_range_kn),
            ("telemetry.rms_range_g", |c| &mut c.telemetry.rms_range_g),
            ("telemetry.stale_after_s", |c| {
                c.telemetry.stale_after_s.insert(10.0)
            }),
            ("telemetry.wob_average_s", |c| {
                &mut c.telemetry.wob_average_s
            }),
        ]
    }

    #[test]
    fn every_float_field_refuses_nan_and_infinities() {
        let fields = float_fields();
        for (field, get) in &fields {
            // The accessor alone (which may fill an Option) keeps it valid.
            let mut c = Config::paper_default();
            get(&mut c);
            assert!(c.validate().is_ok(), "{field}: {:?}", c.validate());
            for (x, shown) in [
                (f64::NAN, "nan"),
                (f64::INFINITY, "inf"),
                (f64::NEG_INFINITY, "-inf"),
            ] {
                let mut c = Config::paper_default();
                *get(&mut c) = x;
                assert_first_error(&c, field, shown, &["finite"]);
            }
        }
    }

    #[test]
    fn toml_nan_and_inf_literals_are_refused_with_origin() {
        for (from, to, field, value) in [
            (
                "mu_static = 0.30",
                "mu_static = nan",
                "friction.mu_static",
                "nan",
            ),
            (
                "od_m = 0.127",
                "od_m = inf",
                "string.sections[0].od_m",
                "inf",
            ),
            (
                "td_md_m = 4200.0",
                "td_md_m = -inf",
                "well.profile.td_md_m",
                "-inf",
            ),
            (
                "drag_n_s_per_m2 = 5.0",
                "drag_n_s_per_m2 = +inf",
                "fluid.drag_n_s_per_m2",
                "inf",
            ),
            ("dx_m = 5.0", "dx_m = -nan", "numerics.dx_m", "nan"),
            (
                "amplitude_kn = 0.0",
                "amplitude_kn = +nan",
                "operation.amplitude_kn",
                "nan",
            ),
        ] {
            let shown = parse(&paper_with(from, to)).expect_err(to).to_string();
            let want = format!("test.toml: {field} = {value} must be a finite number");
            assert!(shown.starts_with(&want), "{shown}");
        }
    }

    #[test]
    fn lengths_that_add_up_are_accepted() {
        let ok = [
            two_sections([Some(3000.0), Some(1200.0)]),
            two_sections([Some(3000.0), Some(1200.0 + 1e-7)]),
            two_sections([Some(4199.0), None]),
        ];
        for (i, m) in ok.iter().enumerate() {
            let mut c = Config::paper_default();
            m(&mut c);
            assert!(c.validate().is_ok(), "{i}: {:?}", c.validate());
        }
        // With a survey the TD is unknown here, so any positive lengths pass,
        // and the (still validated) profile need not match them.
        let mut c = Config::paper_default();
        two_sections([Some(9000.0), Some(5.0)])(&mut c);
        c.well.survey = Some("well.csv".into());
        assert!(c.validate().is_ok(), "{:?}", c.validate());
        c.well.profile = None;
        assert!(c.validate().is_ok(), "{:?}", c.validate());
    }

    #[test]
    fn validate_all_reports_every_problem_in_order() {
        let mut c = Config::paper_default();
        c.numerics.dx_m = -5.0;
        s0(&mut c).id_m = 0.2;
        c.friction.mu_static = f64::NAN;
        let fields: Vec<String> = c
            .validate_all()
            .into_iter()
            .map(|e| match e {
                ConfigError::Invalid { field, .. } => field,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(
            fields,
            [
                "string.sections[0].id_m",
                "friction.mu_static",
                "numerics.dx_m"
            ]
        );
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "string.sections[0].id_m = 0.2 must be less than od_m = 0.127"
        );
    }

    #[test]
    fn numbers_print_as_toml_would_write_them() {
        assert_eq!(num(2500.0), "2500");
        assert_eq!(num(0.1086), "0.1086");
        assert_eq!(num(2.1e11), "2.1e11");
        assert_eq!(num(5e-5), "5e-5");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(-0.001), "-0.001");
        assert_eq!(num(f64::NAN), "nan");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn display_shapes_are_stable() {
        // The CLI prints these verbatim; pin one of each shape.
        let e = ConfigError::Parse {
            origin: "a.toml".into(),
            line: Some(3),
            column: Some(7),
            key: Some("friction.mu_static".into()),
            message: "invalid type: string \"x\", expected f64".into(),
        };
        assert_eq!(
            e.to_string(),
            "a.toml:3:7: invalid type: string \"x\", expected f64 (in `friction.mu_static`)"
        );
        let e = ConfigError::Parse {
            origin: "a.toml".into(),
            line: None,
            column: None,
            key: None,
            message: "missing field `well`".into(),
        };
        assert_eq!(e.to_string(), "a.toml: missing field `well`");
        let e = parse(&paper_with(
            "kickoff_md_m = 1290.0",
            "kickoff_md_m = 2500.0",
        ))
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.toml: well.profile.kickoff_md_m = 2500 must be less than \
             well.profile.landing_md_m = 2190 (kickoff must be above landing)"
        );
    }

    #[test]
    fn telemetry_defaults_to_ideal_and_the_paper_has_none() {
        assert!(!PAPER_TOML.contains("[telemetry]"));
        let c = Config::paper_default();
        assert_eq!(c.telemetry, Telemetry::default());
        assert_eq!(c.telemetry.mode, TelemetryMode::Ideal);
        assert_eq!(c.telemetry.effective_latency_s(), 0.0);
        assert_eq!(c.telemetry.effective_stale_after_s(), 1.0);
    }

    #[test]
    fn telemetry_mode_alone_gives_that_modes_defaults() {
        let c = parse(&format!(
            "{PAPER_TOML}\n[telemetry]\nmode = \"mud_pulse\"\n"
        ))
        .unwrap();
        let t = c.telemetry;
        assert_eq!(t, Telemetry::of_mode(TelemetryMode::MudPulse));
        assert_eq!(t.frame_bits(), 24 + 10 + 8 + 80);
        assert_eq!(t.frame_period_s(), 30.5);
        assert_eq!(t.effective_latency_s(), 3.0);
        assert_eq!(t.effective_stale_after_s(), 3.0 * 30.5);

        let c = parse(&format!("{PAPER_TOML}\n[telemetry]\nmode = \"wired\"\n")).unwrap();
        assert_eq!(c.telemetry.effective_latency_s(), 0.05);
        assert_eq!(c.telemetry.sample_interval_s, 0.01);
        assert_eq!(c.telemetry.effective_stale_after_s(), 1.0);
    }

    #[test]
    fn telemetry_fields_parse_and_round_trip() {
        let text = format!(
            "{PAPER_TOML}
[telemetry]
mode = \"mud_pulse\"
latency_s = 2.5
bit_rate_bps = 2
sync_bits = 16
filler_bits = 0
wob_bits = 12
wob_range_kn = 300.0
rms_bits = 6
rms_range_g = 4.0
sample_interval_s = 0.02
stale_after_s = 200.0
wob_average_s = 0
"
        );
        let c = parse(&text).unwrap();
        let t = c.telemetry;
        assert_eq!(t.mode, TelemetryMode::MudPulse);
        assert_eq!(t.effective_latency_s(), 2.5);
        assert_eq!(
            (t.sync_bits, t.wob_bits, t.rms_bits, t.filler_bits),
            (16, 12, 6, 0)
        );
        assert_eq!(t.frame_period_s(), 17.0);
        assert_eq!(t.effective_stale_after_s(), 200.0);
        assert_eq!(
            (t.wob_range_kn, t.rms_range_g, t.wob_average_s),
            (300.0, 4.0, 0.0)
        );
        assert_eq!(parse(&c.to_toml()).unwrap(), c);
        // Ideal has no delay whatever latency_s says.
        let mut ideal = c.clone();
        ideal.telemetry.mode = TelemetryMode::Ideal;
        assert_eq!(ideal.telemetry.effective_latency_s(), 0.0);
    }

    #[test]
    fn telemetry_unknown_keys_and_modes_are_refused() {
        let (line, _, _, message, shown) =
            expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nlatency = 3\n"));
        assert!(message.contains("latency"), "{message}");
        assert!(
            message.contains("latency_s"),
            "expected keys listed: {message}"
        );
        assert!(line.is_some(), "{shown}");
        let (_, _, _, message, _) =
            expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nmode = \"smoke\"\n"));
        assert!(message.contains("mud_pulse"), "{message}");
        let (_, _, _, message, _) =
            expect_parse(&format!("{PAPER_TOML}\n[telemetry]\nwob_bits = -1\n"));
        assert!(!message.is_empty());
    }

    #[test]
    fn paper_toml_is_serde_json_compatible() {
        // The schema is plain serde, so a tool may record it as JSON too.
        let c = Config::paper_default();
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<Config>(&json).unwrap(), c);
    }
}
