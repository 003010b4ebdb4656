//! The pictures of a run: from an offline `simulate` result, or from a
//! `run` recording (what the rig saw, the ground truth and the commands).

use std::path::{Path, PathBuf};

use surfvib_plant::model::ModelSpec;
use surfvib_plant::offline::RunResult;
use surfvib_plant::recording::RunSeries;
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};

use super::scale::running_mean;
use super::{depth_profile, stacked_panels, DepthProfile, Line, Panel, PlotResult, ProfileLine};

/// File stems of the two run pictures.
pub const TIMESERIES_STEM: &str = "timeseries";
pub const PROFILE_STEM: &str = "profile";

/// What was commanded in an offline run: held for the whole run.
#[derive(Debug, Clone, Copy)]
pub struct Setting {
    /// Force amplitude, kN (or displacement amplitude, m, when `displacement`).
    pub amplitude: f64,
    pub displacement: bool,
    pub frequency_hz: f64,
}

fn line(label: &str, points: Vec<(f64, f64)>) -> Line {
    Line {
        label: label.to_string(),
        points,
        step: false,
    }
}

fn panel(y_label: &str, lines: Vec<Line>) -> Panel {
    Panel {
        y_label: y_label.to_string(),
        lines,
        compact: false,
    }
}

fn compact(y_label: &str, lines: Vec<Line>) -> Panel {
    Panel {
        compact: true,
        ..panel(y_label, lines)
    }
}

/// The series and its running mean over `window_s` (the oscillation at the
/// vibrator frequency hides the trend otherwise).
fn with_mean(label: &str, points: Vec<(f64, f64)>, window_s: f64) -> Vec<Line> {
    let dt = match points.as_slice() {
        [a, b, ..] => (b.0 - a.0).max(1e-9),
        _ => 1.0,
    };
    let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
    let mean = running_mean(&ys, (window_s / dt).round() as usize);
    let mean_points = points.iter().zip(mean).map(|(p, m)| (p.0, m)).collect();
    vec![
        line(label, points),
        line(&format!("{window_s} s trailing mean"), mean_points),
    ]
}

/// `simulate --out`: the time series and the acceleration profile.
pub fn simulate_pictures(
    dir: &Path,
    spec: &ModelSpec,
    r: &RunResult,
    s: Setting,
) -> PlotResult<Vec<PathBuf>> {
    let series = |f: &dyn Fn(&surfvib_plant::model::Outputs) -> f64| -> Vec<(f64, f64)> {
        r.series.samples.iter().map(|o| (o.time, f(o))).collect()
    };
    let t_end = r.series.samples.last().map_or(0.0, |o| o.time);
    let held = |v: f64| vec![(0.0, v), (t_end, v)];
    let (amp_label, amp_line) = if s.displacement {
        ("amplitude (m)", "displacement amplitude")
    } else {
        ("amplitude (kN)", "force amplitude")
    };
    let panels = vec![
        panel(
            "WOB (kN)",
            with_mean("WOB at the bit", series(&|o| n_to_kn(o.wob)), 1.0),
        ),
        panel(
            "ROP (m/h)",
            with_mean("ROP", series(&|o| m_per_s_to_m_per_h(o.rop)), 1.0),
        ),
        panel(
            "hook load (kN)",
            with_mean("hook load", series(&|o| n_to_kn(o.hook_load)), 1.0),
        ),
        compact(amp_label, vec![line(amp_line, held(s.amplitude))]),
        compact(
            "frequency (Hz)",
            vec![line("frequency", held(s.frequency_hz))],
        ),
    ];
    let setting = setting_text(s);
    let p = &r.profile;
    let g = |v: &[f64]| -> Vec<(f64, f64)> {
        p.md.iter()
            .zip(v)
            .map(|(&md, &a)| (md, m_per_s2_to_g(a)))
            .collect()
    };
    let profile = DepthProfile {
        title: format!("Axial acceleration along the string after the settle time, {setting}"),
        lines: vec![
            ProfileLine {
                label: "peak |a|".into(),
                points: g(&p.max_abs),
                markers: false,
            },
            ProfileLine {
                label: "largest running RMS (graded)".into(),
                points: g(&p.rms_window_peak),
                markers: false,
            },
            ProfileLine {
                label: "RMS over the statistics period".into(),
                points: g(&p.rms_overall),
                markers: false,
            },
        ],
        kickoff_landing: spec.kickoff_landing,
        bit_md_m: spec.length(),
    };
    timeseries_and_profile(
        dir,
        &format!("Offline run, {setting}"),
        "time (s)",
        &panels,
        Some(&profile),
    )
}

fn setting_text(s: Setting) -> String {
    if s.displacement {
        format!("{} m at {} Hz", s.amplitude, s.frequency_hz)
    } else {
        format!("{} kN at {} Hz", s.amplitude, s.frequency_hz)
    }
}

