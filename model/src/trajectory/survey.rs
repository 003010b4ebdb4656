//! The survey CSV: a header naming md_m, inc_deg and azi_deg in any order,
//! then one station per line, in degrees.

use std::f64::consts::PI;

use super::{Station, StationRef, TrajectoryError};

/// The survey CSV columns, in their canonical order.
const COLUMNS: [&str; 3] = ["md_m", "inc_deg", "azi_deg"];
pub(super) const HEADER_TEXT: &str = "md_m,inc_deg,azi_deg";

/// Numbered (1-based), trimmed lines that carry content: not blank, not `#`.
pub(super) fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    // Spreadsheet exports often start with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// For each of md, inc, azi (in [`COLUMNS`] order), its position in a row.
pub(super) fn parse_header(line: usize, text: &str) -> Result<[usize; 3], TrajectoryError> {
    let names: Vec<&str> = text.split(',').map(str::trim).collect();
    let mut index = [0; 3];
    for (slot, column) in index.iter_mut().zip(COLUMNS) {
        let mut hits = names.iter().enumerate().filter(|(_, n)| **n == column);
        match (hits.next(), hits.next()) {
            (Some((i, _)), None) => *slot = i,
            _ => {
                return Err(TrajectoryError::BadHeader {
                    line,
                    found: text.to_string(),
                })
            }
        }
    }
    let extra: Vec<String> = names
        .iter()
        .filter(|n| !COLUMNS.contains(n))
        .map(|n| n.to_string())
        .collect();
    if !extra.is_empty() {
        return Err(TrajectoryError::ExtraColumns { line, names: extra });
    }
    Ok(index)
}

pub(super) fn parse_row(
    line: usize,
    text: &str,
    columns: &[usize; 3],
) -> Result<Station, TrajectoryError> {
    let values: Vec<&str> = text.split(',').map(str::trim).collect();
    if values.len() != COLUMNS.len() {
        return Err(TrajectoryError::WrongFieldCount {
            line,
            expected: COLUMNS.len(),
            found: values.len(),
        });
    }
    let mut v = [0.0; 3];
    for ((slot, field), &column) in v.iter_mut().zip(COLUMNS).zip(columns) {
        *slot = parse_value(line, field, values[column])?;
    }
    let [md, inc_deg, azi_deg] = v;
    // Checked in degrees, as written, so 180 is accepted even though
    // 180.to_radians() may land an ulp above pi (clamped below).
    if !(0.0..=180.0).contains(&inc_deg) {
        return Err(TrajectoryError::InclinationOutOfRange {
            at: StationRef::Line(line),
            inc_deg,
        });
    }
    Ok(Station {
        md,
        inc: inc_deg.to_radians().min(PI),
        azi: azi_deg.to_radians(),
    })
}

fn parse_value(line: usize, field: &'static str, text: &str) -> Result<f64, TrajectoryError> {
    let value: f64 = text.parse().map_err(|_| TrajectoryError::NotANumber {
        line,
        field,
        text: text.to_string(),
    })?;
    // Rust parses "nan" and "inf"; they are numbers, but not usable ones.
    if !value.is_finite() {
        return Err(TrajectoryError::NonFinite {
            at: StationRef::Line(line),
            field,
            value,
        });
    }
    Ok(value)
}
