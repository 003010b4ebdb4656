//! A config and its survey, read and checked once for every entry point
//! (the CLI's commands, the plant process, the benchmark harness), so a
//! config that names a survey (`well.survey`, relative to the config file)
//! works the same everywhere.

use std::path::{Path, PathBuf};

use surfvib_shared::config::{Config, PAPER_ORIGIN, PAPER_TOML};
use surfvib_shared::input_file;

use super::SetupError;
use crate::model::trajectory::Trajectory;
use crate::model::{Model, ModelSpec};

/// A config and the trajectory it resolves to.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub config: Config,
    /// Where the config came from, for messages and reports.
    pub origin: String,
    /// The survey in force (`--survey`, else the config's `well.survey`).
    pub survey: Option<Trajectory>,
    /// That survey's text, as read (the recording attaches it).
    pub survey_csv: Option<String>,
}

/// Reads and validates a config (`None`: the embedded paper well) and the
/// survey in force: `survey` if given, else the one the config names.
pub fn load(config: Option<&Path>, survey: Option<&Path>) -> Result<Loaded, SetupError> {
    let (config, origin, dir) = match config {
        Some(path) => {
            let bytes = input_file::read(path, input_file::CONFIG)
                .map_err(|e| SetupError(format!("cannot read config {}: {e}", path.display())))?;
            let origin = path.display().to_string();
            let cfg = Config::from_toml_bytes(&bytes, &origin).map_err(SetupError::of)?;
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            (cfg, origin, dir)
        }
        None => {
            let origin = PAPER_ORIGIN.to_string();
            let cfg = Config::from_toml_str(PAPER_TOML, &origin).map_err(SetupError::of)?;
            (cfg, origin, PathBuf::new())
        }
    };
    let survey_path = match (survey, &config.well.survey) {
        (Some(p), _) => Some(p.to_path_buf()),
        (None, Some(rel)) => Some(dir.join(rel)),
        (None, None) => None,
    };
    let (survey, survey_csv) = match survey_path {
        Some(p) => {
            let (t, text) = read_survey(&p)?;
            (Some(t), Some(text))
        }
        None => (None, None),
    };
    Ok(Loaded {
        config,
        origin,
        survey,
        survey_csv,
    })
}

/// Reads a survey CSV; errors name the file and the line.
pub fn read_survey(path: &Path) -> Result<(Trajectory, String), SetupError> {
    let bytes = input_file::read(path, input_file::SURVEY)
        .map_err(|e| SetupError(format!("cannot read survey {}: {e}", path.display())))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        SetupError(format!(
            "survey {}: not UTF-8 text (invalid byte at offset {}); expected a CSV with header md_m,inc_deg,azi_deg",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })?;
    let t = Trajectory::from_survey_csv(&text)
        .map_err(|e| SetupError(format!("survey {}: {e}", path.display())))?;
    Ok((t, text))
}

impl Loaded {
    /// The SI spec of the (possibly overridden) config.
    pub fn spec(&self) -> Result<ModelSpec, SetupError> {
        self.config
            .validate()
            .map_err(|e| SetupError(format!("{e} (after command-line overrides)")))?;
        let spec = ModelSpec::from_config(&self.config, self.survey.clone())
            .map_err(|e| SetupError(format!("{}: {e}", self.origin)))?;
        // A survey (from the config or --survey) fixes the TD only now: check
        // the scenario's depth triggers and friction intervals against it.
        if let Some(scenario) = &self.config.scenario {
            if let Some(e) = scenario
                .validate_for_td(spec.trajectory.td())
                .into_iter()
                .next()
            {
                return Err(SetupError(format!("{}: {e}", self.origin)));
            }
        }
        Ok(spec)
    }

    /// The model of the (possibly overridden) config; an unstable time step is a usage error.
    pub fn model(&self) -> Result<(ModelSpec, Model), SetupError> {
        let spec = self.spec()?;
        let model = Model::new(&spec).map_err(SetupError::of)?;
        Ok((spec, model))
    }

    /// The same source with another config (an override, a sweep case, a
    /// seed): the survey is kept, its text is not copied.
    pub fn with_config(&self, config: Config) -> Loaded {
        Loaded {
            config,
            origin: self.origin.clone(),
            survey: self.survey.clone(),
            survey_csv: None,
        }
    }

    /// The config as TOML, as the recording keeps it.
    pub fn config_toml(&self) -> String {
        toml::to_string(&self.config)
            .unwrap_or_else(|e| format!("# cannot serialize the config: {e}\n"))
    }
}
