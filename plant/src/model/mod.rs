//! Pure physics: no I/O, no clocks, no processes.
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
//! - [`timeline`]: a scenario's events, and what the physical ones do to the model.

pub mod excitation;
pub mod friction;
pub mod grid;
pub mod sensors;
pub mod solver;
pub mod spec;
pub mod statics;
pub mod telemetry;
pub mod timeline;
pub mod trajectory;
pub mod vibrator;

pub use solver::{Model, ModelError, Outputs, ProbeReading, DEFAULT_COURANT};
pub use spec::ModelSpec;
