//! Running RMS of one signal sampled every tick (the surface accelerometer),
//! over a fixed window, O(1) per sample and allocation-free after set-up.
//! Sums are recomputed from the ring once per window so rounding from the
//! running subtraction cannot accumulate.

#[derive(Debug, Clone)]
pub struct RunningRms {
    ring: Vec<f64>,
    pos: usize,
    filled: usize,
    sum: f64,
    sum_sq: f64,
}

impl RunningRms {
    /// A window of `len` samples (at least one).
    pub fn new(len: usize) -> RunningRms {
        RunningRms {
            ring: vec![0.0; len.max(1)],
            pos: 0,
            filled: 0,
            sum: 0.0,
            sum_sq: 0.0,
        }
    }

    /// Adds a sample; returns the RMS about the window mean.
    #[inline]
    pub fn push(&mut self, x: f64) -> f64 {
        let x = if x.is_finite() { x } else { 0.0 };
        let old = self.ring[self.pos];
        self.ring[self.pos] = x;
        self.pos += 1;
        if self.pos == self.ring.len() {
            self.pos = 0;
        }
        if self.filled < self.ring.len() {
            self.filled += 1;
            self.sum += x;
            self.sum_sq += x * x;
        } else {
            self.sum += x - old;
            self.sum_sq += x * x - old * old;
        }
        if self.pos == 0 {
            self.sum = self.ring.iter().sum();
            self.sum_sq = self.ring.iter().map(|v| v * v).sum();
        }
        self.rms()
    }

    pub fn rms(&self) -> f64 {
        let n = self.filled.max(1) as f64;
        let mean = self.sum / n;
        (self.sum_sq / n - mean * mean).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_a_sine_is_amplitude_over_root_two() {
        let mut r = RunningRms::new(1000);
        let mut last = 0.0;
        for k in 0..5000 {
            last = r.push(3.0 * (2.0 * std::f64::consts::PI * 10.0 * k as f64 * 1e-3).sin() + 7.0);
        }
        assert!((last - 3.0 / 2f64.sqrt()).abs() < 1e-9, "{last}");
    }
}
