//! The surface vibrator as the plant sees it: limits, command checks and
//! rate limiting. Pure logic (no I/O, no clock): the tick loop feeds it.
//!
//! A command outside the limits or with a non-finite value is rejected and
//! counted, and the last good one stays; an accepted command sets a target
//! the actuator moves to at its rate limits, so the drive never jumps.

use surfvib_shared::config::Vibrator;
use surfvib_shared::units::kn_to_n;

/// Actuator limits, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveLimits {
    /// Largest force amplitude, N.
    pub max_amplitude: f64,
    /// Lowest and highest frequency, Hz.
    pub min_frequency: f64,
    pub max_frequency: f64,
    /// Amplitude rate limit, N/s.
    pub amplitude_rate: f64,
    /// Frequency rate limit, Hz/s.
    pub frequency_rate: f64,
}

impl DriveLimits {
    /// The drive limits of a config's `[vibrator]` section, in SI: the one
    /// place kN and kN/s become N and N/s, for the plant process, the
    /// benchmark harness and the tests alike.
    pub fn from_config(v: &Vibrator) -> DriveLimits {
        DriveLimits {
            max_amplitude: kn_to_n(v.max_amplitude_kn),
            min_frequency: v.min_frequency_hz,
            max_frequency: v.max_frequency_hz,
            amplitude_rate: kn_to_n(v.amplitude_rate_kn_per_s),
            frequency_rate: v.frequency_rate_hz_per_s,
        }
    }
}

impl Default for DriveLimits {
    /// The `[vibrator]` section's defaults (50 kN, 0.5 to 40 Hz, 10 kN/s,
    /// 5 Hz/s).
    fn default() -> Self {
        DriveLimits::from_config(&Vibrator::default())
    }
}

/// Why a command was refused (small and `Copy`: it is counted on the tick path).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    NotFinite,
    AmplitudeOutOfRange,
    FrequencyOutOfRange,
}

/// The actuator state: target and applied amplitude/frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    pub limits: DriveLimits,
    target_amplitude: f64,
    target_frequency: f64,
    amplitude: f64,
    frequency: f64,
}

impl Actuator {
    /// At rest: no amplitude, at `frequency` (the drive's idle setting).
    pub fn new(limits: DriveLimits, frequency: f64) -> Actuator {
        let f = frequency.clamp(limits.min_frequency, limits.max_frequency);
        Actuator {
            limits,
            target_amplitude: 0.0,
            target_frequency: f,
            amplitude: 0.0,
            frequency: f,
        }
    }

    /// Checks a command; on success it becomes the target.
    pub fn command(
        &mut self,
        enable: bool,
        amplitude: f64,
        frequency: f64,
    ) -> Result<(), Rejection> {
        if !amplitude.is_finite() || !frequency.is_finite() {
            return Err(Rejection::NotFinite);
        }
        if !(0.0..=self.limits.max_amplitude).contains(&amplitude) {
            return Err(Rejection::AmplitudeOutOfRange);
        }
        if enable && !(self.limits.min_frequency..=self.limits.max_frequency).contains(&frequency) {
            return Err(Rejection::FrequencyOutOfRange);
        }
        self.target_amplitude = if enable { amplitude } else { 0.0 };
        if enable {
            self.target_frequency = frequency;
        }
        Ok(())
    }

    /// New limits (e.g. a scenario's `actuator_limits`): the current target
    /// is clamped into them; the drive follows at its (new) rate limits.
    pub fn set_limits(&mut self, limits: DriveLimits) {
        self.limits = limits;
        // max/min rather than clamp: limits merged from several events may
        // (wrongly) cross, and that must not panic on the tick path.
        self.target_amplitude = self.target_amplitude.min(limits.max_amplitude).max(0.0);
        self.target_frequency = self
            .target_frequency
            .min(limits.max_frequency)
            .max(limits.min_frequency);
    }

    /// Safe state: the target amplitude becomes zero (the ramp still applies).
    pub fn safe(&mut self) {
        self.target_amplitude = 0.0;
    }

    /// Moves the applied setting towards the target over `dt` s; returns it.
    #[inline]
    pub fn advance(&mut self, dt: f64) -> (f64, f64) {
        self.amplitude = approach(
            self.amplitude,
            self.target_amplitude,
            self.limits.amplitude_rate * dt,
        );
        self.frequency = approach(
            self.frequency,
            self.target_frequency,
            self.limits.frequency_rate * dt,
        );
        (self.amplitude, self.frequency)
    }

    pub fn applied(&self) -> (f64, f64) {
        (self.amplitude, self.frequency)
    }

    pub fn target(&self) -> (f64, f64) {
        (self.target_amplitude, self.target_frequency)
    }
}

#[inline]
fn approach(from: f64, to: f64, max_step: f64) -> f64 {
    from + (to - from).clamp(-max_step, max_step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_commands_are_rejected_and_the_last_good_one_stays() {
        let mut a = Actuator::new(DriveLimits::default(), 10.0);
        assert!(a.command(true, 20e3, 10.0).is_ok());
        assert_eq!(a.command(true, f64::NAN, 10.0), Err(Rejection::NotFinite));
        assert_eq!(
            a.command(true, 20e3, f64::INFINITY),
            Err(Rejection::NotFinite)
        );
        assert_eq!(
            a.command(true, -1.0, 10.0),
            Err(Rejection::AmplitudeOutOfRange)
        );
        assert_eq!(
            a.command(true, 60e3, 10.0),
            Err(Rejection::AmplitudeOutOfRange)
        );
        assert_eq!(
            a.command(true, 20e3, 100.0),
            Err(Rejection::FrequencyOutOfRange)
        );
        assert_eq!(a.target(), (20e3, 10.0));
    }

    #[test]
    fn the_drive_moves_at_its_rate_limits() {
        let mut a = Actuator::new(DriveLimits::default(), 10.0);
        a.command(true, 20e3, 20.0).unwrap();
        let (amp, f) = a.advance(0.5);
        assert_eq!(amp, 5e3); // 10 kN/s x 0.5 s
        assert_eq!(f, 12.5); // 5 Hz/s x 0.5 s
        for _ in 0..100 {
            a.advance(0.1);
        }
        assert_eq!(a.applied(), (20e3, 20.0));
        a.safe();
        a.advance(1.0);
        assert_eq!(a.applied().0, 10e3);
    }
}
