//! The run directory: claimed before the run (empty, or an earlier run's
//! files removed with `--overwrite`), and the resolved config written into it.

use std::path::{Path, PathBuf};

use crate::error::CliError;
use crate::input::{Loaded, Source};
use crate::output::write_text;

/// What a run writes into its directory, the files `--overwrite` removes
/// (`recording.mcap` itself the new run's recorder truncates when it opens it).
const RUN_FILES: &[&str] = &[
    "recording.mcap.tmp",
    "plant-report.json",
    "controller-report.json",
    "run-report.json",
    "run-report.txt",
    "config.toml",
    "survey.csv",
    "tick_lateness.hgrm",
    "tick_compute.hgrm",
    "command_latency.hgrm",
    "round_trip.hgrm",
    // The plant's hand-off to the pictures, left by a launcher that died.
    surfvib_plant::recording::SERIES_FILE,
];

/// Refuses a run directory that holds anything (an earlier run's recording
/// would be overwritten at start, and a failed run would leave the earlier
/// reports beside its own files) unless `overwrite`, which removes an
/// earlier run's files first (only those; anything else stays).
pub fn claim_run_dir(dir: &Path, overwrite: bool) -> Result<(), CliError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(()); // new (or unreadable: prepare_dir says why)
    };
    let names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    if !overwrite {
        let mut shown = names.clone();
        shown.sort();
        let more = shown.len().saturating_sub(3);
        shown.truncate(3);
        return Err(CliError::usage(format!(
            "--out {}: the directory is not empty ({}{}); give an empty or new directory, or \
             --overwrite to replace an earlier run's files",
            dir.display(),
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )));
    }
    for name in RUN_FILES {
        let path = dir.join(name);
        if path.exists() {
            std::fs::remove_file(&path).map_err(|e| {
                CliError::usage(format!(
                    "--overwrite: cannot remove {}: {e}",
                    path.display()
                ))
            })?;
        }
    }
    let plots = dir.join("plots");
    if plots.is_dir() {
        std::fs::remove_dir_all(&plots).map_err(|e| {
            CliError::usage(format!(
                "--overwrite: cannot remove {}: {e}",
                plots.display()
            ))
        })?;
    }
    Ok(())
}

/// `DIR/config.toml` (and `DIR/survey.csv` when a survey is in use).
pub fn write_config(
    out: &Path,
    source: &Source,
    loaded: &Loaded,
) -> Result<(PathBuf, Option<PathBuf>), CliError> {
    let mut config = loaded.config.clone();
    let survey_src = match (&source.survey, &config.well.survey, &source.config) {
        (Some(p), _, _) => Some(p.clone()),
        (None, Some(rel), Some(cfg)) => Some(cfg.parent().unwrap_or(Path::new("")).join(rel)),
        (None, Some(rel), None) => Some(PathBuf::from(rel)),
        (None, None, _) => None,
    };
    let survey = match survey_src {
        Some(src) => {
            let dst = out.join("survey.csv");
            let same = std::fs::canonicalize(&src).ok() == std::fs::canonicalize(&dst).ok();
            if !same {
                surfvib_shared::private_fs::copy(&src, &dst).map_err(|e| {
                    CliError::failed(format!(
                        "copying the survey {} to {}: {e}",
                        src.display(),
                        dst.display()
                    ))
                })?;
            }
            config.well.survey = Some("survey.csv".into());
            Some(dst)
        }
        None => None,
    };
    let path = out.join("config.toml");
    let header = format!(
        "# The resolved config of this run (from {}), as the plant read it.\n",
        loaded.origin
    );
    write_text(&path, &(header + &config.to_toml()))?;
    Ok((path, survey))
}
