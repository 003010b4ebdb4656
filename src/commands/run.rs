//! `surfvib run`: the plant and a controller as two processes over iceoryx2,
//! supervised; then the run report against the same well without vibration.
//!
//! With no argument: the paper's well, the adaptive law, 30 s in real time.
//! A scenario's `[scenario]` section sets the duration, the mode (lockstep
//! or real time) and the controller (law, and the fixed law's amplitude and
//! frequency) in place of those defaults; the flags override it.
//! The resolved config is written to `DIR/config.toml` (and a survey to
//! `DIR/survey.csv`) and that file is what the plant reads, so a run
//! directory says exactly what ran.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use surfvib_shared::{errln, out, outln};

use surfvib_controller::law::LAW_NAMES;
use surfvib_plant::recording::scan_recording;
use surfvib_shared::ipc::{Instance, Service};
use surfvib_shared::scenario::{Action, ControllerLaw, RunMode};

use crate::error::{CliError, CliResult};
use crate::input::{non_negative, positive, Loaded, Overrides, Source};
use crate::output::{prepare_dir, print_json, write_text};
use crate::plot;
use crate::run::report::{self, RunInfo};
use crate::run::supervise::{self, ControllerAction, ControllerEvent, Plan, Proc};
use crate::run::{after, logging};
use surfvib_plant::setup::{PlantArgs, PlantOptions, PlantSetup};
use surfvib_shared::report::{ControllerReport, PlantReport};

/// How long the plant waits for an external controller before tick 0, s.
const EXTERNAL_WAIT_S: f64 = 300.0;

/// The plant's lockstep timeout when the scenario kills or hangs the
/// controller, ms: the plant then waits this long (not its default 1 s) at
/// each control boundary nobody answers, so a dead controller does not
/// stretch a lockstep run to many minutes.
pub const EVENT_LOCKSTEP_TIMEOUT_MS: f64 = 50.0;

/// Longest plant tick, ms (a tick is one sample: longer than a second is no
/// longer a real-time plant).
const MAX_TICK_MS: f64 = 1000.0;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A scenario or config TOML (default: the paper's well, embedded).
    #[arg(value_name = "SCENARIO")]
    pub scenario: Option<PathBuf>,
    /// Use this survey CSV (md_m,inc_deg,azi_deg) instead of the config's trajectory.
    #[arg(long, value_name = "CSV")]
    pub survey: Option<PathBuf>,
    /// Lockstep: the plant waits for each command; deterministic, as fast as
    /// it goes (default: the scenario's mode, else real time).
    #[arg(long)]
    pub lockstep: bool,
    /// Real time, whatever the scenario's mode says.
    #[arg(long, conflicts_with = "lockstep")]
    pub real_time: bool,
    /// Simulated time, s (in real time, also the wall time). Default: the
    /// scenario's duration_s, else 30.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Control law (fixed, scan, adaptive), or `external` to start only the
    /// plant and let another iceoryx2 client (e.g. controller/python)
    /// connect. Default: the scenario's controller, else adaptive.
    #[arg(long, value_name = "LAW|external")]
    pub controller: Option<String>,
    /// Amplitude of the fixed law, kN (default: the scenario's
    /// fixed_amplitude_kn, else 20).
    #[arg(long, value_name = "KN", allow_negative_numbers = true)]
    pub amplitude: Option<f64>,
    /// Frequency of the fixed law, Hz (default: the scenario's
    /// fixed_frequency_hz, else 10).
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// How the controller waits for samples: busy (spin), event (WaitSet on
    /// the plant's sample events) or listener (blocking wait on them,
    /// allocation-free). Default: busy in real time, event in lockstep.
    #[arg(long, value_enum)]
    pub wait: Option<WaitArg>,
    /// Control period, ms.
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 100.0,
        allow_negative_numbers = true
    )]
    pub period_ms: f64,
    /// The model's numerics and operating point (`--dx`, `--dt`,
    /// `--nominal-wob`, `--normal-force`), over the config's; the run
    /// directory's config.toml has them.
    #[command(flatten)]
    pub overrides: Overrides,
    /// Plant tick, ms (a whole number of solver steps; 0.1 is 10 kHz).
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub tick_ms: f64,
    /// Instance id (default: a fresh unique one); an external controller needs it.
    #[arg(long, value_name = "ID")]
    pub instance: Option<String>,
    /// Run directory (default: runs/<instance>). It must be empty or new.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace an earlier run's files in the run directory (without it a
    /// non-empty directory is refused, so no recording is overwritten).
    #[arg(long)]
    pub overwrite: bool,
    /// Print the run report as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitArg {
    Busy,
    Event,
    Listener,
}

