//! Latency percentile curves in the HdrHistogram style: percentile on a
//! log axis of 1/(1-p), one line per transport.

use std::path::{Path, PathBuf};

use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Ticked;
use super::scale::{finite_range, percentile_label, percentile_x, PERCENTILE_TICKS};
use super::style::{self, colour};
use super::{draw_legend, save, Figure, PlotResult};

/// Points per decade of 1/(1-p) taken from a histogram.
const PER_DECADE: usize = 40;

/// Writes `dir/STEM.svg` and `.png` from histograms that record
/// **nanoseconds** (as every surfvib latency histogram does); plotted in µs.
/// Each curve runs to the percentile its sample count resolves (1 - 1/n),
/// at most 99.9999%.
pub fn latency_percentiles(
    dir: &Path,
    stem: &str,
    title: &str,
    series: &[(&str, &Histogram<u64>)],
) -> PlotResult<Vec<PathBuf>> {
    let curves: Vec<(String, Vec<(f64, f64)>)> = series
        .iter()
        .map(|(label, h)| (label.to_string(), histogram_points(h)))
        .collect();
    save(dir, stem, &Curves { title, curves })
}

/// `(x on the percentile axis, µs)` of a nanosecond histogram.
fn histogram_points(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    let x_end = (h.len() as f64).log10().clamp(0.5, 6.0);
    let n = (x_end * PER_DECADE as f64).ceil() as usize;
    // The grid plus the marked percentiles, so p50..p99.99 on the curve are
    // the histogram's own values, not interpolations.
    let mut xs: Vec<f64> = (0..=n).map(|i| x_end * i as f64 / n as f64).collect();
    xs.extend(ticks(x_end));
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    xs.into_iter()
        .map(|x| {
            let q = 1.0 - 10f64.powf(-x);
            (x, h.value_at_quantile(q) as f64 / 1e3)
        })
        .collect()
}

struct Curves<'a> {
    title: &'a str,
    curves: Vec<(String, Vec<(f64, f64)>)>,
}

/// Ticks of the percentile axis up to `x_end`.
fn ticks(x_end: f64) -> Vec<f64> {
    let mut t: Vec<f64> = PERCENTILE_TICKS
        .iter()
        .map(|&p| percentile_x(p))
        .filter(|&x| x <= x_end + 1e-9)
        .collect();
    let mut d = 5.0;
    while d <= x_end + 1e-9 {
        t.push(d);
        d += 1.0;
    }
    t
}

impl Figure for Curves<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 640)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.title, (style::FONT, style::TITLE_PX))?;
        let (legend_row, plot) = root.split_vertically(34);
        let all = || self.curves.iter().flat_map(|c| c.1.iter());
        let x_end = finite_range(all().map(|p| p.0))
            .map_or(4.0, |r| r.1)
            .max(percentile_x(99.99));
        let (lo, hi) = finite_range(all().map(|p| p.1).filter(|&v| v > 0.0)).unwrap_or((1.0, 10.0));
        // Whole decades, so the log axis labels read 1, 10, 100 µs.
        let y0 = 10f64.powf((lo * 0.8).log10().floor());
        let y1 = 10f64.powf((hi * 1.25).log10().ceil()).max(y0 * 10.0);
        let x_fmt = |x: &f64| percentile_label(*x);
        let mut chart = ChartBuilder::on(&plot)
            .margin_top(8)
            .margin_left(8)
            .margin_right(30)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(
                Ticked::new(0.0..x_end + 0.05, ticks(x_end)),
                (y0..y1).log_scale(),
            )?;
        chart
            .configure_mesh()
            .bold_line_style(style::GRID)
            .light_line_style(style::GRID.mix(0.4))
            .x_desc("percentile (log scale of 1/(1-p))")
            .y_desc("latency (µs)")
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&|y: &f64| {
                if *y >= 1.0 {
                    format!("{y:.0}")
                } else {
                    format!("{y}")
                }
            })
            .label_style((style::FONT, style::TICK_PX))
            .axis_desc_style((style::FONT, style::LABEL_PX))
            .draw()?;
        for (j, (_, pts)) in self.curves.iter().enumerate() {
            chart.draw_series(LineSeries::new(
                pts.iter().copied().filter(|p| p.1 > 0.0),
                colour(j).stroke_width(2),
            ))?;
        }
        draw_legend(
            &legend_row,
            self.curves.iter().map(|c| (c.0.as_str(), false)),
            (90, 8),
            true,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_curve_reaches_the_resolvable_tail_in_microseconds() {
        let mut h = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
        for i in 1..=10_000u64 {
            h.record(i * 1_000).unwrap(); // 1 µs .. 10 ms
        }
        let pts = histogram_points(&h);
        let (x_end, us_max) = *pts.last().unwrap();
        assert!((x_end - 4.0).abs() < 1e-9, "10^4 samples resolve 99.99%");
        assert!((us_max / 10_000.0 - 1.0).abs() < 0.01, "max {us_max} µs");
        let p50 = pts.iter().find(|p| p.0 == percentile_x(50.0)).unwrap().1;
        assert!((p50 / 5_000.0 - 1.0).abs() < 0.01, "p50 {p50} µs");
        assert!(histogram_points(&Histogram::<u64>::new(3).unwrap()).is_empty());
    }

    #[test]
    fn ticks_stop_at_the_axis_end() {
        assert_eq!(ticks(4.0).len(), 5);
        assert_eq!(ticks(3.0).len(), 4);
        assert_eq!(ticks(6.0).len(), 7);
    }
}
