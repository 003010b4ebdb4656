//! The model's parameters in SI, converted once from a [`Config`].
//!
//! Everything the solver needs is here as plain numbers with their units, so
//! the physics never sees kN, degrees or TOML.

use surfvib_shared::config::{self, Config, VibratorModel};
use surfvib_shared::units::{deg_per_30m_to_rad_per_m, deg_to_rad, kn_to_n};

use super::trajectory::{ProfileSpec, Trajectory, TrajectoryError};
use super::vibrator::VibratorSpec;

/// Standard gravity used for weights, m/s^2.
pub const GRAVITY: f64 = surfvib_shared::units::STANDARD_GRAVITY;

/// One uniform section of the string, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionSpec {
    /// Outer diameter, m.
    pub od: f64,
    /// Inner diameter, m.
    pub id: f64,
    /// Length, m.
    pub length: f64,
    /// Steel density, kg/m^3.
    pub density: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
}

impl SectionSpec {
    /// Steel cross-section area, m^2.
    pub fn area(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * (self.od * self.od - self.id * self.id)
    }

    /// Mass per unit length, kg/m.
    pub fn mass_per_length(&self) -> f64 {
        self.density * self.area()
    }

    /// Buoyant weight per unit length in mud of `mud_density`, N/m. Open-ended
    /// pipe with mud inside and out: the pressure-area result (rho_s - rho_m) A g.
    pub fn buoyant_weight_per_length(&self, mud_density: f64) -> f64 {
        (self.density - mud_density) * self.area() * GRAVITY
    }

    /// Axial bar wave speed sqrt(E/rho), m/s.
    pub fn wave_speed(&self) -> f64 {
        (self.youngs_modulus / self.density).sqrt()
    }

    /// Axial stiffness EA, N.
    pub fn axial_stiffness(&self) -> f64 {
        self.youngs_modulus * self.area()
    }
}

/// Friction law and its parameters, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionSpec {
    pub model: config::FrictionModel,
    pub normal_force: config::NormalForce,
    pub mu_static: f64,
    pub mu_dynamic: f64,
    /// Dahl: mu is mu_static below this speed, m/s.
    pub v_critical: f64,
    /// Dahl/LuGre pre-sliding displacement delta, m: K = mu_dynamic F / delta.
    pub presliding: f64,
    /// Elastoplastic breakaway ratio z_ba / z_max, in (0, 1].
    pub breakaway_ratio: f64,
    /// Elastoplastic contact damping, fraction of critical for one node's
    /// mass on its wall stiffness.
    pub contact_damping_ratio: f64,
    /// LuGre Stribeck velocity, m/s.
    pub stribeck_velocity: f64,
    /// LuGre bristle damping ratio (sigma1 as a fraction of critical).
    pub lugre_damping_ratio: f64,
    /// Coulomb: Karnopp stick window, m/s.
    pub karnopp_window: f64,
}

/// The bit-rock law of eq. (13), SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BitSpec {
    /// K' in m/s per kN^a (kept in the paper's units: the law is written in kN).
    pub rop_coefficient: f64,
    /// WOB_cri, N.
    pub wob_critical: f64,
    /// Exponent a.
    pub wob_exponent: f64,
}

impl BitSpec {
    /// ROP in m/s for a WOB in N: K' ((WOB - WOB_cri)/1 kN)^a above WOB_cri, else 0.
    pub fn rop(&self, wob: f64) -> f64 {
        let excess_kn = (wob - self.wob_critical) / 1000.0;
        if excess_kn > 0.0 {
            if self.wob_exponent == 1.0 {
                self.rop_coefficient * excess_kn
            } else {
                self.rop_coefficient * excess_kn.powf(self.wob_exponent)
            }
        } else {
            0.0
        }
    }
}

/// How the top of the string is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TopDrive {
    /// Hook load per eq. (12): constant part plus `amplitude` N x sin(phase).
    Force,
    /// Top displacement `amplitude` m x sin(phase) about its initial position.
    Displacement,
}

/// Everything needed to build a [`super::Model`], SI.
#[derive(Debug, Clone)]
pub struct ModelSpec {
    pub trajectory: Trajectory,
    /// Sections from the bit up; their lengths add up to the trajectory's TD.
    pub sections: Vec<SectionSpec>,
    /// Mud density, kg/m^3.
    pub mud_density: f64,
    /// Fluid drag c, N s/m^2.
    pub drag: f64,
    pub friction: FrictionSpec,
    pub bit: BitSpec,
    /// Nominal WOB the driller sets, N.
    pub nominal_wob: f64,
    pub top_drive: TopDrive,
    /// Excitation amplitude: N for force, m for displacement.
    pub amplitude: f64,
    /// Excitation frequency, Hz.
    pub frequency: f64,
    /// Requested space step h, m (adjusted so that nodes fall on both ends).
    pub dx: f64,
    /// Time step tau, s; `None` picks [`super::DEFAULT_COURANT`] of the limit.
    pub dt: Option<f64>,
    /// Running RMS window, s.
    pub rms_window: f64,
    /// Kickoff and landing MD, m, when the well is the paper's kind of
    /// profile (reports mark them); `None` for a survey.
    pub kickoff_landing: Option<(f64, f64)>,
    /// The vibrator's stroke, speed, force and power limits (`[vibrator]`),
    /// when its model is hydraulic (the default with force excitation);
    /// `None`: an ideal force source (`vibrator.model = "ideal"`).
    pub vibrator: Option<VibratorSpec>,
}