/// `run`: the pictures from a recording's [`RunSeries`]. The recording
/// holds the running RMS as the largest per section (and where the
/// string's largest is), not per node, so the profile is drawn at that
/// resolution.
pub fn recording_pictures(
    dir: &Path,
    run: &RunSeries,
    spec: Option<&ModelSpec>,
) -> PlotResult<Vec<PathBuf>> {
    if run.samples == 0 {
        return Err(super::PlotError("the recording holds no samples".into()));
    }
    let t_end = run.t_end;
    let tick_s = run.tick_s.unwrap_or(0.0);
    let mut amp_cmd = Vec::new();
    let mut freq_cmd = Vec::new();
    for &(answers, on, amplitude_kn, frequency_hz) in &run.commands {
        // A command takes effect after the sample it answers.
        let t = answers as f64 * tick_s;
        if t > t_end {
            continue;
        }
        amp_cmd.push((t, if on { amplitude_kn } else { 0.0 }));
        freq_cmd.push((t, if on { frequency_hz } else { f64::NAN }));
    }
    if let (Some(&(_, a)), Some(&(_, f))) = (amp_cmd.last(), freq_cmd.last()) {
        amp_cmd.push((t_end, a));
        freq_cmd.push((t_end, f));
    }
    let step = |label: &str, points| Line {
        label: label.to_string(),
        points,
        step: true,
    };
    let panels = vec![
        panel(
            "WOB (kN)",
            vec![
                line("true WOB", run.wob_true.points()),
                line("WOB via telemetry", run.wob_telemetry.points()),
            ],
        ),
        panel("ROP (m/h)", vec![line("true ROP", run.rop.points())]),
        panel(
            "hook load (kN)",
            vec![
                line("hook load", run.hook.points()),
                line("1 s trailing mean", run.hook_mean.points()),
            ],
        ),
        compact(
            "amplitude (kN)",
            vec![
                // Applied first, so the commanded staircase draws over it.
                line("applied (rate-limited)", run.amplitude_applied.points()),
                step("commanded", amp_cmd),
            ],
        ),
        compact(
            "frequency (Hz)",
            vec![
                line("applied (rate-limited)", run.frequency_applied.points()),
                step("commanded", freq_cmd),
            ],
        ),
    ];
    let profile = (run.truths > 0).then(|| run_profile(run, spec));
    timeseries_and_profile(
        dir,
        "Run: what the rig saw, the ground truth and the commands",
        "simulated time (s)",
        &panels,
        profile.as_ref(),
    )
}

/// Draws the time series `panels` and, when there is one, the depth
/// `profile` (on a thread of its own beside the time series); every path.
fn timeseries_and_profile(
    dir: &Path,
    title: &str,
    x_label: &str,
    panels: &[Panel],
    profile: Option<&DepthProfile>,
) -> PlotResult<Vec<PathBuf>> {
    let (timeseries, profile) = std::thread::scope(|s| {
        let profile = profile.map(|p| s.spawn(|| depth_profile(dir, PROFILE_STEM, p)));
        let timeseries = stacked_panels(dir, TIMESERIES_STEM, title, x_label, panels);
        (timeseries, profile.map(super::joined))
    });
    let mut out = timeseries?;
    if let Some(profile) = profile {
        out.extend(profile?);
    }
    Ok(out)
}

/// The run's largest running RMS along the string: per section, and where
/// the string's largest was.
fn run_profile(run: &RunSeries, spec: Option<&ModelSpec>) -> DepthProfile {
    let bit = run.bit_md_m;
    let kickoff_landing = spec.and_then(|s| s.kickoff_landing);
    let bounds = match kickoff_landing {
        Some((k, l)) => [0.0, k, l, bit],
        None => [0.0, bit / 3.0, 2.0 * bit / 3.0, bit],
    };
    let mut steps = Vec::new();
    for i in 0..3 {
        steps.push((bounds[i], run.section_peak[i]));
        steps.push((bounds[i + 1], run.section_peak[i]));
    }
    let where_peak = run.where_peak.clone();
    let section_names = if kickoff_landing.is_some() {
        "vertical, build, lateral"
    } else {
        "upper, middle, lower third"
    };
    DepthProfile {
        title: "Run: largest running RMS along the string (ground truth)".into(),
        lines: vec![
            ProfileLine {
                label: format!("largest per section over the run ({section_names})"),
                points: steps,
                markers: false,
            },
            ProfileLine {
                label: format!(
                    "string's largest, where it was (every {} s)",
                    run.peak_step_s
                ),
                points: where_peak,
                markers: true,
            },
        ],
        kickoff_landing,
        bit_md_m: bit,
    }
}
