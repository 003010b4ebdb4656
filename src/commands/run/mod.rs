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
//!
//! In three steps, so that bad input is refused before anything starts:
//! - [`plan`]: every check of what the user gave (flags, config, the
//!   plant's own setup, the run directory, the controller), a refusal exits 2;
//! - [`launch`]: starts the processes and supervises them to the end;
//! - [`finish`]: their reports, the baseline, the run report (files, the
//!   recording's attachment, plots, stdout) and the exit code.
//!
//! Beside a lockstep run, two threads do post-run work early: the
//! [`baseline`] and the plots' series ([`plot_series`], read from the
//! recording as the plant writes it).

mod baseline;
pub(crate) mod baseline_cache;
mod finish;
mod launch;
mod plan;
mod plot_series;
mod run_dir;

use std::path::PathBuf;

use crate::error::CliResult;
use crate::input::Overrides;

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
    /// Control law (fixed, scan, adaptive), `external` to start only the
    /// plant and let another iceoryx2 client (e.g. controller/python)
    /// connect, or `modbus`: a PLC over Modbus TCP is the controller (real
    /// time; needs --modbus-listen; register map: `surfvib modbus-map`).
    /// Default: the scenario's controller, else adaptive.
    #[arg(long, value_name = "LAW|external|modbus")]
    pub controller: Option<String>,
    /// Serve the run live while it runs: the recording's channels over the
    /// Foxglove WebSocket protocol (open ws://ADDR in Foxglove) and a
    /// dashboard page for any browser at http://ADDR/; default
    /// address 127.0.0.1:8765 (port 0: one the OS picks; the log says
    /// which). docs/live.md.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<std::net::SocketAddr>,
    /// With --live: most samples (and ground-truth messages) per wall
    /// second sent to viewers (default 50; 0: every one).
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub live_rate_hz: Option<f64>,
    /// With --controller modbus: the address the Modbus TCP device listens
    /// on, e.g. 127.0.0.1:1502 (port 0: one the OS chooses; the log says
    /// which).
    #[arg(long, value_name = "ADDR:PORT")]
    pub modbus_listen: Option<std::net::SocketAddr>,
    /// With --controller modbus: word order of the 32-bit float registers
    /// (big: high word first, the default; little: low word first).
    #[arg(long, value_enum)]
    pub modbus_word_order: Option<WordOrderArg>,
    /// With --controller modbus: a heartbeat register unchanged for this
    /// long stops the commands, so the plant's watchdog trips, s (default 1).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub modbus_heartbeat_timeout_s: Option<f64>,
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
    /// Ask the kernel to keep every CPU's wake-up latency at most this many
    /// us while the plant runs (PM QoS, /dev/cpu_dma_latency, root's by
    /// default; refused: the plant says so and runs), or `off`. Default: 0
    /// in real time (idle CPUs poll instead of halting, so a tick does not
    /// start with cold caches), off in lockstep.
    #[arg(long, value_name = "US|off", allow_negative_numbers = true)]
    pub wake_latency_us: Option<surfvib_plant::setup::WakeLatency>,
    /// Real time: the plant spins this long before each tick's deadline
    /// instead of sleeping to it, us (0: sleeps to the deadline, waking
    /// tens of us late on a VM). Default: 100.
    #[arg(long, value_name = "US", allow_negative_numbers = true)]
    pub spin_us: Option<f64>,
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
    /// Draw no pictures (plots/): for sweeps and scoring runs that only read
    /// the reports; the plant then gathers no series for them either.
    #[arg(long)]
    pub no_plots: bool,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitArg {
    Busy,
    Event,
    Listener,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum WordOrderArg {
    Big,
    Little,
}

impl WordOrderArg {
    pub(super) fn name(self) -> &'static str {
        match self {
            WordOrderArg::Big => "big",
            WordOrderArg::Little => "little",
        }
    }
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
    let plan = plan::plan(&args)?;
    let planned = std::time::Instant::now();
    let early = baseline::start(&plan);
    let outcome = launch::launch(&plan);
    let clock = finish::Clock {
        planned,
        processes_ended: std::time::Instant::now(),
    };
    finish::finish(&plan, outcome, clock, early)
}
