//! The plant's run options as the user gives them: one clap struct with one
//! set of defaults, parsed by `surfvib-plant`, rendered back into arguments
//! by the launcher, and used as they are by the in-process harnesses, so a
//! default written here is the default everywhere.

use std::ffi::OsString;
use std::path::PathBuf;

/// Everything `surfvib-plant` takes on its command line.
#[derive(clap::Parser, Debug, Clone, PartialEq)]
#[command(
    name = "surfvib-plant",
    version,
    about = "The surfvib drill-string plant process"
)]
pub struct PlantArgs {
    /// Run instance id (isolates this run's shared memory).
    #[arg(long)]
    pub instance: String,
    /// Config TOML (default: the embedded paper well).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Survey CSV instead of the config's trajectory.
    #[arg(long)]
    pub survey: Option<PathBuf>,
    /// Write plant-report.json, latency .hgrm files and the recording here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// With --out: also gather the run pictures' series while recording and
    /// write them to OUT/plot-series.bin at a clean close (what `surfvib
    /// run` draws its pictures from, instead of reading the recording back;
    /// it removes the file then).
    #[arg(long, requires = "out")]
    pub plot_series: bool,
    /// Serve the run live over the Foxglove WebSocket protocol here
    /// (port 0: one the OS picks; the log says which).
    #[arg(long, value_name = "ADDR:PORT")]
    pub live: Option<std::net::SocketAddr>,
    /// Most samples (and ground-truth messages) per wall second the live
    /// view sends (0: every one).
    #[arg(long, value_name = "HZ", default_value_t = crate::recording::LIVE_DEFAULT_MAX_RATE_HZ, allow_negative_numbers = true)]
    pub live_rate_hz: f64,
    #[command(flatten)]
    pub options: PlantOptions,
}

/// The default spin before each real-time deadline, us (`--spin-us`).
pub const REAL_TIME_SPIN_US: f64 = 100.0;

/// How the plant runs: timing, lockstep, watchdog, real-time knobs and the
/// drive limits that replace the config's `[vibrator]` keys.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct PlantOptions {
    /// Simulated time to run, s.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Tick period, ms.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub tick_ms: f64,
    /// Control period, ms (lockstep waits for a command at each boundary).
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub control_period_ms: f64,
    /// Lockstep: deterministic, as fast as plant and controller go.
    #[arg(long)]
    pub lockstep: bool,
    /// Lockstep: wait this long for the answering command, ms.
    #[arg(long, default_value_t = 1000.0, allow_negative_numbers = true)]
    pub lockstep_timeout_ms: f64,
    /// No fresh command for this long -> vibrator to its safe state, ms.
    #[arg(long, default_value_t = 500.0, allow_negative_numbers = true)]
    pub watchdog_ms: f64,
    /// Real time: spin this long before each tick's deadline instead of
    /// sleeping to it, us (0: sleep to the deadline). A tick thread that
    /// sleeps to the deadline wakes late and starts its tick cold: on a
    /// 2-vCPU VM without a cpuidle driver tick lateness p50 16-26 us, tick
    /// compute p50 9.6-11.7 us; spinning the last 100 us gave 0.02 us and
    /// 7.0-7.3 us for a tenth of the tick's core.
    #[arg(long, default_value_t = REAL_TIME_SPIN_US, allow_negative_numbers = true)]
    pub spin_us: f64,
    /// Pin the tick thread to this CPU (default in real time: the last CPU).
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the tick thread (default in real time: 80; 0 = none).
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Wait this long for a controller before tick 0, s.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub wait_for_controller_s: f64,
    /// Ask the kernel to keep every CPU's wake-up latency at most this while
    /// the plant runs (PM QoS, /dev/cpu_dma_latency; 0: idle CPUs poll
    /// instead of halting), or `off`. Default: 0 in real time, off in lockstep.
    #[arg(long, value_name = "US|off", allow_negative_numbers = true)]
    pub wake_latency_us: Option<WakeLatency>,
    #[command(flatten)]
    pub limits: DriveLimitFlags,
}

/// `--wake-latency-us`: a bound on the CPUs' wake-up latency to hold while
/// the plant runs, or none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeLatency {
    Off,
    AtMostUs(u32),
}

