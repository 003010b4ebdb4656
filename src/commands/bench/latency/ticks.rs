//! Tick lateness and compute time of the real plant loop
//! (`surfvib_plant::rt::tick_loop`) at a given rate, with or without the
//! spin guard, measured the way cyclictest measures wake-up latency: how
//! long after its absolute deadline each tick woke.
//!
//! The loop runs on the paper's well on its own thread with the plant
//! process's real-time requests (mlockall, SCHED_FIFO 80, the last CPU, and
//! the case's CPU wake-up latency bound; each reported, none required) and no controller attached: the watchdog holds
//! the vibrator safe, which does not change the solver's work per tick.
//!
//! [`run_loop`] runs the same loop in lockstep too (`surfvib bench tick`
//! compares the two): with no controller it gives up waiting after
//! [`tick_loop::LOCKSTEP_GIVE_UP`] short timeouts and then runs as fast as
//! it goes, the same ticks, ports and recorder thread as in real time.

use std::sync::atomic::AtomicBool;

use surfvib_plant::model::telemetry::{TelemetryChannel, TelemetryConfig};
use surfvib_plant::model::{Model, ModelSpec};
use surfvib_plant::rt::actuator::{Actuator, DriveLimits};
use surfvib_plant::rt::metrics::Latency;
use surfvib_plant::rt::stages::StageHistograms;
use surfvib_plant::rt::tick_loop::{self, Settings};
use surfvib_plant::rt::{os, recorder};
use surfvib_shared::config::Config;
use surfvib_shared::ipc::Instance;

/// One tick configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickCase {
    pub rate_hz: f64,
    /// Spin guard before each deadline, s (0: sleep all the way).
    pub spin_guard_s: f64,
    /// The bound on the CPUs' wake-up latency held while the loop runs, us
    /// (`None`: none; the plant's real-time default is 0).
    pub wake_latency_us: Option<u32>,
}

/// What one tick run measured.
#[derive(Debug, Clone)]
pub struct TickRun {
    pub case: TickCase,
    /// Solver step, s, and solver steps per tick.
    pub dt_s: f64,
    pub steps_per_tick: u64,
    pub nodes: usize,
    pub ticks: u64,
    /// Ticks whose work ended after the next deadline.
    pub overruns: u64,
    /// Ticks given up because the loop fell more than 10 periods behind.
    pub slipped_ticks: u64,
    pub lateness: Latency,
    pub compute: Latency,
    /// The loop's time per stage.
    pub stages: StageHistograms,
    /// What the OS granted (mlockall, SCHED_FIFO, CPU, wake-up latency), in words.
    pub rt_setup: Vec<String>,
}

/// The paper's well with the largest solver step that is no larger than
/// the default and divides the tick.
fn model_for(tick_s: f64) -> Result<(Model, Config, u64), String> {
    let mut cfg = Config::paper_default();
    let default_dt = Model::new(&ModelSpec::from_config(&cfg, None).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?
        .dt();
    let steps = (tick_s / default_dt - 1e-9).ceil().max(1.0);
    cfg.numerics.dt_s = Some(tick_s / steps);
    let model = Model::new(&ModelSpec::from_config(&cfg, None).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    Ok((model, cfg, steps as u64))
}

/// Runs the plant's tick loop in real time for `duration_s` of wall time.
pub fn run(case: TickCase, duration_s: f64) -> Result<TickRun, String> {
    run_loop(case, duration_s, false)
}

/// Lockstep: how long to wait for the (absent) controller at each of the
/// first boundaries, ns; short, so the timed run is the loop's own work.
const NO_CONTROLLER_TIMEOUT_NS: u64 = 1_000_000;

/// Runs the plant's tick loop for `duration_s` of simulated time, in real
/// time (as much wall time) or in lockstep (as fast as it goes).
pub fn run_loop(case: TickCase, duration_s: f64, lockstep: bool) -> Result<TickRun, String> {
    let tick_s = 1.0 / case.rate_hz;
    let (model, cfg, steps_per_tick) = model_for(tick_s)?;
    let spec = ModelSpec::from_config(&cfg, None).map_err(|e| e.to_string())?;
    let telemetry = TelemetryChannel::new(TelemetryConfig::from_config(&cfg.telemetry))
        .map_err(|e| format!("telemetry: {e}"))?;
    let limits = DriveLimits::default();
    let actuator = Actuator::new(limits, cfg.operation.frequency_hz);
    let ns = |s: f64| (s * 1e9).round() as u64;
    let settings = Settings {
        tick_ns: ns(tick_s),
        ticks: (duration_s / tick_s).round().max(1.0) as u64,
        control_ticks: (0.1 / tick_s).round().max(1.0) as u64,
        lockstep,
        lockstep_timeout_ns: if lockstep {
            NO_CONTROLLER_TIMEOUT_NS
        } else {
            ns(1.0)
        },
        watchdog_ns: ns(0.5),
        spin_guard_ns: ns(case.spin_guard_s),
        max_catchup_ticks: 10,
        wait_for_controller_ns: 0,
        settle_ticks: 0,
        sections: spec.kickoff_landing,
        fault_nan_at_tick: None,
    };
    let (dt_s, nodes) = (model.dt(), model.nodes());
    let instance = Instance::unique();
    let (mut sink, drain) = recorder::start(None).map_err(|e| format!("recorder: {e}"))?;
    let stop = AtomicBool::new(false);
    let cpu = Some(os::cpus().saturating_sub(1));
    let (result, setup) = std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("surfvib-bench-rt".into())
            .spawn_scoped(s, || {
                // The same requests as the plant process's tick thread.
                let mut setup = os::request(true, Some(80), cpu, case.wake_latency_us);
                let r = tick_loop::run(
                    model,
                    telemetry,
                    &[],
                    settings,
                    actuator,
                    &instance,
                    &mut sink,
                    &stop,
                    || {},
                );
                setup.release_wake_latency();
                drop(sink);
                (r, setup)
            })
            .map_err(|e| format!("spawning the tick thread: {e}"))?
            .join()
            .map_err(|_| "the tick thread panicked".to_string())
    })?;
    let _ = drain.join();
    crate::run::release_shared_memory(&instance);
    let report = result.map_err(|e| e.to_string())?;
    Ok(TickRun {
        case,
        dt_s,
        steps_per_tick,
        nodes,
        ticks: report.ticks,
        overruns: report.overruns,
        slipped_ticks: report.slipped_ticks,
        lateness: report.tick_lateness,
        compute: report.tick_compute,
        stages: report.stages,
        rt_setup: setup.lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_solver_step_divides_the_tick() {
        for tick in [1e-3, 1e-4] {
            let (m, _, steps) = model_for(tick).unwrap();
            assert!(((m.dt() * steps as f64) - tick).abs() < 1e-15, "{tick}");
            assert!(m.dt() <= m.stability_limit());
        }
    }
}
