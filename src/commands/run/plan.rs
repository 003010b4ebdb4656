//! Everything that can refuse the user's input, done before anything
//! starts: the flags, the instance, the config with its overrides, the
//! controller, the plant's own checks of its options, the run directory
//! (claimed, the resolved config written into it) and the binaries.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Instant;

use surfvib_controller::law::LAW_NAMES;
use surfvib_plant::setup::{PlantOptions, PlantSetup, WakeLatency};
use surfvib_shared::ipc::Instance;
use surfvib_shared::scenario::{ControllerEvents, ControllerLaw, RunMode, Scenario};

use super::run_dir::{claim_run_dir, write_config};
use super::{Args, WaitArg, WordOrderArg, EVENT_LOCKSTEP_TIMEOUT_MS, EXTERNAL_WAIT_S, MAX_TICK_MS};
use crate::error::CliError;
use crate::input::{non_negative, positive, Loaded, Source};
use crate::output::prepare_dir;

/// `--controller modbus`: the controller process bridges to a PLC.
const MODBUS: &str = "modbus";

/// A checked run, ready to start.
pub struct RunPlan {
    /// When the launcher started (the report's launcher wall time).
    pub started: Instant,
    pub instance: Instance,
    /// The config with the flags' overrides, as the plant reads it.
    pub loaded: Loaded,
    /// The plant's options: duration, tick, period, mode, timeouts.
    pub plant: PlantOptions,
    pub controller: ControllerChoice,
    /// The scenario's controller events, for the launcher.
    pub controller_events: ControllerEvents,
    /// The plant's lockstep timeout when the launcher shortened it, ms.
    pub lockstep_timeout_ms: Option<f64>,
    /// The run directory, and the config (and survey) written into it.
    pub out: PathBuf,
    pub config_path: PathBuf,
    pub survey_path: Option<PathBuf>,
    pub plant_exe: PathBuf,
    /// None with an external controller.
    pub controller_exe: Option<PathBuf>,
    /// Print the report as JSON.
    pub json: bool,
    /// Draw the pictures (not `--no-plots`).
    pub plots: bool,
    /// The plant's numbers for a run of full length.
    pub expected: Expected,
    /// `--live`: the plant serves the run to viewers.
    pub live: Option<LiveChoice>,
}

/// The controller of the run.
pub struct ControllerChoice {
    /// The law's name; None: an external controller.
    pub law: Option<String>,
    pub wait: WaitArg,
    /// The fixed law's amplitude (kN) and frequency (Hz), when given.
    pub amplitude_kn: Option<f64>,
    pub frequency_hz: Option<f64>,
    /// The Modbus device's settings (`--controller modbus` only).
    pub modbus: Option<ModbusChoice>,
}

/// `--controller modbus`: where the device listens and its rules.
#[derive(Debug, Clone)]
pub struct ModbusChoice {
    pub listen: SocketAddr,
    pub word_order: WordOrderArg,
    pub heartbeat_timeout_s: f64,
}

impl ControllerChoice {
    /// The law's name, or "external".
    pub fn name(&self) -> &str {
        self.law.as_deref().unwrap_or("external")
    }
}

/// Checks everything and prepares the run directory; starts nothing.
pub fn plan(args: &Args) -> Result<RunPlan, CliError> {
    let started = Instant::now();
    // Before anything is loaded or started: the children inherit these
    // limits, so this also covers the plant and the controller.
    surfvib_shared::limits::check_run_limits("surfvib run").map_err(CliError::failed)?;
    let flags = Flags::check(args)?;
    let live = live_choice(args)?;
    let instance = claim_instance(args.instance.as_deref(), matches!(flags.law, Some(None)))?;
    let source = Source {
        config: args.scenario.clone(),
        survey: args.survey.clone(),
    };
    let mut loaded = source.load()?;
    args.overrides.apply(&mut loaded.config)?;
    let scenario = loaded.config.scenario.as_ref();
    let lockstep = if args.lockstep || args.real_time {
        args.lockstep
    } else {
        scenario.is_some_and(|s| s.mode == RunMode::Lockstep)
    };
    let controller = choose_controller(&flags, scenario, lockstep)?;
    let controller_events = controller_events(&controller, scenario);
    let lockstep_timeout_ms =
        (lockstep && !controller_events.is_empty()).then_some(EVENT_LOCKSTEP_TIMEOUT_MS);
    let plant = plant_options(&flags, scenario, lockstep, &controller, lockstep_timeout_ms);
    // The plant's own checks of the same options, before anything starts.
    let setup = PlantSetup::new(&loaded, &plant)?;
    let expected = Expected::of(&setup);
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(instance.id()));
    claim_run_dir(&out_dir, args.overwrite)?;
    let out = prepare_dir(&out_dir)?;
    let (config_path, survey_path) = write_config(&out, &source, &loaded)?;
    let plant_exe = sibling("surfvib-plant")?;
    let controller_exe = match controller.law {
        Some(_) => Some(sibling("surfvib-controller")?),
        None => None,
    };
    Ok(RunPlan {
        started,
        instance,
        loaded,
        plant,
        controller,
        controller_events,
        lockstep_timeout_ms,
        out,
        config_path,
        survey_path,
        plant_exe,
        controller_exe,
        json: args.json,
        plots: !args.no_plots,
        expected,
        live,
    })
}