impl WakeLatency {
    /// The bound to hold, us: the flag, else the mode's default (0 in real
    /// time, where a CPU halting between ticks makes the next tick slow;
    /// none in lockstep, where no CPU idles for long and polling siblings
    /// only slow the tick thread).
    pub fn bound_us(flag: Option<WakeLatency>, lockstep: bool) -> Option<u32> {
        match flag {
            Some(WakeLatency::Off) => None,
            Some(WakeLatency::AtMostUs(us)) => Some(us),
            None => (!lockstep).then_some(0),
        }
    }
}

impl std::str::FromStr for WakeLatency {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let max = crate::rt::os::MAX_WAKE_LATENCY_US;
        if s == "off" {
            return Ok(WakeLatency::Off);
        }
        match s.parse::<u32>() {
            Ok(us) if us <= max => Ok(WakeLatency::AtMostUs(us)),
            _ => Err(format!(
                "not allowed: a whole number of microseconds from 0 to {max}, or off"
            )),
        }
    }
}

impl std::fmt::Display for WakeLatency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WakeLatency::Off => f.write_str("off"),
            WakeLatency::AtMostUs(us) => write!(f, "{us}"),
        }
    }
}

/// Drive limits given on the command line; each replaces its `[vibrator]` key.
#[derive(clap::Args, Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveLimitFlags {
    /// Largest force amplitude, kN (default: the config's vibrator.max_amplitude_kn).
    #[arg(long, allow_negative_numbers = true)]
    pub max_amplitude_kn: Option<f64>,
    /// Lowest frequency, Hz (default: the config's vibrator.min_frequency_hz).
    #[arg(long, allow_negative_numbers = true)]
    pub min_frequency_hz: Option<f64>,
    /// Highest frequency, Hz (default: the config's vibrator.max_frequency_hz).
    #[arg(long, allow_negative_numbers = true)]
    pub max_frequency_hz: Option<f64>,
    /// Amplitude rate limit, kN/s (default: the config's vibrator.amplitude_rate_kn_per_s).
    #[arg(long, allow_negative_numbers = true)]
    pub amplitude_rate_kn_per_s: Option<f64>,
    /// Frequency rate limit, Hz/s (default: the config's vibrator.frequency_rate_hz_per_s).
    #[arg(long, allow_negative_numbers = true)]
    pub frequency_rate_hz_per_s: Option<f64>,
}

impl Default for PlantOptions {
    /// The defaults the clap attributes above give, so there is no second copy.
    fn default() -> Self {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            options: PlantOptions,
        }
        <Only as clap::Parser>::parse_from(["surfvib-plant"]).options
    }
}

impl PlantOptions {
    /// The flags that differ from the defaults, as `surfvib-plant` parses
    /// them back (a float prints as the shortest text that reads back to the
    /// same value).
    pub fn to_args(&self) -> Vec<OsString> {
        let d = PlantOptions::default();
        let mut out: Vec<OsString> = Vec::new();
        let mut num = |flag: &str, v: f64, default: Option<f64>| {
            if default != Some(v) {
                out.push(format!("--{flag}").into());
                out.push(v.to_string().into());
            }
        };
        num("duration", self.duration, Some(d.duration));
        num("tick-ms", self.tick_ms, Some(d.tick_ms));
        num(
            "control-period-ms",
            self.control_period_ms,
            Some(d.control_period_ms),
        );
        num(
            "lockstep-timeout-ms",
            self.lockstep_timeout_ms,
            Some(d.lockstep_timeout_ms),
        );
        num("watchdog-ms", self.watchdog_ms, Some(d.watchdog_ms));
        num("spin-us", self.spin_us, Some(d.spin_us));
        num(
            "wait-for-controller-s",
            self.wait_for_controller_s,
            Some(d.wait_for_controller_s),
        );
        let l = &self.limits;
        for (flag, v) in [
            ("max-amplitude-kn", l.max_amplitude_kn),
            ("min-frequency-hz", l.min_frequency_hz),
            ("max-frequency-hz", l.max_frequency_hz),
            ("amplitude-rate-kn-per-s", l.amplitude_rate_kn_per_s),
            ("frequency-rate-hz-per-s", l.frequency_rate_hz_per_s),
        ] {
            if let Some(v) = v {
                num(flag, v, None);
            }
        }
        if self.lockstep {
            out.push("--lockstep".into());
        }
        if let Some(cpu) = self.cpu {
            out.extend(["--cpu".into(), cpu.to_string().into()]);
        }
        if let Some(p) = self.fifo {
            out.extend(["--fifo".into(), p.to_string().into()]);
        }
        if let Some(w) = self.wake_latency_us {
            out.extend(["--wake-latency-us".into(), w.to_string().into()]);
        }
        out
    }
}

