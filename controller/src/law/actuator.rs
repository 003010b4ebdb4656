//! What the vibrator can do: amplitude and frequency ranges and slew rates,
//! the machine's envelope (stroke, flow, force, power) when the plant
//! publishes one, and the one function that keeps a setpoint within them.

use surfvib_shared::units::kn_to_n;
use surfvib_shared::vibrator;

use super::Setpoint;

/// The vibrator's envelope as the plant publishes it in every sample
/// (`PlantSample::envelope_*`, `top_impedance_n_s_m`, `FLAG_ENVELOPE`), SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Half-stroke, m.
    pub stroke_m: f64,
    /// Peak piston speed, m/s.
    pub max_speed_m_s: f64,
    /// Largest dynamic force, N.
    pub max_force_n: f64,
    /// Largest hydraulic power, W.
    pub max_power_w: f64,
    /// Characteristic impedance of the string's top, A sqrt(E rho), N s/m.
    pub impedance_n_s_m: f64,
}

impl Envelope {
    /// The largest force amplitude the envelope allows at `frequency_hz`,
    /// N, on a wave (resistive) load `F = Z v` at the top:
    /// `min(F_max, Z omega X_max, Z v_max, sqrt(P_max Z))` (stroke: the top
    /// moves `F / (Z omega)`; flow: at `F / Z`; power: peaks at `F^2 / Z`).
    /// A term whose numbers are not finite and positive does not cap; a
    /// frequency that is not finite and positive caps by the rest.
    pub fn max_amplitude_n(&self, frequency_hz: f64) -> f64 {
        surfvib_shared::vibrator::wave_load_force_cap(
            self.stroke_m,
            self.max_speed_m_s,
            self.max_force_n,
            self.max_power_w,
            self.impedance_n_s_m,
            frequency_hz,
        )
    }
}

/// The surface vibrator's limits as a law holds itself to them (SI). Every
/// law keeps its output within them; the plant's drive enforces its own
/// (`[vibrator]`, published in the plant's settings), and a law that knows
/// them works within both ([`ActuatorLimits::within`]). By default a law
/// uses the drive's default amplitude and top frequency but stays off the
/// drive's lowest frequencies (1 Hz, not 0.5) and ramps more gently than the
/// drive can (5 kN/s and 2 Hz/s, not 10 kN/s and 5 Hz/s), so that its own
/// slewing, not the drive's, sets the motion the controller sees.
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
    /// The machine's envelope, when the plant publishes one: the amplitude
    /// is also capped to [`Envelope::max_amplitude_n`] at the commanded
    /// frequency. Default `None`. The built-in laws set it from each
    /// observation ([`super::Observation::envelope`]).
    pub envelope: Option<Envelope>,
}

impl Default for ActuatorLimits {
    fn default() -> Self {
        ActuatorLimits {
            max_amplitude_n: kn_to_n(vibrator::DEFAULT_MAX_AMPLITUDE_KN),
            min_frequency_hz: 1.0,
            max_frequency_hz: vibrator::DEFAULT_MAX_FREQUENCY_HZ,
            amplitude_rate_n_per_s: 5e3,
            frequency_rate_hz_per_s: 2.0,
            envelope: None,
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
            envelope: self.envelope,
        }
    }

    /// These limits kept within the plant's (`plant`, e.g. from its
    /// published [`surfvib_shared::wire::PlantSettings`]): the smaller
    /// amplitude and rates, the narrower frequency range. A law built with
    /// them never asks for what the plant would refuse. If the two
    /// frequency ranges do not overlap, the plant's wins. The envelope stays
    /// this one's (the laws take it from each sample).
    pub fn within(self, plant: &ActuatorLimits) -> ActuatorLimits {
        let own = self.sanitized();
        let plant = plant.sanitized();
        let min_f = own.min_frequency_hz.max(plant.min_frequency_hz);
        let max_f = own.max_frequency_hz.min(plant.max_frequency_hz);
        let (min_f, max_f) = if min_f <= max_f {
            (min_f, max_f)
        } else {
            (plant.min_frequency_hz, plant.max_frequency_hz)
        };
        ActuatorLimits {
            max_amplitude_n: own.max_amplitude_n.min(plant.max_amplitude_n),
            min_frequency_hz: min_f,
            max_frequency_hz: max_f,
            amplitude_rate_n_per_s: own.amplitude_rate_n_per_s.min(plant.amplitude_rate_n_per_s),
            frequency_rate_hz_per_s: own
                .frequency_rate_hz_per_s
                .min(plant.frequency_rate_hz_per_s),
            envelope: own.envelope,
        }
    }

    /// The drive limits a plant publishes (its [`PlantSettings`]), SI.
    ///
    /// [`PlantSettings`]: surfvib_shared::wire::PlantSettings
    pub fn of_plant(p: &surfvib_shared::wire::PlantSettings) -> ActuatorLimits {
        ActuatorLimits {
            max_amplitude_n: p.max_amplitude_n,
            min_frequency_hz: p.min_frequency_hz,
            max_frequency_hz: p.max_frequency_hz,
            amplitude_rate_n_per_s: p.amplitude_rate_n_per_s,
            frequency_rate_hz_per_s: p.frequency_rate_hz_per_s,
            envelope: None,
        }
    }

    /// The same limits with the envelope `e` (`None`: no envelope).
    pub fn with_envelope(self, e: Option<Envelope>) -> ActuatorLimits {
        ActuatorLimits {
            envelope: e,
            ..self
        }
    }

