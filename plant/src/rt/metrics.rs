//! Per-tick metrics in HdrHistograms (fixed memory: recording never
//! allocates), and the run statistics the report needs.

use hdrhistogram::Histogram;
use serde_json::Value;
use surfvib_shared::report::LatencySummary;

/// A latency histogram in ns, 1 ns .. 100 s at 3 significant digits.
#[derive(Debug, Clone)]
pub struct Latency {
    hist: Histogram<u64>,
}

impl Default for Latency {
    fn default() -> Self {
        Latency {
            hist: Histogram::new_with_bounds(1, 100_000_000_000, 3)
                .expect("static histogram bounds are valid"),
        }
    }
}

impl Latency {
    /// 1 ns .. 10 s at 2 significant digits: about 25 kB instead of 230 kB,
    /// for the per-stage times (1% is enough to aim a change).
    pub fn coarse() -> Latency {
        Latency {
            hist: Histogram::new_with_bounds(1, 10_000_000_000, 2)
                .expect("static histogram bounds are valid"),
        }
    }

    /// Records one value in ns (clamped into the histogram's range).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.max(1));
    }

    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// Smallest value recorded, ns (0 when empty).
    pub fn min_ns(&self) -> u64 {
        if self.hist.is_empty() {
            0
        } else {
            self.hist.min()
        }
    }

    /// Mean, ns.
    pub fn mean_ns(&self) -> f64 {
        self.hist.mean()
    }

    /// Largest value recorded, ns.
    pub fn max_ns(&self) -> u64 {
        self.hist.max()
    }

    /// The value at quantile `q` in [0, 1], ns.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        self.hist.value_at_quantile(q)
    }

    /// The histogram itself (for plots).
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// p50, p90, p99, p99.9, p99.99 and max in microseconds, and the count.
    pub fn summary(&self) -> LatencySummary {
        let q = |p: f64| self.hist.value_at_quantile(p) as f64 / 1e3;
        LatencySummary {
            p50: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
            p999: q(0.999),
            p9999: q(0.9999),
            max: self.hist.max() as f64 / 1e3,
            count: self.hist.len(),
        }
    }

    /// [`Latency::summary`] as JSON (the benches add keys to it).
    pub fn summary_us(&self) -> Value {
        serde_json::to_value(self.summary()).expect("a summary serializes")
    }

    /// The classic `.hgrm` percentile distribution (values in microseconds),
    /// readable by the standard HdrHistogram plotters.
    pub fn hgrm(&self) -> String {
        let mut out = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
        for v in self.hist.iter_quantiles(1) {
            let p = v.quantile_iterated_to();
            let inv = if p < 1.0 {
                1.0 / (1.0 - p)
            } else {
                f64::INFINITY
            };
            out.push_str(&format!(
                "{:12.3} {:14.12} {:10} {:14.2}\n",
                v.value_iterated_to() as f64 / 1e3,
                p,
                v.count_since_last_iteration(),
                inv
            ));
        }
        out.push_str(&format!(
            "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]\n#[Max     = {:12.3}, Total count    = {:12}]\n",
            self.hist.mean() / 1e3,
            self.hist.stdev() / 1e3,
            self.hist.max() as f64 / 1e3,
            self.hist.len()
        ));
        out
    }
}

/// Mean and standard deviation by Welford's method.
#[derive(Debug, Clone, Copy, Default)]
pub struct Running {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Running {
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }
    pub fn mean(&self) -> f64 {
        self.mean
    }
    pub fn std(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.m2 / self.n as f64).sqrt()
        }
    }
    pub fn count(&self) -> u64 {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_in_microseconds() {
        let mut l = Latency::default();
        for us in 1..=1000u64 {
            l.record(us * 1000);
        }
        let s = l.summary_us();
        assert!((s["p50"].as_f64().unwrap() - 500.0).abs() < 1.0);
        assert!((s["max"].as_f64().unwrap() - 1000.0).abs() < 1.0);
        assert_eq!(s["count"].as_u64(), Some(1000));
        assert!(l.hgrm().contains("Percentile"));
    }

    #[test]
    fn welford_matches_the_definition() {
        let mut r = Running::default();
        for x in [1.0, 2.0, 3.0, 4.0] {
            r.add(x);
        }
        assert_eq!(r.mean(), 2.5);
        assert!((r.std() - 1.118_033_988_749_895).abs() < 1e-12);
    }
}
