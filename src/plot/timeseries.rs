//! Stacked panels against a shared time axis (WOB, ROP, hook load,
//! commanded amplitude and frequency).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::scale::{decimate_minmax, finite_range, padded, tick_decimals, tick_label};
use super::style::{self, colour};
use super::{draw_legend, save, Figure, PlotResult};

/// Points kept per line: enough for the envelope of a 1 kHz series.
const MAX_POINTS: usize = 1600;
const PANEL_PX: u32 = 190;
const COMPACT_PX: u32 = 120;
const AXIS_PX: u32 = 50;
const LEGEND_PX: u32 = 210;

/// One series of a panel. `step` draws it as a staircase (a command holds
/// its value until the next one).
#[derive(Debug, Clone)]
pub struct Line {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub step: bool,
}

/// One panel: its y-axis label (with unit) and its lines. A `compact`
/// panel (a command that changes rarely) gets less height.
#[derive(Debug, Clone)]
pub struct Panel {
    pub y_label: String,
    pub lines: Vec<Line>,
    pub compact: bool,
}

fn panel_px(p: &Panel) -> u32 {
    if p.compact {
        COMPACT_PX
    } else {
        PANEL_PX
    }
}

/// Writes `dir/STEM.svg` and `.png`: `panels` stacked top to bottom, all on
/// the same x axis (`x_label`, with unit).
pub fn stacked_panels(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> PlotResult<Vec<PathBuf>> {
    save(
        dir,
        stem,
        &Stacked {
            title,
            x_label,
            panels,
        },
    )
}

struct Stacked<'a> {
    title: &'a str,
    x_label: &'a str,
    panels: &'a [Panel],
}

fn staircase(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(2 * points.len());
    for (i, &p) in points.iter().enumerate() {
        if i > 0 {
            out.push((p.0, points[i - 1].1));
        }
        out.push(p);
    }
    out
}

impl Figure for Stacked<'_> {
    fn size(&self) -> (u32, u32) {
        (
            1200,
            60 + AXIS_PX + self.panels.iter().map(panel_px).sum::<u32>().max(PANEL_PX),
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.title, (style::FONT, style::TITLE_PX))?;
        let all_x = self
            .panels
            .iter()
            .flat_map(|p| p.lines.iter())
            .flat_map(|l| l.points.iter().map(|p| p.0));
        let (x0, x1) = finite_range(all_x).unwrap_or((0.0, 1.0));
        let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
        let n = self.panels.len();
        let breaks: Vec<u32> = self
            .panels
            .iter()
            .take(n.saturating_sub(1))
            .scan(0, |y, p| {
                *y += panel_px(p);
                Some(*y)
            })
            .collect();
        let areas = root.split_by_breakpoints::<u32, u32, _, _>(Vec::<u32>::new(), breaks);
        let (width, _) = root.dim_in_pixel();
        let blank = |_: &f64| String::new();
        let x_digits = tick_decimals(x0, x1);
        let x_fmt = |v: &f64| tick_label(*v, x_digits);
        for (i, (area, panel)) in areas.iter().zip(self.panels).enumerate() {
            let bottom = i + 1 == n;
            let (plot, legend) = area.split_horizontally(width - LEGEND_PX);
            let lines: Vec<Vec<(f64, f64)>> = panel
                .lines
                .iter()
                .map(|l| {
                    let xs: Vec<f64> = l.points.iter().map(|p| p.0).collect();
                    let ys: Vec<f64> = l.points.iter().map(|p| p.1).collect();
                    let d = decimate_minmax(&xs, &ys, MAX_POINTS);
                    if l.step {
                        staircase(&d)
                    } else {
                        d
                    }
                })
                .collect();
            let (y0, y1) = padded(finite_range(lines.iter().flatten().map(|p| p.1)), 0.08);
            let y_digits = tick_decimals(y0, y1);
            let y_fmt = |v: &f64| tick_label(*v, y_digits);
            let mut chart = ChartBuilder::on(&plot)
                .margin_top(8)
                .margin_left(8)
                .margin_right(12)
                .x_label_area_size(if bottom { AXIS_PX } else { 0 })
                .y_label_area_size(90)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            let mut mesh = chart.configure_mesh();
            mesh.bold_line_style(style::GRID)
                .light_line_style(WHITE)
                .y_desc(panel.y_label.as_str())
                .y_labels(if panel.compact { 3 } else { 5 })
                .y_label_formatter(&y_fmt)
                .x_labels(12)
                .label_style((style::FONT, style::TICK_PX))
                .axis_desc_style((style::FONT, style::LABEL_PX));
            if bottom {
                mesh.x_desc(self.x_label).x_label_formatter(&x_fmt);
            } else {
                mesh.x_label_formatter(&blank);
            }
            mesh.draw()?;
            for (j, pts) in lines.iter().enumerate() {
                chart.draw_series(LineSeries::new(
                    pts.iter().copied().filter(|p| p.1.is_finite()),
                    colour(j).stroke_width(style::line_width(pts)),
                ))?;
            }
            draw_legend(
                &legend,
                panel.lines.iter().map(|l| (l.label.as_str(), false)),
                (8, 16),
                false,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staircase_holds_each_value_until_the_next_point() {
        let s = staircase(&[(0.0, 1.0), (2.0, 3.0), (5.0, 4.0)]);
        assert_eq!(
            s,
            [(0.0, 1.0), (2.0, 1.0), (2.0, 3.0), (5.0, 3.0), (5.0, 4.0)]
        );
        assert!(staircase(&[]).is_empty());
    }
}
