//! # surfvib-plant
//!
//! The drill-string plant. [`model`] (the `surfvib-model` crate,
//! re-exported) is the physics of the surface-vibration paper as a library
//! with no I/O and no clocks: trajectory, string grid, friction, solver, bit,
//! excitation and sensors. [`offline`] runs a model as fast as it goes and
//! gathers statistics and profiles; [`throughput`]
//! times the solver (ns per node-step, real-time factor). [`rt`] is the
//! real-time plant process built on top, which steps the model in fixed ticks.
//!
//! ```no_run
//! use surfvib_plant::model::{Model, ModelSpec};
//! use surfvib_shared::config::Config;
//! let spec = ModelSpec::from_config(&Config::paper_default(), None).unwrap();
//! let mut model = Model::new(&spec).unwrap();
//! model.run_steps(1000);
//! println!("WOB {:.1} kN", model.outputs().wob / 1e3);
//! ```

pub use surfvib_model as model;
pub use surfvib_model::{offline, validation};
pub mod recording;
pub mod replay;
pub mod rt;
pub mod setup;
pub mod throughput;
