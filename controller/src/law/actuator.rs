//! What the vibrator can do: amplitude and frequency ranges and slew rates,
//! and the one function that keeps a setpoint within them.

use super::Setpoint;

/// The surface vibrator's limits (SI). Every law keeps its output within
/// them; the plant side may enforce them again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLimits {
    /// Largest force amplitude, N. Default 50 kN.
    pub max_amplitude_n: f64,
    /// Lowest frequency, Hz. Default 1.
    pub min_frequency_hz: f64,
    /// Highest frequency, Hz. Default 40.
    pub max_frequency_hz: f64,
    /// Fastest amplitude change while vibrating, N/s, both ways. Default 5 kN/s.
    /// Switching off (`enable = false`) is immediate: it is the safe state.
    pub amplitude_rate_n_per_s: f64,
    /// Fastest frequency change while vibrating, Hz/s. Default 2. While the
    /// amplitude is 0 the frequency may be set at once.
    pub frequency_rate_hz_per_s: f64,
}

impl Default for ActuatorLimits {
    fn default() -> Self {
        ActuatorLimits {
            max_amplitude_n: 50e3,
            min_frequency_hz: 1.0,
            max_frequency_hz: 40.0,
            amplitude_rate_n_per_s: 5e3,
            frequency_rate_hz_per_s: 2.0,
        }
    }
}

/// `x` if it is finite and not negative, else `fallback`.
fn non_negative_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() && x >= 0.0 {
        x
    } else {
        fallback
    }
}

impl ActuatorLimits {
    /// The same limits with anything unusable (NaN, negative, min above
    /// max) replaced by the default, so that a law built from bad
    /// parameters still only commands what a vibrator can do.
    pub fn sanitized(self) -> ActuatorLimits {
        let d = ActuatorLimits::default();
        let min_f = non_negative_or(self.min_frequency_hz, d.min_frequency_hz);
        let max_f = non_negative_or(self.max_frequency_hz, d.max_frequency_hz);
        let (min_f, max_f) = if min_f <= max_f && max_f > 0.0 {
            (min_f, max_f)
        } else {
            (d.min_frequency_hz, d.max_frequency_hz)
        };
        ActuatorLimits {
            max_amplitude_n: non_negative_or(self.max_amplitude_n, d.max_amplitude_n),
            min_frequency_hz: min_f,
            max_frequency_hz: max_f,
            amplitude_rate_n_per_s: non_negative_or(
                self.amplitude_rate_n_per_s,
                d.amplitude_rate_n_per_s,
            ),
            frequency_rate_hz_per_s: non_negative_or(
                self.frequency_rate_hz_per_s,
                d.frequency_rate_hz_per_s,
            ),
        }
    }

    /// A frequency within range (NaN reads as the lowest).
    pub fn clamp_frequency(&self, f: f64) -> f64 {
        if f.is_nan() {
            self.min_frequency_hz
        } else {
            f.clamp(self.min_frequency_hz, self.max_frequency_hz)
        }
    }

    /// An amplitude within range (NaN or negative read as 0).
    pub fn clamp_amplitude(&self, a: f64) -> f64 {
        if a.is_nan() {
            0.0
        } else {
            a.clamp(0.0, self.max_amplitude_n)
        }
    }

    /// The setpoint within range; a disabled one has amplitude 0.
    pub fn clamp(&self, sp: Setpoint) -> Setpoint {
        let amplitude_n = if sp.enable {
            self.clamp_amplitude(sp.amplitude_n)
        } else {
            0.0
        };
        Setpoint {
            amplitude_n,
            frequency_hz: self.clamp_frequency(sp.frequency_hz),
            enable: sp.enable,
        }
    }

    /// The setting reached after `dt` s going from `from` towards `to`
    /// within range and rates (see the field docs for the two exceptions:
    /// switching off, `to.enable == false`, is immediate, and the frequency
    /// is free while the amplitude is 0; an enabled `to` with amplitude 0 is
    /// a ramp down). The result is enabled exactly when its amplitude is
    /// above 0. A `dt` that is not a finite positive number moves nothing
    /// but the range.
    pub fn slew(&self, from: Setpoint, to: Setpoint, dt: f64) -> Setpoint {
        let from = self.clamp(from);
        let from_amplitude = if from.enable { from.amplitude_n } else { 0.0 };
        let to = self.clamp(to);
        if !to.enable {
            return Setpoint {
                amplitude_n: 0.0,
                frequency_hz: to.frequency_hz,
                enable: false,
            };
        }
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let step = |x: f64, target: f64, rate: f64| x + (target - x).clamp(-rate * dt, rate * dt);
        let amplitude_n = self.clamp_amplitude(step(
            from_amplitude,
            to.amplitude_n,
            self.amplitude_rate_n_per_s,
        ));
        let frequency_hz = if from_amplitude > 0.0 {
            self.clamp_frequency(step(
                from.frequency_hz,
                to.frequency_hz,
                self.frequency_rate_hz_per_s,
            ))
        } else {
            to.frequency_hz
        };
        Setpoint {
            amplitude_n,
            frequency_hz,
            enable: amplitude_n > 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(a: f64, f: f64) -> Setpoint {
        Setpoint {
            amplitude_n: a,
            frequency_hz: f,
            enable: true,
        }
    }

    #[test]
    fn slew_respects_range_and_rates() {
        let l = ActuatorLimits::default();
        let s = l.slew(sp(0.0, 10.0), sp(20e3, 25.0), 0.1);
        assert_eq!(s, sp(500.0, 25.0), "frequency free from standstill");
        let s = l.slew(sp(10e3, 10.0), sp(90e3, 100.0), 0.1);
        assert_eq!(s, sp(10.5e3, 10.2));
        let s = l.slew(sp(49.9e3, 39.9), sp(90e3, 100.0), 1.0);
        assert_eq!(s, sp(50e3, 40.0));
        let s = l.slew(sp(20e3, 10.0), Setpoint::default(), 0.1);
        assert_eq!((s.amplitude_n, s.enable), (0.0, false), "off at once");
        let s = l.slew(sp(20e3, 10.0), sp(0.0, 10.0), 0.1);
        assert_eq!(s, sp(19.5e3, 10.0), "down to zero at the rate");
    }

    #[test]
    fn garbage_never_leaves_the_range() {
        let l = ActuatorLimits::default();
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 1e300] {
            for dt in [x, 0.1] {
                let s = l.slew(sp(x, x), sp(x, x), dt);
                assert!(s.amplitude_n.is_finite() && (0.0..=50e3).contains(&s.amplitude_n));
                assert!((1.0..=40.0).contains(&s.frequency_hz), "{s:?}");
            }
        }
        let bad = ActuatorLimits {
            max_amplitude_n: f64::NAN,
            min_frequency_hz: 50.0,
            max_frequency_hz: 10.0,
            amplitude_rate_n_per_s: -1.0,
            frequency_rate_hz_per_s: f64::INFINITY,
        };
        assert_eq!(bad.sanitized(), ActuatorLimits::default());
    }
}
