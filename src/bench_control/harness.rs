//! One benchmark run in-process: the plant's per-tick logic and a control
//! law's [`Runner`] in the lockstep loop of
//! [`surfvib_plant::rt::lockstep`], the schedule a `surfvib run --lockstep`
//! keeps between the two processes (the launcher's controller events
//! modelled on simulated time, as that module says).
//!
//! The plant is built by [`PlantSetup`] from the plant's default options
//! ([`PlantOptions::default`]: 500 ms watchdog, the config's drive limits,
//! settle time [`settle_s`](surfvib_plant::setup::settle_s)) with the
//! run's tick, control period and duration, as `surfvib-plant` builds it,
//! and the law is built by [`surfvib_controller::law::by_name`] exactly as
//! the controller process builds it. With no controller events this gives
//! the same samples, commands and statistics as the two processes, to the
//! bit (the test `bench_control_matches_a_lockstep_run` compares it with a
//! real run).

use surfvib_controller::law::ActuatorLimits;
use surfvib_controller::law::{by_name, LawArgs};
use surfvib_controller::runner::Runner;
use surfvib_plant::rt::actuator::DriveLimits;
use surfvib_plant::rt::lockstep::{Controller, Lockstep};
use surfvib_plant::setup::{Loaded, PlantOptions, PlantSetup};
use surfvib_shared::config::Vibrator;
use surfvib_shared::grade;
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::{Gatherer, RunMetrics};

/// The plant's vibrator limits without a `[vibrator]` section (the
/// section's defaults): most amplitude (kN) and the frequency range (Hz).
pub fn plant_limits() -> (f64, f64, f64) {
    let v = Vibrator::default();
    (v.max_amplitude_kn, v.min_frequency_hz, v.max_frequency_hz)
}

/// Length of the WOB blocks kept for the settle time, s.
pub const BLOCK_S: f64 = 1.0;

/// What one run needs.
#[derive(Debug, Clone)]
pub struct RunSpec<'a> {
    /// The scenario (its config as this run has it, and its survey).
    pub loaded: &'a Loaded,
    /// Law name for [`by_name`].
    pub law: &'a str,
    /// `fixed`: amplitude, N, and frequency, Hz.
    pub amplitude_n: Option<f64>,
    pub frequency_hz: Option<f64>,
    pub duration_s: f64,
    /// Plant tick and control period, ms (the `surfvib run` flags).
    pub tick_ms: f64,
    pub period_ms: f64,
}

/// The plant's drive limits as a law takes them (what the plant process
/// publishes in its settings, so the offline runs build laws as the
/// controller process does).
pub fn law_limits(l: &DriveLimits) -> ActuatorLimits {
    ActuatorLimits {
        max_amplitude_n: l.max_amplitude,
        min_frequency_hz: l.min_frequency,
        max_frequency_hz: l.max_frequency,
        amplitude_rate_n_per_s: l.amplitude_rate,
        frequency_rate_hz_per_s: l.frequency_rate,
        envelope: None,
    }
}

/// The law's runner as the lockstep loop's controller, gathering the
/// ground truth and the commands for the run's metrics.
struct Bench<'a> {
    runner: Option<Runner>,
    new_runner: &'a dyn Fn() -> Result<Runner, String>,
    law: &'a str,
    gathered: Gatherer,
}

impl Controller for Bench<'_> {
    fn on_tick(&mut self, sample: &PlantSample, truth: &GroundTruth) {
        self.gathered
            .truth(sample.tick, truth.wob_n, truth.rms_max_m_s2);
    }

    fn answer(&mut self, sample: &PlantSample) -> Result<Option<Command>, String> {
        let Some(rn) = self.runner.as_mut() else {
            return Ok(None);
        };
        let step = rn
            .on_sample(sample, 0)
            .map_err(|e| format!("law {}: {e}", self.law))?;
        if let Some(c) = &step.command {
            self.gathered.command(c);
        }
        Ok(step.command)
    }

    fn kill(&mut self) {
        self.runner = None;
    }

    fn restart(&mut self) -> Result<(), String> {
        self.runner = Some((self.new_runner)()?);
        Ok(())
    }
}

/// Runs one case to its end; the error is a setup problem (config, telemetry, law).
pub fn run(r: &RunSpec) -> Result<RunMetrics, String> {
    let tick_s = r.tick_ms * 1e-3;
    let period_s = r.period_ms * 1e-3;
    let options = PlantOptions {
        duration: r.duration_s,
        tick_ms: r.tick_ms,
        control_period_ms: r.period_ms,
        lockstep: true,
        ..PlantOptions::default()
    };
    let plant = PlantSetup::new(r.loaded, &options).map_err(|e| e.to_string())?;
    let limits = plant.limits;
    let mut lockstep = Lockstep::new(plant).map_err(|e| e.to_string())?;
    let law_args = LawArgs {
        amplitude_n: r.amplitude_n,
        frequency_hz: r.frequency_hz,
        period_s,
        plant_limits: Some(law_limits(&limits)),
    };
    let new_runner = || by_name(r.law, &law_args).map(|l| Runner::new(l, period_s));
    let mut bench = Bench {
        runner: Some(new_runner()?),
        new_runner: &new_runner,
        law: r.law,
        gathered: Gatherer::new(tick_s),
    };
    lockstep.run(&mut bench)?;
    let core = lockstep.core();
    let stats = core.stats();
    let mut m = bench.gathered.finish();
    m.sim_time_s = lockstep.last_tick() as f64 * tick_s;
    m.wob_mean_n = stats.wob.mean();
    m.rop_mean_m_s = stats.rop.mean();
    m.time_in_grade_s = stats.time_in_grade_s.to_vec();
    debug_assert_eq!(m.time_in_grade_s.len(), grade::COUNT);
    m.watchdog_trips = core.watchdog().trips;
    m.envelope_bound_s = core.model().vibrator_saturation().map_or(0.0, |s| s.any_s);
    Ok(m)
}