/// What the plant's report will say of a run that goes its full length,
/// known before it starts: the baseline can then be computed beside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expected {
    /// The plant's `sim_time_s` after its last tick, s.
    pub sim_time_s: f64,
    /// The plant's `settle_s`, s.
    pub settle_s: f64,
    /// Nodes of the model.
    pub nodes: u64,
    /// Solver steps per tick.
    pub steps_per_tick: u64,
}

impl Expected {
    /// The numbers by the functions the plant's tick loop and report use,
    /// so they compare equal bit for bit.
    fn of(setup: &PlantSetup) -> Expected {
        let s = &setup.settings;
        Expected {
            sim_time_s: s.sim_time_s(s.ticks),
            settle_s: s.settle_s(),
            nodes: setup.model.nodes() as u64,
            steps_per_tick: s.steps_per_tick(setup.model.dt()),
        }
    }
}

/// The run's flags, each checked on its own.
struct Flags {
    duration: Option<f64>,
    period_ms: f64,
    tick_ms: f64,
    /// Some(None) is `--controller external`.
    law: Option<Option<String>>,
    amplitude_kn: Option<f64>,
    frequency_hz: Option<f64>,
    wait: Option<WaitArg>,
    modbus: Option<ModbusChoice>,
    wake_latency_us: Option<WakeLatency>,
    spin_us: Option<f64>,
}

impl Flags {
    fn check(args: &Args) -> Result<Flags, CliError> {
        let duration = args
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
        let law = match args.controller.as_deref() {
            None => None,
            Some("external") => Some(None),
            Some(l) if LAW_NAMES.contains(&l) || l == MODBUS => Some(Some(l.to_string())),
            Some(other) => {
                return Err(CliError::usage(format!(
                    "--controller {other:?} is not allowed: use one of {}, external or modbus",
                    LAW_NAMES.join(", ")
                )))
            }
        };
        let amplitude_kn = args
            .amplitude
            .map(|a| non_negative("--amplitude", a, "kN"))
            .transpose()?;
        let frequency_hz = args
            .frequency
            .map(|f| positive("--frequency", f, "Hz"))
            .transpose()?;
        let modbus = modbus_flags(args, law.as_ref())?;
        if period_ms < tick_ms {
            return Err(CliError::usage(format!(
                "--period-ms {period_ms} must be at least --tick-ms {tick_ms} (one command per control period)"
            )));
        }
        Ok(Flags {
            duration,
            period_ms,
            tick_ms,
            law,
            amplitude_kn,
            frequency_hz,
            wait: args.wait,
            modbus,
            wake_latency_us: args.wake_latency_us,
            spin_us: args
                .spin_us
                .map(|us| non_negative("--spin-us", us, "us"))
                .transpose()?,
        })
    }
}

/// `--controller modbus` with its flags, or none of them without it.
fn modbus_flags(
    args: &Args,
    law: Option<&Option<String>>,
) -> Result<Option<ModbusChoice>, CliError> {
    let chosen = law.is_some_and(|l| l.as_deref() == Some(MODBUS));
    if !chosen {
        let given = [
            ("--modbus-listen", args.modbus_listen.is_some()),
            ("--modbus-word-order", args.modbus_word_order.is_some()),
            (
                "--modbus-heartbeat-timeout-s",
                args.modbus_heartbeat_timeout_s.is_some(),
            ),
        ];
        if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
            return Err(CliError::usage(format!(
                "{flag} is for --controller modbus; add it, or drop {flag}"
            )));
        }
        return Ok(None);
    }
    let Some(listen) = args.modbus_listen else {
        return Err(CliError::usage(
            "--controller modbus needs --modbus-listen ADDR:PORT (e.g. 127.0.0.1:1502)",
        ));
    };
    let heartbeat_timeout_s = crate::input::duration(
        "--modbus-heartbeat-timeout-s",
        args.modbus_heartbeat_timeout_s.unwrap_or(1.0),
    )?;
    can_listen("--modbus-listen", listen)?;
    Ok(Some(ModbusChoice {
        listen,
        word_order: args.modbus_word_order.unwrap_or(WordOrderArg::Big),
        heartbeat_timeout_s,
    }))
}

/// A process of the run binds `addr` later; a port in use is refused now,
/// before anything starts, rather than as a process that failed.
fn can_listen(flag: &str, addr: std::net::SocketAddr) -> Result<(), CliError> {
    std::net::TcpListener::bind(addr).map(drop).map_err(|e| {
        CliError::usage(format!(
            "{flag} {addr}: cannot listen there: {e}; choose another address or port"
        ))
    })
}

