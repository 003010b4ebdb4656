//! Everything that turns user input (flags, config and survey files) into a
//! validated model spec. Every problem becomes a `CliError::Usage` that
//! names the flag, file, line or field.

use std::path::PathBuf;

use surfvib_shared::config::{Config, NormalForce};

use crate::error::CliError;

/// The arguments every command shares: `[CONFIG]` and `--survey CSV`.
#[derive(clap::Args, Debug, Clone)]
pub struct Source {
    /// A TOML config (default: the paper's well, embedded).
    pub config: Option<PathBuf>,
    /// Use this survey CSV (md_m,inc_deg,azi_deg) instead of the config's trajectory.
    #[arg(long, value_name = "CSV")]
    pub survey: Option<PathBuf>,
}

pub use surfvib_plant::setup::Loaded;

impl Source {
    /// Reads and validates the config and any survey.
    pub fn load(&self) -> Result<Loaded, CliError> {
        Ok(surfvib_plant::setup::load(
            self.config.as_deref(),
            self.survey.as_deref(),
        )?)
    }
}

/// Operating-point overrides shared by `simulate` and `sweep`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Overrides {
    /// Nominal WOB, kN.
    #[arg(long, value_name = "KN", allow_negative_numbers = true)]
    pub nominal_wob: Option<f64>,
    /// Time step, s (default: from the stability limit).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Space step, m.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub dx: Option<f64>,
    /// Normal force: gravity (w sin alpha) or full (eq. 10).
    #[arg(long, value_name = "MODE")]
    pub normal_force: Option<NormalForceArg>,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum NormalForceArg {
    Gravity,
    Full,
}

impl From<NormalForceArg> for NormalForce {
    fn from(a: NormalForceArg) -> NormalForce {
        match a {
            NormalForceArg::Gravity => NormalForce::Gravity,
            NormalForceArg::Full => NormalForce::Full,
        }
    }
}

impl Overrides {
    pub fn apply(&self, cfg: &mut Config) -> Result<(), CliError> {
        if let Some(w) = self.nominal_wob {
            cfg.operation.nominal_wob_kn = non_negative("--nominal-wob", w, "kN")?;
        }
        if let Some(dt) = self.dt {
            cfg.numerics.dt_s = Some(positive("--dt", dt, "s")?);
        }
        if let Some(dx) = self.dx {
            cfg.numerics.dx_m = positive("--dx", dx, "m")?;
        }
        if let Some(nf) = self.normal_force {
            cfg.friction.normal_force = nf.into();
        }
        Ok(())
    }
}

/// A flag value that must be a finite number > 0.
pub fn positive(flag: &str, v: f64, unit: &str) -> Result<f64, CliError> {
    surfvib_shared::flags::positive(flag, v, unit).map_err(CliError::usage)
}

/// A `--duration` of simulated time: > 0 and at most a day
/// ([`MAX_DURATION_S`](surfvib_shared::scenario::MAX_DURATION_S), the
/// scenario files' limit too).
pub fn duration(flag: &str, v: f64) -> Result<f64, CliError> {
    let max = surfvib_shared::scenario::MAX_DURATION_S;
    let d = positive(flag, v, "s")?;
    if d > max {
        return Err(CliError::usage(format!(
            "{flag} {} is not allowed: use a number of seconds in (0, {max}] (one day)",
            surfvib_shared::flags::shown(v)
        )));
    }
    Ok(d)
}

/// A flag value that must be a finite number >= 0.
pub fn non_negative(flag: &str, v: f64, unit: &str) -> Result<f64, CliError> {
    surfvib_shared::flags::non_negative(flag, v, unit).map_err(CliError::usage)
}
