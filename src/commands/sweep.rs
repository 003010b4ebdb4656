//! `surfvib sweep`: amplitude x frequency cases in parallel, reported as the
//! paper's Table 2 (grade by depth interval) and a mean WOB/ROP table.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use surfvib_shared::{out, outln};

use serde_json::{json, Value};
use surfvib_plant::offline::{self, RunOptions, RunResult};
use surfvib_shared::units::{m_per_s_to_m_per_h, n_to_kn};
use surfvib_shared::vibrator::wave_load_force_cap;

use crate::error::{CliError, CliResult};
use crate::input::{non_negative, positive, Overrides, Source};
use crate::output::{prepare_dir, print_json, write_csv};
use crate::parallel;
use crate::plot;
use crate::summary::{intervals_text, run_json};
use surfvib_plant::model::vibrator::VibratorSpec;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub overrides: Overrides,
    /// Exciting force amplitudes, kN, comma-separated.
    #[arg(
        long,
        value_name = "KN,...",
        value_delimiter = ',',
        required = true,
        allow_negative_numbers = true
    )]
    pub amplitudes: Vec<f64>,
    /// Exciting frequencies, Hz, comma-separated.
    #[arg(
        long,
        value_name = "HZ,...",
        value_delimiter = ',',
        required = true,
        allow_negative_numbers = true
    )]
    pub frequencies: Vec<f64>,
    /// Simulated time per case, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Statistics start after this time, s (default: a third of the duration, at most 10 s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub settle: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub jobs: usize,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Write cases.csv, grade_intervals.csv and the pictures
    /// (grade_by_depth.svg/.png, wob.svg/.png) here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// One case of a sweep: amplitude (kN) and frequency (Hz); amplitude 0 is the
/// baseline without vibration.
#[derive(Debug, Clone, Copy)]
struct Case {
    amplitude_kn: f64,
    frequency_hz: f64,
}

