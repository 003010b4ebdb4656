//! `surfvib-controller`: the controller process. It reads the plant's samples
//! over iceoryx2, runs a control law every control period and publishes the
//! commands, until the plant's last sample (exit 0), SIGINT/SIGTERM (exit
//! 0), or a dead plant (exit 3). Bad flags and a plant speaking another
//! protocol exit 2; other failures exit 1. With `--out DIR` it writes
//! `DIR/controller-report.json` at the end, whatever the ending.
//!
//! ```text
//! surfvib-controller --instance ID --law adaptive --wait busy --out runs/ID
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::Duration;
use surfvib_shared::config::MAX_FORCE_KN;
use surfvib_shared::errln;
use surfvib_shared::flags::{at_most, non_negative, positive, DAY_S};

use clap::{Parser, ValueEnum};
use surfvib_controller::ipc::{self, Ending, Hooks, Ports, Wait};
use surfvib_controller::law::ActuatorLimits;
use surfvib_controller::law::{by_name, LawArgs};
use surfvib_controller::modbus::map::WordOrder;
use surfvib_controller::modbus::Device;
use surfvib_controller::runner::{percentiles_us, Runner};
use surfvib_shared::ipc::Instance;
use surfvib_shared::report::controller::{ControllerLatency, PlantSettingsSeen};
use surfvib_shared::report::ControllerReport;

const NAME: &str = "surfvib-controller";
/// `--law modbus`: the Modbus TCP device, not a law of the registry.
const MODBUS: &str = "modbus";

#[derive(Parser)]
#[command(
    name = "surfvib-controller",
    version,
    about = "Surface-vibrator controller: reads plant samples over iceoryx2, runs a control law, publishes commands"
)]
struct Args {
    /// Instance id of the run (the plant's --instance).
    #[arg(long, value_name = "ID")]
    instance: String,
    /// Control law: fixed, scan or adaptive; or modbus: a PLC over Modbus
    /// TCP is the controller (real time only; see --modbus-listen).
    #[arg(long, value_name = "LAW", default_value = "adaptive")]
    law: String,
    /// With --law modbus: the address the Modbus TCP device listens on
    /// (port 0: one the OS chooses; the address is printed).
    #[arg(long, value_name = "ADDR:PORT")]
    modbus_listen: Option<std::net::SocketAddr>,
    /// With --law modbus: word order of the 32-bit floats (big: high word
    /// first; little: low word first).
    #[arg(long, value_enum, default_value_t = WordOrderArg::Big)]
    modbus_word_order: WordOrderArg,
    /// With --law modbus: a heartbeat older than this stops the commands
    /// (the plant's watchdog then acts), s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    modbus_heartbeat_timeout_s: f64,
    /// Amplitude of the fixed law, kN.
    #[arg(long, value_name = "KN", allow_negative_numbers = true)]
    amplitude_kn: Option<f64>,
    /// Frequency of the fixed law, Hz.
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    frequency_hz: Option<f64>,
    /// Control period, ms of simulated time. Default: the plant's (from its
    /// published settings); when given it must match the plant's.
    #[arg(long, value_name = "MS", allow_negative_numbers = true)]
    period_ms: Option<f64>,
    /// How to wait for samples: busy (spin), event (iceoryx2 event + WaitSet)
    /// or listener (iceoryx2 event, blocking wait on the listener).
    #[arg(long, value_enum, default_value_t = WaitArg::Busy)]
    wait: WaitArg,
    /// Write controller-report.json here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Silence after which the plant's liveness is checked, s (a dead
    /// plant is then noticed at once; a live but quiet one resets it).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    plant_timeout_s: f64,
    /// Pin the controller to this CPU (keep it off the plant's tick CPU, so
    /// a busy-polling controller is never queued behind the plant's tick).
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// Fault injection (tests, docs/reliability.md): stop this process
    /// (SIGSTOP) just before it sends the command with this sequence number;
    /// after SIGCONT it sends it, by then an answer to an old sample.
    #[arg(long, value_name = "SEQ", hide = true)]
    fault_stop_before_command: Option<u64>,
    /// How long to wait for the plant's services at start, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    startup_timeout_s: f64,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum WordOrderArg {
    Big,
    Little,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum WaitArg {
    Busy,
    Event,
    Listener,
}

/// Raised by SIGINT/SIGTERM; the loop polls it.
static STOP: AtomicBool = AtomicBool::new(false);
/// The first stop signal that came, for the report: the launcher tells its
/// own stop from someone else's by it.
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    let _ = STOP_SIGNAL.compare_exchange(0, sig, Ordering::Relaxed, Ordering::Relaxed);
    STOP.store(true, Ordering::Relaxed);
}

fn signal_name(sig: i32) -> Option<&'static str> {
    match sig {
        libc::SIGINT => Some("SIGINT"),
        libc::SIGTERM => Some("SIGTERM"),
        libc::SIGHUP => Some("SIGHUP"),
        _ => None,
    }
}

fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only stores to an atomic (async-signal-safe);
        // the sigaction struct is zeroed and then filled in. No SA_RESTART,
        // so a blocking wait returns EINTR and the loop sees the flag.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// Pins the process to one CPU; says so either way, never fails.
