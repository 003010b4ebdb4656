//! The checks every surfvib value goes through and the spellings their
//! messages use, in one place so that a config key, a scenario event and a
//! command-line flag are refused in the same words:
//!
//! - number formatting: [`shown`] (how a message shows a value a user
//!   wrote), [`shown_rounded`] (a value computed through a unit conversion)
//!   and [`trimmed`] (fixed decimals for report tables);
//! - command-line flags: [`positive`], [`non_negative`], [`at_most`],
//!   [`DAY_S`] (re-exported as `crate::flags`);
//! - config and scenario fields: `Range`/`Bound` (an allowed interval) and
//!   `Checks` (accumulates `ConfigError::Invalid`s in file order), plus the
//!   rules a config table and a scenario event share (friction
//!   coefficients, the ROP law).

use std::fmt;

use crate::config::ConfigError;

// ---- number formatting ----
//
// Three spellings, because each is already part of printed text that tests
// and users compare: they agree on ordinary values (2.5 is "2.5" in all
// three) and differ on the edges (1e7 is "1e7", "10000000", "10000000";
// 1/3 is "0.3333333333333333", "0.333333333333", "0.333333").

/// A value as a message shows it, the way a user would write it in TOML:
/// `nan`/`inf` are TOML's spellings, and very large or small magnitudes
/// use an exponent so that 2.1e11 Pa does not print as twelve digits and a
/// typo of 1e300 not as three hundred.
pub fn shown(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        let a = x.abs();
        if a != 0.0 && !(1e-3..1e6).contains(&a) {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    }
}

/// A value computed from what the user wrote (through deg -> rad -> deg,
/// say), with 12 significant digits so that the round trip prints "190"
/// rather than "190.00000000000003". Non-finite values print as Rust does
/// (`NaN`, `inf`).
pub fn shown_rounded(x: f64) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    format!("{x:.11e}").parse::<f64>().unwrap_or(x).to_string()
}

/// A number with at most 6 decimals and no trailing zeros: 10, 0.5, 2.5
/// (the validation reports' tables).
pub fn trimmed(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

// ---- command-line flags ----

fn name(flag: &str) -> String {
    if flag.starts_with("--") {
        flag.to_string()
    } else {
        format!("--{flag}")
    }
}

/// A finite number > 0.
pub fn positive(flag: &str, v: f64, unit: &str) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{} {} is not allowed: it must be a positive number ({unit})",
            name(flag),
            shown(v)
        ))
    }
}

/// A finite number >= 0.
pub fn non_negative(flag: &str, v: f64, unit: &str) -> Result<f64, String> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{} {} is not allowed: it must be zero or a positive number ({unit})",
            name(flag),
            shown(v)
        ))
    }
}

/// A value already checked by [`positive`] or [`non_negative`] that must
/// also be at most `max`: what a run can hold (a day of simulated time, a
/// force no rig makes), so a typo of 1e300 is refused, not run.
pub fn at_most(flag: &str, v: f64, max: f64, unit: &str) -> Result<f64, String> {
    if v <= max {
        Ok(v)
    } else {
        Err(format!(
            "{} {} is not allowed: at most {} {unit}",
            name(flag),
            shown(v),
            shown(max)
        ))
    }
}

/// A day, s: the longest duration or timeout a flag takes.
pub const DAY_S: f64 = 86_400.0;

// ---- config and scenario fields ----

#[derive(Debug, Clone, Copy)]
pub(crate) enum Bound {
    Free,
    Incl(f64),
    Excl(f64),
}

/// An allowed interval of finite numbers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Range {
    lo: Bound,
    hi: Bound,
}

impl Range {
    pub(crate) const ANY: Range = Range::new(Bound::Free, Bound::Free);

    pub(crate) const fn new(lo: Bound, hi: Bound) -> Range {
        Range { lo, hi }
    }
    pub(crate) const fn at_least(lo: f64) -> Range {
        Range::new(Bound::Incl(lo), Bound::Free)
    }
    pub(crate) const fn above(lo: f64) -> Range {
        Range::new(Bound::Excl(lo), Bound::Free)
    }
    pub(crate) const fn open(lo: f64, hi: f64) -> Range {
        Range::new(Bound::Excl(lo), Bound::Excl(hi))
    }
    pub(crate) const fn closed(lo: f64, hi: f64) -> Range {
        Range::new(Bound::Incl(lo), Bound::Incl(hi))
    }

    /// Written so that NaN fails every comparison and so is never contained.
    pub(crate) fn contains(&self, x: f64) -> bool {
        let lo_ok = match self.lo {
            Bound::Free => true,
            Bound::Incl(a) => x >= a,
            Bound::Excl(a) => x > a,
        };
        let hi_ok = match self.hi {
            Bound::Free => true,
            Bound::Incl(b) => x <= b,
            Bound::Excl(b) => x < b,
        };
        x.is_finite() && lo_ok && hi_ok
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.lo, self.hi) {
            (Bound::Free, Bound::Free) => Ok(()),
            (Bound::Incl(a), Bound::Free) => write!(f, " >= {}", shown(a)),
            (Bound::Excl(a), Bound::Free) => write!(f, " > {}", shown(a)),
            (Bound::Free, Bound::Incl(b)) => write!(f, " <= {}", shown(b)),
            (Bound::Free, Bound::Excl(b)) => write!(f, " < {}", shown(b)),
            (lo, hi) => {
                let (open, a) = match lo {
                    Bound::Incl(a) => ('[', a),
                    Bound::Excl(a) => ('(', a),
                    Bound::Free => unreachable!("handled above"),
                };
                let (close, b) = match hi {
                    Bound::Incl(b) => (']', b),
                    Bound::Excl(b) => (')', b),
                    Bound::Free => unreachable!("handled above"),
                };
                write!(f, " in {open}{}, {}{close}", shown(a), shown(b))
            }
        }
    }
}