/// Why a config could not become a model.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The well path is invalid.
    #[error("{0}")]
    Trajectory(#[from] TrajectoryError),
    /// No trajectory: the config has a survey path but no survey was given.
    #[error("well.survey = {0:?}: the survey file must be read and passed in (internal)")]
    SurveyNotLoaded(String),
    /// The sections do not add up to the hole.
    #[error("string.sections: {0}")]
    Sections(String),
}

impl ModelSpec {
    /// Builds the SI spec. `survey` is the trajectory read from the config's
    /// survey file or from `--survey`; without it the config's profile is used.
    pub fn from_config(cfg: &Config, survey: Option<Trajectory>) -> Result<ModelSpec, SpecError> {
        let kickoff_landing = match (&survey, &cfg.well.survey, &cfg.well.profile) {
            (None, None, Some(p)) => Some((p.kickoff_md_m, p.landing_md_m)),
            _ => None,
        };
        let trajectory = match survey {
            Some(t) => t,
            None => match (&cfg.well.survey, &cfg.well.profile) {
                (Some(path), _) => return Err(SpecError::SurveyNotLoaded(path.clone())),
                (None, Some(p)) => Trajectory::from_profile(&profile_spec(p))?,
                (None, None) => {
                    return Err(SpecError::Sections(
                        "no well path: give [well.profile] or well.survey".into(),
                    ))
                }
            },
        };
        let sections = resolve_sections(&cfg.string.sections, trajectory.td())?;
        let f = &cfg.friction;
        let op = &cfg.operation;
        let (top_drive, amplitude) = match op.excitation {
            config::Excitation::Force => (TopDrive::Force, kn_to_n(op.amplitude_kn)),
            config::Excitation::Displacement => {
                (TopDrive::Displacement, op.displacement_amplitude_m)
            }
        };
        Ok(ModelSpec {
            trajectory,
            sections,
            mud_density: cfg.fluid.mud_density_kg_m3,
            drag: cfg.fluid.drag_n_s_per_m2,
            friction: FrictionSpec {
                model: f.model,
                normal_force: f.normal_force,
                mu_static: f.mu_static,
                mu_dynamic: f.mu_dynamic,
                v_critical: f.v_critical_m_s,
                presliding: f.presliding_m,
                breakaway_ratio: f.breakaway_ratio,
                contact_damping_ratio: f.contact_damping_ratio,
                stribeck_velocity: f.stribeck_velocity_m_s,
                lugre_damping_ratio: f.lugre_damping_ratio,
                karnopp_window: f.karnopp_window_m_s,
            },
            bit: BitSpec {
                rop_coefficient: cfg.bit.rop_coefficient_m_per_s_per_kn,
                wob_critical: kn_to_n(cfg.bit.wob_critical_kn),
                wob_exponent: cfg.bit.wob_exponent,
            },
            nominal_wob: kn_to_n(op.nominal_wob_kn),
            top_drive,
            amplitude,
            frequency: op.frequency_hz,
            dx: cfg.numerics.dx_m,
            dt: cfg.numerics.dt_s,
            rms_window: cfg.numerics.rms_window_s,
            kickoff_landing,
            vibrator: (cfg.vibrator_model() == VibratorModel::Hydraulic).then(|| {
                let v = &cfg.vibrator;
                VibratorSpec {
                    stroke: v.stroke_m,
                    max_speed: v.max_piston_speed_m_s,
                    max_force: kn_to_n(v.max_force_kn),
                    max_power: v.max_power_kw * 1e3,
                }
            }),
        })
    }

    /// Length of the string (= bit depth along the hole), m.
    pub fn length(&self) -> f64 {
        self.sections.iter().map(|s| s.length).sum()
    }
}

/// The profile of a config in SI.
pub fn profile_spec(p: &config::Profile) -> ProfileSpec {
    ProfileSpec {
        kickoff_md: p.kickoff_md_m,
        landing_md: p.landing_md_m,
        build_rate: deg_per_30m_to_rad_per_m(p.build_rate_deg_per_30m),
        td_md: p.td_md_m,
        azimuth: deg_to_rad(p.azimuth_deg),
    }
}

/// Gives every section a length: the top one may fill to `td`.
fn resolve_sections(sections: &[config::Section], td: f64) -> Result<Vec<SectionSpec>, SpecError> {
    let given: f64 = sections.iter().filter_map(|s| s.length_m).sum();
    let mut out = Vec::with_capacity(sections.len());
    for (i, s) in sections.iter().enumerate() {
        let length = match s.length_m {
            Some(l) => l,
            None if i + 1 == sections.len() => td - given,
            None => {
                return Err(SpecError::Sections(format!(
                    "sections[{i}].length_m is missing; only the top (last) section may omit it"
                )))
            }
        };
        if length.is_nan() || length <= 0.0 {
            return Err(SpecError::Sections(format!(
                "the given lengths add up to {given:.3} m, which leaves {length:.3} m for the top \
                 section in a hole of {td:.3} m; shorten the lower sections"
            )));
        }
        out.push(SectionSpec {
            od: s.od_m,
            id: s.id_m,
            length,
            density: s.density_kg_m3,
            youngs_modulus: s.youngs_modulus_pa,
        });
    }
    let total: f64 = out.iter().map(|s| s.length).sum();
    if (total - td).abs() > 1e-6 * td.max(1.0) {
        return Err(SpecError::Sections(format!(
            "the section lengths add up to {total:.3} m but the hole is {td:.3} m deep (differs by \
             {:.3} m); omit length_m on the top section to fill to surface",
            total - td
        )));
    }
    Ok(out)
}
