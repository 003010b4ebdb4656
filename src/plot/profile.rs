//! Acceleration along the measured depth over Table 1's grade bands, with
//! kickoff and landing marked.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use surfvib_shared::grade::Grade;

use super::scale::{finite_range, nice_ceil, tick_decimals, tick_label};
use super::style::{self, colour};
use super::{draw_legend, relative, save, Figure, PlotResult};

/// One curve (or, with `markers`, a cloud of points): MD (m), acceleration (g).
#[derive(Debug, Clone)]
pub struct ProfileLine {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub markers: bool,
}

#[derive(Debug, Clone)]
pub struct DepthProfile {
    pub title: String,
    pub lines: Vec<ProfileLine>,
    /// Kickoff and landing MD, m (a profile well; `None` for a survey).
    pub kickoff_landing: Option<(f64, f64)>,
    /// Bit MD, m: the right end of the axis.
    pub bit_md_m: f64,
}

/// Writes `dir/STEM.svg` and `.png`.
pub fn depth_profile(dir: &Path, stem: &str, p: &DepthProfile) -> PlotResult<Vec<PathBuf>> {
    save(dir, stem, p)
}

/// The y range: the data with headroom, and never less than grade 2's lower
/// bound so the safe/caution boundary is always in view.
fn y_max(p: &DepthProfile) -> f64 {
    let top = finite_range(p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.1)))
        .map_or(0.0, |r| r.1);
    nice_ceil((top * 1.1).max(1.2))
}

impl Figure for DepthProfile {
    fn size(&self) -> (u32, u32) {
        (1200, 620)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, (style::FONT, style::TITLE_PX))?;
        let (legend_row, body) = root.split_vertically(34);
        let (width, _) = body.dim_in_pixel();
        let (plot, bands) = body.split_horizontally(width - 110);
        let x1 = if self.bit_md_m > 0.0 {
            self.bit_md_m
        } else {
            1.0
        };
        let ymax = y_max(self);
        let x_fmt = |v: &f64| tick_label(*v, tick_decimals(0.0, x1));
        let y_fmt = |v: &f64| tick_label(*v, tick_decimals(0.0, ymax));
        let mut chart = ChartBuilder::on(&plot)
            .margin_top(8)
            .margin_left(8)
            .margin_right(4)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x1, 0.0..ymax)?;
        // Bands first, so grid and data draw over them.
        for g in Grade::all() {
            let (lo, hi) = g.range_g();
            if lo >= ymax {
                break;
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, lo), (x1, hi.min(ymax))],
                style::grade_fill(g).filled(),
            )))?;
        }
        chart
            .configure_mesh()
            .bold_line_style(style::GRID.mix(0.6))
            .light_line_style(TRANSPARENT)
            .x_desc("measured depth (m)")
            .y_desc("axial acceleration (g)")
            .x_labels(12)
            .y_labels(8)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((style::FONT, style::TICK_PX))
            .axis_desc_style((style::FONT, style::LABEL_PX))
            .draw()?;
        let font: TextStyle = (style::FONT, style::TICK_PX).into();
        if let Some((kickoff, landing)) = self.kickoff_landing {
            for (md, name) in [(kickoff, "kickoff"), (landing, "landing")] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(md, 0.0), (md, ymax)],
                    style::MARKER.stroke_width(2),
                )))?;
                let (px, py) = relative(&plot, chart.backend_coord(&(md, ymax)));
                plot.draw(&Text::new(
                    format!("{name} {md:.0} m"),
                    (px + 5, py + 4),
                    font.clone(),
                ))?;
            }
        }
        for (j, l) in self.lines.iter().enumerate() {
            let c = colour(j);
            let pts = l.points.iter().copied().filter(|p| p.1.is_finite());
            if l.markers {
                chart.draw_series(pts.map(|p| Circle::new(p, 3, c.filled())))?;
            } else {
                let w = style::line_width(&l.points);
                chart.draw_series(LineSeries::new(pts, c.stroke_width(w)))?;
            }
        }
        // Grade names beside the bands they label.
        for g in Grade::all() {
            let (lo, hi) = g.range_g();
            if lo >= ymax {
                break;
            }
            let mid = 0.5 * (lo + hi.min(ymax));
            let (_, py) = relative(&bands, chart.backend_coord(&(x1, mid)));
            let (_, top) = chart.backend_coord(&(x1, hi.min(ymax)));
            let (_, bottom) = chart.backend_coord(&(x1, lo));
            if bottom - top >= style::TICK_PX as i32 {
                bands.draw(&Text::new(
                    format!("grade {g} {}", g.evaluation().as_str()),
                    (6, py - style::TICK_PX as i32 / 2),
                    font.clone(),
                ))?;
            }
        }
        draw_legend(
            &legend_row,
            self.lines.iter().map(|l| (l.label.as_str(), l.markers)),
            (90, 8),
            true,
        )?;
        Ok(())
    }
}