    /// The largest amplitude at `frequency_hz`, N: `max_amplitude_n`,
    /// capped by the envelope when there is one.
    pub fn max_amplitude_at(&self, frequency_hz: f64) -> f64 {
        match self.envelope {
            Some(e) => self.max_amplitude_n.min(e.max_amplitude_n(frequency_hz)),
            None => self.max_amplitude_n,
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

    /// An amplitude within range (NaN or negative read as 0), without the
    /// envelope (see [`ActuatorLimits::clamp_amplitude_at`]).
    pub fn clamp_amplitude(&self, a: f64) -> f64 {
        if a.is_nan() {
            0.0
        } else {
            a.clamp(0.0, self.max_amplitude_n)
        }
    }

    /// An amplitude within range and within the envelope at `frequency_hz`
    /// (NaN or negative read as 0).
    pub fn clamp_amplitude_at(&self, a: f64, frequency_hz: f64) -> f64 {
        if a.is_nan() {
            0.0
        } else {
            a.clamp(0.0, self.max_amplitude_at(frequency_hz))
        }
    }

    /// The setpoint within range (and the envelope at its frequency); a
    /// disabled one has amplitude 0.
    pub fn clamp(&self, sp: Setpoint) -> Setpoint {
        let frequency_hz = self.clamp_frequency(sp.frequency_hz);
        let amplitude_n = if sp.enable {
            self.clamp_amplitude_at(sp.amplitude_n, frequency_hz)
        } else {
            0.0
        };
        Setpoint {
            amplitude_n,
            frequency_hz,
            enable: sp.enable,
        }
    }

    /// The setting reached after `dt` s going from `from` towards `to`
    /// within range, rates and the envelope at the frequency reached (a
    /// lower cap than `from`'s cuts the amplitude at once: that is safe)
    /// (see the field docs for the two exceptions:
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
        let frequency_hz = if from_amplitude > 0.0 {
            self.clamp_frequency(step(
                from.frequency_hz,
                to.frequency_hz,
                self.frequency_rate_hz_per_s,
            ))
        } else {
            to.frequency_hz
        };
        let amplitude_n = self.clamp_amplitude_at(
            step(from_amplitude, to.amplitude_n, self.amplitude_rate_n_per_s),
            frequency_hz,
        );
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
            envelope: None,
        };
        assert_eq!(bad.sanitized(), ActuatorLimits::default());
    }

    /// The paper's pipe (Z = 138 kN s/m) with a 3 cm stroke, 0.5 m/s,
    /// 60 kN and 30 kW.
    fn envelope() -> Envelope {
        Envelope {
            stroke_m: 0.03,
            max_speed_m_s: 0.5,
            max_force_n: 60e3,
            max_power_w: 30e3,
            impedance_n_s_m: 138e3,
        }
    }

    #[test]
    fn envelope_caps_the_amplitude_by_frequency() {
        let e = envelope();
        let z = 138e3;
        // 1 Hz: the stroke, Z omega X = 26.0 kN.
        let stroke = z * std::f64::consts::TAU * 0.03;
        assert!((e.max_amplitude_n(1.0) - stroke).abs() < 1e-6);
        // 10 Hz: the stroke allows 260 kN, the flow Z v = 69 kN, the
        // power sqrt(P Z) = 64.3 kN, the force 60 kN: the force wins.
        assert_eq!(e.max_amplitude_n(10.0), 60e3);
        let weak_pump = Envelope {
            max_power_w: 10e3,
            ..e
        };
        assert!((weak_pump.max_amplitude_n(10.0) - (10e3 * z).sqrt()).abs() < 1e-6);
        let slow = Envelope {
            max_speed_m_s: 0.2,
            ..e
        };
        assert!((slow.max_amplitude_n(10.0) - 0.2 * z).abs() < 1e-6);
        // Unusable numbers do not cap; a bad frequency caps by the rest.
        let bad = Envelope {
            stroke_m: f64::NAN,
            impedance_n_s_m: -1.0,
            ..e
        };
        assert_eq!(bad.max_amplitude_n(1.0), 60e3);
        assert_eq!(e.max_amplitude_n(f64::NAN), (30e3 * z).sqrt().min(60e3));

        // The limits: the smaller of the command range and the envelope.
        let l = ActuatorLimits::default().with_envelope(Some(e));
        assert!((l.max_amplitude_at(1.0) - stroke).abs() < 1e-6);
        assert_eq!(l.max_amplitude_at(10.0), 50e3);
        assert_eq!(ActuatorLimits::default().max_amplitude_at(1.0), 50e3);
        let s = l.clamp(sp(50e3, 1.0));
        assert!((s.amplitude_n - stroke).abs() < 1e-6, "{s:?}");
        // Slewing up at 1 Hz stops at the stroke's cap; moving the
        // frequency down cuts the amplitude to the new cap at once.
        let mut s = sp(0.0, 1.0);
        for _ in 0..200 {
            s = l.slew(s, sp(50e3, 1.0), 0.1);
        }
        assert!((s.amplitude_n - stroke).abs() < 1e-6, "{s:?}");
        let s = l.slew(sp(40e3, 1.1), sp(40e3, 1.0), 0.1);
        assert_eq!(s.frequency_hz, 1.0);
        assert!((s.amplitude_n - stroke).abs() < 1e-6, "{s:?}");
        // Without the envelope nothing changes.
        let free = ActuatorLimits::default();
        assert_eq!(free.slew(sp(40e3, 1.1), sp(40e3, 1.0), 0.1), sp(40e3, 1.0));
    }
}
