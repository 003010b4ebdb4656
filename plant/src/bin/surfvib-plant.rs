//! `surfvib-plant`: the drill-string plant as a real-time process.
//!
//! Steps the model in fixed ticks on a dedicated thread, publishes what the
//! rig's sensors see over iceoryx2, applies the controllers' commands, and
//! writes its report (and the recording) when the run ends or on SIGINT /
//! SIGTERM. Usually started by `surfvib run`; see `--help`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use surfvib_shared::errln;
use surfvib_shared::flags::{at_most, non_negative, positive, shown, DAY_S};

use clap::Parser;
use surfvib_plant::model::telemetry::{Telemetry, TelemetryConfig};
use surfvib_plant::model::trajectory::Trajectory;
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_plant::recording::RunMeta;
use surfvib_plant::replay::{RecordedSettings, PLANT_SETTINGS_KEY};
use surfvib_plant::rt::actuator::{Actuator, Limits};
use surfvib_plant::rt::tick_loop::{self, Settings};
use surfvib_plant::rt::{os, recorder, report};
use surfvib_shared::config::{Config, Vibrator, MAX_FORCE_KN, PAPER_ORIGIN, PAPER_TOML};
use surfvib_shared::ipc::Instance;
use surfvib_shared::scenario::Event as ScenarioEvent;
use surfvib_shared::vibrator::{
    MAX_AMPLITUDE_RATE_KN_PER_S, MAX_DRIVE_FREQUENCY_HZ, MAX_FREQUENCY_RATE_HZ_PER_S,
};

#[derive(Parser, Debug)]
#[command(
    name = "surfvib-plant",
    version,
    about = "The surfvib drill-string plant process"
)]
struct Args {
    /// Run instance id (isolates this run's shared memory).
    #[arg(long)]
    instance: String,
    /// Config TOML (default: the embedded paper well).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Survey CSV instead of the config's trajectory.
    #[arg(long)]
    survey: Option<PathBuf>,
    /// Simulated time to run, s.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    duration: f64,
    /// Tick period, ms.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    tick_ms: f64,
    /// Control period, ms (lockstep waits for a command at each boundary).
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    control_period_ms: f64,
    /// Lockstep: deterministic, as fast as plant and controller go.
    #[arg(long)]
    lockstep: bool,
    /// Lockstep: wait this long for the answering command, ms.
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    lockstep_timeout_ms: f64,
    /// No fresh command for this long -> vibrator to its safe state, ms.
    #[arg(long, default_value_t = 500.0, allow_negative_numbers = true)]
    watchdog_ms: f64,
    /// Spin this long before each deadline instead of sleeping, us.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    spin_us: f64,
    /// Pin the tick thread to this CPU (default in real time: the last CPU).
    #[arg(long)]
    cpu: Option<usize>,
    /// SCHED_FIFO priority of the tick thread (default in real time: 80; 0 = none).
    #[arg(long)]
    fifo: Option<i32>,
    /// Wait this long for a controller before tick 0, s.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    wait_for_controller_s: f64,
    /// Largest force amplitude, kN (default: the config's vibrator.max_amplitude_kn).
    #[arg(long, allow_negative_numbers = true)]
    max_amplitude_kn: Option<f64>,
    /// Lowest frequency, Hz (default: the config's vibrator.min_frequency_hz).
    #[arg(long, allow_negative_numbers = true)]
    min_frequency_hz: Option<f64>,
    /// Highest frequency, Hz (default: the config's vibrator.max_frequency_hz).
    #[arg(long, allow_negative_numbers = true)]
    max_frequency_hz: Option<f64>,
    /// Amplitude rate limit, kN/s (default: the config's vibrator.amplitude_rate_kn_per_s).
    #[arg(long, allow_negative_numbers = true)]
    amplitude_rate_kn_per_s: Option<f64>,
    /// Frequency rate limit, Hz/s (default: the config's vibrator.frequency_rate_hz_per_s).
    #[arg(long, allow_negative_numbers = true)]
    frequency_rate_hz_per_s: Option<f64>,
    /// Write plant-report.json, latency .hgrm files and the recording here.
    #[arg(long)]
    out: Option<PathBuf>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

fn install_signal_handlers() {
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
        // A closed terminal stops the run cleanly too.
        libc::sigaction(libc::SIGHUP, &sa, std::ptr::null_mut());
    }
}

