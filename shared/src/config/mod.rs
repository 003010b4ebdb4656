//! The run configuration: a TOML schema with unknown keys rejected.
//!
//! Units are part of every key name (`_m`, `_kn`, `_deg`, ...). The plant
//! converts to SI once, at model construction. [`Config::paper_default`] is the
//! paper's well, embedded from `configs/paper.toml`, so every command runs
//! without arguments.
//!
//! # Loading
//!
//! [`Config::from_toml_str`] (or [`Config::from_toml_bytes`] /
//! [`Config::from_file`]) parses and then validates. Parsing refuses unknown
//! keys, wrong types and missing fields with a [`ConfigError::Parse`] that
//! carries the line and column and the toml crate's own message (which names
//! the offending key and, for an unknown key, lists the expected ones).
//!
//! # Validation
//!
//! [`Config::validate`] happens once, after parsing, and reports the first
//! problem as a [`ConfigError::Invalid`] naming the field as a dotted path
//! (`string.sections[0].id_m`), the value and what is allowed;
//! [`Config::validate_all`] returns every problem. The rules are physical
//! plausibility, not solver stability (the time-step limit depends on the mesh
//! and is checked by the plant):
//!
//! - every number is finite: TOML has `nan` and `inf` literals, and a NaN
//!   would otherwise pass every `<` comparison and poison the simulation;
//! - lengths, densities, moduli and rates are positive, within ranges wide
//!   enough for any real rig (e.g. mud below 3000 kg/m3, Young's modulus
//!   1e9..1e12 Pa) so that a unit slip (mm for m, GPa for Pa) is caught;
//! - relations hold: kickoff < landing <= TD, ID < OD, mud lighter than the
//!   pipe, mu_static >= mu_dynamic, a nonzero excitation amplitude has a
//!   nonzero frequency, for a profile well the string lengths add up to TD,
//!   and a mud-pulse telemetry frame has at least one bit.
//!
//! A relation is only checked once both of its operands passed their own
//! checks, so the first error is always the field that is actually wrong.
//!
//! # Scenarios
//!
//! An optional `[scenario]` section ([`crate::scenario`]) makes a config a
//! scenario: run mode, duration, controller, a timeline of events and the
//! expected outcome. It is validated with the rest (its depths against the
//! well's TD), and its `base = "file.toml"` lets the file give only the
//! sections that differ from another config: the loaders read the base
//! (relative to `origin`'s directory) and take from it every section the
//! scenario leaves out, whole.

// One job per file: `schema` is the serde structs and their defaults,
// `load` turns TOML (and `scenario.base` chains) into a `Config`, `validate`
// holds the physical rules. This file is the public face: the error type,
// the embedded paper config and the re-exports every `config::X` path uses.

mod load;
mod schema;
mod validate;

#[cfg(test)]
mod tests;

pub use crate::vibrator::{Vibrator, VibratorModel};
pub use schema::{
    Bit, Config, DrillString, Excitation, Fluid, Friction, FrictionModel, NormalForce, Numerics,
    Operation, Profile, Section, Telemetry, TelemetryMode, Well, MAX_FORCE_KN,
};

/// The embedded default configuration: the paper's well.
pub const PAPER_TOML: &str = include_str!("../../../configs/paper.toml");

/// The origin used in messages about [`PAPER_TOML`].
pub const PAPER_ORIGIN: &str = "<embedded paper.toml>";

/// Why a configuration was refused.
///
/// `Display` gives one line for a user: where (the origin, plus `line:column`
/// when toml reports a span), the field as a dotted path, the value and what
/// is allowed.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read at all.
    #[error("{origin}: cannot read the configuration: {source}")]
    Io {
        /// The path that was read.
        origin: String,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not UTF-8, which TOML requires.
    #[error(
        "{origin}:{line}: not UTF-8 text (invalid byte at offset {offset}); \
         a TOML configuration must be UTF-8"
    )]
    NotUtf8 {
        /// Where the bytes came from (a file path, or a description).
        origin: String,
        /// Byte offset of the first invalid byte.
        offset: usize,
        /// 1-based line of the first invalid byte.
        line: usize,
    },
    /// TOML syntax error, unknown key, wrong type or missing field.
    #[error("{}: {message}{}", location(origin, *line, *column), key_suffix(key.as_deref()))]
    Parse {
        /// Where the text came from (a file path, or `<embedded paper.toml>`).
        origin: String,
        /// 1-based line of the offending text, when toml reports a span.
        line: Option<usize>,
        /// 1-based column (in characters) of the offending text, when toml reports a span.
        column: Option<usize>,
        /// Dotted path toml was reading, when it reports one: the key for a
        /// wrong type (`friction.mu_static`), the enclosing table for an
        /// unknown or missing key (`friction`). Array indices are not
        /// included (`string.sections.od_m`); the line tells which element.
        key: Option<String>,
        /// The toml crate's message, on one line. For an unknown key it names
        /// the key and lists the expected ones; for a missing one it names it.
        message: String,
    },
    /// Parsed, but physically impossible or outside the plausible range.
    #[error("{}{field} = {value} {allowed}", origin_prefix(origin.as_deref()))]
    Invalid {
        /// Where the configuration came from; `None` when validating a
        /// [`Config`] built in code.
        origin: Option<String>,
        /// The field as a dotted path, e.g. `string.sections[0].od_m`.
        field: String,
        /// The offending value as written in TOML (`nan`, `inf`, `2500`, `"..."`, `(absent)`).
        value: String,
        /// What is allowed, phrased to follow the value: `must be > 0 m`,
        /// `must be less than od_m = 0.127`, ...
        allowed: String,
    },
}

impl ConfigError {
    /// The same error, attributed to `origin` if it had none (validation
    /// does not know where the configuration came from; the loader does).
    fn with_origin(self, origin: &str) -> ConfigError {
        match self {
            ConfigError::Invalid {
                origin: None,
                field,
                value,
                allowed,
            } => ConfigError::Invalid {
                origin: Some(origin.to_owned()),
                field,
                value,
                allowed,
            },
            other => other,
        }
    }
}

fn location(origin: &str, line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("{origin}:{l}:{c}"),
        (Some(l), None) => format!("{origin}:{l}"),
        _ => origin.to_owned(),
    }
}

fn key_suffix(key: Option<&str>) -> String {
    key.map(|k| format!(" (in `{k}`)")).unwrap_or_default()
}

fn origin_prefix(origin: Option<&str>) -> String {
    origin.map(|o| format!("{o}: ")).unwrap_or_default()
}

impl Config {
    /// The paper's well (the embedded `configs/paper.toml`), parsed and validated.
    ///
    /// # Panics
    ///
    /// Only if the embedded file is broken, which the tests rule out.
    pub fn paper_default() -> Config {
        Config::from_toml_str(PAPER_TOML, PAPER_ORIGIN)
            .expect("embedded configs/paper.toml is valid")
    }

    /// The vibrator's model in force: `vibrator.model`, or when it is
    /// omitted `"hydraulic"` with force excitation and `"ideal"` with
    /// displacement excitation.
    pub fn vibrator_model(&self) -> VibratorModel {
        self.vibrator.effective_model(self.operation.excitation)
    }

    /// The configuration as TOML, for recording the resolved configuration
    /// next to a run's output; [`Config::from_toml_str`] reads it back to an
    /// equal `Config` (defaults come out explicitly).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect(
            "a Config is only tables, strings, floats and enums, all of which TOML can hold",
        )
    }
}