/// `--live [ADDR]` and `--live-rate-hz`: where the plant serves the live
/// view and how many samples per second it sends.
fn live_choice(args: &Args) -> Result<Option<LiveChoice>, CliError> {
    let Some(listen) = args.live else {
        if args.live_rate_hz.is_some() {
            return Err(CliError::usage(
                "--live-rate-hz is for --live; add --live [ADDR], or drop --live-rate-hz",
            ));
        }
        return Ok(None);
    };
    let rate_hz = args
        .live_rate_hz
        .unwrap_or(surfvib_plant::recording::LIVE_DEFAULT_MAX_RATE_HZ);
    if !(rate_hz.is_finite() && rate_hz >= 0.0) {
        return Err(CliError::usage(format!(
            "--live-rate-hz {rate_hz}: not allowed: samples per second >= 0 (0: every one)"
        )));
    }
    can_listen("--live", listen)?;
    Ok(Some(LiveChoice { listen, rate_hz }))
}

/// Where the live view listens and its sample rate bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveChoice {
    pub listen: std::net::SocketAddr,
    pub rate_hz: f64,
}

/// The instance to run on: `--instance` unless another run lives on it (a
/// dead one's files are cleaned), else a fresh one. For an `external`
/// controller, a controller already waiting on it is that controller (one
/// started first, as `bench control --external` does beside this run), not
/// another run: only another run's plant or monitor refuses it.
fn claim_instance(id: Option<&str>, external: bool) -> Result<Instance, CliError> {
    let Some(id) = id else {
        return Ok(Instance::unique());
    };
    let instance = Instance::new(id).map_err(|e| CliError::usage(format!("--instance: {e}")))?;
    // Two runs on one instance would exchange samples and commands.
    instance.remove_stale();
    let live = instance.live_node_names_but(external.then_some("controller"));
    if !live.is_empty() {
        return Err(CliError::usage(format!(
            "--instance {id} is in use by a run that is still going: {}; choose another \
             --instance, or stop that run first",
            live.join(", ")
        )));
    }
    Ok(instance)
}

/// The controller: the flags, else the scenario, else the adaptive law.
fn choose_controller(
    flags: &Flags,
    scenario: Option<&Scenario>,
    lockstep: bool,
) -> Result<ControllerChoice, CliError> {
    let law = flags
        .law
        .clone()
        .unwrap_or_else(|| match scenario.map(|s| s.controller) {
            Some(ControllerLaw::External) => None,
            Some(c) => Some(c.name().to_string()),
            None => Some("adaptive".to_string()),
        });
    let fixed = law.as_deref() == Some("fixed");
    if (flags.amplitude_kn.is_some() || flags.frequency_hz.is_some()) && !fixed {
        return Err(CliError::usage(format!(
            "--amplitude and --frequency set the fixed law, but the controller is {}: add --controller fixed",
            law.as_deref().unwrap_or("external")
        )));
    }
    if flags.modbus.is_some() && lockstep {
        return Err(CliError::usage(
            "--controller modbus runs in real time only: a PLC does not know the plant waits for \
             it; drop --lockstep (or use --real-time with a lockstep scenario)",
        ));
    }
    let fixed_scenario = scenario.filter(|_| fixed);
    Ok(ControllerChoice {
        law,
        wait: flags.wait.unwrap_or(if lockstep {
            WaitArg::Event
        } else {
            WaitArg::Busy
        }),
        amplitude_kn: flags
            .amplitude_kn
            .or(fixed_scenario.and_then(|s| s.fixed_amplitude_kn)),
        frequency_hz: flags
            .frequency_hz
            .or(fixed_scenario.and_then(|s| s.fixed_frequency_hz)),
        modbus: flags.modbus.clone(),
    })
}

/// The scenario's controller events, for the launcher (none with an
/// external controller: the config check refuses that).
fn controller_events(
    controller: &ControllerChoice,
    scenario: Option<&Scenario>,
) -> ControllerEvents {
    match (&controller.law, scenario) {
        (Some(_), Some(s)) => ControllerEvents::of(&s.events),
        _ => ControllerEvents::default(),
    }
}

/// The plant's options: the flags, else the scenario, else the defaults.
fn plant_options(
    flags: &Flags,
    scenario: Option<&Scenario>,
    lockstep: bool,
    controller: &ControllerChoice,
    lockstep_timeout_ms: Option<f64>,
) -> PlantOptions {
    let defaults = PlantOptions::default();
    PlantOptions {
        duration: flags
            .duration
            .or(scenario.map(|s| s.duration_s))
            .unwrap_or(defaults.duration),
        tick_ms: flags.tick_ms,
        control_period_ms: flags.period_ms,
        lockstep,
        lockstep_timeout_ms: lockstep_timeout_ms.unwrap_or(defaults.lockstep_timeout_ms),
        wait_for_controller_s: if controller.law.is_none() {
            EXTERNAL_WAIT_S
        } else {
            defaults.wait_for_controller_s
        },
        wake_latency_us: flags.wake_latency_us,
        spin_us: flags.spin_us.unwrap_or(defaults.spin_us),
        ..defaults
    }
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
