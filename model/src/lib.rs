//! # surfvib-model
//!
//! The physics of the surface-vibration paper as a library: no I/O, no
//! clocks, no processes, no shared memory or recording (its only surfvib
//! dependency is `surfvib-shared` without the `ipc` feature: the config
//! schema, grades and units). The plant process (`surfvib-plant`), the CLI
//! and the FMU build on it.
//!
//! - [`trajectory`]: the well path (profile or survey, minimum curvature);
//! - [`spec`]: the model's parameters in SI, from a config;
//! - [`grid`]: nodes, masses, stiffnesses and cell integrals along the path;
//! - [`statics`]: slack-off equilibrium (eq. 14) and friction totals;
//! - [`friction`]: Dahl, LuGre and Coulomb-Karnopp, per node;
//! - [`excitation`]: the phase-continuous surface exciter;
//! - [`sensors`]: running RMS and peak acceleration per node;
//! - [`solver`]: the explicit scheme of eq. (22) and its boundaries;
//! - [`vibrator`]: the vibrator's stroke, flow, force and power envelope;
//! - [`telemetry`]: the downhole-to-surface channel (ideal, wired, mud pulse);
//! - [`timeline`]: a scenario's events, and what the physical ones do to the model;
//! - [`offline`]: run a model as fast as it goes: time series, statistics, profile;
//! - [`validation`]: the validation suite (closed forms, the paper's totals and trends).
//!
//! ```no_run
//! use surfvib_model::{Model, ModelSpec};
//! use surfvib_shared::config::Config;
//! let spec = ModelSpec::from_config(&Config::paper_default(), None).unwrap();
//! let mut model = Model::new(&spec).unwrap();
//! model.run_steps(1000);
//! println!("WOB {:.1} kN", model.outputs().wob / 1e3);
//! ```

pub mod excitation;
pub mod friction;
pub mod grid;
pub mod offline;
pub mod sensors;
pub mod solver;
pub mod spec;
pub mod statics;
pub mod telemetry;
pub mod timeline;
pub mod trajectory;
pub mod validation;
pub mod vibrator;

pub use solver::{Model, ModelError, Outputs, ProbeReading, DEFAULT_COURANT};
pub use spec::ModelSpec;
