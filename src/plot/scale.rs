//! Axis ranges, tick helpers and decimation: pure functions of the data.

/// Smallest and largest finite value; `None` when there is none.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// `(lo, hi)` widened by `frac` of its span on both sides. A flat range
/// (a constant command, say) gets a span of its own so the line sits
/// mid-panel instead of on an edge; no data at all gives `0..1`.
pub fn padded(range: Option<(f64, f64)>, frac: f64) -> (f64, f64) {
    let Some((lo, hi)) = range else {
        return (0.0, 1.0);
    };
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - half, hi + half);
    }
    (lo - frac * span, hi + frac * span)
}

/// `x` rounded up to 1, 2, 2.5 or 5 times a power of ten (0 stays 0).
pub fn nice_ceil(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 0.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let nice = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&n| m <= n * (1.0 + 1e-12))
        .unwrap_or(10.0);
    nice * p
}

/// `x` rounded up to a whole number of round steps (about six to the
/// value): 112 -> 120 where [`nice_ceil`] gives 200; 0.83 -> 1.
pub fn round_up(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 0.0;
    }
    let step = nice_ceil(x / 6.0);
    (x / step - 1e-9).ceil() * step
}

/// At most about `max_points` points of `(x, y)` that keep each bucket's
/// minimum and maximum, so a 10 Hz oscillation sampled at 1 kHz still shows
/// its full envelope in a few thousand points.
pub fn decimate_minmax(xs: &[f64], ys: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = xs.len().min(ys.len());
    if n <= max_points.max(2) {
        return xs.iter().copied().zip(ys.iter().copied()).take(n).collect();
    }
    let buckets = (max_points / 2).max(1);
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut imin, mut imax) = (start, start);
        for i in start..end {
            if ys[i] < ys[imin] {
                imin = i;
            }
            if ys[i] > ys[imax] {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((xs[a], ys[a]));
        if b != a {
            out.push((xs[b], ys[b]));
        }
    }
    out
}

/// Decimals a tick label needs on an axis spanning `lo..hi` with about ten
/// ticks: 0 for 0..200, 1 for 0..2, 2 for 0..0.2.
pub fn tick_decimals(lo: f64, hi: f64) -> usize {
    let step = (hi - lo).abs() / 10.0;
    if !(step.is_finite() && step > 0.0) {
        return 0;
    }
    (-step.log10().floor()).clamp(0.0, 6.0) as usize
}

