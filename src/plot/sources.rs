//! The pictures of a run: from an offline `simulate` result, or from a
//! `run` recording (what the rig saw, the ground truth and the commands).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use surfvib_plant::model::ModelSpec;
use surfvib_plant::offline::RunResult;
use surfvib_plant::recording::Recording;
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
    let mut out = stacked_panels(
        dir,
        TIMESERIES_STEM,
        &format!("Offline run, {setting}"),
        "time (s)",
        &panels,
    )?;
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
    out.extend(depth_profile(dir, PROFILE_STEM, &profile)?);
    Ok(out)
}

fn setting_text(s: Setting) -> String {
    if s.displacement {
        format!("{} m at {} Hz", s.amplitude, s.frequency_hz)
    } else {
        format!("{} kN at {} Hz", s.amplitude, s.frequency_hz)
    }
}

/// `run`: the pictures from a recording. The recording holds the running
/// RMS as the largest per section (and where the string's largest is), not
/// per node, so the profile is drawn at that resolution.
pub fn recording_pictures(
    dir: &Path,
    rec: &Recording,
    spec: Option<&ModelSpec>,
) -> PlotResult<Vec<PathBuf>> {
    let samples: Vec<_> = rec.samples().collect();
    let truths: Vec<_> = rec.truths().collect();
    if samples.is_empty() {
        return Err(super::PlotError("the recording holds no samples".into()));
    }
    let time_of: HashMap<u64, f64> = samples.iter().map(|s| (s.tick, s.sim_time_s)).collect();
    let t_end = samples.last().map_or(0.0, |s| s.sim_time_s);
    let mut amp_cmd = Vec::new();
    let mut freq_cmd = Vec::new();
    for c in rec.commands() {
        // A command takes effect after the sample it answers.
        let Some(&t) = time_of.get(&c.answers_tick) else {
            continue;
        };
        let on = c.enable != 0;
        amp_cmd.push((t, if on { n_to_kn(c.amplitude_n) } else { 0.0 }));
        freq_cmd.push((t, if on { c.frequency_hz } else { f64::NAN }));
    }
    if let (Some(&(_, a)), Some(&(_, f))) = (amp_cmd.last(), freq_cmd.last()) {
        amp_cmd.push((t_end, a));
        freq_cmd.push((t_end, f));
    }
    let s = |f: &dyn Fn(&surfvib_shared::wire::PlantSample) -> f64| -> Vec<(f64, f64)> {
        samples.iter().map(|x| (x.sim_time_s, f(x))).collect()
    };
    let g = |f: &dyn Fn(&surfvib_shared::wire::GroundTruth) -> f64| -> Vec<(f64, f64)> {
        truths.iter().map(|x| (x.sim_time_s, f(x))).collect()
    };
    let step = |label: &str, points| Line {
        label: label.to_string(),
        points,
        step: true,
    };
    let panels = vec![
        panel(
            "WOB (kN)",
            vec![
                line("true WOB", g(&|x| n_to_kn(x.wob_n))),
                line("WOB via telemetry", s(&|x| n_to_kn(x.wob_n))),
            ],
        ),
        panel(
            "ROP (m/h)",
            vec![line("true ROP", g(&|x| m_per_s_to_m_per_h(x.rop_m_s)))],
        ),
        panel(
            "hook load (kN)",
            with_mean("hook load", s(&|x| n_to_kn(x.hook_load_n)), 1.0),
        ),
        compact(
            "amplitude (kN)",
            vec![
                // Applied first, so the commanded staircase draws over it.
                line(
                    "applied (rate-limited)",
                    s(&|x| n_to_kn(x.applied_amplitude_n)),
                ),
                step("commanded", amp_cmd),
            ],
        ),
        compact(
            "frequency (Hz)",
            vec![
                line("applied (rate-limited)", s(&|x| x.applied_frequency_hz)),
                step("commanded", freq_cmd),
            ],
        ),
    ];
    let mut out = stacked_panels(
        dir,
        TIMESERIES_STEM,
        "Run: what the rig saw, the ground truth and the commands",
        "simulated time (s)",
        &panels,
    )?;
    if truths.is_empty() {
        return Ok(out);
    }
    let bit = truths.last().map_or(0.0, |t| t.bit_depth_m);
    let kickoff_landing = spec.and_then(|s| s.kickoff_landing);
    let bounds = match kickoff_landing {
        Some((k, l)) => [0.0, k, l, bit],
        None => [0.0, bit / 3.0, 2.0 * bit / 3.0, bit],
    };
    let mut section_peak = [0.0f64; 3];
    for t in &truths {
        for (p, v) in section_peak.iter_mut().zip(t.section_rms_max_m_s2) {
            if v.is_finite() {
                *p = p.max(m_per_s2_to_g(v));
            }
        }
    }
    let mut steps = Vec::new();
    for i in 0..3 {
        steps.push((bounds[i], section_peak[i]));
        steps.push((bounds[i + 1], section_peak[i]));
    }
    // One marker per 0.1 s of sim time is plenty to show where the peak sits.
    let every = (truths.len() / (10.0 * t_end.max(0.1)) as usize).max(1);
    let where_peak: Vec<(f64, f64)> = truths
        .iter()
        .step_by(every)
        .map(|t| (t.rms_max_md_m, m_per_s2_to_g(t.rms_max_m_s2)))
        .collect();
    let section_names = if kickoff_landing.is_some() {
        "vertical, build, lateral"
    } else {
        "upper, middle, lower third"
    };
    let profile = DepthProfile {
        title: "Run: largest running RMS along the string (ground truth)".into(),
        lines: vec![
            ProfileLine {
                label: format!("largest per section over the run ({section_names})"),
                points: steps,
                markers: false,
            },
            ProfileLine {
                label: "string's largest, where it was (every 0.1 s)".into(),
                points: where_peak,
                markers: true,
            },
        ],
        kickoff_landing,
        bit_md_m: bit,
    };
    out.extend(depth_profile(dir, PROFILE_STEM, &profile)?);
    Ok(out)
}
