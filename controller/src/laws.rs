//! Control laws by name: the one place the controller process (and anything
//! else that picks a law from a flag) turns `--law NAME` into a
//! [`ControlLaw`].
//!
//! ```
//! use surfvib_controller::laws::{by_name, LawArgs};
//! let law = by_name("fixed", &LawArgs { amplitude_n: Some(20e3), frequency_hz: Some(10.0), ..LawArgs::default() }).unwrap();
//! assert_eq!(law.name(), "fixed");
//! assert!(by_name("nonsense", &LawArgs::default()).err().unwrap().contains("fixed"));
//! ```

use crate::law::{adaptive, fixed, scan, ControlLaw};

/// The names [`by_name`] knows.
pub const LAW_NAMES: [&str; 3] = ["fixed", "scan", "adaptive"];

/// What a law may be configured with from the command line (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawArgs {
    /// `fixed`: force amplitude, N (default 20 kN). The other laws choose
    /// their own setting (their `Params` defaults).
    pub amplitude_n: Option<f64>,
    /// `fixed`: frequency, Hz (default 10 Hz).
    pub frequency_hz: Option<f64>,
    /// Control period, s: how often `update` is called.
    pub period_s: f64,
}

impl Default for LawArgs {
    fn default() -> LawArgs {
        LawArgs {
            amplitude_n: None,
            frequency_hz: None,
            period_s: 0.1,
        }
    }
}

/// Default amplitude of the `fixed` law, N (the paper's 20 kN case).
pub const FIXED_DEFAULT_AMPLITUDE_N: f64 = 20e3;
/// Default frequency of the `fixed` law, Hz.
pub const FIXED_DEFAULT_FREQUENCY_HZ: f64 = 10.0;

/// Builds the law called `name`; the error names the law and lists the
/// known ones.
pub fn by_name(name: &str, args: &LawArgs) -> Result<Box<dyn ControlLaw>, String> {
    match name {
        "fixed" => Ok(Box::new(fixed::Fixed::new(fixed::Params {
            amplitude_n: args.amplitude_n.unwrap_or(FIXED_DEFAULT_AMPLITUDE_N),
            frequency_hz: args.frequency_hz.unwrap_or(FIXED_DEFAULT_FREQUENCY_HZ),
            period_s: args.period_s,
            ..fixed::Params::default()
        }))),
        "scan" => Ok(Box::new(scan::Scan::new(scan::Params {
            period_s: args.period_s,
            ..scan::Params::default()
        }))),
        "adaptive" => Ok(Box::new(adaptive::Adaptive::new(adaptive::Params {
            period_s: args.period_s,
            ..adaptive::Params::default()
        }))),
        _ => Err(format!(
            "unknown law {name:?}: use one of {}",
            LAW_NAMES.join(", ")
        )),
    }
}
