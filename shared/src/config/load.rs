//! Reading a configuration: UTF-8 and BOM handling, the TOML parse with its
//! line/column and key in every message, and `scenario.base` inheritance.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{Bit, Config, ConfigError, DrillString, Fluid, Friction, Numerics, Operation};
use super::{Telemetry, Vibrator, Well};
use crate::scenario::Scenario;

/// A scenario file that names a `base`: every section but `[scenario]` may
/// be left to the base.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialConfig {
    scenario: Scenario,
    well: Option<Well>,
    fluid: Option<Fluid>,
    string: Option<DrillString>,
    friction: Option<Friction>,
    bit: Option<Bit>,
    operation: Option<Operation>,
    numerics: Option<Numerics>,
    telemetry: Option<Telemetry>,
    vibrator: Option<Vibrator>,
}

/// How many files a chain of `scenario.base` may have (this one included).
const MAX_BASE_CHAIN: usize = 8;

impl Config {
    /// Parses TOML text and validates it; `origin` names the text in messages
    /// (a file path, or [`PAPER_ORIGIN`]).
    ///
    /// Unknown keys, wrong types and missing fields give a
    /// [`ConfigError::Parse`] with line and column; a parsed but impossible
    /// value gives the first [`ConfigError::Invalid`] of [`Config::validate`],
    /// attributed to `origin`.
    ///
    /// A `scenario.base` is resolved against the directory of `origin`, so
    /// pass the path the text was read from (as [`Config::from_file`] does);
    /// see [`crate::scenario`] for how its sections are inherited.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        Config::load_str(text, origin, &mut Vec::new())
    }

    /// Like [`Config::from_toml_str`] for raw bytes (a file's contents):
    /// bytes that are not UTF-8 give [`ConfigError::NotUtf8`] with the offset
    /// and line of the first bad byte.
    pub fn from_toml_bytes(bytes: &[u8], origin: &str) -> Result<Config, ConfigError> {
        Config::load_bytes(bytes, origin, &mut Vec::new())
    }

    /// Reads, parses and validates a configuration file; messages name the
    /// file by `path`. A survey named in it is relative to the file's
    /// directory and is not read here; a `scenario.base` is read (relative
    /// to the file's directory too).
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let origin = path.display().to_string();
        let bytes = crate::input_file::read(path, crate::input_file::CONFIG).map_err(|e| {
            ConfigError::Io {
                origin: origin.clone(),
                source: e.into(),
            }
        })?;
        Config::from_toml_bytes(&bytes, &origin)
    }

    /// `chain`: the files of the `scenario.base` chain being loaded, canonical.
    fn load_bytes(
        bytes: &[u8],
        origin: &str,
        chain: &mut Vec<PathBuf>,
    ) -> Result<Config, ConfigError> {
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let offset = e.valid_up_to();
            ConfigError::NotUtf8 {
                origin: origin.to_owned(),
                offset,
                line: 1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count(),
            }
        })?;
        Config::load_str(text, origin, chain)
    }

    fn load_str(text: &str, origin: &str, chain: &mut Vec<PathBuf>) -> Result<Config, ConfigError> {
        // Editors on Windows like to prepend a BOM; it is not TOML but it is
        // not the user's mistake either.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let cfg = if has_base(text) {
            let partial: PartialConfig =
                toml::from_str(text).map_err(|e| parse_error(&e, text, origin))?;
            Config::inherit(partial, origin, chain)?
        } else {
            toml::from_str(text).map_err(|e| parse_error(&e, text, origin))?
        };
        cfg.validate().map_err(|e| e.with_origin(origin))?;
        Ok(cfg)
    }

    /// Loads the base of `partial` (read from `origin`) and fills in the
    /// sections `partial` does not give.
    fn inherit(
        partial: PartialConfig,
        origin: &str,
        chain: &mut Vec<PathBuf>,
    ) -> Result<Config, ConfigError> {
        let base = partial.scenario.base.clone().unwrap_or_default();
        let refuse = |allowed: String| ConfigError::Invalid {
            origin: Some(origin.to_owned()),
            field: "scenario.base".to_owned(),
            value: format!("{base:?}"),
            allowed,
        };
        if base.trim().is_empty() {
            return Err(refuse(
                "must name a config file, relative to this one".to_owned(),
            ));
        }
        let here = Path::new(origin);
        let base_path = here.parent().unwrap_or(Path::new("")).join(&base);
        let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
        let me = canonical(here);
        if !chain.contains(&me) {
            chain.push(me);
        }
        let key = canonical(&base_path);
        if chain.contains(&key) {
            let names: Vec<String> = chain
                .iter()
                .chain([&key])
                .map(|p| p.display().to_string())
                .collect();
            return Err(refuse(format!(
                "must not lead back to a file of its own chain: {}",
                names.join(" -> ")
            )));
        }
        if chain.len() >= MAX_BASE_CHAIN {
            return Err(refuse(format!(
                "makes a chain of more than {MAX_BASE_CHAIN} files; inherit from a complete config"
            )));
        }
        let bytes =
            crate::input_file::read(&base_path, crate::input_file::CONFIG).map_err(|e| {
                refuse(format!(
                    "must name a readable config file, relative to this one: cannot read {}: {e}",
                    base_path.display()
                ))
            })?;
        chain.push(key);
        let parent = Config::load_bytes(&bytes, &base_path.display().to_string(), chain)?;
        chain.pop();
        let well = partial.well.unwrap_or_else(|| {
            // The base's survey is relative to the base file; make it
            // relative to this one.
            let mut w = parent.well;
            if let Some(survey) = &w.survey {
                let dir = Path::new(&base).parent().unwrap_or(Path::new(""));
                w.survey = Some(dir.join(survey).to_string_lossy().into_owned());
            }
            w
        });
        Ok(Config {
            well,
            fluid: partial.fluid.unwrap_or(parent.fluid),
            string: partial.string.unwrap_or(parent.string),
            friction: partial.friction.unwrap_or(parent.friction),
            bit: partial.bit.unwrap_or(parent.bit),
            operation: partial.operation.unwrap_or(parent.operation),
            numerics: partial.numerics.unwrap_or(parent.numerics),
            telemetry: partial.telemetry.unwrap_or(parent.telemetry),
            vibrator: partial.vibrator.unwrap_or(parent.vibrator),
            scenario: Some(Scenario {
                base: None,
                ..partial.scenario
            }),
        })
    }
}