impl WaitArg {
    fn name(self) -> &'static str {
        match self {
            WaitArg::Busy => "busy",
            WaitArg::Event => "event",
            WaitArg::Listener => "listener",
        }
    }
}

pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    // Before anything is loaded or started: the children inherit these
    // limits, so this also covers the plant and the controller.
    surfvib_shared::limits::check_run_limits("surfvib run").map_err(CliError::failed)?;
    let duration_flag = args
        .duration
        .map(|d| crate::input::duration("--duration", d))
        .transpose()?;
    let period_ms = positive("--period-ms", args.period_ms, "ms")?;
    let tick_ms = positive("--tick-ms", args.tick_ms, "ms")?;
    if tick_ms > MAX_TICK_MS {
        return Err(CliError::usage(format!(
            "--tick-ms {tick_ms} is not allowed: a tick is at most {MAX_TICK_MS} ms"
        )));
    }
    // Some(None) is `--controller external`.
    let law_flag = match args.controller.as_deref() {
        None => None,
        Some("external") => Some(None),
        Some(l) if LAW_NAMES.contains(&l) => Some(Some(l.to_string())),
        Some(other) => {
            return Err(CliError::usage(format!(
                "--controller {other:?} is not allowed: use one of {} or external",
                LAW_NAMES.join(", ")
            )))
        }
    };
    let amplitude_flag = args
        .amplitude
        .map(|a| non_negative("--amplitude", a, "kN"))
        .transpose()?;
    let frequency_flag = args
        .frequency
        .map(|f| positive("--frequency", f, "Hz"))
        .transpose()?;
    if period_ms < tick_ms {
        return Err(CliError::usage(format!(
            "--period-ms {period_ms} must be at least --tick-ms {tick_ms} (one command per control period)"
        )));
    }
    let instance = match &args.instance {
        Some(id) => {
            let instance =
                Instance::new(id).map_err(|e| CliError::usage(format!("--instance: {e}")))?;
            // Two runs on one instance would exchange samples and commands:
            // refuse while another one lives (a dead one's files are cleaned).
            instance.remove_stale();
            let live = instance.live_node_names();
            if !live.is_empty() {
                return Err(CliError::usage(format!(
                    "--instance {id} is in use by a run that is still going: {}; choose another \
                     --instance, or stop that run first",
                    live.join(", ")
                )));
            }
            instance
        }
        None => Instance::unique(),
    };

    let source = Source {
        config: args.scenario.clone(),
        survey: args.survey.clone(),
    };
    let mut loaded = source.load()?;
    args.overrides.apply(&mut loaded.config)?;

    // The flags, else the scenario, else the defaults.
    let scenario = loaded.config.scenario.as_ref();
    let duration = duration_flag
        .or(scenario.map(|s| s.duration_s))
        .unwrap_or(PlantOptions::default().duration);
    let lockstep = if args.lockstep || args.real_time {
        args.lockstep
    } else {
        scenario.is_some_and(|s| s.mode == RunMode::Lockstep)
    };
    let law = law_flag.unwrap_or_else(|| match scenario.map(|s| s.controller) {
        Some(ControllerLaw::External) => None,
        Some(c) => Some(c.name().to_string()),
        None => Some("adaptive".to_string()),
    });
    let fixed = law.as_deref() == Some("fixed");
    if (amplitude_flag.is_some() || frequency_flag.is_some()) && !fixed {
        return Err(CliError::usage(format!(
            "--amplitude and --frequency set the fixed law, but the controller is {}: add --controller fixed",
            law.as_deref().unwrap_or("external")
        )));
    }
    let amplitude = amplitude_flag.or(scenario
        .filter(|_| fixed)
        .and_then(|s| s.fixed_amplitude_kn));
    let frequency = frequency_flag.or(scenario
        .filter(|_| fixed)
        .and_then(|s| s.fixed_frequency_hz));
    let wait = args.wait.unwrap_or(if lockstep {
        WaitArg::Event
    } else {
        WaitArg::Busy
    });
    // The scenario's controller events, for the launcher (not with an
    // external controller: the config check refuses that).
    let controller_events: Vec<ControllerEvent> = match (&law, scenario) {
        (Some(_), Some(s)) => s
            .events
            .iter()
            .filter_map(|e| {
                let action = match e.action {
                    Action::ControllerKill { restart_after_s } => {
                        ControllerAction::Kill { restart_after_s }
                    }
                    Action::ControllerHang { duration_s } => ControllerAction::Hang { duration_s },
                    _ => return None,
                };
                Some(ControllerEvent {
                    trigger: e.trigger,
                    action,
                })
            })
            .collect(),
        _ => Vec::new(),
    };
    let lockstep_timeout_ms =
        (lockstep && !controller_events.is_empty()).then_some(EVENT_LOCKSTEP_TIMEOUT_MS);
    let defaults = PlantOptions::default();
    let plant_options = PlantOptions {
        duration,
        tick_ms,
        control_period_ms: period_ms,
        lockstep,
        lockstep_timeout_ms: lockstep_timeout_ms.unwrap_or(defaults.lockstep_timeout_ms),
        wait_for_controller_s: if law.is_none() {
            EXTERNAL_WAIT_S
        } else {
            defaults.wait_for_controller_s
        },
        ..defaults
    };
    // The plant's own checks of the same options, before anything starts.
    drop(PlantSetup::new(&loaded, &plant_options)?);
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(instance.id()));
    claim_run_dir(&out_dir, args.overwrite)?;
    let out = prepare_dir(&out_dir)?;
    let (config_path, survey_path) = write_config(&out, &source, &loaded)?;

    let plant_exe = sibling("surfvib-plant")?;
    let controller_exe = match law {
        Some(_) => Some(sibling("surfvib-controller")?),
        None => None,
    };

    logging::init();
    let plant_args = PlantArgs {
        instance: instance.id().to_string(),
        config: Some(config_path.clone()),
        survey: survey_path.clone(),
        out: Some(out.clone()),
        options: plant_options,
    }
    .to_args();
    let controller = law.as_ref().zip(controller_exe).map(|(law, exe)| {
        let mut a: Vec<OsString> = vec![
            "--instance".into(),
            instance.id().into(),
            "--law".into(),
            law.into(),
            "--period-ms".into(),
            period_ms.to_string().into(),
            "--wait".into(),
            wait.name().into(),
            "--out".into(),
            out.clone().into(),
        ];
        // In real time the plant pins its tick thread to the last CPU; a
        // busy-polling controller there would wait behind every tick.
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        if !lockstep && cpus >= 2 {
            a.extend(["--cpu".into(), (cpus - 2).to_string().into()]);
        }
        if let Some(x) = amplitude {
            a.extend(["--amplitude-kn".into(), x.to_string().into()]);
        }
        if let Some(x) = frequency {
            a.extend(["--frequency-hz".into(), x.to_string().into()]);
        }
        Proc {
            name: "controller",
            exe,
            args: a,
            ready_marker: "surfvib-controller: ready",
            report: Some(out.join("controller-report.json")),
        }
    });
    tracing::info!(
        "run {}: {} {}, controller {}, {} s simulated, output in {}",
        instance.id(),
        if lockstep { "lockstep" } else { "real-time" },
        loaded.origin,
        law.as_deref().unwrap_or("external"),
        duration,
        out.display()
    );
    if law.is_none() {
        announce_external(&instance, lockstep, period_ms);
    }
    // Reports from an earlier run in the same directory must not pass for ours.
    for f in ["plant-report.json", "controller-report.json"] {
        let _ = std::fs::remove_file(out.join(f));
    }
    let outcome = supervise::supervise(Plan {
        instance: instance.clone(),
        plant: Proc {
            name: "plant",
            exe: plant_exe,
            args: plant_args,
            ready_marker: "surfvib-plant: ready",
            report: None,
        },
        controller,
        duration_s: duration,
        controller_events,
    });
    after::catch_stop_signals();
    let removed = crate::run::release_shared_memory(&instance);
    tracing::debug!(
        "removed {removed} shared-memory file(s) of instance {}",
        instance.id()
    );

    let plant_report: Option<PlantReport> = read_json(&out.join("plant-report.json"));
    if !outcome.problems.is_empty() {
        let mut msg = outcome.problems.join("; ");
        if plant_report.is_none() {
            msg.push_str(" (no plant report was written)");
        }
        msg.push_str(&format!("; logs above, files in {}", out.display()));
        return Err(CliError::failed(msg));
    }
    let Some(plant_report) = plant_report else {
        if outcome.interrupted {
            tracing::warn!("interrupted before the plant wrote its report");
            return Ok(ExitCode::from(130));
        }
        return Err(CliError::failed(format!(
            "the plant ended without writing {}",
            out.join("plant-report.json").display()
        )));
    };
    let controller_report: Option<ControllerReport> =
        read_json(&out.join("controller-report.json"));

    let (sim_time, settle) = (plant_report.sim_time_s, plant_report.settle_s);
    // A run stopped before the settle time has no statistics to compare.
    let mut baseline_applied = Vec::new();
    let baseline = if sim_time > settle {
        let (b, applied) = report::baseline(&loaded, sim_time, settle)?;
        baseline_applied = applied;
        Some(b)
    } else {
        tracing::warn!(
            "the run ended at {sim_time:.1} s, before the statistics start ({settle:.1} s): no WOB/ROP statistics"
        );
        None
    };
    let info = RunInfo {
        instance: instance.id().to_string(),
        controller: law.clone().unwrap_or_else(|| "external".into()),
        wait: law.as_ref().map(|_| wait.name().to_string()),
        config: loaded.origin.clone(),
        out: out.display().to_string(),
        duration_s: duration,
        settle_s: settle,
        period_ms,
        interrupted: outcome.interrupted,
        launcher_wall_time_s: started.elapsed().as_secs_f64(),
        warnings: with_controller_failure(
            with_stop_warning(
                with_recorder_warnings(outcome.warnings.clone(), &plant_report),
                &plant_report,
                outcome.interrupted,
            ),
            outcome.controller_failed.as_deref(),
        ),
        controller_kills: outcome.controller_kills,
        controller_restarts: outcome.controller_restarts,
        controller_hangs: outcome.controller_hangs,
        lockstep_timeout_ms,
        baseline_events_applied: baseline_applied,
    };
    let report = report::build(
        &info,
        &plant_report,
        controller_report.as_ref(),
        baseline.as_ref(),
    );
    let text = report::text(&report);
    write_text(
        &out.join("run-report.json"),
        &(serde_json::to_string_pretty(&report).expect("JSON values serialize") + "\n"),
    )?;
    write_text(&out.join("run-report.txt"), &text)?;
    // The recording carries the run report too, so one file holds the whole
    // run: added to a cleanly closed file by rewriting it beside itself and
    // renaming.
    let recording = out.join(surfvib_plant::recording::FILE_NAME);
    if recording.exists() {
        let json = serde_json::to_vec_pretty(&report).expect("JSON values serialize");
        if let Err(e) = surfvib_plant::recording::append_attachment(
            &recording,
            "run-report.json",
            "application/json",
            &json,
            &mut after::keep_copying(after::rewrite_fault()),
        ) {
            errln!("surfvib run: warning: the run report was not added to the recording: {e}");
        }
    }
    let interrupted = outcome.interrupted || after::stop_asked();
    let plots = (recording.exists() && !interrupted)
        .then(|| run_plots(&out, &recording, &loaded))
        .flatten();
    if args.json {
        print_json(&report);
    } else {
        out!("{text}");
        if let Some(dir) = plots {
            outln!(
                "plots: {}/ (timeseries, profile; .svg and .png)",
                dir.display()
            );
        }
    }
    if interrupted {
        return Ok(ExitCode::from(130));
    }
    if stopped_by_someone_else(&plant_report, outcome.interrupted) {
        return Ok(ExitCode::from(1));
    }
    if let Some(why) = &outcome.controller_failed {
        errln!("surfvib: failed: {why}; the plant held its safe state and ran on (outage in the report)");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The plant stopped early (SIGINT/SIGTERM) although this launcher did not
/// ask it to: someone else ended it, and the run is shorter than asked.
fn stopped_by_someone_else(plant: &PlantReport, interrupted: bool) -> bool {
    !interrupted && plant.stopped_early
}

/// The warnings plus the controller's failure, if it failed.
fn with_controller_failure(mut warnings: Vec<String>, failed: Option<&str>) -> Vec<String> {
    if let Some(why) = failed {
        warnings.push(format!(
            "{why}; the plant held its safe state and ran on, and the run exits 1"
        ));
    }
    warnings
}

/// The launcher's warnings plus one for a plant someone else stopped.
fn with_stop_warning(
    mut warnings: Vec<String>,
    plant: &PlantReport,
    interrupted: bool,
) -> Vec<String> {
    if stopped_by_someone_else(plant, interrupted) {
        warnings.push(format!(
            "the plant was stopped by a signal this launcher did not send, at {:.3} s of \
             simulated time (tick {}); the run is shorter than asked and exits 1",
            plant.sim_time_s, plant.ticks
        ));
    }
    warnings
}

/// What a run writes into its directory, the files `--overwrite` removes
/// (`recording.mcap` itself the new run's recorder truncates when it opens it).
const RUN_FILES: &[&str] = &[
    "recording.mcap.tmp",
    "plant-report.json",
    "controller-report.json",
    "run-report.json",
    "run-report.txt",
    "config.toml",
    "survey.csv",
    "tick_lateness.hgrm",
    "tick_compute.hgrm",
    "command_latency.hgrm",
    "round_trip.hgrm",
];

/// Refuses a run directory that holds anything (an earlier run's recording
/// would be overwritten at start, and a failed run would leave the earlier
/// reports beside its own files) unless `overwrite`, which removes an
/// earlier run's files first (only those; anything else stays).
fn claim_run_dir(dir: &Path, overwrite: bool) -> Result<(), CliError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(()); // new (or unreadable: prepare_dir says why)
    };
    let names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    if !overwrite {
        let mut shown = names.clone();
        shown.sort();
        let more = shown.len().saturating_sub(3);
        shown.truncate(3);
        return Err(CliError::usage(format!(
            "--out {}: the directory is not empty ({}{}); give an empty or new directory, or \
             --overwrite to replace an earlier run's files",
            dir.display(),
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )));
    }
    for name in RUN_FILES {
        let path = dir.join(name);
        if path.exists() {
            std::fs::remove_file(&path).map_err(|e| {
                CliError::usage(format!(
                    "--overwrite: cannot remove {}: {e}",
                    path.display()
                ))
            })?;
        }
    }
    let plots = dir.join("plots");
    if plots.is_dir() {
        std::fs::remove_dir_all(&plots).map_err(|e| {
            CliError::usage(format!(
                "--overwrite: cannot remove {}: {e}",
                plots.display()
            ))
        })?;
    }
    Ok(())
}

