//! After the processes ended: their reports, the no-vibration baseline,
//! the pictures, the run report (JSON and text files with the time each
//! stage took, then an attachment of the recording), what is printed, and
//! the exit code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use surfvib_plant::recording::{AppendError, PreparedAppend};
use surfvib_shared::report::run::RunTiming;
use surfvib_shared::report::{ControllerReport, PlantReport, RunReport};
use surfvib_shared::{errln, out, outln};

use super::plan::RunPlan;
use super::{baseline, plot_series};
use crate::error::{CliError, CliResult};
use crate::output::{print_json, write_text};
use crate::plot;
use crate::run::after;
use crate::run::report::{self, RunInfo};
use crate::run::supervise::Outcome;

/// When the launcher's stages ended, for the report's timing.
pub struct Clock {
    /// The checks are done and the processes are about to start.
    pub planned: Instant,
    /// Both processes have ended.
    pub processes_ended: Instant,
}

/// Reports, writes and prints the run; its exit code.
pub fn finish(
    plan: &RunPlan,
    outcome: Outcome,
    clock: Clock,
    early: Option<baseline::Early>,
) -> CliResult {
    let reports = Instant::now();
    let plant = match plant_report(&plan.out, &outcome) {
        Ok(p) => p,
        Err(end) => return end,
    };
    let controller: Option<ControllerReport> = read_json(&plan.out.join("controller-report.json"));
    let reports_s = reports.elapsed().as_secs_f64();
    let recording = plan.out.join(surfvib_plant::recording::FILE_NAME);
    // The copy that will carry the run report is made while the pictures
    // are drawn: the recording is complete once the plant has exited.
    let copy = start_copy(&recording);
    // The pictures come before the report so that it can say what they cost
    // (they only read the recording, which the attachment does not change),
    // and before the baseline is joined: a baseline still running beside the
    // run then finishes on the other core while they are drawn.
    let drawn = Instant::now();
    let wanted = plan.plots && recording.exists() && !outcome.interrupted && !after::stop_asked();
    let plots = if wanted {
        run_plots(plan, &recording, &plant)
    } else {
        plot_series::discard(&plan.out);
        None
    };
    let plots_s = plots.is_some().then(|| drawn.elapsed().as_secs_f64());
    let base = baseline::finish(early, &plan.loaded, &plant)?;
    let built = Instant::now();
    let info = run_info(plan, &outcome, &plant, base.applied.clone());
    let mut report = report::build(&info, &plant, controller.as_ref(), base.baseline.as_ref());
    let report_s = reports_s + built.elapsed().as_secs_f64();
    report.timing = Some(timing(plan, &clock, &plant, &base, plots_s, report_s));
    let text = report::text(&report);
    write_text(
        &plan.out.join("run-report.json"),
        &(serde_json::to_string_pretty(&report).expect("JSON values serialize") + "\n"),
    )?;
    write_text(&plan.out.join("run-report.txt"), &text)?;
    let attached = Instant::now();
    attach_report(copy, &report);
    tracing::info!(
        "post-run: adding the run report to the recording took {:.3} s; the launcher ran {:.3} s in all",
        attached.elapsed().as_secs_f64(),
        plan.started.elapsed().as_secs_f64()
    );
    let interrupted = outcome.interrupted || after::stop_asked();
    if plan.json {
        print_json(&report);
    } else {
        out!("{text}");
        if let Some(dir) = plots {
            outln!(
                "plots: {}/ (timeseries, profile; .svg and .png)",
                dir.display()
            );
        }
    }
    Ok(exit_code(interrupted, &plant, &outcome))
}

/// The report's timing: each stage's wall time up to now (the report).
fn timing(
    plan: &RunPlan,
    clock: &Clock,
    plant: &PlantReport,
    base: &baseline::Done,
    plots_s: Option<f64>,
    report_s: f64,
) -> RunTiming {
    let processes_s = (clock.processes_ended - clock.planned).as_secs_f64();
    let e = &plan.expected;
    let node_steps = plant.ticks * e.steps_per_tick * e.nodes;
    let total_s = plan.started.elapsed().as_secs_f64();
    let per = |s: f64| s * 1e9 / (node_steps.max(1) as f64);
    RunTiming {
        plan_s: (clock.planned - plan.started).as_secs_f64(),
        start_stop_s: processes_s - plant.wall_time_s,
        run_s: plant.wall_time_s,
        baseline_s: base.compute_s,
        baseline_beside_run: base.beside_run,
        baseline_cached: base.cached,
        baseline_wait_s: base.wait_s,
        plots_s,
        report_s,
        post_run_s: clock.processes_ended.elapsed().as_secs_f64(),
        total_s,
        node_steps,
        run_ns_per_node_step: per(plant.wall_time_s),
        total_ns_per_node_step: per(total_s),
    }
}

