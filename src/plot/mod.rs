//! Pictures: every figure is written twice, as `STEM.svg` (for docs and
//! browsers) and `STEM.png` (for chat, tickets and image viewers).
//!
//! Text is laid out by plotters' `ab_glyph` backend with DejaVu Sans
//! embedded in the binary (`assets/fonts/`, Bitstream Vera licence), so a
//! machine without any system font draws the same pictures. The SVG names
//! the family `sans-serif` and leaves glyphs to the viewer.
//!
//! Each figure module takes plain numbers in the units it labels (kN, m/h,
//! s, Hz, g, m, µs); `sources` turns a `simulate` result or a `run`
//! recording into them. Physics crates stay free of plotting.

mod axis;
mod bars;
mod heatmap;
mod latency;
mod profile;
mod scale;
pub mod sources;
mod style;
mod timeseries;

pub use bars::grouped_bars;
pub use heatmap::{
    grade_map, value_map, value_maps, GradeColumn, GradePanel, ValueGrid, ValueGrids,
};
pub use latency::latency_percentiles;
pub use profile::{depth_profile, DepthProfile, ProfileLine};
pub use timeseries::{stacked_panels, Line, Panel};

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use surfvib_shared::private_fs;

/// A figure could not be drawn or written.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotError(pub String);

impl std::fmt::Display for PlotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlotError {}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError(e.to_string())
    }
}

pub type PlotResult<T = ()> = Result<T, PlotError>;

/// Something that can draw itself on any plotters backend, so one
/// description gives both the SVG and the PNG.
trait Figure {
    /// Picture size in pixels (PNG) or user units (SVG).
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> PlotResult
    where
        DB::ErrorType: 'static;
}

static FONT: Once = Once::new();

const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TrueType file checked in with the source;
        // a failure here would show in every plot test.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS);
    });
}

/// Draws `fig` into `dir/STEM.svg` and `dir/STEM.png`; returns both paths.
/// The SVG is drawn on a thread of its own beside the PNG (the raster takes
/// several times longer), so a picture costs about its PNG's time.
fn save(dir: &Path, stem: &str, fig: &(impl Figure + Sync)) -> PlotResult<Vec<PathBuf>> {
    register_font();
    let size = fig.size();
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    let (svg_drawn, png_drawn) = std::thread::scope(|s| {
        let vector = s.spawn(|| {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            draw_into(&root, fig, &svg)
        });
        let raster = {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            draw_into(&root, fig, &png)
        };
        (joined(vector), raster)
    });
    svg_drawn?;
    png_drawn?;
    Ok(vec![svg, png])
}

/// Draws `fig` on a white `root` and writes it to `path`, owner-only (run
/// outputs are; plotters creates the file itself).
fn draw_into<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &impl Figure,
    path: &Path,
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    fig.draw(root)?;
    root.present()
        .map_err(|e| PlotError(format!("writing {}: {e}", path.display())))?;
    private_fs::restrict(path).map_err(|e| PlotError(format!("{}: {e}", path.display())))
}

/// What a drawing thread returned; its panic goes on in the caller.
pub(super) fn joined<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle
        .join()
        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// Draws legend entries `(label, is_markers)` in palette order from
/// `(x, y)` (pixels in `area`), one under the other or side by side.
/// Legends live in margins, never over data.
fn draw_legend<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: impl IntoIterator<Item = (&'a str, bool)>,
    (x, y): (i32, i32),
    side_by_side: bool,
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    let font: TextStyle = (style::FONT, style::TICK_PX).into();
    let mut cx = x;
    let mut cy = y;
    for (j, (label, marker)) in entries.into_iter().enumerate() {
        let c = style::colour(j);
        let mid = cy + style::TICK_PX as i32 / 2;
        if marker {
            area.draw(&Circle::new((cx + 14, mid), 4, c.filled()))?;
        } else {
            area.draw(&PathElement::new(
                vec![(cx, mid), (cx + 28, mid)],
                c.stroke_width(3),
            ))?;
        }
        area.draw(&Text::new(label.to_string(), (cx + 34, cy), font.clone()))?;
        if side_by_side {
            let (w, _) = area.estimate_text_size(label, &font)?;
            cx += 34 + w as i32 + 24;
        } else {
            cy += style::TICK_PX as i32 + 8;
        }
    }
    Ok(())
}

/// A backend pixel (what `ChartContext::backend_coord` gives) in `area`'s
/// own coordinates, for text placed beside a chart.
fn relative<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: (i32, i32)) -> (i32, i32) {
    let (bx, by) = area.get_base_pixel();
    (p.0 - bx, p.1 - by)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fresh directory under the system temp dir for one test.
    pub fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("surfvib-plot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The SVG holds `texts`; the PNG is a PNG of the SVG's size.
    pub fn check(paths: &[PathBuf], texts: &[&str]) {
        assert_eq!(paths.len(), 2, "{paths:?}");
        let svg = std::fs::read_to_string(&paths[0]).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        for t in texts {
            assert!(svg.contains(t), "{} lacks {t:?}", paths[0].display());
        }
        let png = std::fs::read(&paths[1]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&png[12..16], b"IHDR");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert!(svg.contains(&format!("width=\"{w}\"")), "PNG width {w}");
        assert!(svg.contains(&format!("height=\"{h}\"")), "PNG height {h}");
    }

    #[test]
    fn latency_curves_from_histograms() {
        let dir = scratch("latency");
        let mut fast =
            hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
        let mut slow = fast.clone();
        for i in 0..20_000u64 {
            // Deterministic spread with a tail: 2..~200 µs and 20..~2000 µs.
            let tail = 1 + (i * 7919 % 20_000) / 200;
            fast.record(2_000 * tail).unwrap();
            slow.record(20_000 * tail + (i % 13) * 1_000).unwrap();
        }
        let paths = latency_percentiles(
            &dir,
            "latency",
            "One-way latency",
            &[("iceoryx2 busy-poll", &fast), ("UDP loopback", &slow)],
        )
        .unwrap();
        check(
            &paths,
            &[
                "latency (µs)",
                "percentile",
                "99.9%",
                "99.99%",
                "UDP loopback",
            ],
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn grouped_bars_with_a_reference_line() {
        let dir = scratch("bars");
        let paths = grouped_bars(
            &dir,
            "control",
            "WOB as % of the oracle",
            "WOB (% of oracle)",
            &["01-paper-baseline", "05-mud-pulse", "07-high-friction"],
            &[
                ("adaptive", &[98.0, 96.5, 97.2]),
                ("scan", &[91.0, 88.0, f64::NAN]),
                ("fixed", &[100.0, 70.0, 65.0]),
            ],
            Some((95.0, "target 95%")),
        )
        .unwrap();
        check(
            &paths,
            &[
                "WOB (% of oracle)",
                "05-mud-pulse",
                "target 95%",
                "adaptive",
            ],
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