fn pin_to(cpu: usize) {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays in
    // bounds for cpu < CPU_SETSIZE (1024).
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if cpu < 1024 {
            libc::CPU_SET(cpu, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        errln!("{NAME}: CPU affinity: pinned to CPU {cpu}");
    } else {
        errln!(
            "{NAME}: CPU affinity to CPU {cpu} refused ({}); running unpinned",
            std::io::Error::last_os_error()
        );
    }
}

fn usage(msg: impl std::fmt::Display) -> ExitCode {
    errln!("{NAME}: error: {msg}");
    ExitCode::from(2)
}

struct Stderr;

impl Hooks for Stderr {
    fn plant_restarted(&mut self, previous_tick: u64, tick: u64) {
        errln!(
            "{NAME}: the plant restarted (tick went back from {previous_tick} to {tick}); carrying on with the new plant"
        );
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = surfvib_shared::limits::check_run_limits(NAME) {
        errln!("{NAME}: failed: {e}");
        return ExitCode::from(1);
    }
    let checked = (|| {
        let instance = Instance::new(&args.instance).map_err(|e| format!("--instance: {e}"))?;
        let day = |flag: &str, v: f64| at_most(flag, positive(flag, v, "s")?, DAY_S, "s");
        let period_s = args
            .period_ms
            .map(|ms| {
                at_most(
                    "--period-ms",
                    positive("--period-ms", ms, "ms")?,
                    DAY_S * 1e3,
                    "ms",
                )
            })
            .transpose()?
            .map(|ms| ms * 1e-3);
        let plant_timeout = day("--plant-timeout-s", args.plant_timeout_s)?;
        let startup = day("--startup-timeout-s", args.startup_timeout_s)?;
        let law_args = LawArgs {
            amplitude_n: args
                .amplitude_kn
                .map(|a| {
                    at_most(
                        "--amplitude-kn",
                        non_negative("--amplitude-kn", a, "kN")?,
                        MAX_FORCE_KN,
                        "kN",
                    )
                })
                .transpose()?
                .map(|a| a * 1e3),
            frequency_hz: args
                .frequency_hz
                .map(|f| {
                    at_most(
                        "--frequency-hz",
                        non_negative("--frequency-hz", f, "Hz")?,
                        1e3,
                        "Hz",
                    )
                })
                .transpose()?,
            period_s: period_s.unwrap_or(0.1),
            plant_limits: None,
        };
        // Checked now, so a bad --law is refused before waiting for a plant;
        // built again with the plant's period and limits once they are known.
        if args.law == MODBUS {
            if args.modbus_listen.is_none() {
                return Err(
                    "--law modbus needs --modbus-listen ADDR:PORT (e.g. 127.0.0.1:1502)"
                        .to_string(),
                );
            }
            day(
                "--modbus-heartbeat-timeout-s",
                args.modbus_heartbeat_timeout_s,
            )?;
        } else {
            if args.modbus_listen.is_some() {
                return Err(format!(
                    "--modbus-listen is for --law modbus, not --law {}",
                    args.law
                ));
            }
            by_name(&args.law, &law_args).map_err(|e| format!("--law: {e}"))?;
        }
        if let Some(dir) = &args.out {
            surfvib_shared::private_fs::create_dir_all(dir).map_err(|e| {
                format!("--out {}: cannot create the directory: {e}", dir.display())
            })?;
        }
        Ok::<_, String>((instance, period_s, plant_timeout, startup, law_args))
    })();
    let (instance, period_s, plant_timeout, startup, law_args) = match checked {
        Ok(v) => v,
        Err(m) => return usage(m),
    };
    let wait = match args.wait {
        WaitArg::Busy => Wait::Busy,
        WaitArg::Event => Wait::Event,
        WaitArg::Listener => Wait::Listener,
    };
    ipc::quiet_iceoryx2();
    install_signal_handlers();
    if let Some(cpu) = args.cpu {
        pin_to(cpu);
    }

    let startup = Duration::from_secs_f64(startup);
    let opened = Ports::open(&instance, wait, startup, &STOP).and_then(|ports| {
        let settings = ports.plant_settings(startup, &STOP)?;
        Ok((ports, settings))
    });
    let (mut ports, plant) = match opened {
        Ok(p) => p,
        Err(e @ ipc::OpenError::Incompatible(_)) => return usage(e),
        Err(e) => {
            errln!("{NAME}: failed: {e}");
            return ExitCode::from(1);
        }
    };
    // The plant's control period is the one its lockstep waits on and its
    // samples are answered at; a different one would only time out.
    if let Some(mine) = period_s {
        if (mine - plant.control_period_s).abs() > 1e-9 * plant.control_period_s.max(1.0) {
            return usage(format!(
                "--period-ms {} does not match the plant's control period of {} ms; leave --period-ms out to use the plant's",
                mine * 1e3,
                plant.control_period_s * 1e3
            ));
        }
    }
    let period_s = plant.control_period_s;
    let mut device = None;
    let law = if args.law == MODBUS {
        let listen = args.modbus_listen.expect("checked above");
        let order = match args.modbus_word_order {
            WordOrderArg::Big => WordOrder::Big,
            WordOrderArg::Little => WordOrder::Little,
        };
        match Device::start(listen, order, args.modbus_heartbeat_timeout_s, &plant) {
            Ok((d, law)) => {
                errln!(
                    "{NAME}: modbus: listening on {} (word order {}, heartbeat timeout {} s)",
                    d.addr(),
                    order.name(),
                    args.modbus_heartbeat_timeout_s
                );
                device = Some(d);
                Box::new(law)
            }
            Err(e) => return usage(format!("--modbus-listen {listen}: cannot listen: {e}")),
        }
    } else {
        match by_name(
            &args.law,
            &LawArgs {
                period_s,
                plant_limits: Some(ActuatorLimits::of_plant(&plant)),
                ..law_args
            },
        ) {
            Ok(l) => l,
            Err(e) => return usage(format!("--law: {e}")),
        }
    };
    if let Err(e) = ports.connect() {
        errln!("{NAME}: failed: {e}");
        return ExitCode::from(1);
    }
    if let Some(seq) = args.fault_stop_before_command {
        errln!("{NAME}: fault injection: stopping (SIGSTOP) before sending command {seq}");
        ports.fault_stop_before_command(seq);
    }
    let mut runner = Runner::new(law, period_s);
    errln!(
        "{NAME}: ready (instance {}, law {}, wait {}, period {} ms, the plant's: tick {} ms, amplitude up to {} kN, {}-{} Hz)",
        instance.id(),
        runner.law_name(),
        wait.name(),
        period_s * 1e3,
        plant.tick_s * 1e3,
        plant.max_amplitude_n * 1e-3,
        plant.min_frequency_hz,
        plant.max_frequency_hz
    );
    let ending = ports.run(
        &mut runner,
        wait,
        Duration::from_secs_f64(plant_timeout),
        &STOP,
        &mut Stderr,
    );
    drop(ports);
    // The last process of a run out removes what a peer killed without
    // cleaning up (e.g. the launcher) left in shared memory.
    instance.release_shared_memory();

    let counts = runner.counts();
    let (ending_name, code) = match &ending {
        Ending::Final => ("final", 0),
        Ending::Stopped => ("stopped", 0),
        Ending::PlantGone { .. } => ("plant_gone", 3),
        Ending::Protocol(_) => ("protocol_mismatch", 2),
        Ending::Failed(_) => ("failed", 1),
    };
    let report = ControllerReport {
        law: runner.law_name().into(),
        wait: wait.name().into(),
        instance: instance.id().into(),
        period_ms: period_s * 1e3,
        plant_settings: PlantSettingsSeen {
            revision: plant.revision,
            tick_s: plant.tick_s,
            control_period_s: plant.control_period_s,
            max_amplitude_kn: plant.max_amplitude_n * 1e-3,
            min_frequency_hz: plant.min_frequency_hz,
            max_frequency_hz: plant.max_frequency_hz,
        },
        ending: ending_name.into(),
        commands_sent: counts.commands_sent,
        samples_seen: counts.samples_seen,
        samples_missed: counts.samples_missed,
        plant_restarts: counts.plant_restarts,
        // The newest sample when the loop ended: where a stop came.
        last_tick: runner.last_sample().map(|(t, _)| t),
        last_sim_time_s: runner.last_sample().map(|(_, t)| t),
        stopped_by_signal: match ending {
            Ending::Stopped => signal_name(STOP_SIGNAL.load(Ordering::Relaxed)).map(Into::into),
            _ => None,
        },
        plant_silent_s: match ending {
            Ending::PlantGone { silent_s } => Some(silent_s),
            _ => None,
        },
        latency_us: ControllerLatency {
            sample: percentiles_us(runner.latency_ns()),
        },
        modbus: device.map(Device::finish),
    };
    if let Some(dir) = &args.out {
        let path = dir.join("controller-report.json");
        let text = serde_json::to_string_pretty(&report).expect("JSON values serialize");
        if let Err(e) = surfvib_shared::private_fs::write(&path, text + "\n") {
            errln!("{NAME}: failed: writing {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    let p50 = report.latency_us.sample.p50.unwrap_or(f64::NAN);
    match ending {
        Ending::Final | Ending::Stopped => errln!(
            "{NAME}: done ({ending_name}): {} samples seen, {} missed, {} commands sent, sample latency p50 {p50:.1} us",
            counts.samples_seen, counts.samples_missed, counts.commands_sent
        ),
        Ending::PlantGone { silent_s } => errln!(
            "{NAME}: plant is gone: no sample for {silent_s:.1} s and no live plant node in instance {} (it died or was killed); stopping after {} samples, {} commands",
            instance.id(),
            counts.samples_seen,
            counts.commands_sent
        ),
        Ending::Protocol(e) => errln!("{NAME}: error: {e}"),
        Ending::Failed(m) => errln!("{NAME}: failed: {m}"),
    }
    ExitCode::from(code)
}