/// The plant's report, or how the run ends without one: a problem the
/// supervisor saw fails the run, an interrupted run without a report exits 130.
fn plant_report(out: &Path, outcome: &Outcome) -> Result<PlantReport, CliResult> {
    let plant_report: Option<PlantReport> = read_json(&out.join("plant-report.json"));
    if !outcome.problems.is_empty() {
        let mut msg = outcome.problems.join("; ");
        if plant_report.is_none() {
            msg.push_str(" (no plant report was written)");
        }
        msg.push_str(&format!("; logs above, files in {}", out.display()));
        return Err(Err(CliError::failed(msg)));
    }
    let Some(plant_report) = plant_report else {
        if outcome.interrupted {
            tracing::warn!("interrupted before the plant wrote its report");
            return Err(Ok(ExitCode::from(130)));
        }
        return Err(Err(CliError::failed(format!(
            "the plant ended without writing {}",
            out.join("plant-report.json").display()
        ))));
    };
    Ok(plant_report)
}

/// What the launcher itself knows about the run.
fn run_info(
    plan: &RunPlan,
    outcome: &Outcome,
    plant: &PlantReport,
    baseline_events_applied: Vec<String>,
) -> RunInfo {
    let law = &plan.controller.law;
    RunInfo {
        instance: plan.instance.id().to_string(),
        controller: plan.controller.name().to_string(),
        wait: law
            .as_ref()
            .map(|_| plan.controller.wait.name().to_string()),
        config: plan.loaded.origin.clone(),
        out: plan.out.display().to_string(),
        duration_s: plan.plant.duration,
        settle_s: plant.settle_s,
        period_ms: plan.plant.control_period_ms,
        interrupted: outcome.interrupted,
        launcher_wall_time_s: plan.started.elapsed().as_secs_f64(),
        warnings: with_controller_failure(
            with_stop_warning(
                with_recorder_warnings(outcome.warnings.clone(), plant),
                plant,
                outcome.interrupted,
            ),
            outcome.controller_failed.as_deref(),
        ),
        controller_kills: outcome.controller_kills,
        controller_restarts: outcome.controller_restarts,
        controller_hangs: outcome.controller_hangs,
        lockstep_timeout_ms: plan.lockstep_timeout_ms,
        baseline_events_applied,
    }
}

/// The copy of the recording that [`attach_report`] completes, made on a
/// thread of its own. Dropped on a way out that does not attach (an
/// error), it waits for the thread, whose copy then goes.
struct ReportCopy(Option<std::thread::JoinHandle<Result<PreparedAppend, AppendError>>>);

impl ReportCopy {
    fn join(mut self) -> Result<PreparedAppend, AppendError> {
        let thread = self.0.take().expect("joined once");
        thread.join().expect("the copy does not panic")
    }
}

impl Drop for ReportCopy {
    fn drop(&mut self) {
        if let Some(t) = self.0.take() {
            let _ = t.join();
        }
    }
}

/// The recording carries the run report too, so one file holds the whole
/// run: added to a cleanly closed file by copying its bytes beside it (this
/// half, started as soon as the processes ended), then the attachment and a
/// new summary, and renaming ([`attach_report`]).
fn start_copy(recording: &Path) -> Option<ReportCopy> {
    if !recording.exists() {
        return None;
    }
    let path = recording.to_path_buf();
    std::thread::Builder::new()
        .name("report-copy".into())
        .spawn(move || {
            surfvib_plant::recording::prepare_append(
                &path,
                &mut after::keep_copying(after::rewrite_fault()),
            )
        })
        .map(|t| ReportCopy(Some(t)))
        .map_err(|e| {
            errln!("surfvib run: warning: the run report will not be added to the recording: {e}")
        })
        .ok()
}

