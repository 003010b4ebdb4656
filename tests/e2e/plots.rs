//! The pictures `simulate --out` and `sweep --out` write: both an SVG that
//! names its axes (with units) and a PNG of the same size, for each figure.
//! Runs the real binary on a coarse grid (`--dx 20`) for a few seconds of
//! simulated time.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `surfvib ARGS --duration 3 --dx 20 --out OUT`: short and coarse.
fn surfvib(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfvib"))
        .args(args)
        .args(["--duration", "3", "--dx", "20", "--out"])
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("start the surfvib binary")
}

fn succeed(args: &[&str], out: &Path) -> String {
    let out = surfvib(args, out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "surfvib {args:?}: {:?}\n{stderr}",
        out.status
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A fresh directory for one test; removed again by the test on success.
fn scratch(name: &str) -> PathBuf {
    crate::support::scratch_path(&format!("plots-{name}"))
}

/// `DIR/STEM.svg` is a whole SVG document holding every text in `labels`;
/// `DIR/STEM.png` starts with the PNG signature and an IHDR of the SVG's size.
fn assert_picture(dir: &Path, stem: &str, labels: &[&str]) {
    let svg_path = dir.join(format!("{stem}.svg"));
    let svg = std::fs::read_to_string(&svg_path)
        .unwrap_or_else(|e| panic!("{}: {e}", svg_path.display()));
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{} is not a whole SVG document",
        svg_path.display()
    );
    for l in labels {
        assert!(
            svg.contains(l),
            "{} lacks the text {l:?}",
            svg_path.display()
        );
    }
    let png_path = dir.join(format!("{stem}.png"));
    let png = std::fs::read(&png_path).unwrap_or_else(|e| panic!("{}: {e}", png_path.display()));
    assert!(
        png.len() > 1000,
        "{} is {} bytes",
        png_path.display(),
        png.len()
    );
    assert_eq!(
        &png[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} signature",
        png_path.display()
    );
    assert_eq!(&png[12..16], b"IHDR", "{} first chunk", png_path.display());
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert!(
        svg.contains(&format!("width=\"{w}\"")) && svg.contains(&format!("height=\"{h}\"")),
        "{} is {w}x{h}, not the SVG's size",
        png_path.display()
    );
}

#[test]
fn simulate_out_draws_the_time_series_and_the_depth_profile() {
    let dir = scratch("simulate");
    let stdout = succeed(
        &["simulate", "--amplitude", "20", "--frequency", "10"],
        &dir,
    );
    assert!(stdout.contains("timeseries.svg"), "{stdout}");
    assert_picture(
        &dir,
        "timeseries",
        &[
            "WOB (kN)",
            "ROP (m/h)",
            "hook load (kN)",
            "amplitude (kN)",
            "frequency (Hz)",
            "time (s)",
            "20 kN at 10 Hz",
        ],
    );
    assert_picture(
        &dir,
        "profile",
        &[
            "measured depth (m)",
            "axial acceleration (g)",
            "kickoff 1290 m",
            "landing 2190 m",
            "grade 0 safe",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_out_draws_the_grade_map_and_the_wob_map() {
    let dir = scratch("sweep");
    succeed(
        &["sweep", "--amplitudes", "10,20", "--frequencies", "5,10"],
        &dir,
    );
    assert_picture(
        &dir,
        "grade_by_depth",
        &[
            "amplitude 10 kN",
            "amplitude 20 kN",
            "frequency (Hz)",
            "measured depth (m)",
            "0 safe",
        ],
    );
    assert_picture(
        &dir,
        "wob",
        &[
            "mean WOB (kN)",
            "amplitude (kN)",
            "frequency (Hz)",
            "no vibration",
        ],
    );
    let cases = std::fs::read_to_string(dir.join("cases.csv")).unwrap();
    assert_eq!(
        cases.lines().count(),
        1 + 1 + 2 * 2,
        "header, baseline, 4 cases:\n{cases}"
    );
    let intervals = std::fs::read_to_string(dir.join("grade_intervals.csv")).unwrap();
    assert!(
        intervals.starts_with("amplitude_kn,frequency_hz,from_m,to_m,grade\n0,0,0.00,"),
        "{intervals}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_out_that_cannot_be_created_fails_before_any_case_runs() {
    let dir = scratch("sweep-bad-out");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let bad = file.join("out");
    let out = surfvib(&["sweep", "--amplitudes", "10", "--frequencies", "5"], &bad);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--out") && stderr.contains("a-file"),
        "{stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "no table printed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
