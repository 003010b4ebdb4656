//! Reading an [`Observation`] defensively: a law's own clock, trustworthy
//! downhole samples and their freshness, untrustworthy numbers flagged.
//!
//! Laws never take an observation's numbers at face value: a NaN, an
//! infinity or a negative RMS is treated as "unknown", and for safety
//! signals unknown means unsafe.

use super::{Delivered, Observation};

/// Longest step a law's clock takes between two calls, s: a gap, a time
/// that jumped or garbage in `time_s` never moves a law by more than this.
pub const MAX_STEP_S: f64 = 1.0;

/// A law's time: advanced by the difference of successive `time_s`, or by
/// the nominal period when that difference is unusable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    period_s: f64,
    last_time_s: Option<f64>,
    now_s: f64,
}

impl Clock {
    /// A clock at 0 that expects a call every `period_s` (0.1 s if that is
    /// not a positive finite number).
    pub fn new(period_s: f64) -> Clock {
        let period_s = if period_s.is_finite() && period_s > 0.0 {
            period_s.min(MAX_STEP_S)
        } else {
            0.1
        };
        Clock {
            period_s,
            last_time_s: None,
            now_s: 0.0,
        }
    }

    /// Moves on to the observation's time; returns the step, s, in
    /// [0, MAX_STEP_S]. The first call steps one period. A time that goes
    /// back steps 0; a non-finite one steps one period.
    pub fn advance(&mut self, time_s: f64) -> f64 {
        let dt = match (self.last_time_s, time_s.is_finite()) {
            (_, false) => self.period_s,
            (None, true) => self.period_s,
            (Some(last), true) => (time_s - last).clamp(0.0, MAX_STEP_S),
        };
        if time_s.is_finite() {
            self.last_time_s = Some(time_s);
        }
        self.now_s += dt;
        dt
    }

    /// The law's time now, s (starts at one period after the first call).
    pub fn now(&self) -> f64 {
        self.now_s
    }

    pub fn period(&self) -> f64 {
        self.period_s
    }
}

/// An RMS reading that can be trusted: finite and not negative.
pub fn trusted_rms(x: f64) -> Option<f64> {
    (x.is_finite() && x >= 0.0).then_some(x)
}

/// A delivered value that can be used: valid, finite, not negative, with
/// a finite age that is not negative.
pub fn usable(d: &Delivered) -> bool {
    d.valid && d.value.is_finite() && d.value >= 0.0 && d.age_s.is_finite() && d.age_s >= 0.0
}

/// A downhole sample: its value and when it was measured on the law's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub value: f64,
    /// Measurement time on the law's [`Clock`], s.
    pub t: f64,
}

/// Two samples closer than this in measurement time are the same one, s:
/// the telemetry's clock ticks in 1 ms.
const SAME_SAMPLE_S: f64 = 5e-4;

/// Follows one downhole field and tells when a new sample has arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleTracker {
    last_t: f64,
    /// Mean time between new samples, s (exponentially weighted), once
    /// two have arrived.
    refresh_s: Option<f64>,
    latest: Option<Sample>,
}

impl Default for SampleTracker {
    fn default() -> Self {
        SampleTracker {
            last_t: f64::NEG_INFINITY,
            refresh_s: None,
            latest: None,
        }
    }
}

impl SampleTracker {
    /// Looks at the field at clock time `now`; returns the sample if it is
    /// usable and newer than the last one seen.
    pub fn observe(&mut self, now: f64, d: &Delivered) -> Option<Sample> {
        if !usable(d) {
            return None;
        }
        let t = now - d.age_s;
        if t <= self.last_t + SAME_SAMPLE_S {
            return None;
        }
        if self.last_t.is_finite() {
            let gap = t - self.last_t;
            self.refresh_s = Some(match self.refresh_s {
                Some(r) => 0.7 * r + 0.3 * gap,
                None => gap,
            });
        }
        self.last_t = t;
        let s = Sample { value: d.value, t };
        self.latest = Some(s);
        Some(s)
    }

    /// The observed time between samples, s (`None` until two arrived).
    pub fn refresh_s(&self) -> Option<f64> {
        self.refresh_s
    }

    /// The newest sample seen.
    pub fn latest(&self) -> Option<Sample> {
        self.latest
    }
}

/// The surface RMS of an observation, if it can be trusted.
pub fn surface_rms(obs: &Observation) -> Option<f64> {
    trusted_rms(obs.surface_rms_m_s2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_survives_garbage_time() {
        let mut c = Clock::new(0.1);
        assert_eq!(c.advance(5.0), 0.1);
        assert!((c.advance(5.1) - 0.1).abs() < 1e-12);
        assert_eq!(c.advance(f64::NAN), 0.1);
        assert_eq!(c.advance(4.0), 0.0);
        assert_eq!(c.advance(1e300), MAX_STEP_S);
        assert_eq!(c.advance(f64::NEG_INFINITY), 0.1);
        assert!(c.now().is_finite());
        assert_eq!(Clock::new(f64::NAN).period(), 0.1);
    }

    #[test]
    fn tracker_sees_each_sample_once_and_learns_the_refresh() {
        let mut tr = SampleTracker::default();
        let d = |value, age_s| Delivered {
            value,
            age_s,
            valid: true,
        };
        // A value measured at t = 1 s, held while it ages, then one at 31.5 s.
        assert!(tr.observe(10.0, &d(5.0, 9.0)).is_some());
        assert!(tr.observe(10.1, &d(5.0, 9.1)).is_none());
        assert!(tr.observe(40.0, &d(6.0, 8.5)).is_some());
        assert_eq!(tr.refresh_s(), Some(30.5));
        for bad in [
            d(f64::NAN, 1.0),
            d(1.0, f64::NAN),
            d(-1.0, 1.0),
            d(1.0, -1.0),
            d(1.0, f64::INFINITY),
            Delivered::default(),
        ] {
            assert!(tr.observe(100.0, &bad).is_none(), "{bad:?}");
        }
    }
}