/// A tick label with [`tick_decimals`] digits ("150", "2.5", "-0").
pub fn tick_label(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // "-0" and "-0.0" read as a sign error on an axis.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Trailing running mean over `window` samples (shorter at the start), for
/// the mean line drawn through an oscillating series. Trailing, as a rig
/// display averages: a centred mean would move before a step happens.
pub fn running_mean(ys: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut prefix = Vec::with_capacity(ys.len() + 1);
    prefix.push(0.0);
    for &y in ys {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + y);
    }
    (0..ys.len())
        .map(|i| {
            let a = (i + 1).saturating_sub(w);
            let b = i + 1;
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// The percentiles the latency plot marks, as HdrHistogram plots do.
pub const PERCENTILE_TICKS: [f64; 5] = [50.0, 90.0, 99.0, 99.9, 99.99];

/// Position of percentile `p` (0..100) on the "1/(1-p)" log axis:
/// log10(1/(1-p)), so 90% is 1, 99% is 2, 99.9% is 3.
pub fn percentile_x(p: f64) -> f64 {
    let tail = (1.0 - p / 100.0).max(1e-12);
    -tail.log10()
}

/// The inverse of [`percentile_x`], as a label ("99.9%").
pub fn percentile_label(x: f64) -> String {
    let p = 100.0 * (1.0 - 10f64.powf(-x));
    let digits = (x.round() as i32 - 2).clamp(0, 6) as usize;
    let s = format!("{p:.digits$}");
    format!("{s}%")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_range_skips_nan_and_infinity() {
        assert_eq!(
            finite_range([3.0, f64::NAN, -1.0, f64::INFINITY, 2.0]),
            Some((-1.0, 3.0))
        );
        assert_eq!(finite_range([f64::NAN]), None);
        assert_eq!(finite_range(Vec::<f64>::new()), None);
    }

    #[test]
    fn padded_widens_and_handles_flat_and_empty_ranges() {
        assert_eq!(padded(Some((0.0, 10.0)), 0.1), (-1.0, 11.0));
        assert_eq!(padded(Some((20.0, 20.0)), 0.1), (18.0, 22.0));
        assert_eq!(padded(Some((0.0, 0.0)), 0.1), (-1.0, 1.0));
        assert_eq!(padded(None, 0.1), (0.0, 1.0));
    }

    #[test]
    fn nice_ceil_rounds_up_to_round_numbers() {
        assert_eq!(nice_ceil(0.83), 1.0);
        assert_eq!(nice_ceil(1.0), 1.0);
        assert_eq!(nice_ceil(1.2), 2.0);
        assert_eq!(nice_ceil(2.3), 2.5);
        assert_eq!(nice_ceil(37.0), 50.0);
        assert_eq!(nice_ceil(0.0), 0.0);
        assert!((nice_ceil(640.0) - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn round_up_stays_close_to_the_value() {
        assert!((round_up(112.0) - 120.0).abs() < 1e-9);
        assert!((round_up(0.83) - 1.0).abs() < 1e-9);
        assert!((round_up(47.0) - 50.0).abs() < 1e-9);
        assert!((round_up(100.0) - 100.0).abs() < 1e-9);
        assert_eq!(round_up(0.0), 0.0);
    }

    #[test]
    fn decimation_keeps_the_envelope() {
        let xs: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
        let ys: Vec<f64> = xs
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * 10.0 * t).sin())
            .collect();
        let d = decimate_minmax(&xs, &ys, 1000);
        assert!(d.len() <= 1000, "{} points", d.len());
        let (lo, hi) = finite_range(d.iter().map(|p| p.1)).unwrap();
        assert!(lo < -0.99 && hi > 0.99, "envelope {lo}..{hi}");
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "x stays sorted");
        // Short series pass through untouched.
        assert_eq!(decimate_minmax(&xs[..5], &ys[..5], 1000).len(), 5);
    }

    #[test]
    fn tick_labels_carry_only_the_digits_the_step_needs() {
        assert_eq!(tick_decimals(0.0, 200.0), 0);
        assert_eq!(tick_decimals(9.0, 11.0), 1);
        assert_eq!(tick_decimals(0.0, 0.2), 2);
        assert_eq!(tick_decimals(5.0, 5.0), 0);
        assert_eq!(tick_label(150.0, 0), "150");
        assert_eq!(tick_label(2.5, 1), "2.5");
        assert_eq!(tick_label(-0.01, 1), "0.0");
        assert_eq!(tick_label(-3.0, 0), "-3");
    }

    #[test]
    fn running_mean_removes_the_oscillation() {
        // 10 Hz sine on a 5.0 offset, 1 kHz samples: a 100-sample window is
        // one period, so the mean is the offset once a full window is in.
        let ys: Vec<f64> = (0..2000)
            .map(|i| 5.0 + (2.0 * std::f64::consts::PI * 10.0 * i as f64 * 1e-3).sin())
            .collect();
        let m = running_mean(&ys, 100);
        assert_eq!(m.len(), ys.len());
        assert!(m[99..].iter().all(|v| (v - 5.0).abs() < 1e-9));
        assert_eq!(running_mean(&[0.0, 2.0, 4.0], 2), [0.0, 1.0, 3.0]);
        assert_eq!(running_mean(&[1.0, 3.0], 1), [1.0, 3.0]);
        assert!(running_mean(&[], 10).is_empty());
    }

    #[test]
    fn percentile_axis_is_log_of_the_tail() {
        assert!((percentile_x(90.0) - 1.0).abs() < 1e-12);
        assert!((percentile_x(99.9) - 3.0).abs() < 1e-9);
        assert!((percentile_x(50.0) - 2f64.log10()).abs() < 1e-12);
        assert!(percentile_x(100.0).is_finite());
        let labels: Vec<String> = PERCENTILE_TICKS
            .iter()
            .map(|&p| percentile_label(percentile_x(p)))
            .collect();
        assert_eq!(labels, ["50%", "90%", "99%", "99.9%", "99.99%"]);
    }
}
