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
//! Not in real time: there a run lasts its simulated time anyway, and a
//! second busy thread on a small machine would take CPU from the tick
//! thread or a busy-polling controller.

use std::thread::JoinHandle;
use std::time::Instant;

use surfvib_shared::report::PlantReport;

use super::plan::{Expected, RunPlan};
use crate::error::CliError;
use crate::input::Loaded;
use crate::run::report::{self, Baseline};

/// A baseline and the scenario's event kinds it applied.
type Computed = Result<(Baseline, Vec<String>), CliError>;

/// A baseline started with the run.
pub struct Early {
    expected: Expected,
    thread: JoinHandle<(Computed, f64)>,
}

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
    let (computed, compute_s) = early.unwrap_or_else(|| timed(loaded, sim_time, settle));
    let (baseline, applied) = computed?;
    Ok(Done {
        baseline: Some(baseline),
        applied,
        compute_s: Some(compute_s),
        beside_run,
        wait_s: wait.elapsed().as_secs_f64(),
    })
}

/// The baseline and its compute time, s.
fn timed(loaded: &Loaded, duration: f64, settle: f64) -> (Computed, f64) {
    let t = Instant::now();
    let r = report::baseline(loaded, duration, settle);
    (r, t.elapsed().as_secs_f64())
}

/// The calling thread yields the CPU to the plant and the controller when
/// they want it (nice 19; Linux sets it per thread). Its numbers do not
/// depend on it, only when they are ready.
fn lower_priority() {
    // SAFETY: gettid has no preconditions; setpriority only reads its
    // arguments. A refusal leaves the priority as it was, which is harmless.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, 19);
    }
}
