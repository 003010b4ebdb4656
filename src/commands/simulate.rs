//! `surfvib simulate`: one run as fast as it goes, with a time series, the
//! acceleration profile along the string and a summary.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use surfvib_shared::outln;

use serde_json::json;
use surfvib_plant::model::spec::TopDrive;
use surfvib_plant::offline::{self, RunOptions, RunResult};
use surfvib_shared::config::Excitation;
use surfvib_shared::grade::Grade;
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn, rad_to_deg};

use crate::error::{CliError, CliResult};
use crate::input::{non_negative, positive, Overrides, Source};
use crate::output::{prepare_dir, print_json, write_csv, write_text, Progress};
use crate::plot;
use crate::summary::{intervals_text, run_json, vibrator_text};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub overrides: Overrides,
    /// Exciting force amplitude, kN.
    #[arg(long, value_name = "KN", allow_negative_numbers = true)]
    pub amplitude: Option<f64>,
    /// Exciting frequency, Hz.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Simulated time, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Statistics start after this time, s (default: 10 s, or a third of a
    /// shorter duration).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub settle: Option<f64>,
    /// Time-series sampling interval, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1e-3,
        allow_negative_numbers = true
    )]
    pub sample_interval: f64,
    /// Write timeseries.csv, profile.csv, summary.json and the pictures
    /// (timeseries.svg/.png, profile.svg/.png) here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write timeseries.csv's numbers in full (the shortest text that reads
    /// back to the same bits) instead of fixed decimals: for comparing runs
    /// bit for bit, e.g. against the FMU (`surfvib fmu`).
    #[arg(long, requires = "out")]
    pub full_precision: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Most time-series samples `simulate` keeps in memory.
const MAX_SAMPLES: f64 = 1e7;

pub fn run(args: Args) -> CliResult {
    let duration = crate::input::duration("--duration", args.duration)?;
    let settle = match args.settle {
        Some(s) => non_negative("--settle", s, "s")?,
        None => surfvib_plant::setup::settle_s(duration),
    };
    let sample_interval = positive("--sample-interval", args.sample_interval, "s")?;
    // The time series is kept in memory (the outputs and every probe's
    // reading per sample): refuse what would not fit rather than fail
    // allocating it.
    let samples = duration / sample_interval;
    if samples > MAX_SAMPLES {
        return Err(CliError::usage(format!(
            "--duration {duration} s at --sample-interval {} s is {samples:.3e} time-series samples; at most {MAX_SAMPLES:.0e} are kept: raise --sample-interval or shorten --duration",
            surfvib_shared::flags::shown(sample_interval)
        )));
    }
    if settle >= duration {
        return Err(CliError::usage(format!(
            "--settle {settle} s must be less than --duration {duration} s (statistics start after the settle time)"
        )));
    }
    let mut loaded = args.source.load()?;
    args.overrides.apply(&mut loaded.config)?;
    if let Some(a) = args.amplitude {
        if loaded.config.operation.excitation != Excitation::Force {
            return Err(CliError::usage(
                "--amplitude is a force amplitude (kN), but operation.excitation is \"displacement\"; \
                 set operation.displacement_amplitude_m in the config instead",
            ));
        }
        loaded.config.operation.amplitude_kn = non_negative("--amplitude", a, "kN")?;
    }
    if let Some(f) = args.frequency {
        loaded.config.operation.frequency_hz = non_negative("--frequency", f, "Hz")?;
    }
    let out = args.out.as_deref().map(prepare_dir).transpose()?;
    let (spec, mut model) = loaded.model()?;
    model.set_probes(&probe_depths(&spec));

    let opts = RunOptions {
        duration,
        settle,
        sample_interval: sample_interval.max(model.dt()),
    };
    let mut progress = Progress::new("simulate", duration);
    let started = Instant::now();
    let result = offline::run(&mut model, &opts, &mut |t| progress.update(t));
    let wall = started.elapsed().as_secs_f64();
    progress.finish();
    if let Some(d) = result.diverged {
        return Err(CliError::failed(d));
    }

    let mut summary = run_json(&result);
    let op = &loaded.config.operation;
    let extra = json!({
        "config": loaded.origin,
        "nominal_wob_kn": op.nominal_wob_kn,
        "amplitude_kn": op.amplitude_kn,
        "frequency_hz": op.frequency_hz,
        "duration_s": duration,
        "settle_s": settle,
        "nodes": model.nodes(),
        "dx_m": model.grid().h,
        "dt_s": model.dt(),
        "stability_limit_s": model.stability_limit(),
        "wall_time_s": wall,
        "realtime_factor": duration / wall.max(1e-9),
        "ns_per_node_step": wall * 1e9 / (result.steps as f64 * model.nodes() as f64),
    });
    merge(&mut summary, extra);

    if let Some(dir) = &out {
        write_outputs(dir, &spec, &result, args.full_precision)?;
        let setting = plot::sources::Setting {
            amplitude: match op.excitation {
                Excitation::Force => op.amplitude_kn,
                Excitation::Displacement => op.displacement_amplitude_m,
            },
            displacement: op.excitation == Excitation::Displacement,
            frequency_hz: op.frequency_hz,
        };
        plot::sources::simulate_pictures(dir, &spec, &result, setting)
            .map_err(|e| CliError::failed(format!("plotting into {}: {e}", dir.display())))?;
        write_text(
            &dir.join("summary.json"),
            &serde_json::to_string_pretty(&summary).expect("JSON serializes"),
        )?;
    }
    if args.json {
        print_json(&summary);
    } else {
        print_text(&summary, &result, out.as_deref());
    }
    Ok(ExitCode::SUCCESS)
}

