//! The run configuration: a TOML schema with unknown keys rejected.
//!
//! Units are part of every key name (`_m`, `_kn`, `_deg`, ...). The plant
//! converts to SI once, at model construction. [`Config::paper_default`] is the
//! paper's well, embedded from `configs/paper.toml`, so every command runs
//! without arguments.
//!
//! Validation (`Config::validate`) happens once, after parsing, and reports
//! the first problem as a [`ConfigError`] naming the field, the value and what
//! is allowed.

use serde::{Deserialize, Serialize};

/// The embedded default configuration: the paper's well.
pub const PAPER_TOML: &str = include_str!("../../configs/paper.toml");

/// A whole run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub well: Well,
    pub fluid: Fluid,
    pub string: DrillString,
    pub friction: Friction,
    pub bit: Bit,
    pub operation: Operation,
    #[serde(default)]
    pub numerics: Numerics,
}

/// The well path: either a planar profile or a survey file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Well {
    /// Vertical, constant build, hold. Used when `survey` is absent.
    pub profile: Option<Profile>,
    /// Path of a survey CSV (`md_m,inc_deg,azi_deg`, header required),
    /// relative to the config file. Overrides `profile`.
    pub survey: Option<String>,
}

/// The paper's profile: vertical to kickoff, constant build to landing, hold to TD.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub kickoff_md_m: f64,
    pub landing_md_m: f64,
    /// Build rate between kickoff and landing; the inclination at landing is
    /// `build_rate * (landing - kickoff)` and is held to TD.
    pub build_rate_deg_per_30m: f64,
    /// Total depth (bit depth) along the hole.
    pub td_md_m: f64,
    #[serde(default)]
    pub azimuth_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    pub mud_density_kg_m3: f64,
    /// Viscous fluid drag per unit length and unit velocity, N s/m^2 (the paper's c).
    pub drag_n_s_per_m2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrillString {
    /// Sections from the bit up. The last (top) one may omit `length_m` and
    /// then fills the string to the surface.
    pub sections: Vec<Section>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Section {
    #[serde(default)]
    pub name: String,
    pub od_m: f64,
    pub id_m: f64,
    pub length_m: Option<f64>,
    pub density_kg_m3: f64,
    pub youngs_modulus_pa: f64,
}

/// Which friction law acts between string and wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    /// The paper's Dahl model with mu switching from static to dynamic at `v_critical_m_s`.
    Dahl,
    /// LuGre with a Stribeck curve from mu_static to mu_dynamic.
    Lugre,
    /// Coulomb with a Karnopp stick window.
    Coulomb,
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

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    pub model: FrictionModel,
    pub normal_force: NormalForce,
    pub mu_static: f64,
    pub mu_dynamic: f64,
    /// Dahl: speed below which mu is mu_static.
    #[serde(default = "defaults::v_critical")]
    pub v_critical_m_s: f64,
    /// Dahl and LuGre: pre-sliding (bristle) displacement at which friction
    /// saturates, m. The tangential stiffness is K = mu_dynamic * F_normal / this.
    #[serde(default = "defaults::presliding")]
    pub presliding_m: f64,
    /// LuGre: Stribeck velocity, m/s.
    #[serde(default = "defaults::stribeck")]
    pub stribeck_velocity_m_s: f64,
    /// LuGre: bristle damping as a fraction of critical for one node's mass on
    /// its bristle stiffness (sigma1), dimensionless.
    #[serde(default)]
    pub lugre_damping_ratio: f64,
    /// Coulomb: speed below which a node may stick (Karnopp window), m/s.
    #[serde(default = "defaults::karnopp")]
    pub karnopp_window_m_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bit {
    /// ROP = K' (WOB - WOB_cri)^a above WOB_cri, with WOB in kN and ROP in m/s.
    pub rop_coefficient_m_per_s_per_kn: f64,
    pub wob_critical_kn: f64,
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

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operation {
    pub nominal_wob_kn: f64,
    pub excitation: Excitation,
    /// Force excitation amplitude, kN.
    #[serde(default)]
    pub amplitude_kn: f64,
    /// Displacement excitation amplitude, m.
    #[serde(default)]
    pub displacement_amplitude_m: f64,
    #[serde(default)]
    pub frequency_hz: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Space step h, m (the paper: 5 m).
    #[serde(default = "defaults::dx")]
    pub dx_m: f64,
    /// Time step tau, s. Absent: chosen from the stability limit.
    #[serde(default)]
    pub dt_s: Option<f64>,
    /// Window of the running RMS acceleration, s.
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

mod defaults {
    pub fn v_critical() -> f64 {
        0.01
    }
    pub fn presliding() -> f64 {
        1.0e-3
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
}

impl Config {
    /// The paper's well (the embedded `configs/paper.toml`).
    pub fn paper_default() -> Config {
        toml::from_str(PAPER_TOML).expect("embedded configs/paper.toml is valid")
    }
}
