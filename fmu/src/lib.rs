//! # surfvib-fmu
//!
//! The plant model as an FMI 3.0 co-simulation FMU, for the tools control
//! engineers already use: FMPy, OpenModelica, Dymola, Simulink.
//!
//! The shared library (`binaries/x86_64-linux/surfvib.so` inside the FMU)
//! exports the whole FMI 3.0 C API by hand ([`ffi`]), against the
//! standard's headers: no bindgen (so no libclang at build time), no
//! generated code, and only co-simulation is offered. Its physics is
//! [`surfvib_model`] and nothing else: no iceoryx2, MCAP or CLI (`.ci/run`
//! checks the dependency tree). The well comes from the FMU's
//! `resources/config.toml` (and `resources/survey.csv` if it names one),
//! which `surfvib fmu CONFIG --out FILE.fmu` writes, so the FMU runs the
//! same well, bit for bit, as `surfvib simulate CONFIG`.
//!
//! - [`variables`]: the one table of variables (value references, names,
//!   causality, units), which the XML and the getters and setters share;
//! - [`description`]: `modelDescription.xml` and the instantiation token;
//! - [`slave`]: one instance's states, inputs, outputs and step, in plain
//!   Rust (unit-tested without the C boundary);
//! - [`ffi`]: the `fmi3*` functions: pointers checked, panics caught
//!   (never across the C boundary), every error logged with its reason.

pub mod description;
pub mod ffi;
pub mod slave;
pub mod variables;

/// The FMU's `modelIdentifier`: the shared library is `surfvib.so`.
pub const MODEL_IDENTIFIER: &str = "surfvib";
/// The config inside `resources/`.
pub const CONFIG_FILE: &str = "config.toml";
/// The survey inside `resources/` (when the config names one).
pub const SURVEY_FILE: &str = "survey.csv";