/// The run's pictures into `OUT/plots/`, from the recording. A picture is
/// a by-product: a failure is a warning, never a failed run.
fn run_plots(out: &Path, recording: &Path, loaded: &Loaded) -> Option<PathBuf> {
    let dir = out.join("plots");
    let result = surfvib_shared::private_fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|()| {
            let mut series = plot::sources::RunSeries::default();
            scan_recording(recording, |m| {
                series.push(&m);
                Ok(())
            })
            .map(|_| series)
            .map_err(|e| e.to_string())
        })
        .and_then(|series| {
            let spec = loaded.spec().ok();
            plot::sources::recording_pictures(&dir, &series, spec.as_ref())
                .map_err(|e| e.to_string())
        });
    match result {
        Ok(_) => Some(dir),
        Err(e) => {
            errln!("surfvib run: warning: no plots in {}: {e}", dir.display());
            None
        }
    }
}

/// `DIR/config.toml` (and `DIR/survey.csv` when a survey is in use).
fn write_config(
    out: &Path,
    source: &Source,
    loaded: &Loaded,
) -> Result<(PathBuf, Option<PathBuf>), CliError> {
    let mut config = loaded.config.clone();
    let survey_src = match (&source.survey, &config.well.survey, &source.config) {
        (Some(p), _, _) => Some(p.clone()),
        (None, Some(rel), Some(cfg)) => Some(cfg.parent().unwrap_or(Path::new("")).join(rel)),
        (None, Some(rel), None) => Some(PathBuf::from(rel)),
        (None, None, _) => None,
    };
    let survey = match survey_src {
        Some(src) => {
            let dst = out.join("survey.csv");
            let same = std::fs::canonicalize(&src).ok() == std::fs::canonicalize(&dst).ok();
            if !same {
                surfvib_shared::private_fs::copy(&src, &dst).map_err(|e| {
                    CliError::failed(format!(
                        "copying the survey {} to {}: {e}",
                        src.display(),
                        dst.display()
                    ))
                })?;
            }
            config.well.survey = Some("survey.csv".into());
            Some(dst)
        }
        None => None,
    };
    let path = out.join("config.toml");
    let header = format!(
        "# The resolved config of this run (from {}), as the plant read it.\n",
        loaded.origin
    );
    write_text(&path, &(header + &config.to_toml()))?;
    Ok((path, survey))
}