fn merge(into: &mut serde_json::Value, from: serde_json::Value) {
    if let (Some(a), serde_json::Value::Object(b)) = (into.as_object_mut(), from) {
        a.extend(b);
    }
}

/// Where the time series probes the string: surface, kickoff and landing
/// (of a profile), the bit.
fn probe_depths(spec: &surfvib_plant::model::ModelSpec) -> Vec<f64> {
    let mut mds = vec![0.0];
    if let Some((kickoff, landing)) = spec.kickoff_landing {
        mds.extend([kickoff, landing]);
    }
    mds.push(spec.length());
    mds
}

/// `x` with `decimals` decimals, or in full (Rust's shortest round trip).
fn number(x: f64, decimals: usize, full: bool) -> String {
    if full {
        format!("{x}")
    } else {
        format!("{x:.decimals$}")
    }
}

fn write_outputs(
    dir: &std::path::Path,
    spec: &surfvib_plant::model::ModelSpec,
    r: &RunResult,
    full: bool,
) -> Result<(), CliError> {
    // Probe columns: displacement, velocity and acceleration at each probed MD.
    let first_probes = if r.series.probe_count > 0 && !r.series.samples.is_empty() {
        r.series.probes_at(0).to_vec()
    } else {
        Vec::new()
    };
    let (excitation_label, excitation_scale) = match spec.top_drive {
        TopDrive::Force => ("excitation_force_kn", 1e-3),
        TopDrive::Displacement => ("excitation_displacement_m", 1.0),
    };
    let mut header = format!(
        "time_s,wob_kn,rop_m_per_h,hook_load_kn,bit_depth_m,surface_accel_g,surface_velocity_m_per_s,{excitation_label},off_bottom"
    );
    for pr in &first_probes {
        let md = pr.md.round();
        header.push_str(&format!(",u_{md}m_m,v_{md}m_m_per_s,a_{md}m_g"));
    }
    write_csv(&dir.join("timeseries.csv"), &header, |w: &mut dyn Write| {
        for (i, o) in r.series.samples.iter().enumerate() {
            let n = |x: f64, decimals: usize| number(x, decimals, full);
            write!(
                w,
                "{},{},{},{},{},{},{},{},{}",
                n(o.time, 6),
                n(n_to_kn(o.wob), 4),
                n(m_per_s_to_m_per_h(o.rop), 4),
                n(n_to_kn(o.hook_load), 4),
                n(o.bit_depth, 6),
                n(m_per_s2_to_g(o.surface_acceleration), 5),
                n(o.surface_velocity, 6),
                n(o.excitation * excitation_scale, 6),
                u8::from(o.off_bottom)
            )?;
            if r.series.probe_count > 0 {
                for pr in r.series.probes_at(i) {
                    write!(
                        w,
                        ",{},{},{}",
                        n(pr.displacement, 7),
                        n(pr.velocity, 6),
                        n(m_per_s2_to_g(pr.acceleration), 5)
                    )?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    let p = &r.profile;
    write_csv(
        &dir.join("profile.csv"),
        "md_m,tvd_m,inc_deg,rms_window_peak_g,rms_overall_g,max_abs_g,grade",
        |w: &mut dyn Write| {
            for i in 0..p.md.len() {
                let pt = spec.trajectory.point(p.md[i]);
                let g = Grade::from_rms_g(m_per_s2_to_g(p.rms_window_peak[i]));
                writeln!(
                    w,
                    "{:.3},{:.3},{:.4},{:.5},{:.5},{:.5},{}",
                    p.md[i],
                    pt.tvd,
                    rad_to_deg(pt.inc),
                    m_per_s2_to_g(p.rms_window_peak[i]),
                    m_per_s2_to_g(p.rms_overall[i]),
                    m_per_s2_to_g(p.max_abs[i]),
                    g
                )?;
            }
            Ok(())
        },
    )
}

fn print_text(s: &serde_json::Value, r: &RunResult, out: Option<&std::path::Path>) {
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    outln!(
        "surfvib simulate: {} nodes, dt {:.3e} s, {} steps, {:.2} s wall, {:.0}x real time",
        s["nodes"],
        f("dt_s"),
        s["steps"],
        f("wall_time_s"),
        f("realtime_factor")
    );
    outln!(
        "  nominal WOB {:.1} kN, excitation {:.1} kN at {:.2} Hz; statistics over {:.1}..{:.1} s",
        f("nominal_wob_kn"),
        f("amplitude_kn"),
        f("frequency_hz"),
        f("settle_s"),
        f("duration_s")
    );
    outln!(
        "  WOB   mean {:7.2} kN   std {:6.2} kN   min {:7.2}  max {:7.2} kN",
        f("wob_mean_kn"),
        f("wob_std_kn"),
        f("wob_min_kn"),
        f("wob_max_kn")
    );
    outln!(
        "  ROP   mean {:7.2} m/h  drilled {:.3} m   off bottom {:.1}% of the time",
        f("rop_mean_m_per_h"),
        f("drilled_m"),
        100.0 * f("off_bottom_fraction")
    );
    outln!(
        "  wall friction mean {:7.2} kN   vibrator power into the string {:.1} W",
        f("wall_friction_mean_kn"),
        f("top_power_mean_w")
    );
    outln!(
        "  RMS   max {:.3} g   near bit {:.3} g   grade by depth: {}",
        f("rms_max_g"),
        f("rms_near_bit_g"),
        intervals_text(r)
    );
    if let Some(line) = vibrator_text(r) {
        outln!("  vibrator: {line}");
    }
    if let Some(dir) = out {
        outln!(
            "  wrote {}/timeseries.csv, profile.csv, summary.json, timeseries.svg/.png, profile.svg/.png",
            dir.display()
        );
    }
}
