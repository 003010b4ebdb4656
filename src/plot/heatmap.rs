//! Sweep pictures: vibration grade by depth and frequency, one panel per
//! amplitude (the paper's Table 2 drawn), and a value (mean WOB) by
//! amplitude and frequency.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use surfvib_shared::grade::Grade;

use super::axis::Ticked;
use super::scale::{finite_range, tick_label};
use super::style::{self, grade_fill, sequential, text_on};
use super::{relative, save, Figure, PlotResult};

/// One sweep case's grade intervals along the string: (from MD, to MD,
/// grade), as `Profile::grade_intervals` gives them.
#[derive(Debug, Clone)]
pub struct GradeColumn {
    pub frequency_hz: f64,
    pub intervals: Vec<(f64, f64, Grade)>,
}

/// The cases of one amplitude, one column per frequency.
#[derive(Debug, Clone)]
pub struct GradePanel {
    pub amplitude_kn: f64,
    pub columns: Vec<GradeColumn>,
}

/// Writes `dir/STEM.svg` and `.png`: grade by MD (down) and frequency
/// (across), a panel per amplitude, cells labelled with the grade.
pub fn grade_map(
    dir: &Path,
    stem: &str,
    title: &str,
    panels: &[GradePanel],
    bit_md_m: f64,
) -> PlotResult<Vec<PathBuf>> {
    save(
        dir,
        stem,
        &GradeMap {
            title,
            panels,
            bit_md_m,
        },
    )
}

struct GradeMap<'a> {
    title: &'a str,
    panels: &'a [GradePanel],
    bit_md_m: f64,
}

/// Category axis `0..n` with ticks at the cell centres.
fn centres(n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 + 0.5).collect()
}

fn category_label(values: &[f64], x: f64, unit: &str) -> String {
    let i = x.floor();
    if i >= 0.0 && (i as usize) < values.len() {
        format!("{}{unit}", trim_number(values[i as usize]))
    } else {
        String::new()
    }
}

/// 10 -> "10", 2.5 -> "2.5", 0.125 -> "0.125".
fn trim_number(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl Figure for GradeMap<'_> {
    fn size(&self) -> (u32, u32) {
        let cols: usize = self.panels.iter().map(|p| p.columns.len().max(1)).sum();
        (
            (160 + 70 * cols as u32 + 40 * self.panels.len() as u32).max(820),
            760,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.title, (style::FONT, style::TITLE_PX))?;
        let (_, h) = root.dim_in_pixel();
        let (body, key) = root.split_vertically(h - 44);
        let (w, _) = body.dim_in_pixel();
        // The first panel carries the depth axis: give it that much more room.
        let axis_px = 90u32;
        let cols: Vec<u32> = self
            .panels
            .iter()
            .map(|p| p.columns.len().max(1) as u32)
            .collect();
        let total: u32 = cols.iter().sum::<u32>().max(1);
        let per_col = (w.saturating_sub(axis_px + 20 * cols.len() as u32)) / total;
        let mut breaks = Vec::new();
        let mut x = axis_px;
        for (i, c) in cols.iter().enumerate() {
            x += c * per_col + 20;
            if i + 1 < cols.len() {
                breaks.push(x);
            }
        }
        let areas = body.split_by_breakpoints::<u32, u32, _, _>(breaks, Vec::<u32>::new());
        let bit = self.bit_md_m.max(1.0);
        let font: TextStyle = (style::FONT, style::TICK_PX).into();
        for (k, (area, panel)) in areas.iter().zip(self.panels).enumerate() {
            let n = panel.columns.len().max(1);
            let freqs: Vec<f64> = panel.columns.iter().map(|c| c.frequency_hz).collect();
            let x_fmt = |x: &f64| category_label(&freqs, *x, "");
            let y_fmt = |y: &f64| tick_label(-y, 0);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("amplitude {} kN", trim_number(panel.amplitude_kn)),
                    (style::FONT, style::LABEL_PX),
                )
                .margin_right(if k + 1 == self.panels.len() { 12 } else { 0 })
                .x_label_area_size(50)
                .y_label_area_size(if k == 0 { axis_px } else { 0 })
                .build_cartesian_2d(Ticked::new(0.0..n as f64, centres(n)), -bit..0.0)?;
            for (i, col) in panel.columns.iter().enumerate() {
                for &(from, to, g) in &col.intervals {
                    let fill = grade_fill(g);
                    let x0 = i as f64 + 0.04;
                    let x1 = i as f64 + 0.96;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, -from), (x1, -to)],
                        fill.filled(),
                    )))?;
                    let (_, top) = chart.backend_coord(&(x0, -from));
                    let (_, bottom) = chart.backend_coord(&(x0, -to));
                    if bottom - top > style::TICK_PX as i32 + 4 {
                        let (cx, cy) = relative(
                            area,
                            chart.backend_coord(&(i as f64 + 0.5, -0.5 * (from + to))),
                        );
                        area.draw(&Text::new(
                            format!("{g}"),
                            (cx - 4, cy - style::TICK_PX as i32 / 2),
                            font.clone().color(&text_on(fill)),
                        ))?;
                    }
                }
            }
            let mut mesh = chart.configure_mesh();
            mesh.disable_x_mesh()
                .bold_line_style(BLACK.mix(0.15))
                .light_line_style(TRANSPARENT)
                .x_desc("frequency (Hz)")
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .y_labels(12)
                .label_style((style::FONT, style::TICK_PX))
                .axis_desc_style((style::FONT, style::LABEL_PX));
            if k == 0 {
                mesh.y_desc("measured depth (m)");
            }
            mesh.draw()?;
        }
        let worst = self
            .panels
            .iter()
            .flat_map(|p| {
                p.columns
                    .iter()
                    .flat_map(|c| c.intervals.iter().map(|i| i.2))
            })
            .max();
        draw_grade_key(&key, worst)
    }
}