fn usage(msg: impl std::fmt::Display) -> ExitCode {
    errln!("surfvib-plant: error: {msg}");
    ExitCode::from(2)
}

struct Prepared {
    model: Model,
    telemetry: Telemetry,
    /// The scenario timeline (`scenario.events`; empty without a scenario).
    events: Vec<ScenarioEvent>,
    settings: Settings,
    limits: Limits,
    idle_frequency: f64,
    /// For the recording: the resolved config, where it came from, the survey.
    config_toml: String,
    config_origin: String,
    survey_csv: Option<String>,
}

fn prepare(a: &Args) -> Result<Prepared, String> {
    let duration = at_most(
        "duration",
        positive("duration", a.duration, "s")?,
        DAY_S,
        "s",
    )?;
    let tick_s = at_most("tick-ms", positive("tick-ms", a.tick_ms, "ms")?, 1e3, "ms")? * 1e-3;
    let control_s = at_most(
        "control-period-ms",
        positive("control-period-ms", a.control_period_ms, "ms")?,
        DAY_S * 1e3,
        "ms",
    )? * 1e-3;
    let config = match &a.config {
        Some(p) => Config::from_file(p).map_err(|e| e.to_string())?,
        None => Config::from_toml_str(PAPER_TOML, PAPER_ORIGIN).map_err(|e| e.to_string())?,
    };
    let config_toml = toml::to_string(&config)
        .unwrap_or_else(|e| format!("# cannot serialize the config: {e}\n"));
    let config_origin = a
        .config
        .as_ref()
        .map_or(PAPER_ORIGIN.to_string(), |p| p.display().to_string());
    let mut survey_csv = None;
    let survey = match &a.survey {
        Some(p) => {
            let text =
                surfvib_shared::input_file::read_to_string(p, surfvib_shared::input_file::SURVEY)
                    .map_err(|e| format!("cannot read survey {}: {e}", p.display()))?;
            let t = Trajectory::from_survey_csv(&text)
                .map_err(|e| format!("survey {}: {e}", p.display()))?;
            survey_csv = Some(text);
            Some(t)
        }
        None => None,
    };
    let spec = ModelSpec::from_config(&config, survey).map_err(|e| e.to_string())?;
    let model = Model::new(&spec).map_err(|e| e.to_string())?;
    let steps = tick_s / model.dt();
    if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
        return Err(format!(
            "--tick-ms {} is not a whole number of solver steps of dt = {:.3e} s; use a multiple of {} ms or set numerics.dt_s",
            a.tick_ms,
            model.dt(),
            model.dt() * 1e3
        ));
    }
    let control_ticks = (control_s / tick_s).round().max(1.0) as u64;
    let ticks = (duration / tick_s).round() as u64;
    let limits = drive_limits(a, &config.vibrator)?;
    let ns = |s: f64| (s * 1e9).round() as u64;
    // A timeout in ms, > 0 and at most a day, as ns.
    let timeout_ns = |flag: &str, ms: f64| -> Result<u64, String> {
        Ok(ns(at_most(
            flag,
            positive(flag, ms, "ms")?,
            DAY_S * 1e3,
            "ms",
        )? * 1e-3))
    };
    let settings = Settings {
        tick_ns: ns(tick_s),
        ticks,
        control_ticks,
        lockstep: a.lockstep,
        lockstep_timeout_ns: timeout_ns("lockstep-timeout-ms", a.lockstep_timeout_ms)?,
        watchdog_ns: timeout_ns("watchdog-ms", a.watchdog_ms)?,
        spin_guard_ns: ns(at_most(
            "spin-us",
            non_negative("spin-us", a.spin_us, "us")?,
            1e6,
            "us",
        )? * 1e-6),
        max_catchup_ticks: 10,
        wait_for_controller_ns: ns(at_most(
            "wait-for-controller-s",
            non_negative("wait-for-controller-s", a.wait_for_controller_s, "s")?,
            DAY_S,
            "s",
        )?),
        settle_ticks: ((duration / 3.0).min(10.0) / tick_s).round() as u64,
        sections: spec.kickoff_landing,
        fault_nan_at_tick: nan_fault()?,
    };
    let telemetry = Telemetry::new(TelemetryConfig::from_config(&config.telemetry))
        .map_err(|e| format!("telemetry: {e}"))?;
    Ok(Prepared {
        telemetry,
        events: config
            .scenario
            .as_ref()
            .map_or_else(Vec::new, |s| s.events.clone()),
        idle_frequency: config.operation.frequency_hz.max(limits.min_frequency),
        model,
        settings,
        limits,
        config_toml,
        config_origin,
        survey_csv,
    })
}

