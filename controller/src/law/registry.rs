//! Control laws by name: the one place the controller process (and anything
//! else that picks a law from a flag) turns `--law NAME` into a
//! [`ControlLaw`].
//!
//! ```
//! use surfvib_controller::law::{by_name, LawArgs};
//! let law = by_name("fixed", &LawArgs { amplitude_n: Some(20e3), frequency_hz: Some(10.0), ..LawArgs::default() }).unwrap();
//! assert_eq!(law.name(), "fixed");
//! assert!(by_name("nonsense", &LawArgs::default()).err().unwrap().contains("fixed"));
//! ```

use super::{adaptive, fixed, scan, ActuatorLimits, ControlLaw};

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
    /// The plant's drive limits (its published settings): every law keeps
    /// its own limits within them ([`ActuatorLimits::within`]). `None`:
    /// the law's own defaults alone.
    pub plant_limits: Option<ActuatorLimits>,
}

impl Default for LawArgs {
    fn default() -> LawArgs {
        LawArgs {
            amplitude_n: None,
            frequency_hz: None,
            period_s: 0.1,
            plant_limits: None,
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
    let limits = |own: ActuatorLimits| match &args.plant_limits {
        Some(plant) => own.within(plant),
        None => own,
    };
    match name {
        "fixed" => Ok(Box::new(fixed::Fixed::new(fixed::Params {
            amplitude_n: args.amplitude_n.unwrap_or(FIXED_DEFAULT_AMPLITUDE_N),
            frequency_hz: args.frequency_hz.unwrap_or(FIXED_DEFAULT_FREQUENCY_HZ),
            period_s: args.period_s,
            limits: limits(fixed::Params::default().limits),
        }))),
        "scan" => {
            let d = scan::Params::default();
            Ok(Box::new(scan::Scan::new(scan::Params {
                period_s: args.period_s,
                limits: limits(d.limits),
                ..d
            })))
        }
        "adaptive" => {
            let d = adaptive::Params::default();
            Ok(Box::new(adaptive::Adaptive::new(adaptive::Params {
                period_s: args.period_s,
                limits: limits(d.limits),
                ..d
            })))
        }
        _ => Err(format!(
            "unknown law {name:?}: use one of {}",
            LAW_NAMES.join(", ")
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::Observation;

    #[test]
    fn every_law_stays_within_the_plant_limits() {
        let plant = ActuatorLimits {
            max_amplitude_n: 20e3,
            min_frequency_hz: 4.0,
            max_frequency_hz: 12.0,
            ..ActuatorLimits::default()
        };
        for name in LAW_NAMES {
            let args = LawArgs {
                amplitude_n: Some(45e3),
                frequency_hz: Some(30.0),
                plant_limits: Some(plant),
                ..LawArgs::default()
            };
            let mut law = by_name(name, &args).unwrap();
            for k in 0..3000 {
                let obs = Observation {
                    tick: k * 100,
                    time_s: k as f64 * 0.1,
                    ..Observation::default()
                };
                let sp = law.update(&obs);
                assert!(sp.amplitude_n <= 20e3, "{name}: {sp:?}");
                if sp.enable {
                    assert!((4.0..=12.0).contains(&sp.frequency_hz), "{name}: {sp:?}");
                }
            }
        }
    }

    #[test]
    fn within_takes_the_narrower_of_each_limit() {
        let own = ActuatorLimits::default();
        let plant = ActuatorLimits {
            max_amplitude_n: 60e3,
            min_frequency_hz: 0.5,
            max_frequency_hz: 30.0,
            amplitude_rate_n_per_s: 10e3,
            frequency_rate_hz_per_s: 1.0,
            envelope: None,
        };
        let w = own.within(&plant);
        assert_eq!(w.max_amplitude_n, 50e3);
        assert_eq!((w.min_frequency_hz, w.max_frequency_hz), (1.0, 30.0));
        assert_eq!(w.amplitude_rate_n_per_s, 5e3);
        assert_eq!(w.frequency_rate_hz_per_s, 1.0);
        // Ranges that do not overlap: the plant's range wins.
        let low = ActuatorLimits {
            min_frequency_hz: 0.5,
            max_frequency_hz: 0.8,
            ..plant
        };
        let w = own.within(&low);
        assert_eq!((w.min_frequency_hz, w.max_frequency_hz), (0.5, 0.8));
    }
}
