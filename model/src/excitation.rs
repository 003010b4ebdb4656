//! The surface exciter: a sinusoid whose phase is integrated, not computed
//! from `omega t`, so that changing amplitude or frequency mid-run never
//! makes the drive jump (a controller retuning every 100 ms would otherwise
//! inject a step each time).

use std::f64::consts::TAU;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exciter {
    /// Amplitude: N for force excitation, m for displacement excitation.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Phase, rad in [0, 2 pi).
    pub phase: f64,
}

impl Exciter {
    pub fn new(amplitude: f64, frequency: f64) -> Exciter {
        Exciter {
            amplitude,
            frequency,
            phase: 0.0,
        }
    }

    /// The drive now.
    #[inline]
    pub fn value(&self) -> f64 {
        self.amplitude * self.phase.sin()
    }

    /// Moves the phase on by one step.
    #[inline]
    pub fn advance(&mut self, dt: f64) {
        self.phase += TAU * self.frequency * dt;
        if self.phase >= TAU {
            self.phase = self.phase.rem_euclid(TAU);
        }
    }

    /// New amplitude and frequency from the next step on; the phase carries over.
    pub fn retune(&mut self, amplitude: f64, frequency: f64) {
        self.amplitude = amplitude;
        self.frequency = frequency;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retuning_keeps_the_phase_continuous() {
        let mut e = Exciter::new(1.0, 10.0);
        let dt = 1e-4;
        let mut last = e.value();
        let mut worst_jump: f64 = 0.0;
        for k in 0..20_000 {
            if k == 7_333 {
                e.retune(1.0, 3.0);
            }
            e.advance(dt);
            let v = e.value();
            worst_jump = worst_jump.max((v - last).abs());
            last = v;
        }
        // Largest change per step is about 2 pi f dt = 6.3e-3 at 10 Hz.
        assert!(worst_jump < 7e-3, "jump {worst_jump}");
    }

    #[test]
    fn frequency_is_right() {
        let mut e = Exciter::new(1.0, 10.0);
        let dt = 1e-4;
        let mut crossings = 0;
        let mut last = e.value();
        // 1.005 s: ten upward zero crossings, the last at 1.0 s.
        for _ in 0..10_050 {
            e.advance(dt);
            let v = e.value();
            if last < 0.0 && v >= 0.0 {
                crossings += 1;
            }
            last = v;
        }
        assert_eq!(crossings, 10); // 10 Hz over 1 s
    }
}