/// The config's drive limits (`[vibrator]`) with each flag that was given
/// in place of its key. A flag's value is checked against the key's range
/// and named as the flag; the config's own values were checked when it loaded.
fn drive_limits(a: &Args, config: &Vibrator) -> Result<Limits, String> {
    let mut v = *config;
    // (flag, its value, the key it replaces, 0 allowed, largest, unit).
    let flags = [
        (
            "max-amplitude-kn",
            a.max_amplitude_kn,
            &mut v.max_amplitude_kn,
            true,
            MAX_FORCE_KN,
            "kN",
        ),
        (
            "min-frequency-hz",
            a.min_frequency_hz,
            &mut v.min_frequency_hz,
            false,
            MAX_DRIVE_FREQUENCY_HZ,
            "Hz",
        ),
        (
            "max-frequency-hz",
            a.max_frequency_hz,
            &mut v.max_frequency_hz,
            false,
            MAX_DRIVE_FREQUENCY_HZ,
            "Hz",
        ),
        (
            "amplitude-rate-kn-per-s",
            a.amplitude_rate_kn_per_s,
            &mut v.amplitude_rate_kn_per_s,
            false,
            MAX_AMPLITUDE_RATE_KN_PER_S,
            "kN/s",
        ),
        (
            "frequency-rate-hz-per-s",
            a.frequency_rate_hz_per_s,
            &mut v.frequency_rate_hz_per_s,
            false,
            MAX_FREQUENCY_RATE_HZ_PER_S,
            "Hz/s",
        ),
    ];
    for (flag, given, key, zero_ok, max, unit) in flags {
        if let Some(x) = given {
            let x = if zero_ok {
                non_negative(flag, x, unit)?
            } else {
                positive(flag, x, unit)?
            };
            *key = at_most(flag, x, max, unit)?;
        }
    }
    if v.min_frequency_hz > v.max_frequency_hz {
        // Name each side as the user set it: a flag, or the config's key.
        let side = |flag: Option<f64>, key: &str, x: f64| match flag {
            Some(_) => format!("--{} {}", key.replace('_', "-"), shown(x)),
            None => format!("the config's vibrator.{key} = {}", shown(x)),
        };
        return Err(format!(
            "{} must not exceed {}",
            side(a.min_frequency_hz, "min_frequency_hz", v.min_frequency_hz),
            side(a.max_frequency_hz, "max_frequency_hz", v.max_frequency_hz)
        ));
    }
    Ok(Limits::from_config(&v))
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = surfvib_shared::limits::check_run_limits("surfvib-plant") {
        errln!("surfvib-plant: failed: {e}");
        return ExitCode::from(1);
    }
    let instance = match Instance::new(&args.instance) {
        Ok(i) => i,
        Err(e) => return usage(e),
    };
    let p = match prepare(&args) {
        Ok(p) => p,
        Err(e) => return usage(e),
    };
    // A second plant on one instance would answer the first one's
    // controller; refuse it before it opens anything.
    instance.remove_stale();
    let plants: Vec<String> = instance
        .live_node_names()
        .into_iter()
        .filter(|n| n.starts_with("surfvib-plant "))
        .collect();
    if !plants.is_empty() {
        return usage(format!(
            "--instance {}: a plant already runs on it ({}); choose another instance",
            instance.id(),
            plants.join(", ")
        ));
    }
    if let Some(dir) = &args.out {
        if let Err(e) = surfvib_shared::private_fs::create_dir_all(dir) {
            return usage(format!(
                "--out {}: cannot create the directory: {e}",
                dir.display()
            ));
        }
    }
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    install_signal_handlers();

    let options = match recorder_options() {
        Ok(o) => o,
        Err(e) => return usage(e),
    };
    let (mut sink, mut recorder) =
        match recorder::start_with_options(args.out.as_deref(), &run_meta(&args, &p), options) {
            Ok(r) => r,
            Err(e) => return usage(format!("--out: cannot create the recording: {e}")),
        };
    let lockstep = args.lockstep;
    let fifo = match args.fifo {
        Some(0) => None,
        Some(p) => Some(p),
        None if lockstep => None,
        None => Some(80),
    };
    let cpu = args
        .cpu
        .or((!lockstep).then(|| os::cpus().saturating_sub(1)));
    let settings = p.settings;
    let actuator = Actuator::new(p.limits, p.idle_frequency);
    let inst = instance.clone();
    let rt = std::thread::Builder::new()
        .name("surfvib-rt".into())
        .spawn(move || {
            let setup = os::request(true, fifo, cpu);
            for line in &setup.lines {
                errln!("surfvib-plant: {line}");
            }
            let r = tick_loop::run(
                p.model,
                p.telemetry,
                &p.events,
                settings,
                actuator,
                &inst,
                &mut sink,
                &STOP,
                || {
                    errln!(
                        "surfvib-plant: ready instance={} mode={}",
                        inst.id(),
                        if lockstep { "lockstep" } else { "real-time" }
                    )
                },
            );
            drop(sink); // ends the recorder
            (r, setup)
        });
    let rt = match rt {
        Ok(rt) => rt,
        Err(e) => {
            // EAGAIN/ENOMEM: no address space or threads left for its stack.
            errln!("surfvib-plant: failed: cannot start the tick thread: {e}");
            return ExitCode::from(1);
        }
    };
    let (result, setup) = rt.join().expect("the tick thread does not panic");
    // A peer that died without cleaning up (a launcher killed with SIGKILL,
    // whose death sent us here) leaves shared memory that nothing would
    // remove until the next run on this instance: the last process out
    // removes it.
    instance.release_shared_memory();
    let recorded = recorder.drained();
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            errln!("surfvib-plant: failed: {e}");
            return ExitCode::from(1);
        }
    };
    let json = report::plant_report(&report, &settings, &setup, &recorded);
    let recorded = recorder.finish(Some(serde_json::to_string_pretty(&json).expect("JSON")));
    if let Some(dir) = &args.out {
        let write = |name: &str, text: &str| {
            surfvib_shared::private_fs::write(&dir.join(name), text)
                .map_err(|e| errln!("surfvib-plant: writing {name}: {e}"))
                .is_ok()
        };
        let ok = write(
            "plant-report.json",
            &serde_json::to_string_pretty(&json).expect("JSON"),
        ) && write("tick_lateness.hgrm", &report.tick_lateness.hgrm())
            && write("tick_compute.hgrm", &report.tick_compute.hgrm())
            && write("command_latency.hgrm", &report.command_latency.hgrm())
            && write("round_trip.hgrm", &report.round_trip.hgrm());
        if !ok {
            return ExitCode::from(1);
        }
    }
    if let Some((tick, d)) = report.diverged {
        errln!(
            "surfvib-plant: failed: {d}, tick {tick}; the run stopped there, the recording and the report hold every tick up to it"
        );
        return ExitCode::from(1);
    }
    if let Some(e) = &recorded.error {
        // The recorder raised the stop flag: the run ended here, cleanly.
        errln!(
            "surfvib-plant: error: {e}; the run stopped at tick {} ({:.3} s simulated); the recording holds what was written before",
            report.ticks, report.sim_time_s
        );
        return ExitCode::from(1);
    }
    errln!(
        "surfvib-plant: done: {} ticks, {:.1} s simulated in {:.2} s, {} overruns, {} commands applied, {} rejected, {} dropped records",
        report.ticks, report.sim_time_s, report.wall_time_s, report.overruns, report.commands_applied,
        report.commands_rejected, report.dropped_records
    );
    ExitCode::SUCCESS
}

