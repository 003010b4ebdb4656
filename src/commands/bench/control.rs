//! `surfvib bench control`: every built-in law over the scenario library
//! in lockstep, scored against the oracle (the best safe fixed setting of
//! a sweep grid), in parallel across cores; `--shard I/N` runs one slice
//! of the jobs for `bench merge`. The benchmark itself is in
//! [`crate::bench_control`]; this module reads the flags and files and
//! writes the outputs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use surfvib_plant::setup::{Loaded, PlantOptions, PlantSetup};
use surfvib_shared::{errln, out, outln};

use serde_json::{json, Value};
use surfvib_controller::law::LAW_NAMES;
use surfvib_shared::scenario::{Action, FaultKind};

use crate::bench_control::external::{self, ExternalRun};
use crate::bench_control::harness::{self, RunSpec, BLOCK_S};
use crate::bench_control::jobs::{self, Job, RunRecord, ScenarioEntry, Settings, Shard};
use crate::bench_control::report;
use crate::error::{CliError, CliResult};
use crate::input::{non_negative, positive, Source};
use crate::output::{prepare_dir, print_json, write_csv, write_text};
use crate::parallel;

/// Where the scenario library is when `--scenarios` is not given.
const LIBRARY: &str = "configs/scenarios";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario files (default: every configs/scenarios/*.toml, in name order).
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub scenarios: Vec<PathBuf>,
    /// Laws to score, comma-separated (`external` is added by --external).
    #[arg(
        long,
        value_name = "LAW,...",
        value_delimiter = ',',
        default_value = "fixed,scan,adaptive"
    )]
    pub laws: Vec<String>,
    /// Also score a controller of your own, started by this shell command
    /// for each run, with `{instance}` replaced by the run's iceoryx2
    /// instance id (also in $SURFVIB_INSTANCE), `{period_ms}` and
    /// `{tick_ms}` by the control period and tick (also in
    /// $SURFVIB_PERIOD_MS, $SURFVIB_TICK_MS, and on the plant's settings
    /// service); each run is a real
    /// `surfvib run --lockstep --controller external`. Its rows are law
    /// `external`. Not run on scenarios with controller events.
    #[arg(long, value_name = "CMD")]
    pub external: Option<String>,
    /// The oracle's sweep: fixed amplitudes, kN, comma-separated.
    #[arg(
        long,
        value_name = "KN,...",
        value_delimiter = ',',
        default_value = "10,15,20,25,30,35,40,45,50",
        allow_negative_numbers = true
    )]
    pub amplitudes: Vec<f64>,
    /// The oracle's sweep: frequencies, Hz, comma-separated.
    #[arg(
        long,
        value_name = "HZ,...",
        value_delimiter = ',',
        default_value = "1,2,3,5,7.5,10,15,20",
        allow_negative_numbers = true
    )]
    pub frequencies: Vec<f64>,
    /// Runs per noisy scenario (one with seeded sensor noise): seed i adds i
    /// to each noise fault's seed.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub seeds: u64,
    /// Simulated time of every run, s (default: each scenario's duration_s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Plant tick, ms (a whole number of solver steps).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub tick_ms: f64,
    /// Control period, ms.
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 100.0,
        allow_negative_numbers = true
    )]
    pub period_ms: f64,
    /// Run only slice I of N of the jobs (1 <= I <= N); combine the JSON
    /// outputs with `surfvib bench merge`. `auto`: the slice of this task
    /// of a Slurm job array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT)
    /// or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, 0-based, with
    /// SURFVIB_SHARD_COUNT set to its completions); docs/cluster.md.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub jobs: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write bench-control.json and bench-control.csv here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the markdown section (for docs/benchmarks.md) to this file.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
}

pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    let shard = match args.shard.as_deref() {
        None => None,
        Some("auto") => {
            let (shard, source) =
                Shard::from_env(&|name| std::env::var(name).ok().filter(|v| !v.is_empty()))
                    .map_err(CliError::usage)?;
            errln!(
                "surfvib bench control: --shard auto: shard {}/{} ({source})",
                shard.index,
                shard.count
            );
            Some(shard)
        }
        Some(text) => Some(Shard::parse(text).map_err(CliError::usage)?),
    };
    let mut laws = args.laws.clone();
    for l in &laws {
        if l == external::LAW && args.external.is_none() {
            return Err(CliError::usage(
                "--laws external needs --external CMD (the command that starts your controller)",
            ));
        }
        if !LAW_NAMES.contains(&l.as_str()) && l != external::LAW {
            return Err(CliError::usage(format!(
                "--laws: unknown law {l:?}: use one of {} (or give --external CMD)",
                LAW_NAMES.join(", ")
            )));
        }
    }
    if let Some(cmd) = &args.external {
        if cmd.trim().is_empty() {
            return Err(CliError::usage(
                "--external \"\" is not allowed: give the shell command that starts your controller, e.g. --external 'python3 controller/python/surfvib_controller.py --instance {instance}'",
            ));
        }
        if !laws.iter().any(|l| l == external::LAW) {
            laws.push(external::LAW.to_string());
        }
    }
    // The grid must be what the plant's vibrator accepts: outside its
    // limits every command would be refused and the row would score the
    // watchdog, not the setting.
    let (max_kn, f_lo, f_hi) = harness::plant_limits();
    for &a in &args.amplitudes {
        let a = non_negative("--amplitudes", a, "kN")?;
        if a > max_kn {
            return Err(CliError::usage(format!(
                "--amplitudes {} is not allowed: the plant's vibrator takes 0 to {max_kn} kN",
                surfvib_shared::flags::shown(a)
            )));
        }
    }
    for &f in &args.frequencies {
        let f = positive("--frequencies", f, "Hz")?;
        if !(f_lo..=f_hi).contains(&f) {
            return Err(CliError::usage(format!(
                "--frequencies {} is not allowed: the plant's vibrator takes {f_lo} to {f_hi} Hz",
                surfvib_shared::flags::shown(f)
            )));
        }
    }
    if args.seeds == 0 {
        return Err(CliError::usage("--seeds 0 is not allowed: use 1 or more"));
    }
    let duration = args
        .duration
        .map(|d| crate::input::duration("--duration", d))
        .transpose()?;
    let tick_ms = positive("--tick-ms", args.tick_ms, "ms")?;
    let period_ms = positive("--period-ms", args.period_ms, "ms")?;
    if period_ms < tick_ms {
        return Err(CliError::usage(format!(
            "--period-ms {period_ms} must be at least --tick-ms {tick_ms}"
        )));
    }
    let files = if args.scenarios.is_empty() {
        library()?
    } else {
        args.scenarios.clone()
    };
    let mut loaded = Vec::new();
    let mut entries = Vec::new();
    for f in &files {
        let (entry, l) = load(f, duration, tick_ms, period_ms)?;
        entries.push(entry);
        loaded.push(l);
    }
    let out = args.out.as_deref().map(prepare_dir).transpose()?;
    let settings = Settings {
        scenarios: entries,
        laws,
        external: args.external.clone(),
        amplitudes_kn: args.amplitudes.clone(),
        frequencies_hz: args.frequencies.clone(),
        seeds: args.seeds,
        tick_ms,
        period_ms,
    };
    let all = jobs::jobs(&settings);
    let mine: Vec<Job> = match shard {
        Some(s) => s
            .positions(all.len())
            .into_iter()
            .map(|p| all[p].clone())
            .collect(),
        None => all.clone(),
    };
    errln!(
        "surfvib bench control: {} of {} runs ({} scenario(s), {} grid settings, laws {}){}",
        mine.len(),
        all.len(),
        settings.scenarios.len(),
        settings.amplitudes_kn.len() * settings.frequencies_hz.len(),
        settings.laws.join(", "),
        shard.map_or(String::new(), |s| format!(
            ", shard {}/{}",
            s.index, s.count
        ))
    );
    // The external law's runs keep their files: under --out, or in a
    // scratch directory removed when every run succeeded (a failed run's
    // error names its logs there).
    let (external_dir, scratch) = match &out {
        Some(dir) => (dir.join("external"), false),
        None => (
            std::env::temp_dir().join(format!("surfvib-bench-external-{}", std::process::id())),
            true,
        ),
    };
    let position = |job: &Job| all.iter().position(|j| j == job).unwrap_or(0);
    let results = parallel::map(&mine, args.jobs, |job| {
        let ext = settings.external.as_deref().map(|command| ExternalRun {
            command,
            scenario_dir: Path::new(&settings.scenarios[job.scenario].file)
                .parent()
                .unwrap_or(Path::new(".")),
            dir: external_dir.join(format!(
                "{}{}",
                settings.scenarios[job.scenario].name,
                job.seed.map_or(String::new(), |s| format!("-seed{s}"))
            )),
            instance: format!("bx{}j{}", std::process::id(), position(job)),
        });
        run_job(&settings, &loaded[job.scenario], job, ext.as_ref())
    });
    if scratch && results.iter().all(Result::is_ok) {
        let _ = std::fs::remove_dir_all(&external_dir);
    }
    // A failed run is a row of its own: the others are kept and written.
    let runs: Vec<RunRecord> = mine
        .iter()
        .zip(results)
        .map(|(job, r)| match r {
            Ok(m) => RunRecord::new(job.clone(), &m, BLOCK_S),
            Err(e) => RunRecord::failed(job.clone(), e),
        })
        .collect();
    let command = command_line();
    let provenance = super::provenance(&command);
    let wall = started.elapsed().as_secs_f64();
    let report = match shard {
        Some(s) => json!({
            "benchmark": "control",
            "shard": s,
            "provenance": provenance,
            "settings": settings,
            "wall_time_s": wall,
            "runs": runs,
        }),
        None => {
            let mut r = report::build(provenance, &settings, &runs);
            r["wall_time_s"] = json!(wall);
            r
        }
    };
    write_outputs(&report, args.json, out.as_deref(), args.markdown.as_deref())?;
    errln!("surfvib bench control: {} runs in {wall:.1} s", runs.len());
    failed_exit(&settings, &runs)
}

/// Exit 1 naming the first failed runs when any failed (after every
/// output is written), else success.
pub fn failed_exit(settings: &Settings, runs: &[RunRecord]) -> CliResult {
    match jobs::failure_summary(settings, runs, 3) {
        Some(msg) => Err(CliError::failed(format!("surfvib bench control: {msg}"))),
        None => Ok(ExitCode::SUCCESS),
    }
}

/// Prints the report (JSON or text) and writes `--out` and `--markdown`.
/// A shard (no `scenarios`) prints a line saying how to merge it.
pub fn write_outputs(
    report: &Value,
    json_out: bool,
    out: Option<&Path>,
    markdown: Option<&Path>,
) -> Result<(), CliError> {
    let whole = report.get("scenarios").is_some();
    if let Some(dir) = out {
        write_text(
            &dir.join("bench-control.json"),
            &(serde_json::to_string_pretty(report).expect("JSON values serialize") + "\n"),
        )?;
        if whole {
            let (header, lines) = report::csv(report);
            write_csv(&dir.join("bench-control.csv"), &header, |w| {
                lines.iter().try_for_each(|l| writeln!(w, "{l}"))
            })?;
            write_score_plot(dir, report);
        }
    }
    if let Some(path) = markdown {
        if !whole {
            return Err(CliError::usage(
                "--markdown needs the whole benchmark: merge the shards first (surfvib bench merge ... --markdown FILE)",
            ));
        }
        write_text(path, &report::markdown(report))?;
    }
    if json_out {
        print_json(report);
    } else if whole {
        out!("{}", report::text(report));
    } else {
        outln!(
            "shard {}/{}: {} runs; combine the --json outputs of all shards with `surfvib bench merge A.json B.json ...`",
            report["shard"]["index"],
            report["shard"]["count"],
            report["runs"].as_array().map_or(0, Vec::len)
        );
    }
    Ok(())
}

/// WOB as % of each scenario's oracle, one bar per law. A picture that
/// fails is reported and skipped: the numbers are in the JSON and CSV.
fn write_score_plot(dir: &Path, report: &Value) {
    let scenarios: Vec<&Value> = report["scenarios"]
        .as_array()
        .into_iter()
        .flatten()
        .collect();
    let groups: Vec<&str> = scenarios
        .iter()
        .map(|sc| sc["name"].as_str().unwrap_or("?"))
        .collect();
    let mut laws: Vec<&str> = Vec::new();
    for sc in &scenarios {
        for row in sc["laws"].as_array().into_iter().flatten() {
            let law = row["law"].as_str().unwrap_or("?");
            if !laws.contains(&law) {
                laws.push(law);
            }
        }
    }
    let values: Vec<Vec<f64>> = laws
        .iter()
        .map(|law| {
            scenarios
                .iter()
                .map(|sc| {
                    sc["laws"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .find(|r| r["law"].as_str() == Some(law))
                        .and_then(|r| r["wob_of_oracle_percent"].as_f64())
                        .unwrap_or(f64::NAN)
                })
                .collect()
        })
        .collect();
    let series: Vec<(&str, &[f64])> = laws
        .iter()
        .zip(&values)
        .map(|(l, v)| (*l, v.as_slice()))
        .collect();
    if let Err(e) = crate::plot::grouped_bars(
        dir,
        "bench-control-wob-of-oracle",
        "Mean WOB against the best safe fixed setting (oracle)",
        "WOB, % of oracle",
        &groups,
        &series,
        Some((95.0, "adaptive target 95%")),
    ) {
        errln!("surfvib bench control: warning: plot not written: {e}");
    }
}

/// This process's command line, for the provenance.
pub fn command_line() -> String {
    let mut args: Vec<String> = std::env::args().collect();
    if let Some(first) = args.first_mut() {
        *first = "surfvib".into();
    }
    args.join(" ")
}

/// Every `configs/scenarios/*.toml`, in name order.
fn library() -> Result<Vec<PathBuf>, CliError> {
    let dir = Path::new(LIBRARY);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| {
            CliError::usage(format!(
                "no --scenarios given and cannot read {LIBRARY}/ ({e}): run from the project root or name the files"
            ))
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(CliError::usage(format!(
            "no --scenarios given and {LIBRARY}/ holds no .toml files"
        )));
    }
    Ok(files)
}

/// Reads and checks a scenario; `duration` overrides its duration_s.
fn load(
    file: &Path,
    duration: Option<f64>,
    tick_ms: f64,
    period_ms: f64,
) -> Result<(ScenarioEntry, Loaded), CliError> {
    if !file.is_file() {
        return Err(CliError::usage(format!(
            "--scenarios: {} is not a file (give scenario TOML files, e.g. configs/scenarios/01-paper-baseline.toml)",
            file.display()
        )));
    }
    let source = Source {
        config: Some(file.to_path_buf()),
        survey: None,
    };
    let l = source.load()?;
    let Some(scenario) = l.config.scenario.as_ref() else {
        return Err(CliError::usage(format!(
            "--scenarios: {} has no [scenario] section: it is a config, not a scenario",
            file.display()
        )));
    };
    // The plant the runs build, checked once here (a tick that is not a
    // whole number of solver steps, ...), named by the file.
    let options = PlantOptions {
        duration: duration.unwrap_or(scenario.duration_s),
        tick_ms,
        control_period_ms: period_ms,
        lockstep: true,
        ..PlantOptions::default()
    };
    PlantSetup::new(&l, &options)
        .map_err(|e| CliError::usage(format!("{}: {e}", file.display())))?;
    let noisy = scenario
        .events
        .iter()
        .any(|e| matches!(&e.action, Action::SensorFault(f) if f.fault == FaultKind::Noise));
    let entry = ScenarioEntry {
        file: file.display().to_string(),
        name: scenario.name.clone(),
        duration_s: duration.unwrap_or(scenario.duration_s),
        noisy,
        config_digest: format!(
            "{:016x}",
            crate::digest::fnv1a(l.config.to_toml().as_bytes())
        ),
        controller_events: scenario.events.iter().any(|e| {
            matches!(
                e.action,
                Action::ControllerKill { .. } | Action::ControllerHang { .. }
            )
        }),
    };
    Ok((entry, l))
}

/// One job: the scenario's config with the job's seed, through the harness.
fn run_job(
    settings: &Settings,
    l: &Loaded,
    job: &Job,
    external: Option<&ExternalRun>,
) -> Result<crate::bench_control::RunMetrics, String> {
    let mut config = l.config.clone();
    if let (Some(seed), Some(sc)) = (job.seed, config.scenario.as_mut()) {
        for e in &mut sc.events {
            if let Action::SensorFault(f) = &mut e.action {
                if f.fault == FaultKind::Noise {
                    f.seed = Some(f.seed.unwrap_or(0).wrapping_add(seed));
                }
            }
        }
    }
    let (law, amplitude_n, frequency_hz) = job.law();
    let loaded = l.with_config(config);
    let spec = RunSpec {
        loaded: &loaded,
        law,
        amplitude_n,
        frequency_hz,
        duration_s: settings.scenarios[job.scenario].duration_s,
        tick_ms: settings.tick_ms,
        period_ms: settings.period_ms,
    };
    match external {
        Some(x) if law == external::LAW => external::run(&spec, x),
        _ => harness::run(&spec),
    }
}
