//! # surfvib-plant
//!
//! The drill-string plant. [`model`] is the physics of the surface-vibration
//! paper as a library with no I/O and no clocks: trajectory, string, friction,
//! solver, bit, excitation and sensors. The real-time plant process that steps
//! it in fixed ticks is built on top of it (issue 3).

pub mod model;