/// Fault injection: `SURFVIB_FAULT_NAN_AT_TICK=K` puts a NaN into the
/// model's state at tick K, so a test can see the divergence guard stop the
/// run.
fn nan_fault() -> Result<Option<u64>, String> {
    match std::env::var("SURFVIB_FAULT_NAN_AT_TICK") {
        Err(_) => Ok(None),
        Ok(v) => {
            let k = v.trim().parse::<u64>().map_err(|_| {
                format!("environment variable SURFVIB_FAULT_NAN_AT_TICK={v:?} is not allowed: use a whole number")
            })?;
            errln!("surfvib-plant: fault injection: a NaN enters the model at tick {k}");
            Ok(Some(k))
        }
    }
}

/// The recorder's options: the fault-injection knobs from the environment
/// (`SURFVIB_FAULT_RECORD_DELAY_US`: sleep before each record written, a
/// slow disk on purpose; `SURFVIB_FAULT_RECORD_QUEUE`: queue capacity in
/// records), and a write error stopping the run.
fn recorder_options() -> Result<recorder::Options, String> {
    let knob = |name: &str| -> Result<Option<u64>, String> {
        match std::env::var(name) {
            Err(_) => Ok(None),
            Ok(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
                format!("environment variable {name}={v:?} is not allowed: use a whole number")
            }),
        }
    };
    let mut o = recorder::Options {
        stop_on_error: Some(&STOP),
        ..recorder::Options::default()
    };
    if let Some(us) = knob("SURFVIB_FAULT_RECORD_DELAY_US")? {
        o.write_delay = std::time::Duration::from_micros(us);
        errln!("surfvib-plant: fault injection: the recorder sleeps {us} us before each record");
    }
    if let Some(n) = knob("SURFVIB_FAULT_RECORD_QUEUE")? {
        if n == 0 {
            return Err(
                "environment variable SURFVIB_FAULT_RECORD_QUEUE=0 is not allowed: use at least 1"
                    .into(),
            );
        }
        o.queue_capacity = n as usize;
        errln!("surfvib-plant: fault injection: the recorder queue holds {n} records");
    }
    Ok(o)
}

/// What the recording holds besides the records.
fn run_meta(a: &Args, p: &Prepared) -> RunMeta {
    let mode = if a.lockstep { "lockstep" } else { "real-time" };
    let mut meta = RunMeta {
        version: env!("CARGO_PKG_VERSION").to_string(),
        config_toml: Some(p.config_toml.clone()),
        ..RunMeta::default()
    };
    let recorded = RecordedSettings {
        core: p.settings.core(),
        limits: p.limits,
        idle_frequency_hz: p.idle_frequency,
    };
    for (k, v) in [
        ("program", "surfvib-plant"),
        ("config_origin", p.config_origin.as_str()),
        ("mode", mode),
        (PLANT_SETTINGS_KEY, recorded.to_json().as_str()),
    ] {
        meta.metadata.insert(k.into(), v.into());
    }
    if let Some(csv) = &p.survey_csv {
        let csv = csv.clone().into_bytes();
        meta.attachments
            .push(("survey.csv".into(), "text/csv".into(), csv));
    }
    meta
}
