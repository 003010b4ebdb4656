//! One way to set up a plant, for every entry point: the plant process, the
//! launcher that starts it, the in-process benchmark harness and the tests.
//!
//! - [`options`]: the plant's flags ([`PlantArgs`], [`PlantOptions`]) with
//!   one set of defaults; the launcher renders them back into arguments;
//! - [`source`]: a config and its survey, read and checked ([`Loaded`]);
//! - [`build`]: the checked settings, the model, telemetry and scenario
//!   timeline ([`PlantSetup`]), and from them a [`PlantCore`](crate::rt::core::PlantCore).

pub mod build;
pub mod options;
pub mod source;

pub use build::PlantSetup;
pub use options::{DriveLimitFlags, PlantArgs, PlantOptions, WakeLatency};
pub use source::{load, read_survey, Loaded};

/// A problem with what the user gave (a flag, a config, a survey): the
/// message names it; the CLI exits 2 on it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SetupError(pub String);

impl SetupError {
    pub fn of(e: impl std::fmt::Display) -> SetupError {
        SetupError(e.to_string())
    }
}

impl From<String> for SetupError {
    fn from(s: String) -> SetupError {
        SetupError(s)
    }
}

/// The statistics' settle time of a run of `duration_s`, s: a third of the
/// run, at most 10 s (the start-up transient of the paper's well is over by
/// then). Every run that reports WOB and ROP statistics uses it unless told
/// otherwise.
pub fn settle_s(duration_s: f64) -> f64 {
    (duration_s / 3.0).min(10.0)
}