pub fn run(args: Args) -> CliResult {
    let duration = crate::input::duration("--duration", args.duration)?;
    let settle = match args.settle {
        Some(s) => non_negative("--settle", s, "s")?,
        None => surfvib_plant::setup::settle_s(duration),
    };
    if settle >= duration {
        return Err(CliError::usage(format!(
            "--settle {settle} s must be less than --duration {duration} s"
        )));
    }
    for &a in &args.amplitudes {
        non_negative("--amplitudes", a, "kN")?;
    }
    for &f in &args.frequencies {
        positive("--frequencies", f, "Hz")?;
    }
    let mut loaded = args.source.load()?;
    args.overrides.apply(&mut loaded.config)?;
    loaded.config.operation.amplitude_kn = 0.0;
    // Validate once up front so a bad config fails before any thread starts.
    let (spec, probe) = loaded.model()?;
    let (nodes, dt) = (probe.nodes(), probe.dt());
    let out = args.out.as_deref().map(prepare_dir).transpose()?;

    let mut cases = vec![Case {
        amplitude_kn: 0.0,
        frequency_hz: 0.0,
    }];
    for &a in args.amplitudes.iter().filter(|&&a| a > 0.0) {
        for &f in &args.frequencies {
            cases.push(Case {
                amplitude_kn: a,
                frequency_hz: f,
            });
        }
    }
    let opts = RunOptions {
        duration,
        settle,
        sample_interval: 0.0,
    };
    let started = Instant::now();
    let results: Vec<Result<RunResult, CliError>> = parallel::map(&cases, args.jobs, |c| {
        let mut l = loaded.config.clone();
        l.operation.amplitude_kn = c.amplitude_kn;
        l.operation.frequency_hz = c.frequency_hz;
        let case_loaded = loaded.with_config(l);
        let (_, mut model) = case_loaded.model()?;
        let r = offline::run(&mut model, &opts, &mut |_| {});
        match r.diverged {
            Some(d) => Err(CliError::failed(format!(
                "{} kN at {} Hz: {d}",
                c.amplitude_kn, c.frequency_hz
            ))),
            None => Ok(r),
        }
    });
    let wall = started.elapsed().as_secs_f64();
    let results: Vec<RunResult> = results.into_iter().collect::<Result<_, _>>()?;
    let written = match &out {
        Some(dir) => write_outputs(
            dir,
            &cases,
            &results,
            &args.amplitudes,
            &args.frequencies,
            spec.length(),
        )?,
        None => Vec::new(),
    };

    if args.json {
        let rows: Vec<Value> = cases
            .iter()
            .zip(&results)
            .map(|(c, r)| {
                let mut v = run_json(r);
                v["amplitude_kn"] = json!(c.amplitude_kn);
                v["frequency_hz"] = json!(c.frequency_hz);
                v
            })
            .collect();
        print_json(&json!({
            "config": loaded.origin,
            "nominal_wob_kn": loaded.config.operation.nominal_wob_kn,
            "duration_s": duration,
            "settle_s": settle,
            "nodes": nodes,
            "dt_s": dt,
            "wall_time_s": wall,
            "cases": rows,
        }));
    } else {
        print_tables(
            &cases,
            &results,
            &args.amplitudes,
            &args.frequencies,
            probe.top_impedance(),
        );
        outln!(
            "{} cases, {nodes} nodes, dt {dt:.3e} s, {duration} s each (statistics after {settle:.2} s), {wall:.1} s wall",
            cases.len()
        );
        if let Some(dir) = &out {
            outln!("wrote {}/{}", dir.display(), written.join(", "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The result of `(a, f)`; every amplitude x frequency was run.
fn result_of<'a>(cases: &[Case], results: &'a [RunResult], a: f64, f: f64) -> &'a RunResult {
    let i = cases
        .iter()
        .position(|c| c.amplitude_kn == a && c.frequency_hz == f)
        .expect("every amplitude x frequency was run");
    &results[i]
}

fn write_outputs(
    dir: &Path,
    cases: &[Case],
    results: &[RunResult],
    amps: &[f64],
    freqs: &[f64],
    bit_md_m: f64,
) -> Result<Vec<&'static str>, CliError> {
    write_csv(
        &dir.join("cases.csv"),
        "amplitude_kn,frequency_hz,wob_mean_kn,rop_mean_m_per_h,hook_load_mean_kn,rms_max_g,max_grade,envelope_bound_fraction,envelope_limited_by,peak_stroke_m",
        |w: &mut dyn Write| {
            for (c, r) in cases.iter().zip(results) {
                let max_grade = r.profile.grades().into_iter().max().map_or(0, |g| g.number());
                // Empty envelope columns for an ideal force source.
                let envelope = match r.vibrator {
                    Some((_, sat)) => format!(
                        "{:.5},{},{:.6}",
                        bound_fraction(r),
                        sat.longest_binding().unwrap_or(""),
                        sat.peak_stroke
                    ),
                    None => ",,".to_string(),
                };
                writeln!(
                    w,
                    "{},{},{:.4},{:.4},{:.4},{:.5},{max_grade},{envelope}",
                    c.amplitude_kn,
                    c.frequency_hz,
                    n_to_kn(r.stats.wob_mean),
                    m_per_s_to_m_per_h(r.stats.rop_mean),
                    n_to_kn(r.stats.hook_load_mean),
                    r.profile.rms_max_g()
                )?;
            }
            Ok(())
        },
    )?;
    write_csv(
        &dir.join("grade_intervals.csv"),
        "amplitude_kn,frequency_hz,from_m,to_m,grade",
        |w: &mut dyn Write| {
            for (c, r) in cases.iter().zip(results) {
                for (from, to, g) in r.profile.grade_intervals() {
                    writeln!(
                        w,
                        "{},{},{from:.2},{to:.2},{g}",
                        c.amplitude_kn, c.frequency_hz
                    )?;
                }
            }
            Ok(())
        },
    )?;
    let amps: Vec<f64> = amps.iter().copied().filter(|&a| a > 0.0).collect();
    let fail =
        |e: plot::PlotError| CliError::failed(format!("plotting into {}: {e}", dir.display()));
    let mut written = vec!["cases.csv", "grade_intervals.csv"];
    if amps.is_empty() {
        // Only the baseline ran: nothing to draw against amplitude.
        return Ok(written);
    }
    let panels: Vec<plot::GradePanel> = amps
        .iter()
        .map(|&a| plot::GradePanel {
            amplitude_kn: a,
            columns: freqs
                .iter()
                .map(|&f| plot::GradeColumn {
                    frequency_hz: f,
                    intervals: result_of(cases, results, a, f).profile.grade_intervals(),
                })
                .collect(),
        })
        .collect();
    plot::grade_map(
        dir,
        "grade_by_depth",
        "Vibration grade by depth (largest 1 s running RMS)",
        &panels,
        bit_md_m,
    )
    .map_err(fail)?;
    let base = n_to_kn(results[0].stats.wob_mean);
    let grid = plot::ValueGrid {
        title: format!("Mean WOB after the settle time (no vibration: {base:.1} kN)"),
        x_label: "frequency (Hz)".into(),
        y_label: "amplitude (kN)".into(),
        xs: freqs.to_vec(),
        ys: amps.clone(),
        values: amps
            .iter()
            .map(|&a| {
                freqs
                    .iter()
                    .map(|&f| n_to_kn(result_of(cases, results, a, f).stats.wob_mean))
                    .collect()
            })
            .collect(),
        value_label: "mean WOB (kN)".into(),
        notes: Vec::new(),
        outlined: Vec::new(),
    };
    plot::value_map(dir, "wob", &grid).map_err(fail)?;
    written.extend(["grade_by_depth.svg/.png", "wob.svg/.png"]);
    if let Some((spec, _)) = results[0].vibrator {
        let region = envelope_figure(cases, results, &amps, freqs, &spec, &grid);
        plot::value_maps(dir, "envelope", &region).map_err(fail)?;
        written.push("envelope.svg/.png");
    }
    Ok(written)
}

/// Cells where the envelope cut the force for more than this fraction of
/// the statistics time are drawn as outside the feasible region.
pub const OUTSIDE_FRACTION: f64 = 0.01;

/// Fraction of the statistics time the envelope cut the force (0 for an
/// ideal force source).
fn bound_fraction(r: &RunResult) -> f64 {
    r.vibrator
        .map_or(0.0, |(_, sat)| sat.any_fraction(r.stats.time))
}

/// The feasible amplitude x frequency region: mean WOB and largest running
/// RMS over the cases, with the cells where the envelope bound outlined
/// and labelled with the limit and its share of the time.
fn envelope_figure(
    cases: &[Case],
    results: &[RunResult],
    amps: &[f64],
    freqs: &[f64],
    spec: &VibratorSpec,
    wob: &plot::ValueGrid,
) -> plot::ValueGrids {
    let cell = |a: f64, f: f64| result_of(cases, results, a, f);
    let per_cell = |g: &dyn Fn(&RunResult) -> String| -> Vec<Vec<String>> {
        amps.iter()
            .map(|&a| freqs.iter().map(|&f| g(cell(a, f))).collect())
            .collect()
    };
    let notes = per_cell(
        &|r| match r.vibrator.and_then(|(_, sat)| sat.longest_binding()) {
            Some(name) => format!("{name} {:.0}%", 100.0 * bound_fraction(r)),
            None => String::new(),
        },
    );
    let outlined: Vec<Vec<bool>> = amps
        .iter()
        .map(|&a| {
            freqs
                .iter()
                .map(|&f| bound_fraction(cell(a, f)) > OUTSIDE_FRACTION)
                .collect()
        })
        .collect();
    let wob = plot::ValueGrid {
        title: "mean WOB (kN)".into(),
        notes: notes.clone(),
        outlined: outlined.clone(),
        ..wob.clone()
    };
    let rms = plot::ValueGrid {
        title: "largest 1 s running RMS along the string (g)".into(),
        values: amps
            .iter()
            .map(|&a| {
                freqs
                    .iter()
                    .map(|&f| cell(a, f).profile.rms_max_g())
                    .collect()
            })
            .collect(),
        value_label: "RMS (g)".into(),
        notes,
        outlined,
        ..wob.clone()
    };
    plot::ValueGrids {
        title: format!(
            "Vibrator envelope (stroke {:.0} mm, piston {:.2} m/s, {:.0} kN, {:.0} kW): red cells cut the force > {:.0}% of the time",
            spec.stroke * 1e3,
            spec.max_speed,
            n_to_kn(spec.max_force),
            spec.max_power * 1e-3,
            100.0 * OUTSIDE_FRACTION
        ),
        grids: vec![wob, rms],
    }
}

fn print_tables(
    cases: &[Case],
    results: &[RunResult],
    amps: &[f64],
    freqs: &[f64],
    impedance: f64,
) {
    outln!("Vibration grade by depth interval (m), from the largest 1 s running RMS (paper's Table 2):");
    for (c, r) in cases.iter().zip(results) {
        let label = if c.amplitude_kn == 0.0 {
            "no vibration     ".to_string()
        } else {
            format!("{:5.1} kN {:6.2} Hz", c.amplitude_kn, c.frequency_hz)
        };
        outln!("  {label}  {}", intervals_text(r));
    }
    outln!();
    outln!("Mean WOB (kN) / mean ROP (m/h) after the settle time:");
    out!("  {:>9}", "kN \\ Hz");
    for f in freqs {
        out!(" {f:>15.2}");
    }
    outln!();
    let base = &results[0];
    outln!(
        "  {:>9} {:>15}",
        "none",
        format!(
            "{:.1} / {:.2}",
            n_to_kn(base.stats.wob_mean),
            m_per_s_to_m_per_h(base.stats.rop_mean)
        )
    );
    for &a in amps.iter().filter(|&&a| a > 0.0) {
        out!("  {a:>9.1}");
        for &f in freqs {
            let s = &result_of(cases, results, a, f).stats;
            out!(
                " {:>15}",
                format!(
                    "{:.1} / {:.2}",
                    n_to_kn(s.wob_mean),
                    m_per_s_to_m_per_h(s.rop_mean)
                )
            );
        }
        outln!();
    }
    if let Some((spec, _)) = base.vibrator {
        print_envelope_table(cases, results, amps, freqs, &spec, impedance);
    }
}

/// Where the envelope bound: per case the share of the statistics time it
/// cut the force and the limit that cut it longest, beside the wave-load
/// estimate of the largest force at each frequency.
fn print_envelope_table(
    cases: &[Case],
    results: &[RunResult],
    amps: &[f64],
    freqs: &[f64],
    spec: &VibratorSpec,
    impedance: f64,
) {
    outln!();
    outln!(
        "Vibrator envelope (stroke {:.1} mm, piston speed {:.2} m/s, force {:.1} kN, power {:.1} kW): % of the time it cut the force (limit), after the settle time:",
        spec.stroke * 1e3,
        spec.max_speed,
        n_to_kn(spec.max_force),
        spec.max_power * 1e-3
    );
    out!("  {:>9}", "kN \\ Hz");
    for f in freqs {
        out!(" {f:>15.2}");
    }
    outln!();
    out!("  {:>9}", "est. cap");
    for &f in freqs {
        let cap = wave_load_force_cap(
            spec.stroke,
            spec.max_speed,
            spec.max_force,
            spec.max_power,
            impedance,
            f,
        );
        out!(" {:>15}", format!("{:.1} kN", n_to_kn(cap)));
    }
    outln!();
    for &a in amps.iter().filter(|&&a| a > 0.0) {
        out!("  {a:>9.1}");
        for &f in freqs {
            let r = result_of(cases, results, a, f);
            let text = r
                .vibrator
                .map_or("-".to_string(), |(_, sat)| sat.describe(r.stats.time));
            out!(" {text:>15}");
        }
        outln!();
    }
    outln!(
        "  (est. cap: min(F_max, Z omega X_max, Z v_max, sqrt(P_max Z)) on a wave load, Z = {:.1} kN s/m; standing waves move the real boundary)",
        n_to_kn(impedance)
    );
}