/// Whether the text names a `scenario.base` (a string). Text that does not
/// parse has none: the full parse then reports the problem.
fn has_base(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| {
        t.get("scenario")
            .and_then(toml::Value::as_table)
            .and_then(|s| s.get("base"))
            .is_some_and(toml::Value::is_str)
    })
}

fn parse_error(err: &toml::de::Error, text: &str, origin: &str) -> ConfigError {
    let (line, column) = match err.span() {
        Some(span) => {
            let (l, c) = line_column(text, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    // toml keeps the key path private and prints it only when it has no
    // source text to point into, so ask for that rendering.
    let mut bare = err.clone();
    bare.set_input(None);
    let key = bare
        .to_string()
        .lines()
        .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`').map(str::to_owned))
        .filter(|k| !k.is_empty());
    let message = err
        .message()
        .lines()
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    // toml spans an error inside an array of tables by the whole array (its
    // first header); an event's error names its index, so point at its header.
    let (line, column) = event_index(&message)
        .and_then(|i| event_header_line(text, i))
        .map_or((line, column), |l| (Some(l), Some(1)));
    ConfigError::Parse {
        origin: origin.to_owned(),
        line,
        column,
        key,
        message,
    }
}

/// N of a message that starts `scenario.events[N]`.
fn event_index(message: &str) -> Option<usize> {
    let rest = message.strip_prefix("scenario.events[")?;
    rest[..rest.find(']')?].parse().ok()
}

/// 1-based line of the header of the `i`-th `[[scenario.events]]` table,
/// when the events are written as an array of tables.
fn event_header_line(text: &str, i: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| {
            let code = l.split('#').next().unwrap_or("");
            let compact: String = code.chars().filter(|c| !c.is_whitespace()).collect();
            compact == "[[scenario.events]]"
        })
        .nth(i)
        .map(|(n, _)| n + 1)
}

/// 1-based line and character column of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}