impl PlantArgs {
    /// The whole command line (without the program name).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut out: Vec<OsString> = vec!["--instance".into(), self.instance.clone().into()];
        for (flag, path) in [
            ("--config", &self.config),
            ("--survey", &self.survey),
            ("--out", &self.out),
        ] {
            if let Some(p) = path {
                out.extend([flag.into(), p.clone().into_os_string()]);
            }
        }
        if self.plot_series {
            out.push("--plot-series".into());
        }
        if let Some(a) = self.live {
            out.extend(["--live".into(), a.to_string().into()]);
            if self.live_rate_hz != crate::recording::LIVE_DEFAULT_MAX_RATE_HZ {
                out.extend([
                    "--live-rate-hz".into(),
                    self.live_rate_hz.to_string().into(),
                ]);
            }
        }
        out.extend(self.options.to_args());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn parse(args: &[OsString]) -> PlantArgs {
        let mut argv: Vec<OsString> = vec!["surfvib-plant".into()];
        argv.extend_from_slice(args);
        PlantArgs::try_parse_from(argv).expect("the rendered arguments parse")
    }

    #[test]
    fn the_defaults_are_the_flags_defaults() {
        let d = PlantOptions::default();
        assert_eq!(d.duration, 30.0);
        assert_eq!(d.tick_ms, 1.0);
        assert_eq!(d.control_period_ms, 100.0);
        assert_eq!(d.watchdog_ms, 500.0);
        assert!(!d.lockstep);
        assert_eq!(d.limits, DriveLimitFlags::default());
        assert!(d.to_args().is_empty(), "{:?}", d.to_args());
    }

    #[test]
    fn rendered_arguments_parse_back_to_the_same_args() {
        let a = PlantArgs {
            instance: "abc".into(),
            config: Some("runs/x/config.toml".into()),
            survey: Some("runs/x/survey.csv".into()),
            out: Some("runs/x".into()),
            plot_series: true,
            live: Some("127.0.0.1:0".parse().unwrap()),
            live_rate_hz: 12.5,
            options: PlantOptions {
                duration: 12.345678901234567,
                tick_ms: 0.5,
                control_period_ms: 50.0,
                lockstep: true,
                lockstep_timeout_ms: 50.0,
                watchdog_ms: 1e-7,
                spin_us: 20.0,
                cpu: Some(1),
                fifo: Some(0),
                wait_for_controller_s: 300.0,
                wake_latency_us: Some(WakeLatency::AtMostUs(25)),
                limits: DriveLimitFlags {
                    max_amplitude_kn: Some(0.0),
                    min_frequency_hz: Some(1.0 / 3.0),
                    max_frequency_hz: None,
                    amplitude_rate_kn_per_s: Some(-1.0),
                    frequency_rate_hz_per_s: Some(2.0),
                },
            },
        };
        assert_eq!(parse(&a.to_args()), a);
        let only_instance = PlantArgs {
            instance: "i".into(),
            config: None,
            survey: None,
            out: None,
            plot_series: false,
            live: None,
            live_rate_hz: crate::recording::LIVE_DEFAULT_MAX_RATE_HZ,
            options: PlantOptions::default(),
        };
        assert_eq!(parse(&only_instance.to_args()), only_instance);
        let off = PlantArgs {
            options: PlantOptions {
                wake_latency_us: Some(WakeLatency::Off),
                ..PlantOptions::default()
            },
            ..only_instance
        };
        assert_eq!(parse(&off.to_args()), off);
    }

    #[test]
    fn the_wake_latency_bound_is_the_flags_else_0_in_real_time_only() {
        assert_eq!(WakeLatency::bound_us(None, false), Some(0));
        assert_eq!(WakeLatency::bound_us(None, true), None);
        let off = Some(WakeLatency::Off);
        assert_eq!(WakeLatency::bound_us(off, false), None);
        assert_eq!(
            WakeLatency::bound_us(Some(WakeLatency::AtMostUs(5)), true),
            Some(5)
        );
        for bad in ["-1", "1.5", "1000001", "on", ""] {
            let e = bad.parse::<WakeLatency>().unwrap_err();
            assert!(e.contains("0 to 1000000, or off"), "{bad}: {e}");
        }
        assert_eq!("1000000".parse(), Ok(WakeLatency::AtMostUs(1_000_000)));
    }
}
