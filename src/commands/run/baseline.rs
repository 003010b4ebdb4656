//! The run report's no-vibration baseline, computed beside a lockstep run.
//!
//! The baseline depends only on the config, the run's simulated time and
//! its settle time ([`report::baseline`]). For a lockstep run those are known
//! before the plant starts ([`Expected`]), so the baseline is started on a
//! thread of its own with the run and is usually done when the plant is: it
//! no longer adds its solver time after the run. The plant's report decides:
//! if it ended at another time (stopped, diverged) the early result is
//! dropped and the baseline is computed after the run, as before, over what
//! the plant ran. Either way it is the same function on the same inputs, so
//! the same numbers to the bit.
//!
//! Both read and fill the [`super::baseline_cache`]: a run whose inputs
//! an earlier run had takes that run's numbers (the same bits) instead.
//!
//! Not in real time: there a run lasts its simulated time anyway, and a
//! second busy thread on a small machine would take CPU from the tick
//! thread or a busy-polling controller.

use std::thread::JoinHandle;
use std::time::Instant;

use surfvib_shared::report::PlantReport;

use super::baseline_cache as cache;
use super::plan::{Expected, RunPlan};
use crate::error::CliError;
use crate::input::Loaded;
use crate::run::report::{self, Baseline};

/// A baseline and the scenario's event kinds it applied.
type Computed = Result<(Baseline, Vec<String>), CliError>;

/// A baseline started with the run.
pub struct Early {
    expected: Expected,
    thread: JoinHandle<Timed>,
}

/// A baseline, the time it took, s, and whether it came from the cache.
type Timed = (Computed, f64, bool);

/// The baseline the run report uses, and what it cost.
pub struct Done {
    /// `None`: the run ended before the statistics start.
    pub baseline: Option<Baseline>,
    /// The scenario's event kinds it applied.
    pub applied: Vec<String>,
    /// Its compute time, s (`None`: none computed).
    pub compute_s: Option<f64>,
    /// It was computed beside the run.
    pub beside_run: bool,
    /// It was read from the cache, not computed.
    pub cached: bool,
    /// Wall time the launcher waited for it after the processes ended, s.
    pub wait_s: f64,
}

/// Starts the baseline of a lockstep run of full length on its own thread
/// (`None`: real time, no statistics, or a scenario that may end the run
/// early, whose length is then not known).
pub fn start(plan: &RunPlan) -> Option<Early> {
    let e = plan.expected;
    let may_end_early = plan
        .loaded
        .config
        .scenario
        .as_ref()
        .is_some_and(|s| s.events.iter().any(|ev| ev.action.kind() == "end"));
    if !plan.plant.lockstep || e.sim_time_s <= e.settle_s || may_end_early {
        return None;
    }
    let loaded = plan.loaded.clone();
    let thread = std::thread::Builder::new()
        .name("baseline".into())
        .spawn(move || {
            lower_priority();
            timed(&loaded, e.sim_time_s, e.settle_s)
        })
        .ok()?;
    Some(Early {
        expected: e,
        thread,
    })
}

/// The baseline over the plant's statistics window: the early one when the
/// plant ran the length it was started for, else computed now.
pub fn finish(
    early: Option<Early>,
    loaded: &Loaded,
    plant: &PlantReport,
) -> Result<Done, CliError> {
    let (sim_time, settle) = (plant.sim_time_s, plant.settle_s);
    if sim_time <= settle {
        tracing::warn!(
            "the run ended at {sim_time:.1} s, before the statistics start ({settle:.1} s): no WOB/ROP statistics"
        );
        return Ok(Done {
            baseline: None,
            applied: Vec::new(),
            compute_s: None,
            beside_run: false,
            cached: false,
            wait_s: 0.0,
        });
    }
    let wait = Instant::now();
    // Bitwise equality: the early run used exactly the plant's numbers.
    let same = |e: &Expected| {
        e.sim_time_s.to_bits() == sim_time.to_bits() && e.settle_s.to_bits() == settle.to_bits()
    };
    let early = early
        .filter(|e| same(&e.expected))
        .and_then(|e| e.thread.join().ok());
    let beside_run = early.is_some();
    let (computed, compute_s, cached) = early.unwrap_or_else(|| timed(loaded, sim_time, settle));
    let (baseline, applied) = computed?;
    Ok(Done {
        baseline: Some(baseline),
        applied,
        compute_s: Some(compute_s),
        beside_run,
        cached,
        wait_s: wait.elapsed().as_secs_f64(),
    })
}

/// The baseline, from the cache or computed (and then stored), with the
/// time that took.
fn timed(loaded: &Loaded, duration: f64, settle: f64) -> Timed {
    let t = Instant::now();
    let cache = cache::dir().zip(cache::Key::new(loaded, duration, settle));
    if let Some(hit) = cache.as_ref().and_then(|(dir, key)| cache::read(dir, key)) {
        return (Ok(hit), t.elapsed().as_secs_f64(), true);
    }
    let r = report::baseline(loaded, duration, settle);
    if let (Ok((b, applied)), Some((dir, key))) = (&r, &cache) {
        if let Err(e) = cache::write(dir, key, b, applied) {
            tracing::debug!("baseline cache {}: not stored: {e}", dir.display());
        }
    }
    (r, t.elapsed().as_secs_f64(), false)
}

/// The calling thread yields the CPU to the plant and the controller when
/// they want it: SCHED_IDLE, so the scheduler counts a core running only
/// this thread as idle and wakes the controller and the recorder there,
/// not on the tick thread's core (nice 19 alone did not: with both cores
/// busy a woken controller landed beside the tick thread, and a config's
/// first lockstep run was ~20% slower than a repeat). Nice 19 where
/// SCHED_IDLE is refused. Linux sets both per thread. Its numbers do not
/// depend on it, only when they are ready.
pub(super) fn lower_priority() {
    if surfvib_plant::rt::os::idle_priority() {
        return;
    }
    // SAFETY: gettid has no preconditions; setpriority only reads its
    // arguments. A refusal leaves the priority as it was, which is harmless.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, 19);
    }
}