/// The colour key: one swatch per grade with Table 1's evaluation, up to
/// the worst grade drawn (and at least grade 3, so caution is always keyed).
fn draw_grade_key<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    worst: Option<Grade>,
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    let font: TextStyle = (style::FONT, style::TICK_PX).into();
    let last = worst.map_or(3, |g| g.number().max(3));
    area.draw(&Text::new("grade:".to_string(), (20, 12), font.clone()))?;
    let mut x = 90;
    for g in Grade::all().filter(|g| g.number() <= last) {
        area.draw(&Rectangle::new(
            [(x, 10), (x + 22, 30)],
            grade_fill(g).filled(),
        ))?;
        let label = format!("{g} {}", g.evaluation().as_str());
        area.draw(&Text::new(label.clone(), (x + 27, 12), font.clone()))?;
        let (w, _) = area.estimate_text_size(&label, &font)?;
        x += 27 + w as i32 + 16;
    }
    Ok(())
}

/// A value per (row, column) cell, e.g. mean WOB by amplitude and frequency.
#[derive(Debug, Clone)]
pub struct ValueGrid {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Column values (e.g. frequencies, Hz).
    pub xs: Vec<f64>,
    /// Row values (e.g. amplitudes, kN), bottom row first.
    pub ys: Vec<f64>,
    /// `values[row][column]`.
    pub values: Vec<Vec<f64>>,
    /// Name and unit of the colour scale, e.g. "mean WOB (kN)".
    pub value_label: String,
    /// A second line of text per cell, `notes[row][column]` (empty: none).
    pub notes: Vec<Vec<String>>,
    /// Cells drawn with a thick red border, `outlined[row][column]`
    /// (empty: none), e.g. where the vibrator's envelope cut the force.
    pub outlined: Vec<Vec<bool>>,
}

/// Several [`ValueGrid`]s side by side under one title, e.g. mean WOB and
/// RMS over the same amplitude x frequency cases.
#[derive(Debug, Clone)]
pub struct ValueGrids {
    pub title: String,
    pub grids: Vec<ValueGrid>,
}

/// Writes `dir/STEM.svg` and `.png`: the grids side by side.
pub fn value_maps(dir: &Path, stem: &str, grids: &ValueGrids) -> PlotResult<Vec<PathBuf>> {
    save(dir, stem, grids)
}

impl Figure for ValueGrids {
    fn size(&self) -> (u32, u32) {
        let sizes: Vec<(u32, u32)> = self.grids.iter().map(Figure::size).collect();
        let w = sizes.iter().map(|s| s.0).sum::<u32>().max(640);
        let h = sizes.iter().map(|s| s.1).max().unwrap_or(420) + 40;
        (w, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, (style::FONT, style::TITLE_PX))?;
        for (area, grid) in root
            .split_evenly((1, self.grids.len().max(1)))
            .iter()
            .zip(&self.grids)
        {
            grid.draw(area)?;
        }
        Ok(())
    }
}

/// Writes `dir/STEM.svg` and `.png`: a heat map with every cell's value
/// written in it and a colour bar.
pub fn value_map(dir: &Path, stem: &str, grid: &ValueGrid) -> PlotResult<Vec<PathBuf>> {
    save(dir, stem, grid)
}

impl ValueGrid {
    /// Decimals for the cell values: enough to tell small values apart
    /// (RMS in g), one for large ones (WOB in kN).
    fn precision(&self) -> usize {
        let (lo, hi) = finite_range(self.values.iter().flatten().copied()).unwrap_or((0.0, 1.0));
        if hi.abs().max(lo.abs()) < 10.0 {
            2
        } else {
            1
        }
    }
}

