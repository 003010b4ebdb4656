//! The serde structs of a run configuration and their documented defaults.
//! Unknown keys are refused (`deny_unknown_fields`) everywhere.

use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;
use crate::vibrator::Vibrator;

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