/// Ends the copy with the run report and puts it in the recording's place.
/// A failure is a warning: the recording stays as it was.
fn attach_report(copy: Option<ReportCopy>, report: &RunReport) {
    let Some(copy) = copy else {
        return;
    };
    let json = serde_json::to_vec_pretty(report).expect("JSON values serialize");
    let done = copy.join().and_then(|c| {
        // A stop signal that came after the copy's last look at it (the
        // copy ran beside the plots) abandons it all the same.
        if after::stop_asked() {
            return Err(AppendError::Abandoned);
        }
        c.finish("run-report.json", "application/json", &json)
    });
    if let Err(e) = done {
        errln!("surfvib run: warning: the run report was not added to the recording: {e}");
    }
}

/// 130 when interrupted, 1 when someone else stopped the plant or the
/// controller failed on its own, else 0.
fn exit_code(interrupted: bool, plant: &PlantReport, outcome: &Outcome) -> ExitCode {
    if interrupted {
        return ExitCode::from(130);
    }
    if stopped_by_someone_else(plant, outcome.interrupted) {
        return ExitCode::from(1);
    }
    if let Some(why) = &outcome.controller_failed {
        errln!("surfvib: failed: {why}; the plant held its safe state and ran on (outage in the report)");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// The plant stopped early (SIGINT/SIGTERM) although this launcher did not
/// ask it to: someone else ended it, and the run is shorter than asked.
fn stopped_by_someone_else(plant: &PlantReport, interrupted: bool) -> bool {
    !interrupted && plant.stopped_early
}

/// The warnings plus the controller's failure, if it failed.
fn with_controller_failure(mut warnings: Vec<String>, failed: Option<&str>) -> Vec<String> {
    if let Some(why) = failed {
        warnings.push(format!(
            "{why}; the plant held its safe state and ran on, and the run exits 1"
        ));
    }
    warnings
}

/// The launcher's warnings plus one for a plant someone else stopped.
fn with_stop_warning(
    mut warnings: Vec<String>,
    plant: &PlantReport,
    interrupted: bool,
) -> Vec<String> {
    if stopped_by_someone_else(plant, interrupted) {
        warnings.push(format!(
            "the plant was stopped by a signal this launcher did not send, at {:.3} s of \
             simulated time (tick {}); the run is shorter than asked and exits 1",
            plant.sim_time_s, plant.ticks
        ));
    }
    warnings
}

/// The launcher's warnings plus what the plant's recorder lost.
fn with_recorder_warnings(mut warnings: Vec<String>, plant: &PlantReport) -> Vec<String> {
    let d = plant.dropped_records;
    if d > 0 {
        warnings.push(format!(
            "{d} records dropped: the recorder fell behind the plant (slow disk?); the recording misses them, the plant never waited for it"
        ));
    }
    warnings
}

/// The run's pictures into `OUT/plots/`, from the series the plant
/// gathered (or the recording). A picture is a by-product: a failure is a
/// warning, never a failed run.
fn run_plots(plan: &RunPlan, recording: &Path, plant: &PlantReport) -> Option<PathBuf> {
    let dir = plan.out.join("plots");
    let result = surfvib_shared::private_fs::create_dir_all(&dir)
        .map_err(|e| e.to_string())
        .and_then(|()| plot_series::series(&plan.out, recording, plan.instance.id(), plant))
        .and_then(|series| {
            let spec = plan.loaded.spec().ok();
            plot::sources::recording_pictures(&dir, &series, spec.as_ref())
                .map_err(|e| e.to_string())
        });
    match result {
        Ok(_) => Some(dir),
        Err(e) => {
            errln!("surfvib run: warning: no plots in {}: {e}", dir.display());
            None
        }
    }
}

/// A report a process wrote (`None`: missing, unreadable or not the
/// report's schema, which the log says).
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    let text = surfvib_shared::input_file::read_to_string(path, surfvib_shared::input_file::REPORT)
        .ok()?;
    match serde_json::from_str(&text) {
        Ok(v) => Some(v),
        Err(e) => {
            tracing::warn!("{}: not valid JSON: {e}", path.display());
            None
        }
    }
}