impl Figure for ValueGrid {
    fn size(&self) -> (u32, u32) {
        let w = 260 + 90 * self.xs.len().max(1) as u32;
        let h = 200 + 60 * self.ys.len().max(1) as u32;
        (w.max(640), h.max(420))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, (style::FONT, style::TITLE_PX))?;
        let (w, _) = root.dim_in_pixel();
        let (plot, bar) = root.split_horizontally(w - 150);
        let (nx, ny) = (self.xs.len().max(1), self.ys.len().max(1));
        let (lo, hi) = finite_range(self.values.iter().flatten().copied()).unwrap_or((0.0, 1.0));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let t = |v: f64| (v - lo) / span;
        let x_fmt = |x: &f64| category_label(&self.xs, *x, "");
        let y_fmt = |y: &f64| category_label(&self.ys, *y, "");
        let mut chart = ChartBuilder::on(&plot)
            .margin(10)
            .margin_left(18)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(
                Ticked::new(0.0..nx as f64, centres(nx)),
                Ticked::new(0.0..ny as f64, centres(ny)),
            )?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((style::FONT, style::TICK_PX))
            .axis_desc_style((style::FONT, style::LABEL_PX))
            .draw()?;
        let font: TextStyle = (style::FONT, style::LABEL_PX).into();
        for (r, row) in self.values.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                let fill = if v.is_finite() {
                    sequential(t(v))
                } else {
                    RGBColor(200, 200, 200)
                };
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(c as f64, r as f64), (c as f64 + 1.0, r as f64 + 1.0)],
                    fill.filled(),
                )))?;
                if self.outlined.get(r).and_then(|row| row.get(c)) == Some(&true) {
                    let inset = 0.04;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [
                            (c as f64 + inset, r as f64 + inset),
                            (c as f64 + 1.0 - inset, r as f64 + 1.0 - inset),
                        ],
                        RGBColor(200, 0, 0).stroke_width(3),
                    )))?;
                }
                let text = if v.is_finite() {
                    format!("{v:.prec$}", prec = self.precision())
                } else {
                    "-".into()
                };
                let (cx, cy) = relative(
                    &plot,
                    chart.backend_coord(&(c as f64 + 0.5, r as f64 + 0.5)),
                );
                let note = self
                    .notes
                    .get(r)
                    .and_then(|row| row.get(c))
                    .filter(|n| !n.is_empty());
                let (tw, th) = plot.estimate_text_size(&text, &font)?;
                let lift = if note.is_some() { th as i32 / 2 + 2 } else { 0 };
                plot.draw(&Text::new(
                    text,
                    (cx - tw as i32 / 2, cy - th as i32 / 2 - lift),
                    font.clone().color(&text_on(fill)),
                ))?;
                if let Some(note) = note {
                    let small: TextStyle = (style::FONT, style::TICK_PX).into();
                    let (nw, _) = plot.estimate_text_size(note, &small)?;
                    plot.draw(&Text::new(
                        note.clone(),
                        (cx - nw as i32 / 2, cy + 2),
                        small.color(&text_on(fill)),
                    ))?;
                }
            }
        }
        // Colour bar: low at the bottom, high at the top.
        let (_, bh) = bar.dim_in_pixel();
        let (top, bottom) = (30i32, bh as i32 - 70);
        let steps = 64;
        for s in 0..steps {
            let f0 = s as f64 / steps as f64;
            let y0 = bottom - ((bottom - top) as f64 * f0) as i32;
            let y1 = bottom - ((bottom - top) as f64 * (f0 + 1.0 / steps as f64)) as i32;
            bar.draw(&Rectangle::new(
                [(20, y1), (44, y0)],
                sequential(f0 + 0.5 / steps as f64).filled(),
            ))?;
        }
        let tick_font: TextStyle = (style::FONT, style::TICK_PX).into();
        for k in 0..=4 {
            let f = k as f64 / 4.0;
            let y = bottom - ((bottom - top) as f64 * f) as i32;
            bar.draw(&PathElement::new(vec![(44, y), (50, y)], BLACK))?;
            bar.draw(&Text::new(
                format!("{:.1}", lo + f * span),
                (54, y - 7),
                tick_font.clone(),
            ))?;
        }
        bar.draw(&Text::new(
            self.value_label.clone(),
            (8, bottom + 16),
            tick_font,
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn category_labels_name_the_cell_under_each_tick() {
        let f = [1.0, 5.0, 10.0, 2.5];
        assert_eq!(category_label(&f, 0.5, ""), "1");
        assert_eq!(category_label(&f, 2.5, " Hz"), "10 Hz");
        assert_eq!(category_label(&f, 3.5, ""), "2.5");
        assert_eq!(category_label(&f, 4.5, ""), "");
        assert_eq!(category_label(&f, -0.5, ""), "");
        assert_eq!(centres(3), [0.5, 1.5, 2.5]);
    }
}