/// Accumulates validation failures in the order the checks run.
#[derive(Default)]
pub(crate) struct Checks {
    pub(crate) errors: Vec<ConfigError>,
}

impl Checks {
    pub(crate) fn fail(
        &mut self,
        field: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) {
        self.errors.push(ConfigError::Invalid {
            origin: None,
            field: field.into(),
            value: value.into(),
            allowed: allowed.into(),
        });
    }

    /// Records a failure unless the whole number `n` is at most `max`; returns whether it is.
    pub(crate) fn count(&mut self, field: &str, n: u32, max: u32) -> bool {
        let ok = n <= max;
        if !ok {
            self.fail(field, n.to_string(), format!("must be in [0, {max}] bits"));
        }
        ok
    }

    /// Records a failure unless `x` is finite and in `range`; returns whether it is.
    /// `unit` and `note` follow the range in the message (" m", " (steel 7850)").
    pub(crate) fn number(
        &mut self,
        field: &str,
        x: f64,
        range: Range,
        unit: &str,
        note: &str,
    ) -> bool {
        let ok = range.contains(x);
        if !ok {
            let allowed = if x.is_finite() {
                format!("must be{range}{unit}{note}")
            } else {
                format!("must be a finite number{range}{unit}{note}")
            };
            self.fail(field, shown(x), allowed);
        }
        ok
    }
}

/// Friction coefficients at `{prefix}.mu_static` and `{prefix}.mu_dynamic`
/// (the `[friction]` table, or a `friction` event): each in [0, 2], static
/// at least dynamic.
pub(crate) fn friction_coefficients(c: &mut Checks, prefix: &str, mu_static: f64, mu_dynamic: f64) {
    let (ms_field, md_field) = (
        format!("{prefix}.mu_static"),
        format!("{prefix}.mu_dynamic"),
    );
    let ms_ok = c.number(&ms_field, mu_static, MU, "", "");
    let md_ok = c.number(&md_field, mu_dynamic, MU, "", "");
    if ms_ok && md_ok && mu_static < mu_dynamic {
        c.fail(
            ms_field,
            shown(mu_static),
            format!(
                "must be at least {md_field} = {} (sliding friction cannot exceed static friction)",
                shown(mu_dynamic)
            ),
        );
    }
}

/// The constants of the ROP law at `{prefix}.KEY` (the `[bit]` table, where
/// all three are given, or a `rop_law` event, where any may be absent).
pub(crate) fn rop_law(
    c: &mut Checks,
    prefix: &str,
    rop_coefficient_m_per_s_per_kn: Option<f64>,
    wob_critical_kn: Option<f64>,
    wob_exponent: Option<f64>,
) {
    if let Some(x) = rop_coefficient_m_per_s_per_kn {
        c.number(
            &format!("{prefix}.rop_coefficient_m_per_s_per_kn"),
            x,
            Range::at_least(0.0),
            " m/s per kN^a",
            "",
        );
    }
    if let Some(x) = wob_critical_kn {
        c.number(
            &format!("{prefix}.wob_critical_kn"),
            x,
            Range::at_least(0.0),
            " kN",
            "",
        );
    }
    if let Some(x) = wob_exponent {
        c.number(
            &format!("{prefix}.wob_exponent"),
            x,
            Range::new(Bound::Excl(0.0), Bound::Incl(5.0)),
            "",
            "",
        );
    }
}

/// A friction coefficient, dimensionless.
const MU: Range = Range::closed(0.0, 2.0);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_flag_value_and_rule() {
        assert_eq!(positive("--dt", 1e-4, "s"), Ok(1e-4));
        let e = positive("duration", -5.0, "s").unwrap_err();
        assert_eq!(
            e,
            "--duration -5 is not allowed: it must be a positive number (s)"
        );
        assert!(positive("--dt", f64::NAN, "s").is_err());
        assert_eq!(non_negative("--settle", 0.0, "s"), Ok(0.0));
        assert!(non_negative("--settle", f64::INFINITY, "s")
            .unwrap_err()
            .contains("zero or a positive number"));
        assert_eq!(at_most("--duration", 86_400.0, DAY_S, "s"), Ok(86_400.0));
        assert_eq!(
            at_most("duration", 1e300, DAY_S, "s").unwrap_err(),
            "--duration 1e300 is not allowed: at most 86400 s"
        );
        assert_eq!(
            positive("--x", -1e300, "s").unwrap_err(),
            "--x -1e300 is not allowed: it must be a positive number (s)"
        );
    }

    #[test]
    fn numbers_print_as_toml_would_write_them() {
        assert_eq!(shown(2500.0), "2500");
        assert_eq!(shown(0.1086), "0.1086");
        assert_eq!(shown(2.1e11), "2.1e11");
        assert_eq!(shown(5e-5), "5e-5");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(-0.001), "-0.001");
        assert_eq!(shown(f64::NAN), "nan");
        assert_eq!(shown(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn the_three_spellings_agree_on_ordinary_values_and_differ_at_the_edges() {
        for f in [shown, shown_rounded, trimmed] {
            assert_eq!(f(2.5), "2.5");
        }
        assert_eq!(
            [shown(1e7), shown_rounded(1e7), trimmed(1e7)],
            ["1e7", "10000000", "10000000"]
        );
        assert_eq!(
            [
                shown(1.0 / 3.0),
                shown_rounded(1.0 / 3.0),
                trimmed(1.0 / 3.0)
            ],
            ["0.3333333333333333", "0.333333333333", "0.333333"]
        );
        assert_eq!(shown_rounded(190.00000000000003), "190");
        assert_eq!(trimmed(10.0), "10");
    }
}
