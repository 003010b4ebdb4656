//! Checks of numeric command-line values shared by every surfvib binary, so
//! that each names the flag, the value and what is allowed in the same words.

/// A value as a message shows it: `1e300`, not three hundred digits
/// (the config checks' spelling).
pub fn shown(v: f64) -> String {
    crate::config::num(v)
}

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
}
