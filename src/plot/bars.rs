//! Grouped bars: one group per scenario, one bar per control law.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Ticked;
use super::scale::{finite_range, round_up, tick_decimals, tick_label};
use super::style::{self, colour};
use super::{draw_legend, relative, save, Figure, PlotResult};

/// Writes `dir/STEM.svg` and `.png`: for each group (e.g. scenario) a bar per
/// series (e.g. law) with its value written above it; `reference` draws a
/// labelled horizontal line (e.g. `(95.0, "target 95%")`). Non-finite values
/// leave a gap.
pub fn grouped_bars(
    dir: &Path,
    stem: &str,
    title: &str,
    y_label: &str,
    groups: &[&str],
    series: &[(&str, &[f64])],
    reference: Option<(f64, &str)>,
) -> PlotResult<Vec<PathBuf>> {
    save(
        dir,
        stem,
        &Bars {
            title,
            y_label,
            groups,
            series,
            reference,
        },
    )
}

struct Bars<'a> {
    title: &'a str,
    y_label: &'a str,
    groups: &'a [&'a str],
    series: &'a [(&'a str, &'a [f64])],
    reference: Option<(f64, &'a str)>,
}

impl Figure for Bars<'_> {
    fn size(&self) -> (u32, u32) {
        let per_group = 40 + 34 * self.series.len().max(1) as u32;
        (
            (200 + per_group * self.groups.len().max(1) as u32).max(800),
            600,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.title, (style::FONT, style::TITLE_PX))?;
        let (legend_row, plot) = root.split_vertically(34);
        let ng = self.groups.len().max(1);
        let ns = self.series.len().max(1);
        let values = self.series.iter().flat_map(|s| s.1.iter().copied());
        let top =
            finite_range(values.chain(self.reference.map(|r| r.0))).map_or(1.0, |r| r.1.max(0.0));
        let ymax = round_up(top * 1.12).max(1e-9);
        let y_digits = tick_decimals(0.0, ymax);
        let y_fmt = |v: &f64| tick_label(*v, y_digits);
        let centres: Vec<f64> = (0..ng).map(|i| i as f64 + 0.5).collect();
        let x_fmt = |x: &f64| {
            let i = x.floor();
            if i >= 0.0 && (i as usize) < self.groups.len() {
                self.groups[i as usize].to_string()
            } else {
                String::new()
            }
        };
        let mut chart = ChartBuilder::on(&plot)
            .margin_top(8)
            .margin_left(8)
            .margin_right(20)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(Ticked::new(0.0..ng as f64, centres), 0.0..ymax)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(style::GRID)
            .light_line_style(TRANSPARENT)
            .y_desc(self.y_label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((style::FONT, style::TICK_PX))
            .axis_desc_style((style::FONT, style::LABEL_PX))
            .draw()?;
        let width = 0.8 / ns as f64;
        let font: TextStyle = (style::FONT, 12).into();
        for (j, (_, vals)) in self.series.iter().enumerate() {
            for (i, &v) in vals.iter().enumerate().take(ng) {
                if !v.is_finite() {
                    continue;
                }
                let x0 = i as f64 + 0.1 + j as f64 * width;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x0 + width * 0.92, v.max(0.0))],
                    colour(j).filled(),
                )))?;
                let text = format!("{v:.0}");
                let (tw, _) = plot.estimate_text_size(&text, &font)?;
                let (cx, cy) =
                    relative(&plot, chart.backend_coord(&(x0 + width * 0.46, v.max(0.0))));
                plot.draw(&Text::new(
                    text,
                    (cx - tw as i32 / 2, cy - 15),
                    font.clone(),
                ))?;
            }
        }
        if let Some((y, label)) = self.reference {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, y), (ng as f64, y)],
                style::MARKER.stroke_width(2),
            )))?;
            // Its label goes in the legend row, at the right: over the
            // plot it would collide with the bars' value labels.
            let f: TextStyle = (style::FONT, style::TICK_PX).into();
            let (tw, th) = legend_row.estimate_text_size(label, &f)?;
            let (w, _) = legend_row.dim_in_pixel();
            let x_text = w as i32 - 20 - tw as i32;
            let y_mid = 8 + th as i32 / 2;
            legend_row.draw(&PathElement::new(
                vec![(x_text - 36, y_mid), (x_text - 8, y_mid)],
                style::MARKER.stroke_width(2),
            ))?;
            legend_row.draw(&Text::new(label.to_string(), (x_text, 8), f))?;
        }
        draw_legend(
            &legend_row,
            self.series.iter().map(|s| (s.0, false)),
            (90, 8),
            true,
        )
    }
}
