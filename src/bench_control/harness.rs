//! One benchmark run in-process: the plant's per-tick logic
//! ([`PlantCore`]) and a control law's [`Runner`] stepped together, tick
//! by tick, on the schedule a `surfvib run --lockstep` keeps between the
//! two processes:
//!
//! - the plant publishes a sample every tick; at each control boundary
//!   (every `period / tick` ticks) the controller answers that sample and
//!   the plant waits for the answer, which it applies at the start of the
//!   next tick (the command arrives after the boundary tick);
//! - the plant is built by [`PlantSetup`] from the plant's default options
//!   ([`PlantOptions::default`]: 500 ms watchdog, the config's drive
//!   limits, settle time [`settle_s`](surfvib_plant::setup::settle_s)) with
//!   the run's tick, control period and duration, as `surfvib-plant` builds
//!   it, and the law is built by
//!   [`surfvib_controller::law::by_name`] exactly as the controller
//!   process builds it.
//!
//! With no controller events this gives the same samples, commands and
//! statistics as the two processes, to the bit (the test
//! `bench_control_matches_a_lockstep_run` compares it with a real run).
//! The launcher's controller events (`controller_kill`,
//! `controller_hang`) are modelled on simulated time: a killed
//! controller answers nothing from the first boundary at or after the
//! trigger (a restarted one starts afresh), a hung one answers nothing
//! until the hang ends. The launcher acts when its monitor sees the
//! trigger, a few control periods later in a real run, so those two
//! scenarios are close to, not identical with, a process run.

use surfvib_controller::law::ActuatorLimits;
use surfvib_controller::law::{by_name, LawArgs};
use surfvib_controller::runner::Runner;
use surfvib_plant::rt::actuator::Limits;
use surfvib_plant::setup::{Loaded, PlantOptions, PlantSetup};
use surfvib_shared::config::Vibrator;
use surfvib_shared::grade;
use surfvib_shared::scenario::{Action, Trigger};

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

/// A controller event on the launcher's side.
#[derive(Debug, Clone, Copy)]
enum ControllerEvent {
    Kill { restart_after_s: Option<f64> },
    Hang { duration_s: f64 },
}

/// The plant's drive limits as a law takes them (what the plant process
/// publishes in its settings, so the offline runs build laws as the
/// controller process does).
pub fn law_limits(l: &Limits) -> ActuatorLimits {
    ActuatorLimits {
        max_amplitude_n: l.max_amplitude,
        min_frequency_hz: l.min_frequency,
        max_frequency_hz: l.max_frequency,
        amplitude_rate_n_per_s: l.amplitude_rate,
        frequency_rate_hz_per_s: l.frequency_rate,
        envelope: None,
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
    let (ticks, control_ticks, tick_ns) = (
        plant.settings.ticks,
        plant.settings.control_ticks,
        plant.settings.tick_ns,
    );
    let limits = plant.limits;
    // The launcher's events, read before the plant takes the timeline.
    let mut pending: Vec<(Trigger, ControllerEvent)> = plant
        .events
        .iter()
        .filter_map(|e| match e.action {
            Action::ControllerKill { restart_after_s } => {
                Some((e.trigger, ControllerEvent::Kill { restart_after_s }))
            }
            Action::ControllerHang { duration_s } => {
                Some((e.trigger, ControllerEvent::Hang { duration_s }))
            }
            _ => None,
        })
        .collect();
    let mut core = plant.into_core().map_err(|e| e.to_string())?;
    let law_args = LawArgs {
        amplitude_n: r.amplitude_n,
        frequency_hz: r.frequency_hz,
        period_s,
        plant_limits: Some(law_limits(&limits)),
    };
    let new_runner = || by_name(r.law, &law_args).map(|l| Runner::new(l, period_s));
    let mut runner = Some(new_runner()?);
    let (mut hung_until, mut restart_at): (Option<f64>, Option<f64>) = (None, None);

    let mut gathered = Gatherer::new(tick_s);
    let mut k = 0u64;
    loop {
        let last = k == ticks;
        let (sample, truth) = core.tick(k, last);
        if let Some((tick, d)) = core.diverged() {
            return Err(format!("{d}, tick {tick}"));
        }
        gathered.truth(k, truth.wob_n, truth.rms_max_m_s2);
        if last || core.ended() {
            break;
        }
        if k % control_ticks == 0 {
            let t = sample.sim_time_s;
            if hung_until.is_some_and(|u| t >= u) {
                hung_until = None;
            }
            if runner.is_none() && restart_at.is_some_and(|at| t >= at) {
                restart_at = None;
                runner = Some(new_runner()?);
            }
            while let Some(i) = pending.iter().position(|(trigger, _)| match *trigger {
                Trigger::Time(at) => t >= at,
                Trigger::BitDepth(d) => truth.bit_depth_m >= d,
            }) {
                let (_, e) = pending.remove(i);
                match e {
                    ControllerEvent::Kill { restart_after_s } if runner.is_some() => {
                        runner = None;
                        hung_until = None;
                        restart_at = restart_after_s.map(|d| t + d);
                    }
                    ControllerEvent::Hang { duration_s } if runner.is_some() => {
                        let until = t + duration_s;
                        hung_until = Some(hung_until.map_or(until, |u| u.max(until)));
                    }
                    _ => {}
                }
            }
            if let (Some(rn), None) = (runner.as_mut(), hung_until) {
                let step = rn
                    .on_sample(&sample, 0)
                    .map_err(|e| format!("law {}: {e}", r.law))?;
                if let Some(mut c) = step.command {
                    // A monotonic send time, as the process's clock gives:
                    // the plant tells a restarted controller from a repeat by it.
                    c.send_time_ns = (k + 1) * tick_ns;
                    gathered.command(&c);
                    core.command(&c);
                }
            }
        }
        k += 1;
    }
    let stats = core.stats();
    let mut m = gathered.finish();
    m.sim_time_s = k as f64 * tick_s;
    m.wob_mean_n = stats.wob.mean();
    m.rop_mean_m_s = stats.rop.mean();
    m.time_in_grade_s = stats.time_in_grade_s.to_vec();
    debug_assert_eq!(m.time_in_grade_s.len(), grade::COUNT);
    m.watchdog_trips = core.watchdog().trips;
    m.envelope_bound_s = core.model().vibrator_saturation().map_or(0.0, |s| s.any_s);
    Ok(m)
}