/// A binary installed next to this one (`target/release/` in a build).
fn sibling(name: &str) -> Result<PathBuf, CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::failed(format!("cannot locate the surfvib executable: {e}")))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(CliError::failed(format!(
            "{} not found next to {}: build it with `cargo build --release` (it is part of the workspace)",
            name,
            exe.display()
        )))
    }
}

/// A report a process wrote (`None`: missing, unreadable or not the
/// report's schema, which the log says).
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    let text = surfvib_shared::input_file::read_to_string(path, surfvib_shared::input_file::REPORT)
        .ok()?;
    match serde_json::from_str(&text) {
        Ok(v) => Some(v),
        Err(e) => {
            tracing::warn!("{}: not valid JSON: {e}", path.display());
            None
        }
    }
}

/// What an external controller needs to connect.
fn announce_external(instance: &Instance, lockstep: bool, period_ms: f64) {
    let names = [
        ("samples (PlantSample, every tick)", Service::Samples),
        (
            "sample events (event after each sample)",
            Service::SampleEvents,
        ),
        ("commands (Command, yours to publish)", Service::Commands),
        ("ground truth (GroundTruth)", Service::GroundTruth),
        (
            "settings (PlantSettings: period, tick, limits; read it first)",
            Service::Settings,
        ),
    ];
    tracing::info!(
        "external controller: instance {} (iceoryx2 global.prefix \"surfvib_{}_\"; choose it with --instance); the plant waits up to {EXTERNAL_WAIT_S} s for a command publisher{}",
        instance.id(),
        instance.id(),
        if lockstep {
            format!(", then for the command answering each {period_ms} ms boundary")
        } else {
            String::new()
        }
    );
    for (what, s) in names {
        tracing::info!("  {what}: {}", instance.service_name(s).as_str());
    }
}

/// The launcher's warnings plus what the plant's recorder lost.
fn with_recorder_warnings(mut warnings: Vec<String>, plant: &PlantReport) -> Vec<String> {
    let d = plant.dropped_records;
    if d > 0 {
        warnings.push(format!(
            "{d} records dropped: the recorder fell behind the plant (slow disk?); the recording misses them, the plant never waited for it"
        ));
    }
    warnings
}
