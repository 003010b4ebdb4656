//! `surfvib-plant`: the drill-string plant as a real-time process.
//!
//! Steps the model in fixed ticks on a dedicated thread, publishes what the
//! rig's sensors see over iceoryx2, applies the controllers' commands, and
//! writes its report (and the recording) when the run ends or on SIGINT /
//! SIGTERM. Usually started by `surfvib run`; see `--help`.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use surfvib_shared::errln;

use clap::Parser;
use surfvib_plant::recording::{LiveServer, RunMeta};
use surfvib_plant::replay::{RecordedSettings, PLANT_SETTINGS_KEY};
use surfvib_plant::rt::tick_loop;
use surfvib_plant::rt::{os, recorder, report};
use surfvib_plant::setup::{self, Loaded, PlantArgs, PlantSetup, SetupError, WakeLatency};
use surfvib_shared::ipc::Instance;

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

/// The config and survey, and the plant built from them with the flags.
fn prepare(args: &PlantArgs) -> Result<(Loaded, PlantSetup), SetupError> {
    let loaded = setup::load(args.config.as_deref(), args.survey.as_deref())?;
    let mut plant = PlantSetup::new(&loaded, &args.options)?;
    plant.settings.fault_nan_at_tick = nan_fault()?;
    Ok((loaded, plant))
}

fn main() -> ExitCode {
    let args = PlantArgs::parse();
    if let Err(e) = surfvib_shared::limits::check_run_limits("surfvib-plant") {
        errln!("surfvib-plant: failed: {e}");
        return ExitCode::from(1);
    }
    let instance = match Instance::new(&args.instance) {
        Ok(i) => i,
        Err(e) => return usage(e),
    };
    let (loaded, p) = match prepare(&args) {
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

    let options = match recorder_options(args.options.lockstep) {
        Ok(o) => recorder::Options {
            series_of: args.plot_series.then(|| instance.id().to_string()),
            ..o
        },
        Err(e) => return usage(e),
    };
    let live = match args.live {
        None => None,
        Some(_) if !(args.live_rate_hz.is_finite() && args.live_rate_hz >= 0.0) => {
            return usage(format!(
                "--live-rate-hz {}: not allowed: a rate >= 0 (0: every sample)",
                args.live_rate_hz
            ))
        }
        Some(addr) => match LiveServer::start(addr, args.live_rate_hz) {
            Ok(l) => {
                errln!(
                    "surfvib-plant: live: ws://{0} (Foxglove WebSocket; samples at most {1} per second); dashboard http://{0}/",
                    l.addr(),
                    if args.live_rate_hz > 0.0 { args.live_rate_hz.to_string() } else { "every one".into() }
                );
                Some(l)
            }
            Err(e) => return usage(format!("--live {addr}: {e}")),
        },
    };
    let (mut sink, mut recorder) = match recorder::start_with_live(
        args.out.as_deref(),
        &run_meta(&args, &loaded, &p),
        options,
        live,
    ) {
        Ok(r) => r,
        Err(e) => return usage(format!("--out: cannot create the recording: {e}")),
    };
    let lockstep = args.options.lockstep;
    let fifo = match args.options.fifo {
        Some(0) => None,
        Some(p) => Some(p),
        None if lockstep => None,
        None => Some(80),
    };
    let cpu = args
        .options
        .cpu
        .or((!lockstep).then(|| os::cpus().saturating_sub(1)));
    let wake_latency_us = WakeLatency::bound_us(args.options.wake_latency_us, lockstep);
    let settings = p.settings;
    let actuator = p.actuator();
    let inst = instance.clone();
    let rt = std::thread::Builder::new()
        .name("surfvib-rt".into())
        .stack_size(os::THREAD_STACK_BYTES)
        .spawn(move || {
            // Locked memory is for the real-time tick (no page fault in a
            // tick); in lockstep it only costs the start-up the faulting-in
            // of every mapped page (6 ms of the 0.04 s start and stop of a
            // 60 s run here, medians of 8 alternating runs).
            let mut setup = os::request(!lockstep, fifo, cpu, wake_latency_us);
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
            // The run's ticks are over: idle CPUs may halt again while the
            // recording and the report are finished.
            setup.release_wake_latency();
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
/// records), the queue's capacity for the mode, and a write error
/// stopping the run.
fn recorder_options(lockstep: bool) -> Result<recorder::Options, String> {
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
        queue_capacity: if lockstep {
            recorder::LOCKSTEP_QUEUE_CAPACITY
        } else {
            recorder::QUEUE_CAPACITY
        },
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
fn run_meta(a: &PlantArgs, loaded: &Loaded, p: &PlantSetup) -> RunMeta {
    let mode = if a.options.lockstep {
        "lockstep"
    } else {
        "real-time"
    };
    let mut meta = RunMeta {
        version: env!("CARGO_PKG_VERSION").to_string(),
        config_toml: Some(loaded.config_toml()),
        ..RunMeta::default()
    };
    let recorded = RecordedSettings {
        core: p.settings.core(),
        limits: p.limits,
        idle_frequency_hz: p.idle_frequency,
    };
    for (k, v) in [
        ("program", "surfvib-plant"),
        ("config_origin", loaded.origin.as_str()),
        ("mode", mode),
        (PLANT_SETTINGS_KEY, recorded.to_json().as_str()),
    ] {
        meta.metadata.insert(k.into(), v.into());
    }
    if let Some(csv) = &loaded.survey_csv {
        let csv = csv.clone().into_bytes();
        meta.attachments
            .push(("survey.csv".into(), "text/csv".into(), csv));
    }
    meta
}
