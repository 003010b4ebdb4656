//! `surfvib sweep`: amplitude x frequency cases in parallel, reported as the
//! paper's Table 2 (grade by depth interval) and a mean WOB/ROP table.

use std::process::ExitCode;
use std::time::Instant;

use serde_json::{json, Value};
use surfvib_plant::offline::{self, RunOptions, RunResult};
use surfvib_shared::units::{m_per_s_to_m_per_h, n_to_kn};

use crate::error::{CliError, CliResult};
use crate::input::{non_negative, positive, Overrides, Source};
use crate::output::print_json;
use crate::parallel;
use crate::summary::{intervals_text, run_json};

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
}

/// One case of a sweep: amplitude (kN) and frequency (Hz); amplitude 0 is the
/// baseline without vibration.
#[derive(Debug, Clone, Copy)]
struct Case {
    amplitude_kn: f64,
    frequency_hz: f64,
}

pub fn run(args: Args) -> CliResult {
    let duration = positive("--duration", args.duration, "s")?;
    let settle = match args.settle {
        Some(s) => non_negative("--settle", s, "s")?,
        None => (duration / 3.0).min(10.0),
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
    let (_, probe) = loaded.model()?;
    let (nodes, dt) = (probe.nodes(), probe.dt());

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
        let case_loaded = crate::input::Loaded {
            config: l,
            origin: loaded.origin.clone(),
            survey: loaded.survey.clone(),
        };
        let (_, mut model) = case_loaded.model()?;
        Ok(offline::run(&mut model, &opts, &mut |_| {}))
    });
    let wall = started.elapsed().as_secs_f64();
    let results: Vec<RunResult> = results.into_iter().collect::<Result<_, _>>()?;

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
        print_tables(&cases, &results, &args.amplitudes, &args.frequencies);
        println!(
            "{} cases, {nodes} nodes, dt {dt:.3e} s, {duration} s each (statistics after {settle:.2} s), {wall:.1} s wall",
            cases.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn print_tables(cases: &[Case], results: &[RunResult], amps: &[f64], freqs: &[f64]) {
    println!("Vibration grade by depth interval (m), from the largest 1 s running RMS (paper's Table 2):");
    for (c, r) in cases.iter().zip(results) {
        let label = if c.amplitude_kn == 0.0 {
            "no vibration     ".to_string()
        } else {
            format!("{:5.1} kN {:6.2} Hz", c.amplitude_kn, c.frequency_hz)
        };
        println!("  {label}  {}", intervals_text(r));
    }
    println!();
    println!("Mean WOB (kN) / mean ROP (m/h) after the settle time:");
    print!("  {:>9}", "kN \\ Hz");
    for f in freqs {
        print!(" {f:>15.2}");
    }
    println!();
    let base = &results[0];
    println!(
        "  {:>9} {:>15}",
        "none",
        format!(
            "{:.1} / {:.2}",
            n_to_kn(base.stats.wob_mean),
            m_per_s_to_m_per_h(base.stats.rop_mean)
        )
    );
    for &a in amps.iter().filter(|&&a| a > 0.0) {
        print!("  {a:>9.1}");
        for &f in freqs {
            let i = cases
                .iter()
                .position(|c| c.amplitude_kn == a && c.frequency_hz == f)
                .expect("every amplitude x frequency was run");
            let s = &results[i].stats;
            print!(
                " {:>15}",
                format!(
                    "{:.1} / {:.2}",
                    n_to_kn(s.wob_mean),
                    m_per_s_to_m_per_h(s.rop_mean)
                )
            );
        }
        println!();
    }
}
