//! Colours and text sizes shared by every figure.

use plotters::style::RGBColor;
use surfvib_shared::grade::{Evaluation, Grade};

/// Line colours, in order: distinguishable and readable in greyscale print
/// (Okabe-Ito, colour-blind safe).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Line width for a series: 1 px for a zigzag (an oscillation with many
/// reversals), else 2 px. plotters joins wide polylines with unlimited
/// miters, which turn each sharp reversal of a 2 px line into a long spike
/// in the PNG.
pub fn line_width(points: &[(f64, f64)]) -> u32 {
    let reversals = points
        .windows(3)
        .filter(|w| (w[1].1 - w[0].1) * (w[2].1 - w[1].1) < 0.0)
        .count();
    if reversals > 50 {
        1
    } else {
        2
    }
}

pub const FONT: &str = "sans-serif";
pub const TITLE_PX: u32 = 22;
pub const LABEL_PX: u32 = 17;
pub const TICK_PX: u32 = 14;
pub const GRID: RGBColor = RGBColor(225, 225, 225);
pub const MARKER: RGBColor = RGBColor(90, 90, 90);

/// Table 1's colour marking, light enough to draw data over: two shades
/// per evaluation so neighbouring grades stay apart.
pub fn grade_fill(g: Grade) -> RGBColor {
    match (g.evaluation(), g.number() % 2) {
        (Evaluation::Safe, 0) => RGBColor(214, 240, 214),
        (Evaluation::Safe, _) => RGBColor(150, 210, 150),
        (Evaluation::Caution, 0) => RGBColor(255, 240, 170),
        (Evaluation::Caution, _) => RGBColor(245, 200, 80),
        (Evaluation::Danger, 0) => RGBColor(245, 170, 160),
        (Evaluation::Danger, _) => RGBColor(232, 130, 120),
    }
}

/// A sequential colour map (light yellow to dark blue, viridis-like
/// endpoints), `t` in 0..=1.
pub fn sequential(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [253.0, 231.0, 37.0]),
        (0.25, [94.0, 201.0, 98.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [59.0, 82.0, 139.0]),
        (1.0, [68.0, 1.0, 84.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let i = STOPS
        .windows(2)
        .position(|w| t <= w[1].0)
        .unwrap_or(STOPS.len() - 2);
    let (t0, a) = STOPS[i];
    let (t1, b) = STOPS[i + 1];
    let u = (t - t0) / (t1 - t0);
    let mix = |k: usize| (a[k] + u * (b[k] - a[k])).round() as u8;
    RGBColor(mix(0), mix(1), mix(2))
}

/// Black or white, whichever reads better on `bg`.
pub fn text_on(bg: RGBColor) -> RGBColor {
    let luma = 0.299 * f64::from(bg.0) + 0.587 * f64::from(bg.1) + 0.114 * f64::from(bg.2);
    if luma > 140.0 {
        RGBColor(0, 0, 0)
    } else {
        RGBColor(255, 255, 255)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequential_map_hits_its_endpoints_and_clamps() {
        assert_eq!(sequential(0.0), RGBColor(253, 231, 37));
        assert_eq!(sequential(1.0), RGBColor(68, 1, 84));
        assert_eq!(sequential(-3.0), sequential(0.0));
        assert_eq!(sequential(f64::NAN), sequential(0.0));
    }

    #[test]
    fn dense_lines_are_thin() {
        let zigzag: Vec<(f64, f64)> = (0..200).map(|i| (i as f64, (i % 2) as f64)).collect();
        let ramp: Vec<(f64, f64)> = (0..2000).map(|i| (i as f64, i as f64)).collect();
        assert_eq!(line_width(&zigzag), 1);
        assert_eq!(line_width(&ramp), 2);
    }

    #[test]
    fn text_contrasts_with_background() {
        assert_eq!(text_on(sequential(0.0)), RGBColor(0, 0, 0));
        assert_eq!(text_on(sequential(1.0)), RGBColor(255, 255, 255));
    }
}
